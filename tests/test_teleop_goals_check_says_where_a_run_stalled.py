"""``experiments.teleop_study.goals``: the diagnosis of a run that did not finish reads the
goal it stalled on, the goal errors, the joints on a limit, the workspace clamp and the
follower's tracking off the run's own series (a run built by hand, no simulation)."""

from __future__ import annotations

import numpy as np

import kinematics as K
import teleop as T
from experiments.teleop_study.goals import _diagnose

N = 300  # 3 s at 100 Hz


def _run(q):
    lo, hi = (np.asarray(b) for b in K.joint_limits())
    qs = np.tile(np.clip(q, lo, hi), (N, 1))
    tool = np.tile([0.5, 0.0, 0.4], (N, 1))
    return T.TeleopRun(
        t=np.arange(1, N + 1) * 0.01, q=qs, q_belief=qs + np.radians(2.0), q_std=np.zeros_like(qs),
        q_star=qs, suggestion_feasible=np.ones(N, bool), suggestion_shown=np.ones(N, bool),
        grip=np.zeros((N, 3)),
        tool=tool, command=tool - [0.002, 0.0, 0.0], goal=np.full(N, 3, np.int32),
        goal_position_error=np.full(N, 0.02), goal_rotation_error=np.full(N, np.radians(12.0)),
        robot_q=np.zeros((N, 7)), command_rotation=np.tile(np.eye(3), (N, 1, 1)),
        engaged=np.ones(N, bool), n_pauses=np.zeros(N, np.int32),
        q_resume=np.full((N, 10), np.nan), scale=np.ones((N, 3)),
        n_corrections=np.zeros(N, np.int32))


def test_a_stalled_run_is_described():
    params = K.default_params()
    lo, hi = (np.asarray(b) for b in K.joint_limits())
    q = np.radians([5.0, 0, 0, 20, 10, 0, 90, 0, 0, 0])
    q[9] = lo[9]  # wrist deviation on its lower limit
    q[6] = hi[6]  # elbow flexion on its upper limit
    d = _diagnose(_run(q), 6, params, T.LeaderConfig())
    assert d["stalled_on_goal"] == 3 and d["n_goals"] == 6
    assert np.isclose(d["position_error_mm"], 20.0) and np.isclose(d["rotation_error_deg"], 12.0)
    assert d["joints_at_limit"] == ["elbow_flexion@upper", "wrist_deviation@lower"]
    assert np.isclose(d["tracking_mm"], 2.0)
    assert d["joint_speed_deg_s"] == 0.0
    assert np.isclose(d["belief_error_deg"], 2.0) and d["suggestion_distance_deg"] == 0.0
    assert d["suggestion_shown"] == 1.0
    # A leader box whose top face is 5 cm below the grip: 50 mm outside.
    p = np.asarray(K.hand_pose(np.clip(q, lo, hi), params)[0])
    box = T.LeaderConfig(base_position=np.zeros(3), workspace_lower=p - [0.1, 0.1, 0.2],
                         workspace_upper=p + [0.1, 0.1, -0.05])
    assert np.isclose(_diagnose(_run(q), 6, params, box)["grip_outside_workspace_mm"], 50.0)
    assert _diagnose(_run(q), 6, params, T.LeaderConfig(
        base_position=np.zeros(3), workspace_lower=p - 0.1, workspace_upper=p + 0.1))[
        "grip_outside_workspace_mm"] == 0.0
