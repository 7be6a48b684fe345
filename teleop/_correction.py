"""Automatic correction through the coupling (beyond the paper; its future work): the ergonomic
system, not the person, changes the leader-follower mapping so that the rest of the task's hand
path stays in low-risk postures.

The mapping is the coupling's per-axis ``scale`` ``S`` (3,) (``teleop._coupling``) and an
``offset`` ``o`` (3,) (m, chair frame): where in the leader's workspace the rest of the path is
placed, the hand ending up ``o`` away from where the unchanged mapping would put it for the same
follower pose. :func:`choose_correction` picks both by CEM (``optimize.cem_minimize``) over
``x = (log S, o)`` within ``[log scale_lower, log scale_upper]`` and ``[-offset_max,
offset_max]``, on the mean over the rest of the task of

    grand(q_t) + twist_weight max(0, e_t / epsilon - 1) + 10 [q_t invalid]
               + workspace_weight d_t,

``q_t`` the postures of ``optimize.replay`` from the belief along the hand path that the
candidate mapping asks for (``teleop._rest_path``: first the offset ``o`` as a hand move, then
the remaining goals mapped back through ``S``), ``e_t`` its twist error and ``d_t`` the grip's
distance outside the leader's workspace box (m): the cost of ``optimize``'s CEM initial-posture
problem with the mapping, not the start, as the decision. The unchanged mapping (the current
``S``, ``o = 0``) is CEM's first incumbent, so the chosen cost is never above it.

In the loop (``LoopConfig.correction``; off by default) the system corrects at the first plan
period and again each time a goal has been reached, at most ``max_corrections`` times, while
the clutch is engaged. A correction is applied without a jump in the follower's command:

- the scale by re-indexing the coupling at the current leader reading and follower command
  (``coupling_engage``), so the command continues from where it is at the new scale;
- the offset as a bounded-rate drift of the coupling's leader reference: each control period it
  moves by at most ``drift_speed dt`` toward ``o`` (the command moves by ``-R_lf (S * delta)``),
  and the person's MPC, following the follower's goal, moves the hand to compensate.

Chosen mappings that do not lower the cost are not applied.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike
from jaxtyping import Array

import dula_jax as D
import kinematics as K
import optimize as O
from kinematics._checks import check_number

from ._coupling import CouplingConfig
from ._leader import LeaderConfig
from ._pause import workspace_bounds
from ._rest_path import RestPathConfig, rest_path_twists
from ._task import FollowerTask

__all__ = ["CorrectionConfig", "CorrectionResult", "choose_correction", "correction_cost",
           "drift_step"]


def _cem() -> O.CEMConfig:
    return O.CEMConfig(n_samples=64, n_elite=8, n_iters=6)


def _vec(value) -> np.ndarray:
    return np.full(3, value, float)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class CorrectionConfig:
    """The coupling correction, ``LoopConfig.correction`` (None: off). CEM's counts and the
    path's ``n_steps`` are static; every number traced.

    Attributes:
        max_corrections: most corrections in a run, () (an integer >= 0; 0 turns correcting
            off without changing the program).
        scale_lower: least scale per chair axis, (3,) (> 0).
        scale_upper: largest scale per chair axis, (3,) (>= ``scale_lower``).
        offset_max: largest offset per chair axis (m), (3,) (>= 0).
        drift_speed: how fast the offset is applied (m/s of the leader reference), () (> 0).
        path: the nominal rest-of-task path (``RestPathConfig``).
        replay: ``optimize.ReplayConfig`` of the evaluation (its ``epsilon`` the tolerance).
        twist_weight: weight of the twist error past the tolerance, () (>= 0).
        workspace_weight: weight of the grip's distance outside the workspace (1/m), () (>= 0).
        log_scale_std: CEM's initial spread of ``log S``, () (> 0).
        offset_std: CEM's initial spread of ``o`` (m), () (> 0).
        cem: ``optimize.CEMConfig`` (its counts static).
        task: ``dula_jax.TaskParams`` of exact RULA. rula: its ``RulaConfig``.
    """

    max_corrections: int | float | Array = 8
    scale_lower: ArrayLike = dataclasses.field(default_factory=lambda: _vec(0.5))
    scale_upper: ArrayLike = dataclasses.field(default_factory=lambda: _vec(2.0))
    offset_max: ArrayLike = dataclasses.field(default_factory=lambda: _vec(0.08))
    drift_speed: float | Array = 0.02
    path: RestPathConfig = dataclasses.field(default_factory=RestPathConfig)
    replay: O.ReplayConfig = dataclasses.field(default_factory=O.ReplayConfig)
    twist_weight: float | Array = 10.0
    workspace_weight: float | Array = 100.0
    log_scale_std: float | Array = 0.3
    offset_std: float | Array = 0.03
    cem: O.CEMConfig = dataclasses.field(default_factory=_cem)
    task: D.TaskParams = dataclasses.field(default_factory=D.TaskParams)
    rula: D.RulaConfig = dataclasses.field(default_factory=D.RulaConfig)

    def __post_init__(self):
        check_number("CorrectionConfig", "max_corrections", self.max_corrections, strict=False)
        if isinstance(self.max_corrections, float | np.floating | np.ndarray) and not np.all(
                np.mod(np.asarray(self.max_corrections, float), 1.0) == 0):
            raise ValueError(f"CorrectionConfig.max_corrections must be a whole number, got "
                             f"{self.max_corrections!r}")
        arrays = {}
        for name in ("scale_lower", "scale_upper", "offset_max"):
            value = getattr(self, name)
            # Only NumPy and Python values: JAX rebuilds configs with tracers and placeholders.
            if isinstance(value, np.ndarray | list | tuple):
                if np.shape(value)[-1:] != (3,):
                    raise ValueError(f"CorrectionConfig.{name} must have shape (3,), got "
                                     f"{np.shape(value)}")
                check_number("CorrectionConfig", name, np.asarray(value, float),
                             strict=name != "offset_max")
                arrays[name] = np.asarray(value, float)
        if "scale_lower" in arrays and "scale_upper" in arrays and np.any(
                arrays["scale_upper"] < arrays["scale_lower"]):
            raise ValueError(f"CorrectionConfig.scale_upper must be >= scale_lower on every "
                             f"axis, got {arrays['scale_upper']} and {arrays['scale_lower']}")
        check_number("CorrectionConfig", "drift_speed", self.drift_speed)
        for name in ("twist_weight", "workspace_weight"):
            check_number("CorrectionConfig", name, getattr(self, name), strict=False)
        check_number("CorrectionConfig", "log_scale_std", self.log_scale_std)
        check_number("CorrectionConfig", "offset_std", self.offset_std)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class CorrectionResult:
    """A chosen mapping.

    Attributes:
        scale: the chosen per-axis scale, (3,).
        offset: the chosen offset (m, chair frame), (3,).
        cost_before: the cost of the unchanged mapping (module docstring), ().
        cost: the cost of the chosen one, () (<= ``cost_before``).
        improved: ``cost < cost_before``, () bool.
    """

    scale: Array
    offset: Array
    cost_before: Array
    cost: Array
    improved: Array


def correction_cost(scale, offset, q, params, task: FollowerTask, goal, command_position,
                    command_rotation, coupling: CouplingConfig, leader: LeaderConfig,
                    config: CorrectionConfig):
    """The cost (module docstring) of the mapping ``(scale (3,), offset (3,))``, (), with the
    rest of the task from goal ``goal`` and the follower's command pose, replayed from the
    belief ``q`` (10,)."""
    dtype = q.dtype
    mapped = CouplingConfig(scale=scale, leader_to_follower=coupling.leader_to_follower)
    twists, dt, _ = rest_path_twists(task, goal, command_position, command_rotation, mapped,
                                     config.path, lead=offset)
    rep = O.replay(q, twists, dt, params, config.replay)
    grand = D.score_joints(rep.q, params, config.task, config.rula).grand.astype(dtype)
    lo, hi = workspace_bounds(leader, dtype)
    grip = jax.vmap(lambda x: K.grip_position(x, params))(rep.q)
    gap = jnp.maximum(lo[None] - grip, 0.0) + jnp.maximum(grip - hi[None], 0.0)
    outside = jnp.sqrt(jnp.sum(gap**2, axis=1) + 1e-12) - 1e-6
    x = rep.twist_error / config.replay.epsilon
    per_step = (grand + config.twist_weight * jnp.maximum(x - 1.0, 0.0)
                + 10.0 * (~rep.valid).astype(dtype) + config.workspace_weight * outside)
    return jnp.mean(per_step)


def choose_correction(key: Array, q: ArrayLike, params: K.HumanParams | None,
                      task: FollowerTask, goal: ArrayLike, command_position: ArrayLike,
                      command_rotation: ArrayLike, coupling: CouplingConfig,
                      leader: LeaderConfig, config: CorrectionConfig) -> CorrectionResult:
    """Choose the coupling's scale and offset for the rest of the task (module docstring).

    Args:
        key: ``jax.random`` key (CEM's samples).
        q: the belief (rad), (10,): where the replays start.
        params: the person (None: the default person).
        task: the ``FollowerTask``. goal: the index of the goal being approached, () int
            (``n_goals`` once done).
        command_position: the follower's commanded position (m, follower base frame), (3,).
        command_rotation: its commanded rotation, (3, 3).
        coupling: the current ``CouplingConfig``; its scale is CEM's start and the
            unchanged mapping's.
        leader: the ``LeaderConfig`` (the workspace box).
        config: the ``CorrectionConfig``.

    Returns:
        A :class:`CorrectionResult`.
    """
    q = jnp.asarray(q)
    dtype = q.dtype
    lo = jnp.concatenate([jnp.log(jnp.asarray(config.scale_lower, dtype)),
                          -jnp.asarray(config.offset_max, dtype)])
    hi = jnp.concatenate([jnp.log(jnp.asarray(config.scale_upper, dtype)),
                          jnp.asarray(config.offset_max, dtype)])
    current = jnp.concatenate([jnp.log(jnp.asarray(coupling.scale, dtype)), jnp.zeros(3, dtype)])
    start = jnp.clip(current, lo, hi)
    std = jnp.concatenate([jnp.full(3, config.log_scale_std, dtype),
                           jnp.full(3, config.offset_std, dtype)])

    def cost(x):
        return correction_cost(jnp.exp(x[:3]), x[3:], q, params, task, goal, command_position,
                               command_rotation, coupling, leader, config)

    before = cost(current)
    state, _ = O.cem_minimize(key, cost, start, std, lo, hi, config.cem)
    improved = state.best_cost < before
    best = jnp.where(improved, state.best_x, current)
    return CorrectionResult(scale=jnp.exp(best[:3]), offset=best[3:], cost_before=before,
                            cost=jnp.minimum(state.best_cost, before), improved=improved)


def drift_step(remaining: ArrayLike, dt, speed) -> tuple[Array, Array]:
    """One period of the offset's drift: ``(delta (3,), remaining - delta)``, ``delta`` the
    move toward ``remaining`` (3,) of at most ``speed dt`` (m)."""
    remaining = jnp.asarray(remaining)
    sq = jnp.sum(remaining**2)
    norm = jnp.sqrt(jnp.where(sq > 0, sq, 1.0))
    step = jnp.asarray(speed, remaining.dtype) * jnp.asarray(dt, remaining.dtype)
    factor = jnp.where(sq > 0, jnp.minimum(1.0, step / norm), 0.0)
    delta = factor * remaining
    return delta, remaining - delta
