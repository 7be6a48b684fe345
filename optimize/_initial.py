"""Initial postural optimisation (the paper's Eq. 6): the best posture to start a recorded task.

Given the interaction-point twists of a recorded task (n_steps, 6) and ``dt``, find the start
posture ``q0`` whose replay (``optimize.replay``: damped resolved-rate motion within the joint
limits, the person's motion model) has the least summed risk,

    q0* = argmin_{q0 in limits}  sum_t risk(q_t)   s.t.  e_t <= epsilon for every t,

``e_t`` the weighted squared twist error of step t (``optimize._replay``). Clipping at a joint
limit can make the replay miss the twist, so ``e_t`` is both reported and penalised:

    cost(q0) = mean_t [ risk(q_t) + w_twist * h(e_t / epsilon - 1) + w_valid * v(q_t)
                        + w_work * d(q_t) ] + tie_break * mean_t e_t / epsilon

over the steps (a mask lets ``optimize.plan_reconfiguration`` score only the rest of a task).
``v`` is the posture's validity violation and ``d`` the grip's distance outside the leader's
workspace box. Two solvers:

- **gradient** (:func:`optimize_initial_posture`): a differentiable risk (DULA), the gradient
  taken through the whole replay (a ``lax.scan``), minimised by optax's L-BFGS for at most a
  fixed number of steps from the given ``q0``, each iterate clipped to the joint limits;
  ``h(x) = max(0, x)^2``, ``v`` is ``kinematics.validity_penalty``, ``d`` squared. The iterate
  with the lowest cost is kept. The line search (``line_search``) is by default a backtracking
  one that asks only for a sufficient decrease of the value: DULA's default derivative is a
  surrogate (``dula_jax.load_dula``), not the derivative of its value, so the strong Wolfe
  curvature condition of the zoom search rarely holds and it ran to its cap of line-search steps
  (``benchmarks/README.md``, Eq. 6). Once a line search finds no sufficient decrease the solver
  stops (the remaining steps are skipped, outside ``vmap``).
- **CEM** (:func:`optimize_initial_posture_cem`): exact RULA, candidates' replays vmapped
  (``optimize.cem_minimize``); ``h(x) = max(0, x)``, ``v`` the share of invalid steps.

**Coarse to fine.** Each solver may search on the replay at ``k dt`` (``coarse_steps_cem``,
``coarse_steps_gradient``; each block of ``k`` twists integrated into one step,
``optimize._replay.coarsen``, and replayed by the midpoint rule,
``optimize._replay.coarse_replay``): an approximation of the full-rate replay at about ``2 / k``
of its cost. The answer is then finished at full rate:
the full-rate replays of the given start and of the solution are compared on the solver's
full-rate cost and the better is returned, so ``cost <= cost_before`` holds at full rate for
both solvers. ``k = 1`` searches at full rate.

Everything is jit-able and vmappable; counts are static, numbers traced.
"""

from __future__ import annotations

import dataclasses
import functools
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np
import optax
from jax.typing import ArrayLike
from jaxtyping import Array

import kinematics as K
from dula_jax import RulaConfig, TaskParams, score_joints
from kinematics._checks import check_count, check_number

from ._cem import CEMConfig, cem_minimize
from ._replay import (
    Replay,
    ReplayConfig,
    check_posture,
    check_twists,
    coarse_replay,
    coarsen,
    replay,
)

LINE_SEARCHES = ("backtracking", "zoom")


def _lbfgs(config: InitialPostureConfig) -> optax.GradientTransformationExtraArgs:
    if config.line_search == "zoom":
        search = optax.scale_by_zoom_linesearch(config.max_linesearch_steps,
                                                initial_guess_strategy="one")
    else:
        search = optax.scale_by_backtracking_linesearch(config.max_linesearch_steps,
                                                        store_grad=True)
    return optax.lbfgs(linesearch=search)


