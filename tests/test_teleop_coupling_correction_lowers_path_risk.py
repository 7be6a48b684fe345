"""The automatic coupling correction (``LoopConfig.correction``): the chosen scale and offset
lower the rest of the task's exact RULA against the unchanged mapping, the follower's command
stays continuous when a correction is applied (the scale by re-indexing, the offset by a
bounded-rate drift), and bad settings are named.

Oracles: the rest of the task's path built segment by segment in NumPy (``rest_path_oracle``),
replayed by the per-step NumPy replay (``replay_oracle``), exact RULA recomputed; the
command's step against the leader's own step times the scale, plus the drift's bound.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import teleop_loop_cases as C
from rest_path_oracle import np_path_cost, np_rest_path

import optimize as O
import teleop as T

DT = 0.01
# The risky posture of the reconfiguration's test (RULA 5, the path inside the workspace).
Q_REACH = np.asarray(C.Q0) + np.radians([15.0, 11, -11, -5, 24, 18, 23, 26, -14, 9])
CONFIG = T.CorrectionConfig(path=T.RestPathConfig(n_steps=24),
                            cem=O.CEMConfig(n_samples=48, n_elite=8, n_iters=5))


def test_the_chosen_mapping_lowers_the_rest_of_the_tasks_rula():
    task, leader = C.TASK, T.LeaderConfig()
    start_p, start_r = (jnp.asarray(x) for x in (T.FOLLOWER_HOME_POSITION,
                                                   T.FOLLOWER_HOME_ROTATION))
    choose = jax.jit(T.choose_correction)
    res = choose(jax.random.key(0), jnp.asarray(Q_REACH), C.PARAMS, task, 0, start_p, start_r,
                 T.CouplingConfig(), leader, CONFIG)
    assert bool(res.improved) and float(res.cost) < float(res.cost_before)
    scale, offset = np.asarray(res.scale), np.asarray(res.offset)
    assert np.all(scale >= 0.5 - 1e-12) and np.all(scale <= 2.0 + 1e-12)
    assert np.all(np.abs(offset) <= 0.08 + 1e-12)
    lo, hi = (np.asarray(b) for b in T.workspace_bounds(leader, jnp.float64))
    path = CONFIG.path

    def plain(scale, lead):
        tw, dt, _ = np_rest_path(np.asarray(task.positions), np.asarray(task.rotations), 0,
                                 np.asarray(start_p), np.asarray(start_r), scale, np.eye(3),
                                 path.n_steps, path.speed, path.angular_speed,
                                 path.min_segment_s, lead)
        return np_path_cost(Q_REACH, tw, dt, C.PARAMS, CONFIG.replay, lo, hi)

    cost_before, rula_before = plain(np.ones(3), None)
    cost_after, rula_after = plain(scale, offset)
    # The library's costs, re-evaluated independently, and the RULA itself lower.
    np.testing.assert_allclose([cost_before, cost_after], [res.cost_before, res.cost],
                               rtol=0, atol=1e-9)
    assert rula_after < rula_before, (rula_after, rula_before)


def test_the_drift_is_bounded_and_adds_up():
    step = jax.jit(T.drift_step)
    left = jnp.array([0.03, -0.04, 0.0])
    total, n = np.zeros(3), 0
    while float(jnp.linalg.norm(left)) > 0 and n < 1000:
        delta, left = step(left, DT, 0.02)
        assert float(jnp.linalg.norm(delta)) <= 0.02 * DT + 1e-15
        total += np.asarray(delta)
        n += 1
    np.testing.assert_allclose(total, [0.03, -0.04, 0.0], rtol=0, atol=1e-12)
    # |o| / (v dt) steps, one more where rounding leaves a remainder below a step
    assert int(np.ceil(0.05 / (0.02 * DT) - 1e-9)) <= n <= int(np.ceil(0.05 / (0.02 * DT))) + 1
    delta, left = step(jnp.zeros(3), DT, 0.02)
    assert not np.any(np.asarray(delta)) and not np.any(np.asarray(left))


@pytest.fixture(scope="module")
def corrected_run():
    cfg = C.corrections_config(max_corrections=8)
    run = jax.tree.map(np.asarray, C.SIMULATE(jax.random.key(5), jnp.asarray(Q_REACH), 0.0, cfg))
    return cfg, run


def test_the_loop_applies_corrections_and_keeps_the_command_continuous(corrected_run):
    cfg, run = corrected_run
    assert run.n_corrections[-1] >= 1 and np.all(run.engaged)
    changed = np.flatnonzero(np.any(run.scale[1:] != run.scale[:-1], axis=1)) + 1
    assert changed.size or np.any(run.scale != 1.0), "a correction must change the mapping"
    # Each step the command moves by the leader's step times the scale in force, plus at most
    # the drift of the offset (times the scale): no jump where the scale changes.
    step = np.diff(run.command, axis=0)
    own = run.scale[1:] * np.diff(run.grip, axis=0)
    bound = np.max(run.scale[1:], axis=1) * float(cfg.correction.drift_speed) * DT
    assert np.all(np.linalg.norm(step - own, axis=1) <= bound + 1e-12)


def test_the_corrected_run_still_reaches_its_goals_in_order(corrected_run):
    _, run = corrected_run
    assert np.all(np.diff(run.goal) >= 0)
    passed = np.flatnonzero(np.diff(run.goal) > 0)
    assert passed.size >= 1
    tol = float(C.TASK.position_tolerance)
    assert np.all(run.goal_position_error[passed] <= tol + 1e-12)


@pytest.mark.parametrize("change, match", [
    (dict(max_corrections=-2), "max_corrections"),
    (dict(max_corrections=0.5), "max_corrections"),
    (dict(scale_lower=np.array([0.0, 1.0, 1.0])), "scale_lower"),
    (dict(scale_upper=np.array([0.4, 2.0, 2.0])), "scale_upper"),
    (dict(scale_lower=np.ones(2)), "scale_lower"),
    (dict(offset_max=np.array([-0.1, 0.1, 0.1])), "offset_max"),
    (dict(drift_speed=0.0), "drift_speed"),
    (dict(twist_weight=-1.0), "twist_weight"),
    (dict(log_scale_std=0.0), "log_scale_std"),
    (dict(offset_std=float("inf")), "offset_std"),
])
def test_bad_correction_settings_are_named(change, match):
    with pytest.raises(ValueError, match=match):
        T.CorrectionConfig(**change)
