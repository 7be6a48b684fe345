"""The real-data study's learned rest posture: leave one development trial out."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_close

from experiments._mocap_run import configs, learned_rests, spring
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


def test_spring_groups_the_joints_and_damps_critically():
    k, c = spring(100.0, 20.0, 1.0, 8.8)
    assert k == (100.0,) * 3 + (20.0,) * 4 + (1.0,) + (8.8,) * 2
    assert_close(np.asarray(c), 2.0 * np.sqrt(np.asarray(k)), atol=1e-3)
    # The study's settings are such a spring, and reach the filter joint by joint.
    assert_close(np.asarray(SETTINGS["pf"]["damping"]),
                 2.0 * np.sqrt(np.asarray(SETTINGS["pf"]["stiffness"])), atol=1e-3)
    pf, _, _ = configs(SETTINGS, np.zeros(10))
    assert_close(np.asarray(pf.stiffness), np.asarray(SETTINGS["pf"]["stiffness"]), atol=0.0)
    # (trunk, arm) pairs still spread over the three trunk and seven arm joints.
    pair = configs({**SETTINGS, "pf": {**SETTINGS["pf"], "stiffness": (100.0, 4.0)}},
                   np.zeros(10))[0]
    assert_close(np.asarray(pair.stiffness), np.array([100.0] * 3 + [4.0] * 7), atol=0.0)