def _default_cem() -> CEMConfig:
    return CEMConfig(n_samples=96, n_elite=12, n_iters=8)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class InitialPostureConfig:
    """Settings of the initial-posture problem and its two solvers.

    Counts (``n_steps_gradient`` and those of ``cem``) are static; every number is traced.

    Attributes:
        replay: the motion model and the tolerance ``epsilon`` on the twist error.
        twist_weight: ``w_twist``, weight of the twist-error penalty, () (>= 0).
        validity_weight: ``w_valid``, weight of the validity penalty, () (>= 0).
        workspace_weight: ``w_work``, weight of leaving the workspace box, () (>= 0).
        workspace_lower: the leader's workspace, lower corner of the grip's box (m, chair
            frame), (3,); -inf for no bound.
        workspace_upper: its upper corner, (3,); +inf for no bound.
        tie_break: weight of the mean twist error, which ranks starts of equal risk, ().
        n_steps_gradient: the most L-BFGS steps of the gradient solver (static).
        line_search: the gradient solver's line search, ``"backtracking"`` (sufficient
            decrease only, the default) or ``"zoom"`` (strong Wolfe: optax's L-BFGS default with
            ``max_linesearch_steps=20``, the earlier default and the setting of the posture
            study's recorded run) (static).
        max_linesearch_steps: the most trial steps of one line search (static, >= 1).
        coarse_steps_cem: CEM searches on the replay at ``coarse_steps_cem * dt`` (module
            docstring; static, >= 1; 1 for the full rate).
        coarse_steps_gradient: the same for the gradient solver (static, >= 1).
        cem: ``CEMConfig`` of the CEM solver (its counts static).
        init_std: CEM's initial standard deviation around ``q0`` (rad), ().
        task: ``TaskParams`` for exact RULA. rula: ``RulaConfig`` for exact RULA.
    """

    replay: ReplayConfig = dataclasses.field(default_factory=ReplayConfig)
    twist_weight: float | Array = 10.0
    validity_weight: float | Array = 100.0
    workspace_weight: float | Array = 100.0
    # NumPy defaults: a JAX array given in their place then has the same (strong) type, so
    # swapping the box does not recompile.
    workspace_lower: ArrayLike = dataclasses.field(
        default_factory=lambda: np.full((3,), -np.inf))
    workspace_upper: ArrayLike = dataclasses.field(
        default_factory=lambda: np.full((3,), np.inf))
    tie_break: float | Array = 1e-3
    n_steps_gradient: int = dataclasses.field(default=15, metadata=dict(static=True))
    line_search: str = dataclasses.field(default="backtracking", metadata=dict(static=True))
    max_linesearch_steps: int = dataclasses.field(default=10, metadata=dict(static=True))
    # benchmarks/README.md, Eq. 6: at 100 Hz, CEM at 10 Hz finds starts of the same exact RULA
    # and twist error as at full rate in about a tenth of the time. The gradient solver
    # (backtracking line search) searches at 3 dt: on the synthetic study's tuning seed its
    # starts were 2.5% riskier in summed RULA than the full-rate zoom search's, at a 22nd of the
    # time (at 10 dt: 4% riskier, 10.5% on the worst task).
    coarse_steps_cem: int = dataclasses.field(default=10, metadata=dict(static=True))
    coarse_steps_gradient: int = dataclasses.field(default=3, metadata=dict(static=True))
    cem: CEMConfig = dataclasses.field(default_factory=_default_cem)
    init_std: float | Array = 0.25
    task: TaskParams = dataclasses.field(default_factory=TaskParams)
    rula: RulaConfig = dataclasses.field(default_factory=RulaConfig)

    def __post_init__(self):
        for name in ("twist_weight", "validity_weight", "workspace_weight", "tie_break"):
            check_number("InitialPostureConfig", name, getattr(self, name), strict=False)
        check_number("InitialPostureConfig", "init_std", self.init_std)
        check_count("InitialPostureConfig", "n_steps_gradient", self.n_steps_gradient)
        check_count("InitialPostureConfig", "max_linesearch_steps", self.max_linesearch_steps)
        if self.line_search not in LINE_SEARCHES:
            raise ValueError(f"InitialPostureConfig.line_search must be one of "
                             f"{', '.join(map(repr, LINE_SEARCHES))}, got {self.line_search!r}")
        check_count("InitialPostureConfig", "coarse_steps_cem", self.coarse_steps_cem)
        check_count("InitialPostureConfig", "coarse_steps_gradient", self.coarse_steps_gradient)
        for name in ("workspace_lower", "workspace_upper"):
            value = getattr(self, name)
            # Only NumPy and Python values: JAX rebuilds configs with tracers and placeholders.
            if isinstance(value, np.ndarray | list | tuple) and np.shape(value) != (3,):
                raise ValueError(f"InitialPostureConfig.{name} must have shape (3,), got "
                                 f"{jnp.shape(getattr(self, name))}")


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class InitialPostureResult:
    """Solution of the initial-posture problem.

    Attributes:
        q0: the start posture found, (10,).
        replay: its replayed trajectory (``Replay``: q, qdot, twist_error, valid), n_steps.
        rula_before: exact RULA grand score per step replayed from the given start, (n_steps,).
        rula_after: the same from ``q0``, (n_steps,).
        cost_before: the solver's cost of the given start, (). cost: the cost of ``q0``, ().
        max_twist_error: ``max_t e_t / epsilon`` of the solution, ().
        feasible: every step within the twist tolerance, a valid posture and inside the
            workspace, () bool.
        cost_trace: the incumbent cost per solver iteration, on the coarse replay the solver
            searched (``coarse_steps_*``), (n_iters,).
    """

    q0: Array  # (10,)
    replay: Replay
    rula_before: Array  # (n_steps,)
    rula_after: Array  # (n_steps,)
    cost_before: Array  # ()
    cost: Array  # ()
    max_twist_error: Array  # ()
    feasible: Array  # ()
    cost_trace: Array  # (n_iters,)


