"""Postural optimisation by interface reconfiguration (the paper's Eq. 7): when to clutch.

In path-constrained teleoperation the operator can pause (disengage the leader from the
follower with the clutch), move to another posture and resume; the follower's path is
unchanged. Given a recorded task, its postures ``q`` (n_steps, 10) (measured or estimated) and
its interaction-point twists (n_steps, 6), :func:`plan_reconfiguration` finds pause steps and,
for each, the posture to resume from, so that the rest of the task is low-risk.

A pause at step ``p`` means: the task runs as recorded (or as replayed since the previous pause)
up to step ``p - 1``; at the clutch the person moves to the resume posture ``q*``, which is the
posture of step ``p``; from there the remaining twists ``xdot_p, ..., xdot_{n-1}`` are replayed
(``optimize.replay``). The pause itself takes no time on the task's clock. ``q*`` solves Eq. 7,

    q* = argmin_q  sum_{t >= p} risk(q_t)   s.t.  e_t <= epsilon for every t >= p,

with the solvers of the initial-posture problem (``optimize._initial``: CEM on exact RULA, or
the gradient through the replay on a differentiable risk), started from the posture at ``p``.

**Where to pause** (greedy, in time order, at most ``max_pauses`` attempts): a step is high
risk when its exact RULA grand score is at least ``risk_threshold``; a *held* high risk is a
run of such steps lasting at least ``hold_s`` seconds (``ceil(hold_s / dt)`` steps). Because the
task is recorded, the pause is placed at the first step of the first held high-risk run (or the
earliest step allowed, if the run is already under way there), no earlier than
``min_interval_s`` after the previous pause attempt and never at step 0 (that is Eq. 6). The
pause is kept only if the replay from ``q*`` lowers the summed exact RULA of the rest of the
task and keeps every step within the twist tolerance and valid; otherwise the task goes on as
before and the next attempt searches from ``min_interval_s`` later.

Static shapes throughout (the remaining twists are shifted to the front and the tail masked),
so the plan is one jit-compiled program, vmappable over tasks.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike
from jaxtyping import Array

import kinematics as K
from dula_jax import score_joints
from kinematics._checks import check_count, check_number

from ._initial import InitialPostureConfig, solve_cem, solve_gradient
from ._replay import check_twists, replay


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class ReconfigurationConfig:
    """When a task counts as high-risk, how often it may pause, and the Eq. 7 solver.

    Attributes:
        risk_threshold: RULA grand score that counts as high risk, () (default 5: RULA's
            action level 3, "investigation and changes are required soon").
        hold_s: how long high risk must last to call for a pause (s), () (> 0).
        min_interval_s: least time between two pause attempts (s), () (>= 0).
        max_pauses: most pauses (attempts) per task (static, >= 1).
        solver: ``InitialPostureConfig``: the replay, its twist tolerance, both solvers'
            settings and the exact RULA task and thresholds.
    """

    risk_threshold: float | Array = 5.0
    hold_s: float | Array = 1.0
    min_interval_s: float | Array = 2.0
    max_pauses: int = dataclasses.field(default=3, metadata=dict(static=True))
    solver: InitialPostureConfig = dataclasses.field(default_factory=InitialPostureConfig)

    def __post_init__(self):
        check_number("ReconfigurationConfig", "risk_threshold", self.risk_threshold, high=7.0)
        check_number("ReconfigurationConfig", "hold_s", self.hold_s)
        check_number("ReconfigurationConfig", "min_interval_s", self.min_interval_s,
                     strict=False)
        check_count("ReconfigurationConfig", "max_pauses", self.max_pauses)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class ReconfigurationResult:
    """A reconfiguration plan.

    Attributes:
        pause_steps: the steps of the pauses kept, ascending, then -1, (max_pauses,) int32.
        n_pauses: how many pauses were kept, () int32.
        resume_postures: the posture at each kept pause, NaN after ``n_pauses``,
            (max_pauses, 10).
        q: the task's postures with the pauses, (n_steps, 10).
        rula_before: exact RULA grand score per step as recorded, (n_steps,).
        rula_after: the same with the pauses, (n_steps,).
        replayed: steps whose posture comes from a replay after a pause, (n_steps,) bool.
        twist_error: weighted squared twist error per replayed step, 0 elsewhere, (n_steps,).
        high_risk_before: steps of held high risk as recorded, (n_steps,) bool.
        high_risk_after: the same with the pauses, (n_steps,) bool.
        feasible: every replayed step within the twist tolerance and valid, () bool.
    """

    pause_steps: Array
    n_pauses: Array
    resume_postures: Array
    q: Array
    rula_before: Array
    rula_after: Array
    replayed: Array
    twist_error: Array
    high_risk_before: Array
    high_risk_after: Array
    feasible: Array


@functools.partial(jax.jit, static_argnames="reverse")  # eagerly, the scan was traced again
def _run_lengths(flag, reverse: bool):
    """Length of the run of True through each step, counted forward (or backward)."""
    def step(n, f):
        n = jnp.where(f, n + 1, 0)
        return n, n
    _, out = jax.lax.scan(step, jnp.zeros((), jnp.int32), flag, reverse=reverse)
    return out


def _hold_steps(dt, hold_s):
    return jnp.maximum(jnp.ceil(jnp.asarray(hold_s) / dt - 1e-6), 1).astype(jnp.int32)


def high_risk_steps(grand: ArrayLike, dt, risk_threshold=5.0,
                    hold_s=1.0) -> Array:
    """Steps inside a run of RULA >= ``risk_threshold`` lasting at least ``hold_s`` seconds.

    A run of ``k`` consecutive steps lasts ``k * dt``; it is held when ``k >=
    ceil(hold_s / dt)``. ``grand`` is one trajectory's grand scores (n_steps,); returns
    (n_steps,) bool. Jit-able, all numbers traced.

    Example:
        >>> import jax.numpy as jnp
        >>> g = jnp.array([3, 5, 5, 5, 4, 6, 6, 3])
        >>> high_risk_steps(g, 0.5, 5, 1.5).tolist()
        [False, True, True, True, False, False, False, False]
    """
    grand = jnp.asarray(grand)
    if grand.ndim != 1 or grand.shape[0] < 1:
        raise ValueError(f"grand must have shape (n_steps,) with n_steps >= 1, got {grand.shape}")
    high = grand >= risk_threshold
    total = _run_lengths(high, False) + _run_lengths(high, True) - 1
    return high & (total >= _hold_steps(dt, hold_s))


def plan_reconfiguration(
    key: jax.Array,
    q: ArrayLike,
    twists: ArrayLike,
    dt,
    params: K.HumanParams | None = None,
    risk_fn: Callable[[Array], Array] | None = None,
    config: ReconfigurationConfig | None = None,
) -> ReconfigurationResult:
    """Eq. 7: where to pause a recorded task and which posture to resume from.

    Args:
        key: ``jax.random`` key (CEM's samples; unused by the gradient solver).
        q: the task's postures as performed (rad), (n_steps, 10).
        twists: its interaction-point twists ``(v, omega)``, chair frame, linear first,
            (n_steps, 6), in ``optimize.replay``'s convention.
        dt: time step (s), ().
        params: the person; None for the default person.
        risk_fn: None to solve each pause by CEM on exact RULA; a differentiable risk of one
            posture (10,) -> () (DULA) to solve it by the gradient through the replay.
        config: ``ReconfigurationConfig``; None for the defaults.

    Returns:
        A :class:`ReconfigurationResult` (module docstring for the rules).

    Raises:
        ValueError: naming ``q``, ``twists`` or ``dt``: wrong shapes or dtypes, different
            numbers of steps, a concrete non-finite value, fewer than 2 steps, ``dt <= 0``.
    """
    config = ReconfigurationConfig() if config is None else config
    q = jnp.asarray(q)
    if q.ndim != 2 or q.shape[1] != K.N_JOINTS or q.shape[0] < 2:
        raise ValueError(f"q must have shape (n_steps, {K.N_JOINTS}) with n_steps >= 2 "
                         f"(one task; vmap for batches), got {q.shape}")
    if not jnp.issubdtype(q.dtype, jnp.floating):
        raise ValueError(f"q must be a floating-point array, got dtype {q.dtype}")
    try:
        concrete = np.asarray(q)
    except jax.errors.TracerArrayConversionError:
        concrete = None
    if concrete is not None and not np.all(np.isfinite(concrete)):
        raise ValueError("q must be finite (fill dropouts before planning)")
    twists, dt = check_twists(twists, dt, q.dtype)
    if twists.shape[0] != q.shape[0]:
        raise ValueError(f"twists must have one row per step of q ({q.shape[0]}), "
                         f"got {twists.shape[0]}")
    solver = config.solver
    n = q.shape[0]
    steps = jnp.arange(n)
    grand = lambda x: score_joints(x, params, solver.task, solver.rula).grand  # noqa: E731
    hold = _hold_steps(dt, config.hold_s)
    gap = jnp.maximum(jnp.ceil(config.min_interval_s / dt - 1e-6), 1).astype(jnp.int32)
    eps = solver.replay.epsilon

    def attempt(carry, k):
        traj, rula, replayed, err, search_from = carry
        high = rula >= config.risk_threshold
        ahead = _run_lengths(high, True)  # length of the high-risk run from each step on
        cand = (steps >= search_from) & (steps >= 1) & (ahead >= hold)
        found = jnp.any(cand)
        p = jnp.argmax(cand)
        idx = p + steps
        mask = idx < n
        tw = jnp.where(mask[:, None], twists[jnp.minimum(idx, n - 1)], 0.0)
        if risk_fn is None:
            q_star, _ = solve_cem(k, traj[p], tw, dt, mask, params, solver)
        else:
            q_star, _ = solve_gradient(traj[p], tw, dt, mask, params, risk_fn, solver)
        rep = replay(q_star, tw, dt, params, solver.replay)
        back = jnp.clip(steps - p, 0, n - 1)
        rest = steps >= p
        new_traj = jnp.where(rest[:, None], rep.q[back], traj)
        new_rula = grand(new_traj)
        new_err = jnp.where(rest, rep.twist_error[back], err)
        ok_rest = jnp.all(jnp.where(rest, (new_err <= eps) & rep.valid[back], True))
        better = jnp.sum(jnp.where(rest, new_rula, 0)) < jnp.sum(jnp.where(rest, rula, 0))
        keep = found & better & ok_rest
        carry = (jnp.where(keep, new_traj, traj), jnp.where(keep, new_rula, rula),
                 jnp.where(keep, replayed | rest, replayed), jnp.where(keep, new_err, err),
                 jnp.where(found, p + gap, search_from).astype(jnp.int32))
        out = (jnp.where(keep, p, -1).astype(jnp.int32),
               jnp.where(keep, q_star, jnp.full_like(q_star, jnp.nan)))
        return carry, out

    rula0 = grand(q)
    init = (q, rula0, jnp.zeros(n, bool), jnp.zeros(n, q.dtype), jnp.ones((), jnp.int32))
    (traj, rula, replayed, err, _), (pauses, postures) = jax.lax.scan(
        attempt, init, jax.random.split(key, config.max_pauses))
    # Kept pauses first, in time order (attempts are in time order already).
    order = jnp.argsort(pauses < 0, stable=True)
    pauses, postures = pauses[order], postures[order]
    valid = jax.vmap(lambda x: K.is_valid(x, params))(traj)
    feasible = jnp.all(jnp.where(replayed, (err <= eps) & valid, True))
    return ReconfigurationResult(
        pause_steps=pauses, n_pauses=jnp.sum(pauses >= 0).astype(jnp.int32),
        resume_postures=postures, q=traj, rula_before=rula0, rula_after=rula,
        replayed=replayed, twist_error=err,
        high_risk_before=high_risk_steps(rula0, dt, config.risk_threshold, config.hold_s),
        high_risk_after=high_risk_steps(rula, dt, config.risk_threshold, config.hold_s),
        feasible=feasible)
