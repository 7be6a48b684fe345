"""A rest posture and spring learned from real motion: the UE_ADL development participant.

The filter's restoring force (``estimation.RestoringForce``) with its white acceleration noise
is, per joint and away from the limits, a linear stationary process. Its prediction step
(``estimation._pf._cloud_step``), with spacing ``dt``, stiffness ``k``, damping ``c``,
acceleration noise ``a`` and direct posture noise ``s``:

    q'    = q + dt qdot + s e_q
    qdot' = qdot - dt (k (q - rest) + c qdot) + dt a e_a,     e_q, e_a ~ N(0, 1)

so ``x = [q - rest, qdot]`` follows ``x' = A x + w`` with ``A = [[1, dt], [-dt k, 1 - dt c]]``
and ``cov(w) = diag(s^2, dt^2 a^2)``, and its stationary covariance ``P`` solves the discrete
Lyapunov equation ``P = A P A^T + cov(w)`` (``stationary_std``). A spring *learned from motion*
is one whose stationary spread equals the spread of the joint angles people show: for each
joint the critically damped stiffness whose stationary sd is the target (``spring_for_spread``,
by bisection: the sd falls as k grows), with the filter's own ``accel_std``, ``q_std`` and the
100 Hz spacing. The rest posture is the per-joint median of the same postures
(``estimation_mocap.settings.learned_rests``, the real-data study's rule).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.linalg import solve_discrete_lyapunov

from ..estimation_mocap.settings import learned_rests

# 1/s^2, where ``spring_for_spread`` looks: up to 4 times the trunk's stiffness in
# ``estimation.WORKING_POSTURE_FILTER``, critically damped (dt c = 0.4 at 100 Hz).
_K_RANGE = (1e-4, 400.0)


def stationary_std(stiffness, damping, accel_std, q_std, dt: float) -> np.ndarray:
    """Stationary sd of ``q`` (rad, (10,)) of the filter's spring-and-noise motion model.

    Every argument but ``dt`` (s) is () or (10,); ``stiffness`` must be > 0 and the recursion
    stable (``dt`` small against ``1 / sqrt(k)`` and ``1 / c``), else ``ValueError``.
    """
    k, c, a, s = np.broadcast_arrays(*(np.asarray(v, np.float64) for v in (
        stiffness, damping, accel_std, q_std)), np.zeros(10))[:4]
    if not (np.all(k > 0) and np.all(c >= 0) and dt > 0):
        raise ValueError(f"stationary_std needs stiffness > 0, damping >= 0 and dt > 0, got "
                         f"{k}, {c}, {dt}")
    out = np.empty(10)
    for j in range(10):
        a_mat = np.array([[1.0, dt], [-dt * k[j], 1.0 - dt * c[j]]])
        if np.max(np.abs(np.linalg.eigvals(a_mat))) >= 1.0:
            raise ValueError(f"joint {j}: the spring (k {k[j]}, c {c[j]}) is unstable at "
                             f"dt {dt}")
        p = solve_discrete_lyapunov(a_mat, np.diag([s[j] ** 2, (dt * a[j]) ** 2]))
        out[j] = np.sqrt(p[0, 0])
    return out


def spring_for_spread(target_std, accel_std, q_std, dt: float) -> np.ndarray:
    """Critically damped stiffness (1/s^2, (10,)) whose stationary sd is ``target_std``.

    ``target_std`` (rad) is () or (10,); bisection in log k over ``_K_RANGE`` to a relative
    1e-9. A target tighter than the stiffest spring of the range holds (the direct posture
    noise ``q_std`` alone spreads the posture that far) gets that spring, ``_K_RANGE[1]``; a
    target looser than the softest one raises ``ValueError``.
    """
    target = np.broadcast_to(np.asarray(target_std, np.float64), (10,))
    sd = lambda k: stationary_std(k, 2.0 * np.sqrt(k), accel_std, q_std, dt)
    lo, hi = np.full(10, np.log(_K_RANGE[0])), np.full(10, np.log(_K_RANGE[1]))
    loosest, tightest = sd(np.exp(lo)), sd(np.exp(hi))
    if not np.all(target <= loosest):
        raise ValueError(f"target_std {target} looser than the softest spring here "
                         f"({loosest} rad)")
    while np.max(hi - lo) > 1e-9:
        mid = 0.5 * (lo + hi)
        soft = sd(np.exp(mid)) > target  # too loose: stiffer
        lo, hi = np.where(soft, mid, lo), np.where(soft, hi, mid)
    return np.where(target <= tightest, _K_RANGE[1], np.exp(0.5 * (lo + hi)))


@dataclasses.dataclass(frozen=True)
class LearnedMotion:
    """What is learned from reference postures.

    Attributes:
        rest_posture: per-joint median (rad, (10,)).
        spread: per-joint sd of the postures pooled over every trial (rad, (10,)).
    """

    rest_posture: np.ndarray
    spread: np.ndarray


def learn_motion(fits: dict[str, np.ndarray]) -> tuple[LearnedMotion, dict[str, LearnedMotion]]:
    """From the development participant's reference postures (trial code -> (n, 10)).

    Returns the motion learned from every trial, and per trial code the one learned from the
    other trials (a development trial is never scored with a model learned from itself).
    """
    every, loo = learned_rests(fits)
    spread = lambda codes: np.std(np.concatenate([fits[c] for c in codes]), axis=0)
    return (LearnedMotion(every, spread(list(fits))),
            {c: LearnedMotion(loo[c], spread([k for k in fits if k != c])) for c in fits})