def _outside(q, params, config: InitialPostureConfig):
    """Distance of the grip outside the workspace box per step (m), (n_steps,)."""
    p = jax.vmap(lambda x: K.grip_position(x, params))(q)
    lo = jnp.asarray(config.workspace_lower, q.dtype)[None]
    hi = jnp.asarray(config.workspace_upper, q.dtype)[None]
    gap = jnp.maximum(lo - p, 0.0) + jnp.maximum(p - hi, 0.0)
    return jnp.sqrt(jnp.sum(jnp.square(gap), axis=-1) + 1e-12) - 1e-6


def _mean(x, mask):
    return jnp.sum(jnp.where(mask, x, 0.0)) / jnp.maximum(jnp.sum(mask), 1)


def _smooth_per_step(rep: Replay, params, risk_fn, config: InitialPostureConfig):
    x = rep.twist_error / config.replay.epsilon
    per_step = (jax.vmap(risk_fn)(rep.q).astype(x.dtype)
                + config.twist_weight * jnp.square(jnp.maximum(x - 1.0, 0.0))
                + config.validity_weight * jax.vmap(lambda q: K.validity_penalty(q, params))(
                    rep.q)
                + config.workspace_weight * jnp.square(_outside(rep.q, params, config)))
    return per_step + config.tie_break * x


def _rula_per_step(rep: Replay, grand, params, config: InitialPostureConfig):
    x = rep.twist_error / config.replay.epsilon
    return (grand.astype(x.dtype) + config.twist_weight * jnp.maximum(x - 1.0, 0.0)
            + 10.0 * (~rep.valid).astype(x.dtype)
            + config.workspace_weight * _outside(rep.q, params, config)
            + config.tie_break * x)


def _replay_for(coarse: bool):
    return coarse_replay if coarse else replay


def smooth_cost(q0, twists, dt, mask, params, risk_fn, config: InitialPostureConfig,
                coarse: bool = False):
    """The gradient solver's cost of the start ``q0`` (10,) on the steps in ``mask``, ().

    ``coarse`` (static): ``twists`` and ``dt`` are ``coarsen``'s, replayed by the midpoint rule.
    """
    rep = _replay_for(coarse)(q0, twists, dt, params, config.replay)
    return _mean(_smooth_per_step(rep, params, risk_fn, config), mask)


def rula_cost(q0, twists, dt, mask, params, config: InitialPostureConfig, coarse: bool = False):
    """The CEM solver's cost of the start ``q0`` (10,) on exact RULA, (); ``coarse`` as for
    :func:`smooth_cost`."""
    rep = _replay_for(coarse)(q0, twists, dt, params, config.replay)
    grand = score_joints(rep.q, params, config.task, config.rula).grand
    return _mean(_rula_per_step(rep, grand, params, config), mask)


