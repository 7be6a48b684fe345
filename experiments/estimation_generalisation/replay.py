"""Real human motion with exact truth: UE_ADL reference postures replayed on simulated bodies.

The real-data study (``estimation_mocap``) fits the 10-DOF model to every UE_ADL frame (its
reference postures, at 25 Hz, left-arm trials already mirrored to right arms). Here those joint
trajectories are the truth: interpolated to the estimators' 100 Hz (a shape-preserving cubic,
PCHIP, through every reference posture: no overshoot past a joint limit), and played on bodies
of the heights ``HEIGHTS`` (``kinematics.params_from_height``) by forward kinematics. The grip
pose and twist of that chain are what the robot would see; the same encoder-like noise and
dropouts as the synthetic study's are added. Unlike the real-data study, the estimators'
observation model is then exact and the truth is known, so what remains is the motion itself:
real people's postures, with their own habits in the directions the hand leaves free.

Trials are padded with unobserved steps to ``N_STEPS`` (10 s at 100 Hz, the synthetic
generators' length), so every source shares one compiled filter.
"""

from __future__ import annotations

from pathlib import Path

import jax.numpy as jnp
import numpy as np
from scipy.interpolate import PchipInterpolator

from estimation import GripObservation, simulate_observations
from kinematics import HumanParams

from ..estimation_mocap.run import STEP, participants_table, prepare
from ..estimation_mocap.settings import TRIALS
from ..estimation_study.synthetic_motion import DT, N_STEPS

HEIGHTS = (1.55, 1.70, 1.85)  # m, the simulated bodies every recording is replayed on
REFERENCE_DT = STEP * 0.01  # s, the reference postures' spacing (every 4th frame of 100 Hz)
UPSAMPLE = int(round(REFERENCE_DT / DT))  # 100 Hz steps per reference posture


def upsample(q_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Postures and velocities at 100 Hz through ``q_ref`` (n, 10) at 25 Hz (PCHIP).

    Returns ``(q, qdot)``, each ((n - 1) * UPSAMPLE + 1, 10); ``q[UPSAMPLE * i]`` is
    ``q_ref[i]`` exactly.
    """
    q_ref = np.asarray(q_ref, np.float64)
    if q_ref.ndim != 2 or q_ref.shape[1] != 10 or q_ref.shape[0] < 2:
        raise ValueError(f"q_ref must be (n >= 2, 10) reference postures, got {q_ref.shape}")
    t_ref = np.arange(q_ref.shape[0]) * REFERENCE_DT
    spline = PchipInterpolator(t_ref, q_ref, axis=0)
    n = (q_ref.shape[0] - 1) * UPSAMPLE + 1
    t = np.arange(n) * DT
    q = spline(t)
    q[::UPSAMPLE] = q_ref  # exact at the reference postures (not just to rounding)
    return q, spline.derivative()(t)


def replay_observations(q: np.ndarray, qdot: np.ndarray, params: HumanParams) -> GripObservation:
    """Noise-free observations (n steps) of a replayed trajectory ``q``, ``qdot`` (n, 10) at
    100 Hz: the grip pose and twist of ``params``' chain."""
    return simulate_observations(jnp.asarray(q), jnp.asarray(qdot), DT, params)


def pad_observations(obs: GripObservation) -> GripObservation:
    """``obs`` (n <= N_STEPS steps) padded to ``N_STEPS`` with unobserved (NaN) steps."""
    n = obs.position.shape[0]
    if n > N_STEPS:
        raise ValueError(f"a replayed trial has {n} steps, more than N_STEPS = {N_STEPS}")

    def pad(a):
        a = np.asarray(a)
        return jnp.asarray(np.pad(a, [(0, N_STEPS - n)] + [(0, 0)] * (a.ndim - 1),
                                  constant_values=np.nan))

    return GripObservation(position=pad(obs.position), rotation=pad(obs.rotation),
                           linear_velocity=pad(obs.linear_velocity),
                           angular_velocity=pad(obs.angular_velocity),
                           dt=jnp.full((N_STEPS,), DT, jnp.float64))


def reference_postures(data: Path, pid: str, codes=TRIALS, progress=None) -> dict[str, np.ndarray]:
    """The real-data study's reference postures (rad, (n_steps, 10) at 25 Hz) of ``pid``'s
    trials ``codes``, by trial code (``estimation_mocap.run.prepare``)."""
    height = float(participants_table(data)[pid]["Height"])
    out = {}
    for code in codes:
        out[code] = prepare(data, pid, code, height)["fit"].q
        if progress is not None:
            progress.update(1)
    return out
