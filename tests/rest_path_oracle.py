"""A plain per-segment, per-step NumPy construction of the rest-of-task hand path, the oracle
for ``teleop.rest_path_twists``, and a plain evaluation of postures along it.

Written from the definition (teleop/_rest_path.py's docstring): the segments one by one in a
Python loop, the rotation vector by ``scipy.spatial.transform.Rotation``, each step's twist the
displacement between its two ends, found by walking the segments.
"""

from __future__ import annotations

import numpy as np
from replay_oracle import np_replay
from scipy.spatial.transform import Rotation

import kinematics as K
from dula_jax import score_joints


def np_rest_path(positions, rotations, goal, start_p, start_r, scale, r_lf, n_steps, speed,
                 angular_speed, min_segment_s, lead=None):
    """``(twists (n_steps, 6), dt, total)`` by plain loops."""
    segments = []  # (displacement (6,), duration)
    lead = np.zeros(3) if lead is None else np.asarray(lead, float)
    if np.linalg.norm(lead) > 1e-9:
        segments.append((np.concatenate([lead, np.zeros(3)]), np.linalg.norm(lead) / speed))
    prev_p, prev_r = np.asarray(start_p, float), np.asarray(start_r, float)
    for i in range(goal, len(positions)):
        d_f = positions[i] - prev_p
        phi_f = Rotation.from_matrix(rotations[i] @ prev_r.T).as_rotvec()
        duration = max(np.linalg.norm(d_f) / speed, np.linalg.norm(phi_f) / angular_speed,
                       min_segment_s)
        d_l = (r_lf.T @ d_f) / scale
        segments.append((np.concatenate([d_l, r_lf.T @ phi_f]), duration))
        prev_p, prev_r = positions[i], rotations[i]
    total = sum(d for _, d in segments)
    dt = max(total, min_segment_s) / n_steps

    def at(t):
        x, t0 = np.zeros(6), 0.0
        for disp, duration in segments:
            x += disp * min(max((t - t0) / duration, 0.0), 1.0)
            t0 += duration
        return x

    twists = np.array([(at((j + 1) * dt) - at(j * dt)) / dt for j in range(n_steps)])
    return twists, dt, total


def np_path_cost(q0, twists, dt, params, replay_cfg, box_lo, box_hi, twist_weight=10.0,
                 workspace_weight=100.0, tie_break=0.0):
    """``(mean cost, mean exact RULA)`` of the replay from ``q0``: grand + twist penalty +
    10 per invalid posture + workspace distance (+ ``tie_break`` times the scaled twist error),
    per step, by the per-step NumPy replay."""
    qs, _, es = np_replay(np.asarray(q0), np.asarray(twists), dt, replay_cfg, params)
    grand = np.asarray(score_joints(qs, params).grand, float)
    valid = np.array([bool(K.is_valid(q, params)) for q in qs])
    grip = np.array([np.asarray(K.grip_position(q, params)) for q in qs])
    gap = np.maximum(box_lo - grip, 0.0) + np.maximum(grip - box_hi, 0.0)
    outside = np.sqrt(np.sum(gap**2, axis=1) + 1e-12) - 1e-6
    x = es / replay_cfg.epsilon
    cost = grand + twist_weight * np.maximum(x - 1.0, 0.0) + 10.0 * ~valid + (
        workspace_weight * outside) + tie_break * x
    return float(np.mean(cost)), float(np.mean(grand))