def solve_gradient(q0, twists, dt, mask, params, risk_fn, config: InitialPostureConfig):
    """L-BFGS on :func:`smooth_cost` from ``q0``: ``(best q0, cost trace (n_steps_gradient,))``.

    The cost is the one at ``config.coarse_steps_gradient * dt`` (module docstring). The trace
    is the lowest cost among the iterates evaluated so far; the best of them is returned (the update
    after the last evaluation is not taken). The line search's value and gradient at the
    accepted point are reused as the next step's, unless clipping to the joint limits moved
    that point (then they are computed again). After a backtracking line search that found no
    sufficient decrease, the remaining steps are skipped (``lax.cond``; under ``vmap`` both
    branches run and the skipped steps leave the iterate unchanged).
    """
    lo, hi = (x.astype(q0.dtype) for x in K.joint_limits(params))
    twists, mask, dt = coarsen(twists, mask, dt, config.coarse_steps_gradient)
    opt = _lbfgs(config)
    coarse = config.coarse_steps_gradient > 1
    cost = lambda x: smooth_cost(x, twists, dt, mask, params, risk_fn, config,  # noqa: E731
                                 coarse)
    f = jax.value_and_grad(cost)

    def value_and_grad(x, state, moved):
        stored_f = optax.tree.get(state, "value")
        stored_g = optax.tree.get(state, "grad")
        reuse = jnp.isfinite(stored_f) & ~moved
        return jax.lax.cond(reuse, lambda: (stored_f, stored_g), lambda: f(x))

    def active(carry):
        x, state, best_x, best_f, moved, _ = carry
        value, g = value_and_grad(x, state, moved)
        g = jnp.where(jnp.isfinite(g), g, 0.0)
        better = value < best_f
        best_x = jnp.where(better, x, best_x)
        best_f = jnp.where(better, value, best_f)
        updates, state = opt.update(g, state, x, value=value, grad=g, value_fn=cost)
        x_new = optax.apply_updates(x, updates)
        x = jnp.clip(x_new, lo, hi)
        stalled = (optax.tree.get(state, "decrease_error") > 0.0
                   if config.line_search == "backtracking" else jnp.asarray(False))
        return x, state, best_x, best_f, jnp.any(x != x_new), stalled

    def step(carry, _):
        carry = jax.lax.cond(carry[-1], lambda c: c, active, carry)
        return carry, carry[3]

    x = jnp.clip(q0, lo, hi)
    init = (x, opt.init(x), x, jnp.asarray(jnp.inf, q0.dtype), jnp.asarray(True),
            jnp.asarray(False))
    (_, _, best_x, _, _, _), trace = jax.lax.scan(step, init, length=config.n_steps_gradient)
    return best_x, trace


def solve_cem(key, q0, twists, dt, mask, params, config: InitialPostureConfig):
    """CEM on :func:`rula_cost` around ``q0``: ``(best q0, cost trace (cem.n_iters,))``.

    The cost is the one at ``config.coarse_steps_cem * dt`` (module docstring).
    """
    lo, hi = (x.astype(q0.dtype) for x in K.joint_limits(params))
    twists, mask, dt = coarsen(twists, mask, dt, config.coarse_steps_cem)

    def cost(x):
        return rula_cost(x, twists, dt, mask, params, config, config.coarse_steps_cem > 1)

    state, trace = cem_minimize(key, cost, jnp.clip(q0, lo, hi), config.init_std, lo, hi,
                                config.cem)
    return state.best_x, trace


def _result(q0_given, q0, twists, dt, params, config, risk_fn, trace) -> InitialPostureResult:
    # Both starts in one vmapped replay and one scoring: one compiled copy of each.
    lo, hi = (x.astype(q0.dtype) for x in K.joint_limits(params))
    starts = jnp.stack([jnp.clip(q0_given, lo, hi), q0])
    reps = jax.vmap(lambda x: replay(x, twists, dt, params, config.replay))(starts)
    grand = score_joints(reps.q, params, config.task, config.rula).grand  # (2, n_steps)
    if risk_fn is None:
        per_step = jax.vmap(lambda r, g: _rula_per_step(r, g, params, config))(reps, grand)
    else:
        per_step = jax.vmap(lambda r: _smooth_per_step(r, params, risk_fn, config))(reps)
    cost = jnp.mean(per_step, axis=1)
    # Finish at full rate: the solver searched on the coarse replay, so keep the given start
    # when the solution is no better at full rate.
    pick = jnp.where(cost[1] <= cost[0], 1, 0)
    q0 = starts[pick]
    grand = jnp.stack([grand[0], grand[pick]])
    cost = jnp.stack([cost[0], cost[pick]])
    rep = jax.tree_util.tree_map(lambda a: a[pick], reps)
    x = rep.twist_error / config.replay.epsilon
    inside = _outside(rep.q, params, config) <= 1e-6
    return InitialPostureResult(
        q0=q0, replay=rep, rula_before=grand[0], rula_after=grand[1],
        cost_before=cost[0], cost=cost[1], max_twist_error=jnp.max(x),
        feasible=jnp.all(x <= 1.0) & jnp.all(rep.valid) & jnp.all(inside), cost_trace=trace)


