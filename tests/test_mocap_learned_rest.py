"""The real-data study's learned rest posture: leave one development trial out."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_close

from experiments._mocap_run import configs, learned_rests
from experiments.estimation_mocap import SETTINGS


def test_learned_rest_leaves_each_trial_out(rng):
    fits = {f"T{k}": rng.normal(size=(5 + k, 10)) + k for k in range(4)}
    every, loo = learned_rests(fits)
    assert_close(every, np.median(np.concatenate(list(fits.values())), axis=0), atol=0.0)
    for code in fits:
        others = np.concatenate([q for c, q in fits.items() if c != code])
        assert_close(loo[code], np.median(others, axis=0), atol=0.0)
    # A trial's own postures do not enter its posture: shifting them leaves it unchanged.
    shifted = {**fits, "T0": fits["T0"] + 100.0}
    assert_close(learned_rests(shifted)[1]["T0"], loo["T0"], atol=0.0)


def test_learned_rest_needs_two_trials_and_a_posture(rng):
    with pytest.raises(ValueError, match="two development trials"):
        learned_rests({"T0": rng.normal(size=(5, 10))})
    settings = {**SETTINGS, "pf": {**SETTINGS["pf"], "rest_posture": "learned"}}
    with pytest.raises(ValueError, match="learned"):
        configs(settings)
    pf, _, _ = configs(settings, np.full(10, 0.1))
    assert_close(np.asarray(pf.prior_mean), np.full(10, 0.1), atol=0.0)
