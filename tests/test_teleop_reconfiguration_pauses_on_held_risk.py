"""Interface reconfiguration in the loop (``LoopConfig.reconfigure``, the paper's Eq. 7): the
watch pauses on held high risk and not on a brief spike, the follower holds while clutched and
its command has no jump at the re-engage, the person ends the pause near the resume posture,
the resume posture's rest of the task is no worse than the posture at the pause, and bad
settings are named.

Oracles: a plain Python count of the high-risk run (and ``optimize.high_risk_steps``); the rest
of the task's path built segment by segment in NumPy (``rest_path_oracle``); its replay by the
per-step NumPy replay (``replay_oracle``) and exact RULA recomputed.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import teleop_loop_cases as C
from rest_path_oracle import np_path_cost, np_rest_path

import kinematics as K
import optimize as O
import teleop as T

DT = 0.01
HOLD_S = 0.5
# A posture of RULA 5 whose hand still has the reach/place path inside the leader's
# workspace: trunk bent and turned, the arm out to the side, the wrist bent and turned.
Q_RISKY = np.asarray(C.Q0) + np.radians([15.0, 11, -11, -5, 24, 18, 23, 26, -14, 9])


def _watch(grand, dt, config):
    def step(s, g):
        s = T.watch_update(s, g, True, dt, config)
        return s, s.high_s >= config.hold_s - 0.5 * dt
    return jax.lax.scan(step, T.pause_init(jnp.float64), grand)[1]


WATCH = jax.jit(_watch)


def _plain_flags(grand, dt, threshold, hold_s):
    """Plain Python: step i is flagged when the run of high steps ending there lasts hold_s."""
    need, run, out = int(np.ceil(hold_s / dt - 1e-6)), 0, []
    for g in grand:
        run = run + 1 if g >= threshold else 0
        out.append(run >= max(need, 1))
    return np.array(out)


def test_the_watch_flags_held_high_risk_as_a_plain_count(rng):
    for _ in range(40):
        g = rng.choice([2, 4, 5, 6, 7], size=60, p=[0.15, 0.2, 0.25, 0.2, 0.2])
        thr, hold = float(rng.integers(3, 8)), float(rng.choice([0.03, 0.05, 0.1]))
        cfg = T.PauseConfig(risk_threshold=thr, hold_s=hold)
        got = np.asarray(WATCH(jnp.asarray(g), DT, cfg))
        np.testing.assert_array_equal(got, _plain_flags(g, DT, thr, hold))
        # the same held runs as optimize's rule on a recorded task
        assert got.any() == bool(np.any(O.high_risk_steps(jnp.asarray(g), DT, thr, hold)))


def test_a_brief_spike_does_not_pause_and_a_held_one_does():
    cfg = T.PauseConfig(risk_threshold=5.0, hold_s=HOLD_S)
    need = int(round(HOLD_S / DT))
    spike = np.array([3] * 20 + [7] * (need - 1) + [3] * 20)
    held = np.array([3] * 20 + [7] * need + [3] * 20)
    assert not np.any(WATCH(jnp.asarray(spike), DT, cfg))
    flags = np.asarray(WATCH(jnp.asarray(held), DT, cfg))
    assert np.flatnonzero(flags).tolist() == [20 + need - 1]


def test_the_rest_path_matches_a_plain_construction():
    task = C.TASK
    scale = np.array([1.5, 0.8, 1.2])
    r_lf = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
    path = T.RestPathConfig(n_steps=40)
    start_p = np.asarray(task.positions[1]) + np.array([0.01, -0.02, 0.03])
    start_r = np.asarray(task.rotations[1])
    f = jax.jit(T.rest_path_twists)
    for goal, lead in ((2, None), (0, np.array([0.03, 0.0, -0.04])), (5, None)):
        tw, dt, total = f(task, goal, jnp.asarray(start_p), jnp.asarray(start_r),
                          T.CouplingConfig(scale, r_lf), path,
                          None if lead is None else jnp.asarray(lead))
        want, want_dt, want_total = np_rest_path(
            np.asarray(task.positions), np.asarray(task.rotations), goal, start_p, start_r,
            scale, r_lf, path.n_steps, path.speed, path.angular_speed, path.min_segment_s, lead)
        np.testing.assert_allclose(float(total), want_total, rtol=0, atol=1e-12)
        np.testing.assert_allclose(float(dt), want_dt, rtol=0, atol=1e-12)
        np.testing.assert_allclose(np.asarray(tw), want, rtol=0, atol=1e-9)
    # a task already done has no path left
    tw, _, total = f(task, task.n_goals, jnp.asarray(start_p), jnp.asarray(start_r),
                     T.CouplingConfig(), path)
    assert float(total) == 0.0 and not np.any(np.asarray(tw))


@pytest.fixture(scope="module")
def paused_run():
    cfg = C.corrections_config(max_pauses=2, risk_threshold=4.0, hold_s=HOLD_S,
                               min_interval_s=1.0, max_pause_s=3.0)
    run = jax.tree.map(np.asarray, C.SIMULATE(jax.random.key(5), jnp.asarray(Q_RISKY), 0.0, cfg))
    return cfg, run


def _pauses(run):
    """(first disengaged step, first engaged step after it) of each pause."""
    off = ~run.engaged
    starts = np.flatnonzero(off & ~np.concatenate([[False], off[:-1]]))
    ends = [s + int(np.argmax(run.engaged[s:])) if run.engaged[s:].any() else None
            for s in starts]
    return list(zip(starts, ends, strict=True))


def test_the_loop_pauses_after_the_hold_and_counts_it(paused_run):
    cfg, run = paused_run
    pauses = _pauses(run)
    assert pauses, "the risky posture must trigger a pause"
    assert run.n_pauses[-1] == len(pauses) <= 2
    grand = np.asarray(T.rula_series(run.q_belief, C.PARAMS))
    first = pauses[0][0]
    # Held: the belief's RULA was high for at least hold_s just before; and the pause began
    # at the first plan period after the hold was reached.
    flags = _plain_flags(grand, DT, 4.0, HOLD_S)
    reached = int(np.argmax(flags))
    assert flags.any() and reached < first <= reached + 10 + 1
    assert first % 10 == 0  # plan periods start at steps 0, 10, 20, ...


def test_the_follower_holds_while_clutched_and_resumes_without_a_jump(paused_run):
    _, run = paused_run
    for start, end in _pauses(run):
        held = run.command[start - 1]
        np.testing.assert_allclose(run.command[start:end], np.broadcast_to(
            held, run.command[start:end].shape), rtol=0, atol=1e-12)
        assert np.all(run.goal[start:end] == run.goal[start - 1])  # no progress while paused
        if end is not None:
            # Re-indexed at the reading and the held command: the step is the leader's own.
            step = run.command[end] - run.command[end - 1]
            np.testing.assert_allclose(step, run.scale[end] * (run.grip[end] - run.grip[end - 1]),
                                       rtol=0, atol=1e-12)


def test_the_person_ends_the_pause_near_the_resume_posture(paused_run):
    cfg, run = paused_run
    pauses = _pauses(run)
    start, end = pauses[0]
    assert end is not None, "the pause must end within the run"
    tol = float(cfg.reconfigure.resume_tolerance)
    # True posture mode: the belief is the posture; re-engaged within the tolerance, before the
    # pause's time limit.
    assert (end - start) * DT < float(cfg.reconfigure.max_pause_s) - 1e-9
    assert np.max(np.abs(run.q[end - 1] - run.q_resume[end - 1])) <= tol + 1e-12
    assert np.max(np.abs(run.q[start - 1] - run.q_resume[start])) > tol


def test_the_resume_posture_is_no_worse_for_the_rest_of_the_task(paused_run):
    cfg, run = paused_run
    start, _ = _pauses(run)[0]
    rc = cfg.reconfigure
    goal = int(run.goal[start - 1])
    tw, dt, _ = np_rest_path(np.asarray(C.TASK.positions), np.asarray(C.TASK.rotations), goal,
                             run.command[start - 1], run.command_rotation[start - 1],
                             run.scale[start - 1], np.eye(3), rc.path.n_steps, rc.path.speed,
                             rc.path.angular_speed, rc.path.min_segment_s)
    lo, hi = (np.asarray(b) for b in T.workspace_bounds(T.LeaderConfig(), jnp.float64))
    kw = dict(twist_weight=rc.solver.twist_weight, workspace_weight=rc.solver.workspace_weight,
              tie_break=rc.solver.tie_break)
    before, rula_before = np_path_cost(run.q_belief[start - 1], tw, dt, C.PARAMS,
                                       rc.solver.replay, lo, hi, **kw)
    after, rula_after = np_path_cost(run.q_resume[start], tw, dt, C.PARAMS, rc.solver.replay,
                                     lo, hi, **kw)
    assert after < before, (after, before)
    assert rula_after <= rula_before, (rula_after, rula_before)


def test_postures_stay_inside_the_joint_limits(paused_run):
    _, run = paused_run
    lo, hi = (np.asarray(b) for b in K.joint_limits(C.PARAMS))
    assert np.all(run.q >= lo - 1e-12) and np.all(run.q <= hi + 1e-12)


@pytest.mark.parametrize("cls, change, match", [
    (T.PauseConfig, dict(hold_s=0.0), "hold_s"),
    (T.PauseConfig, dict(risk_threshold=8.0), "risk_threshold"),
    (T.PauseConfig, dict(min_interval_s=-1.0), "min_interval_s"),
    (T.PauseConfig, dict(max_pauses=-1), "max_pauses"),
    (T.PauseConfig, dict(max_pauses=1.5), "max_pauses"),
    (T.PauseConfig, dict(resume_tolerance=0.0), "resume_tolerance"),
    (T.PauseConfig, dict(max_pause_s=float("nan")), "max_pause_s"),
    (T.PauseConfig, dict(method="lbfgs"), "method"),
    (T.RestPathConfig, dict(n_steps=1), "n_steps"),
    (T.RestPathConfig, dict(speed=0.0), "speed"),
    (T.RestPathConfig, dict(angular_speed=-1.0), "angular_speed"),
    (T.RestPathConfig, dict(min_segment_s=0.0), "min_segment_s"),
])
def test_bad_pause_settings_are_named(cls, change, match):
    with pytest.raises(ValueError, match=match):
        cls(**change)


def test_a_loop_config_takes_only_a_pause_config():
    with pytest.raises(TypeError, match="reconfigure"):
        T.LoopConfig(reconfigure=dict(hold_s=1.0))
    with pytest.raises(TypeError, match="correction"):
        dataclasses.replace(T.LoopConfig(), correction=0.5)
