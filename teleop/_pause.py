"""Interface reconfiguration in the loop (the paper's Eq. 7): when the risk the ergonomic system
sees stays high, clutch, suggest the posture to resume from, and re-engage.

The rule is ``optimize``'s held-high-risk rule (``optimize.high_risk_steps``), applied online:

- **Watch.** Each control period the system scores its belief (the filter's mean, or the truth
  with ``posture="true"``) by exact RULA. While engaged, ``high_s`` grows by ``dt`` each period
  whose grand score is at least ``risk_threshold`` and is reset to 0 by any other
  (:func:`watch_update`): a run of ``k`` high periods has lasted ``k dt``.
- **Pause.** At a plan period (10 Hz) the system pauses when ``high_s >= hold_s`` (half a
  period of slack for rounding), at least ``min_interval_s`` after its previous attempt, with
  fewer than ``max_pauses`` pauses so far, the clutch engaged and the task not done. It then
  chooses the resume posture (:func:`resume_posture`): Eq. 7 on the **rest of the task** (the
  nominal hand path of the goals still ahead, ``teleop._rest_path``), started from the belief,
  by CEM on exact RULA (``optimize.optimize_initial_posture_cem``) or by the gradient through
  the replay on DULA (``optimize.optimize_initial_posture``), with the replay's twist
  tolerance and the leader's workspace box as penalties. The pause is kept only if the solver's
  posture has a strictly lower cost than the belief's (the solvers return the start when they
  find nothing better); otherwise the task goes on and the next attempt waits
  ``min_interval_s``.
- **During the pause** the clutch is pressed (the follower holds the command it had), the task's
  progress and dwell do not advance, and the simulated person moves to the resume posture: the
  MPC (Eq. 8) with ``alpha = 1`` and ``q* = q_resume`` (disengaged, its follower term does not
  depend on the plan), within its velocity limits and the leader's workspace.
- **Re-engage** at the first plan period where the belief is within ``resume_tolerance`` of
  the resume posture on every joint, or ``max_pause_s`` after the pause began: the coupling is
  re-indexed at the leader's reading and the held command, so the follower's path continues
  without a jump.

The pause takes time on the task's clock, as it would in a live loop: completion time counts it.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike
from jaxtyping import Array

import dula_jax as D
import kinematics as K
import optimize as O
from kinematics._checks import check_number

from ._leader import LeaderConfig, _base_rotation, _box
from ._rest_path import RestPathConfig

__all__ = ["PauseConfig", "PauseState", "pause_init", "resume_posture", "watch_update",
           "workspace_bounds"]

_METHODS = ("cem", "gradient")


def _solver() -> O.InitialPostureConfig:
    # The rest of the task is sampled with RestPathConfig.n_steps (48) steps: CEM searches on
    # blocks of 3 (16 steps, the midpoint rule) and the answer is checked at full rate.
    return O.InitialPostureConfig(coarse_steps_cem=3)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class PauseConfig:
    """Interface reconfiguration in the loop, ``LoopConfig.reconfigure`` (None: off, the
    paper's comparison). ``method`` and the solver's counts are static; every number traced.

    Attributes:
        risk_threshold: exact RULA grand score that counts as high risk, () (1 to 7; default
            5, RULA's action level 3).
        hold_s: how long high risk must last before a pause (s), () (> 0).
        min_interval_s: least time between two pause attempts (s), () (>= 0).
        max_pauses: most pauses in a run, () (an integer >= 0; 0 turns pausing off without
            changing the program).
        resume_tolerance: the belief must be within this of the resume posture on every joint
            to re-engage (rad), () (> 0).
        max_pause_s: a pause re-engages at the latest after this long (s), () (> 0).
        method: ``"cem"`` (exact RULA) or ``"gradient"`` (DULA through the replay), static.
        path: the nominal rest-of-task path (``RestPathConfig``).
        solver: ``optimize.InitialPostureConfig`` of Eq. 7 (its workspace box is replaced by
            the leader's, in the chair frame, at each solve; its ``task`` and ``rula`` also
            score the watch).
    """

    risk_threshold: float | Array = 5.0
    hold_s: float | Array = 1.0
    min_interval_s: float | Array = 2.0
    max_pauses: int | float | Array = 3
    resume_tolerance: float | Array = math.radians(5.0)
    max_pause_s: float | Array = 3.0
    method: str = dataclasses.field(default="cem", metadata=dict(static=True))
    path: RestPathConfig = dataclasses.field(default_factory=RestPathConfig)
    solver: O.InitialPostureConfig = dataclasses.field(default_factory=_solver)

    def __post_init__(self):
        check_number("PauseConfig", "risk_threshold", self.risk_threshold, low=1.0,
                     strict=False, high=7.0)
        check_number("PauseConfig", "hold_s", self.hold_s)
        check_number("PauseConfig", "min_interval_s", self.min_interval_s, strict=False)
        check_number("PauseConfig", "max_pauses", self.max_pauses, strict=False)
        if isinstance(self.max_pauses, float | np.floating | np.ndarray) and not np.all(
                np.mod(np.asarray(self.max_pauses, float), 1.0) == 0):
            raise ValueError(f"PauseConfig.max_pauses must be a whole number, got "
                             f"{self.max_pauses!r}")
        check_number("PauseConfig", "resume_tolerance", self.resume_tolerance)
        check_number("PauseConfig", "max_pause_s", self.max_pause_s)
        if self.method not in _METHODS:
            raise ValueError(f"PauseConfig.method must be one of {_METHODS}, got "
                             f"{self.method!r}")


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class PauseState:
    """The watch and the pause; every field traced.

    Attributes:
        high_s: how long the belief's RULA has been at or above the threshold (s), ().
        since_attempt_s: time since the last pause attempt (s), () (inf before the first).
        n_pauses: pauses so far, () int32.
        paused: the clutch is pressed for a pause, () bool.
        pause_s: time since the current pause began (s), ().
        q_resume: the posture of the last pause (rad), (10,) (NaN before the first).
    """

    high_s: Array
    since_attempt_s: Array
    n_pauses: Array
    paused: Array
    pause_s: Array
    q_resume: Array


def pause_init(dtype) -> PauseState:
    """No pause yet, nothing watched."""
    return PauseState(high_s=jnp.zeros((), dtype), since_attempt_s=jnp.full((), jnp.inf, dtype),
                      n_pauses=jnp.zeros((), jnp.int32), paused=jnp.zeros((), bool),
                      pause_s=jnp.zeros((), dtype), q_resume=jnp.full((K.N_JOINTS,), jnp.nan,
                                                                       dtype))


def watch_update(state: PauseState, grand: ArrayLike, engaged: ArrayLike, dt,
                 config: PauseConfig) -> PauseState:
    """One control period of the watch: ``grand`` the belief's exact RULA grand score (),
    ``engaged`` the clutch (), ``dt`` the period (s). Pure, for ``lax.scan``.

    ``high_s`` grows by ``dt`` while engaged at high risk and is reset otherwise; the clocks
    ``since_attempt_s`` and ``pause_s`` (while paused) advance by ``dt``.

    Example:
        >>> s = pause_init(jnp.float32)
        >>> for g in (5, 6, 4, 5):
        ...     s = watch_update(s, g, True, 0.5, PauseConfig())
        >>> float(s.high_s)
        0.5
    """
    dtype = state.high_s.dtype
    dt = jnp.asarray(dt, dtype)
    high = jnp.asarray(engaged, bool) & (jnp.asarray(grand) >= config.risk_threshold)
    return dataclasses.replace(
        state, high_s=jnp.where(high, state.high_s + dt, 0.0).astype(dtype),
        since_attempt_s=state.since_attempt_s + dt,
        pause_s=jnp.where(state.paused, state.pause_s + dt, state.pause_s))


def should_pause(state: PauseState, engaged, done, dt, config: PauseConfig):
    """Whether a plan period starts a pause attempt (module docstring), () bool."""
    return (jnp.asarray(engaged, bool) & ~jnp.asarray(done, bool)
            & (state.high_s >= config.hold_s - 0.5 * dt)
            & (state.since_attempt_s >= config.min_interval_s)
            & (state.n_pauses < config.max_pauses))


def should_resume(state: PauseState, belief, config: PauseConfig):
    """Whether a pause ends at this plan period (module docstring), () bool."""
    near = jnp.max(jnp.abs(belief - state.q_resume)) <= config.resume_tolerance
    return state.paused & (near | (state.pause_s >= config.max_pause_s))


def workspace_bounds(leader: LeaderConfig, dtype) -> tuple[Array, Array]:
    """The chair-frame box enclosing the leader's workspace, ``(lower (3,), upper (3,))`` (m):
    the workspace itself when the device is not turned (``base_yaw = 0``), else the box around
    its turned corners."""
    lo, hi = _box(leader, dtype)
    corners = jnp.stack([jnp.where(jnp.array([(i >> a) & 1 for a in range(3)], bool), hi, lo)
                         for i in range(8)])
    r = _base_rotation(leader, dtype)
    world = corners @ r.T + jnp.asarray(leader.base_position, dtype)[None]
    return jnp.min(world, axis=0), jnp.max(world, axis=0)


def resume_posture(key: Array, q: ArrayLike, params: K.HumanParams | None, twists: ArrayLike,
                   dt, leader: LeaderConfig, config: PauseConfig
                   ) -> tuple[Array, Array, O.InitialPostureResult]:
    """Eq. 7 at a pause: the posture to resume the rest of the task from.

    Args:
        key: ``jax.random`` key (CEM's samples; unused by the gradient method).
        q: the belief at the pause (rad), (10,): the start of the search.
        params: the person (None: the default person).
        twists: the rest of the task's hand twists (n_steps, 6) (``rest_path_twists``).
        dt: their step (s), ().
        leader: the leader, whose workspace box bounds the grip along the replay.
        config: the ``PauseConfig``.

    Returns:
        ``(q_resume (10,), improved () bool, result)``: the solver's posture, whether its cost
        is strictly below the belief's, and the solver's ``InitialPostureResult``.
    """
    q = jnp.asarray(q)
    lo, hi = workspace_bounds(leader, q.dtype)
    solver = dataclasses.replace(config.solver, workspace_lower=lo, workspace_upper=hi)
    if config.method == "cem":
        res = O.optimize_initial_posture_cem(key, q, twists, dt, params, solver)
    else:
        dula = D.load_dula()
        task = solver.task
        res = O.optimize_initial_posture(q, twists, dt, params, lambda x: dula(x, task), solver)
    return res.q0, res.cost < res.cost_before, res
