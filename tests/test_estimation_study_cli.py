"""The synthetic study end to end on its ``--quick`` subset (2 participants x 2 tasks), each
trial cut to its first 5 s (``--steps 500``)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from estimation import WORKING_POSTURE_FILTER
from experiments.estimation_study.__main__ import main
from experiments.estimation_study.estimators import FILTERS, METHODS
from experiments.estimation_study.rest_model import rest_scale
from experiments.estimation_study.run import run_study
from experiments.estimation_study.tuning import TUNE_GRID, tune_config


def test_rest_scale_weighs_joints_as_the_spring_holds_them():
    spring = WORKING_POSTURE_FILTER.restoring
    k, scale = np.asarray(spring.stiffness), rest_scale(spring)
    # A spring of stiffness k pulls with weight k: k * scale^2 is the same on every joint.
    np.testing.assert_allclose(k * scale**2, k[3] * math.radians(20.0) ** 2, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(spring.damping), 2.0 * np.sqrt(k), rtol=1e-12)
    # The library's default is a point of the study's tuning grid.
    points = [tune_config(p, 10) for p in TUNE_GRID]
    assert any(np.array_equal(np.asarray(c.restoring.stiffness), k)
               and c.accel_std == WORKING_POSTURE_FILTER.accel_std for c in points)


@pytest.mark.slow
def test_quick_study_writes_every_method(tmp_path):
    assert main(["--quick", "--steps", "500", "--out", str(tmp_path)]) == 0
    res = json.loads((tmp_path / "results.json").read_text())
    assert res["settings"]["n_steps"] == 500
    assert set(res["summary"]) == set(METHODS)
    for m in METHODS:
        overall = res["summary"][m]["overall"]
        assert np.isfinite(overall["median_deg"]) and overall["median_deg"] >= 0.0
    for m in FILTERS:
        assert 0.0 <= res["summary"][m]["coverage_2sd"] <= 1.0
    assert set(res["null_space_reference"]) == {"rest", "learned", "population", "own"}
    # The restoring force holds the directions the hand leaves open; the paper's model does not
    # (in this subset 6.4 against 12.0 deg).
    s = res["summary"]
    assert s["particle_filter_rest"]["overall"]["median_deg"] < (
        0.6 * s["particle_filter"]["overall"]["median_deg"])
    for name in ("results.md", "deviation_boxplot.png", "max_rula.png"):
        assert (tmp_path / name).stat().st_size > 0
    assert len(res["settings"]["learned_rest_posture_deg"]) == 10


@pytest.mark.parametrize("bad", [0, 1, 1001, 2.5, True])
def test_a_trial_length_outside_the_trials_is_refused(bad):
    with pytest.raises(ValueError, match="n_steps"):
        run_study(quick=True, n_steps=bad)