def _prepare(q0, twists, dt, config):
    config = InitialPostureConfig() if config is None else config
    q0 = check_posture("q0", q0)
    twists, dt = check_twists(twists, dt, q0.dtype)
    return q0, twists, dt, config


def optimize_initial_posture(
    q0: ArrayLike,
    twists: ArrayLike,
    dt,
    params: K.HumanParams | None,
    risk_fn: Callable[[Array], Array],
    config: InitialPostureConfig | None = None,
) -> InitialPostureResult:
    """Eq. 6 by the gradient through the replay: the start posture of least summed risk.

    Args:
        q0: the start to improve (the task's recorded start, say), (10,), rad.
        twists: the recorded interaction-point twists ``(v, omega)``, chair frame, linear
            first, (n_steps, 6).
        dt: time step (s), ().
        params: the person; None for the default person.
        risk_fn: differentiable risk of one posture, (10,) -> (); e.g.
            ``lambda q: dula(q, task)``.
        config: ``InitialPostureConfig``; None for the defaults.

    Returns:
        An :class:`InitialPostureResult`; ``cost`` is the smooth cost (module docstring).

    Raises:
        ValueError: naming ``q0``, ``twists`` or ``dt`` (shape, dtype, non-finite, empty,
            ``dt <= 0``); the configs name their fields.

    Example:
        >>> import jax.numpy as jnp
        >>> q0 = jnp.zeros(10).at[0].set(0.3).at[6].set(1.2)
        >>> tw = jnp.zeros((20, 6)).at[:, 0].set(0.05)
        >>> res = optimize_initial_posture(q0, tw, 0.01, None, lambda q: jnp.sum(q[:3] ** 2))
        >>> bool(res.cost <= res.cost_before), bool(res.feasible)
        (True, True)
    """
    q0, twists, dt, config = _prepare(q0, twists, dt, config)
    return _initial_gradient(q0, twists, dt, params, risk_fn, config)


# The solvers and their finish as one program each: called eagerly (a script, a notebook), the
# L-BFGS scan and the full-rate finish would otherwise run as hundreds of separately compiled
# operations, again on every call with a new ``risk_fn`` closure. Inside a caller's jit they are
# inlined.
@functools.partial(jax.jit, static_argnames=("risk_fn",))
def _initial_gradient(q0, twists, dt, params, risk_fn, config):
    mask = jnp.ones(twists.shape[0], bool)
    best, trace = solve_gradient(q0, twists, dt, mask, params, risk_fn, config)
    return _result(q0, best, twists, dt, params, config, risk_fn, trace)


@jax.jit
def _initial_cem(key, q0, twists, dt, params, config):
    mask = jnp.ones(twists.shape[0], bool)
    best, trace = solve_cem(key, q0, twists, dt, mask, params, config)
    return _result(q0, best, twists, dt, params, config, None, trace)


def optimize_initial_posture_cem(
    key: jax.Array,
    q0: ArrayLike,
    twists: ArrayLike,
    dt,
    params: K.HumanParams | None = None,
    config: InitialPostureConfig | None = None,
) -> InitialPostureResult:
    """Eq. 6 by CEM on exact RULA: ``config.cem.n_samples`` replays per iteration, vmapped.

    The search starts from ``N(q0, init_std^2)`` clipped to the joint limits, and the given
    ``q0`` is the first incumbent, so ``cost <= cost_before`` always. Arguments as for
    :func:`optimize_initial_posture`, with a ``jax.random`` key first and exact RULA
    (``config.task``, ``config.rula``) as the risk; ``cost`` is :func:`rula_cost`.
    """
    q0, twists, dt, config = _prepare(q0, twists, dt, config)
    return _initial_cem(key, q0, twists, dt, params, config)
