"""The simulated human at the leader: the paper's Eq. 8, model-predictive control with re-planning.

Every re-plan chooses the joint velocities ``qdot_1 .. qdot_H`` (rad/s) of the next ``H`` steps
of ``dt`` that minimise

    (1/H) sum_t  ||x^f_g - x^f_t||^2_Sigma + alpha ||q_t - q*||^2 + effort ||qdot_t||^2
                 + w_valid validity_penalty(q_t) + w_work outside(grip_t)^2

with ``q_t = clip(q + dt sum_{s <= t} qdot_s, joint limits)`` and ``|qdot_t| <= qdot_max``. The
follower's pose ``x^f_t`` is the coupling's command (``teleop._coupling``) for the grip pose
``kinematics.hand_pose(q_t, params)`` (the leader's handle is the grip, read without noise), so
the human plans as if the follower tracked its command exactly; ``follower_bias`` (3,), the
follower's current tracking error (actual minus commanded position), is added to every
predicted position so that the human corrects for the follower's lag. The pose error is
weighted by ``Sigma``: ``(x_g - x_t)^T diag(position_weight) (x_g - x_t)`` for the position
and ``rotation_weight (3 - tr(R_g^T R_t))`` for the orientation, which is ``2 (1 - cos angle)``,
about ``angle^2`` near the goal, smooth everywhere. ``alpha`` in [0, 1] is the paper's
acceptance of the suggested posture ``q*``; with ``alpha = 0`` the suggestion has no effect at
all on the plan. The two further terms, not in the paper's Eq. 8, keep the person's posture
valid (``kinematics.validity_penalty``: the shoulder ceiling; the fixed limits are also kept by
the clip) and, given a ``LeaderConfig``, the grip inside the leader's workspace (the squared
distance outside its box).

The solver (``method``, static) runs a fixed number of iterations (``n_iters``, static) from the
warm start (the previous plan shifted, ``mpc_shift``), projecting onto the velocity box after
every step:

- ``"gauss_newton"`` (default): Levenberg-Marquardt on the residuals (every term is a sum of
  squares: the rotation term is ``||R_f - R_g||_F^2 / 2``, the validity penalty the squares of
  its softplus margins), the (10 H) x (10 H) Gauss-Newton system assembled from per-step Jacobians
  and solved by Cholesky, a step kept only if it lowers the cost (the damping falls by 3 after
  a kept step and rises by 4 after a refused one);
- ``"adam"``: optax's ``scale_by_adam`` on the gradient, the step falling linearly from
  ``step_size`` to a tenth of it. Kept for comparison: with 30 iterations and a step of
  0.1 rad/s (``n_iters=30, step_size=0.1``) it leaves the plan
  unconverged along the directions the hand leaves free (the cost is flat there and Adam's
  normalised steps are not small where the gradient is), so in a closed loop with ``alpha = 0``
  the posture drifted by 136 degrees in 4 s with the grip held at its goal, and with
  ``alpha = 1`` it ended 14 degrees from ``q*``; Gauss-Newton ends 0.0 degrees from it and does
  not drift (default person, one reachable goal, 40 re-plans).

Joint limits. The plan is kept feasible: after every step (and for the warm start) each
velocity is cut so that ``q_t = q_{t-1} + dt qdot_t`` stops at the fixed limits instead of
passing them, so the postures the solver models are the ones the loop executes (it clips each
control period). In the Gauss-Newton model a joint on a limit is held there (its column of the
step's Jacobian masked) only when the step's own cost would fall by pushing it further out,
the active-set rule of projected Newton methods (Bertsekas, "Projected Newton methods for
optimization problems with simple constraints", SIAM J. Control Optim. 20(2), 1982); a joint
the cost pulls back inside moves. Masking every joint on a limit (the clip's derivative, as
before) held a joint that had reached its limit there for good, and a task that needed it back
stalled: the two-blocks task's return from its 70 degree turn (``results/teleop_study``).

Everything is one ``lax.scan``: ``mpc_plan`` can be jit-compiled and vmapped over ``alpha``,
people (the leaves of ``HumanParams``), goals and warm starts.

``qdot_max`` defaults are settings for unhurried task motion (0.6 rad/s for the trunk, 1.5 to
2 rad/s for the arm and wrist), not physiological maxima, which are several times higher.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
import optax
from jax.typing import ArrayLike
from jaxtyping import Array, Float

from kinematics import (
    N_JOINTS,
    HumanParams,
    joint_limits,
    kinematic_chain,
    shoulder_validity_margin,
)
from kinematics._checks import check_count, check_number

from ._coupling import CouplingConfig, CouplingState, follower_pose_command
from ._leader import LeaderConfig, _box, _check_shape, to_device_frame

# kinematics.validity_penalty's default softness (rad).
_VALIDITY_SCALE = math.radians(2.0)
_METHODS = ("gauss_newton", "adam")
_QDOT_MAX = np.array([0.6, 0.6, 0.6, 1.5, 1.5, 2.0, 2.0, 2.0, 2.0, 2.0])


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class HumanMPCConfig:
    """Settings of the simulated human's MPC (module docstring).

    ``horizon``, ``replan_steps``, ``n_iters`` and ``method`` are static (they shape the
    program); every other field is traced, so sweeping a weight or the step size does not
    recompile.

    The default weights put the goal first: at ``alpha = 1`` a posture 0.5 rad from ``q*``
    costs as much as a grip 1.6 cm from its goal, and a 5 degree turn about as much as 1.5 cm.

    Attributes:
        horizon: ``H``, steps planned ahead (static, >= 1).
        replan_steps: steps executed between re-plans (static, 1 to ``horizon``); the re-plan
            period is ``replan_steps * dt``, 0.1 s by default.
        n_iters: optimiser iterations per re-plan (static, >= 1); Gauss-Newton's first
            evaluates the warm start, so it takes ``n_iters - 1`` steps.
        method: ``"gauss_newton"`` or ``"adam"`` (module docstring; static).
        dt: the step (s), ().
        position_weight: ``Sigma``'s position block, per axis of the follower's base frame
            (1/m^2), () or (3,).
        rotation_weight: ``Sigma``'s orientation weight (1/rad^2), ().
        effort_weight: weight of ``||qdot_t||^2`` (s^2/rad^2), ().
        validity_weight: weight of ``kinematics.validity_penalty`` (1/rad^2), ().
        workspace_weight: weight of the squared distance outside the leader's workspace
            (1/m^2), (); used when ``mpc_plan`` is given a ``LeaderConfig``.
        qdot_max: joint-velocity limits (rad/s), (10,), every entry > 0.
        step_size: the fraction of the Gauss-Newton step taken (1: the full step), or Adam's
            initial step (rad/s per iteration), ().
        damping: Levenberg-Marquardt's initial damping, relative to the curvature, ().
    """

    horizon: int = dataclasses.field(default=10, metadata=dict(static=True))
    replan_steps: int = dataclasses.field(default=2, metadata=dict(static=True))
    n_iters: int = dataclasses.field(default=5, metadata=dict(static=True))
    method: str = dataclasses.field(default="gauss_newton", metadata=dict(static=True))
    dt: float | Array = 0.05
    position_weight: ArrayLike = 1e3
    rotation_weight: float | Array = 30.0
    effort_weight: float | Array = 1e-2
    validity_weight: float | Array = 100.0
    workspace_weight: float | Array = 1e3
    qdot_max: ArrayLike = dataclasses.field(default_factory=lambda: _QDOT_MAX.copy())
    step_size: float | Array = 1.0
    damping: float | Array = 1e-3

    def __post_init__(self):
        check_count("HumanMPCConfig", "horizon", self.horizon)
        check_count("HumanMPCConfig", "replan_steps", self.replan_steps)
        check_count("HumanMPCConfig", "n_iters", self.n_iters)
        if self.replan_steps > self.horizon:
            raise ValueError(f"HumanMPCConfig.replan_steps must be <= horizon ({self.horizon}), "
                             f"got {self.replan_steps}")
        check_number("HumanMPCConfig", "dt", self.dt)
        if self.method not in _METHODS:
            raise ValueError(f"HumanMPCConfig.method must be one of {_METHODS}, got "
                             f"{self.method!r}")
        check_number("HumanMPCConfig", "step_size", self.step_size)
        check_number("HumanMPCConfig", "damping", self.damping)
        for name in ("position_weight", "rotation_weight", "effort_weight", "validity_weight",
                     "workspace_weight"):
            check_number("HumanMPCConfig", name, getattr(self, name), strict=False)
        if isinstance(self.position_weight, np.ndarray | list | tuple) and np.shape(
                self.position_weight) not in ((), (3,)):
            raise ValueError(f"HumanMPCConfig.position_weight must be a scalar or (3,), got "
                             f"shape {np.shape(self.position_weight)}")
        if isinstance(self.qdot_max, np.ndarray | list | tuple):
            if np.shape(self.qdot_max) != (N_JOINTS,):
                raise ValueError(f"HumanMPCConfig.qdot_max must have shape ({N_JOINTS},), got "
                                 f"{np.shape(self.qdot_max)}")
            check_number("HumanMPCConfig", "qdot_max", np.asarray(self.qdot_max, float))

    @property
    def replan_period(self):
        """Time between re-plans, ``replan_steps * dt`` (s)."""
        return self.replan_steps * self.dt


def _check_plan(name: str, plan, config: HumanMPCConfig) -> Array:
    return _check_shape(name, plan, (config.horizon, N_JOINTS))


def mpc_rollout(
    q: ArrayLike, plan: ArrayLike, config: HumanMPCConfig, params: HumanParams | None = None
) -> Float[Array, "horizon 10"]:
    """The postures ``q_1 .. q_H`` (H, 10) a plan of joint velocities (H, 10) leads to from ``q``.

    ``q_t = clip(q + dt cumsum(clip(qdot, -qdot_max, qdot_max))_t, joint limits)``: the
    integration ``mpc_plan`` optimises, to execute its first ``replan_steps`` rows.
    """
    q = _check_shape("q", q, (N_JOINTS,))
    plan = _check_plan("plan", plan, config).astype(q.dtype)
    lo, hi = joint_limits(params)
    vmax = jnp.asarray(config.qdot_max, q.dtype)
    qdot = jnp.clip(plan, -vmax[None], vmax[None])
    return jnp.clip(q[None] + jnp.asarray(config.dt, q.dtype) * jnp.cumsum(qdot, axis=0),
                    lo.astype(q.dtype)[None], hi.astype(q.dtype)[None])


def mpc_shift(plan: ArrayLike, n_steps: int = 1) -> Float[Array, "horizon 10"]:
    """The warm start of the next re-plan: ``plan`` (H, 10) without its first ``n_steps`` rows
    (the executed ones; pass ``config.replan_steps``), the last row repeated to fill (static
    ``n_steps``, 0 to H)."""
    plan = jnp.asarray(plan)
    if plan.ndim != 2 or plan.shape[1] != N_JOINTS:
        raise ValueError(f"plan must have shape (horizon, {N_JOINTS}), got {plan.shape}")
    if isinstance(n_steps, bool) or not isinstance(n_steps, int) or not (
            0 <= n_steps <= plan.shape[0]):
        raise ValueError(f"n_steps must be an int from 0 to {plan.shape[0]}, got {n_steps!r}")
    tail = jnp.repeat(plan[-1:], n_steps, axis=0)
    return jnp.concatenate([plan[n_steps:], tail], axis=0)


# The point each joint turns the grip about (``kinematics.JOINT_POSITION_NAMES`` index): the hip
# for the trunk's joints, the shoulder, the elbow for elbow flexion and forearm pronation, and
# the wrist (docs/design.md section 3.1).
_PIVOTS = (0, 0, 0, 1, 1, 1, 2, 2, 3, 3)


def _grip_pose_fn(params):
    """``q (10,) -> (position (3,), rotation (3, 3))`` of the grip, as ``kinematics.hand_pose``,
    whose derivative is the chain's geometric Jacobian: one pass of the chain gives the pose
    and the joint axes, where differentiating through the chain would carry a tangent through
    every entry of it (the solver's Jacobians then compile in about 60% of the time)."""

    def pose_and_jacobian(q):
        s = kinematic_chain(q, params)
        p = jnp.stack(s.points[4])
        r = jnp.stack([jnp.stack(c) for c in s.rotations[4]], axis=-1)
        axes = jnp.stack([jnp.stack(a) for a in s.axes])  # (10, 3)
        pivots = jnp.stack([jnp.stack(s.points[k]) for k in _PIVOTS])  # (10, 3)
        return p, r, jnp.cross(axes, p[None] - pivots).T, axes.T  # ..., (3, 10), (3, 10)

    @jax.custom_jvp
    def pose(q):
        p, r, _, _ = pose_and_jacobian(q)
        return p, r

    @pose.defjvp
    def _pose_jvp(primals, tangents):
        (q,), (dq,) = primals, tangents
        p, r, jac_v, jac_w = pose_and_jacobian(q)
        w = jac_w @ dq
        zero = jnp.zeros((), w.dtype)
        skew = jnp.stack([jnp.stack([zero, -w[2], w[1]]), jnp.stack([w[2], zero, -w[0]]),
                          jnp.stack([-w[1], w[0], zero])])
        return (p, r), (jac_v @ dq, skew @ r)

    return pose


def _n_residuals(leader) -> int:
    """Residuals a step: position 3, rotation 9, posture 10, validity 21, workspace 3."""
    return 3 + 9 + N_JOINTS + 2 * N_JOINTS + 1 + (0 if leader is None else 3)


def _posture_residual_fn(params, coupling_state, coupling_config, goal_position, goal_rotation,
                         q_star, alpha, config, follower_bias, leader, dtype):
    """The residuals of one step's posture ``q_t`` (10,) -> (n_res,), every term of the
    objective but the effort (module docstring); the step's cost is their squared sum."""
    goal_p = _check_shape("goal_position", goal_position, (3,)).astype(dtype)
    goal_r = _check_shape("goal_rotation", goal_rotation, (3, 3)).astype(dtype)
    q_star = _check_shape("q_star", q_star, (N_JOINTS,)).astype(dtype)
    alpha = jnp.asarray(alpha, dtype)
    if alpha.shape != ():
        raise ValueError(f"alpha must be a scalar (vmap for several), got shape {alpha.shape}")
    bias = (jnp.zeros(3, dtype) if follower_bias is None
            else _check_shape("follower_bias", follower_bias, (3,)).astype(dtype))
    w_p = jnp.broadcast_to(jnp.asarray(config.position_weight, dtype), (3,))
    lo, hi = (x.astype(dtype) for x in joint_limits(params))
    scale = jnp.asarray(_VALIDITY_SCALE, dtype)
    root = lambda w: jnp.sqrt(jnp.asarray(w, dtype))  # noqa: E731
    grip_pose = _grip_pose_fn(params)

    def residual(q_t):
        grip_p, grip_r = grip_pose(q_t)
        f_p, f_r = follower_pose_command(coupling_state, grip_p, grip_r, coupling_config)
        # ||R_f - R_g||_F^2 = 2 (3 - tr(R_g^T R_f)), so half the weight on the matrix residual.
        margins = jnp.concatenate([q_t - lo, hi - q_t, shoulder_validity_margin(q_t)[None]])
        parts = [
            jnp.sqrt(w_p) * (goal_p - (f_p + bias)),
            root(0.5 * config.rotation_weight) * (f_r - goal_r).reshape(9),
            jnp.sqrt(alpha) * (q_t - q_star),
            # kinematics.validity_penalty's terms, one by one.
            root(config.validity_weight) * scale * jnp.logaddexp(0.0, -margins / scale),
        ]
        if leader is not None:
            p = to_device_frame(grip_p, leader)
            box_lo, box_hi = _box(leader, dtype)
            parts.append(root(config.workspace_weight)
                         * (jnp.maximum(box_lo - p, 0.0) + jnp.maximum(p - box_hi, 0.0)))
        return jnp.concatenate(parts)

    return residual


def _total_cost(plan, q, residual, config, params):
    """The objective summed over the horizon (``mpc_cost`` times ``H``)."""
    qs = mpc_rollout(q, plan, config, params)
    f = jax.vmap(residual)(qs)
    return jnp.sum(f**2) + config.effort_weight * jnp.sum(plan**2)


def mpc_cost(
    plan: ArrayLike,
    q: ArrayLike,
    params: HumanParams | None,
    coupling_state: CouplingState,
    coupling_config: CouplingConfig,
    goal_position: ArrayLike,
    goal_rotation: ArrayLike,
    q_star: ArrayLike,
    alpha: ArrayLike,
    config: HumanMPCConfig,
    follower_bias: ArrayLike | None = None,
    leader: LeaderConfig | None = None,
) -> Float[Array, ""]:
    """The MPC's objective (module docstring) of one plan (H, 10), a scalar (); the other
    arguments as ``mpc_plan``'s."""
    q = _check_shape("q", q, (N_JOINTS,))
    plan = _check_plan("plan", plan, config).astype(q.dtype)
    residual = _posture_residual_fn(params, coupling_state, coupling_config, goal_position,
                                    goal_rotation, q_star, alpha, config, follower_bias, leader,
                                    q.dtype)
    return _total_cost(plan, q, residual, config, params) / config.horizon


def _solve_gauss_newton(residual, n_res, q, plan0, vmax, config, params):
    """Levenberg-Marquardt on the stacked residuals, each step projected onto the box.

    The Gauss-Newton model is assembled from the per-step Jacobians ``A_t = d r_t / d q_t``
    (10 directions a step, not 10 H): ``q_t`` is ``q + dt sum_{s <= t} qdot_s`` (the plan
    is projected so that it stops at the limits; ``M_t`` masks the joints held on a limit by
    the active-set rule of the module docstring), so ``J^T J`` has the blocks
    ``dt^2 sum_{t >= max(s, s')} M_t A_t^T A_t M_t`` plus the effort's ``w_e I``, and
    ``J^T r`` the rows ``dt sum_{t >= s} M_t A_t^T r_t + w_e qdot_s``.
    """
    dtype = q.dtype
    horizon, n_joints = plan0.shape
    n = horizon * n_joints
    dt = jnp.asarray(config.dt, dtype)
    w_e = jnp.asarray(config.effort_weight, dtype)
    lo, hi = (x.astype(dtype)[None] for x in joint_limits(params))
    vmax = vmax[None]
    later = jnp.maximum(jnp.arange(horizon)[:, None], jnp.arange(horizon)[None, :])
    value_and_jac = jax.vmap(jax.jacfwd(lambda x: (residual(x), residual(x)), has_aux=True))
    suffix = lambda a: jnp.flip(jnp.cumsum(jnp.flip(a, 0), 0), 0)  # noqa: E731

    # A posture within this of a limit is on it (rounding of the projected rollout).
    on_bound = 64.0 * jnp.finfo(dtype).eps * jnp.maximum(1.0, jnp.max(jnp.abs(hi)))

    def project(plan):
        """The plan's velocities cut so that the rollout stops at the joint limits instead of
        passing them: ``q_t = q_{t-1} + dt qdot_t`` stays in the limits, and the loop executes
        the same postures (module docstring, "Joint limits")."""
        def one(q_prev, u):
            u = jnp.clip(u, jnp.maximum(-vmax[0], (lo[0] - q_prev) / dt),
                         jnp.minimum(vmax[0], (hi[0] - q_prev) / dt))
            return jnp.clip(q_prev + dt * u, lo[0], hi[0]), u

        return jax.lax.scan(one, q, plan)[1]

    def evaluate(plan):
        qs = jnp.clip(q[None] + dt * jnp.cumsum(plan, axis=0), lo, hi)
        jac, r = value_and_jac(qs)  # (H, n_res, 10), (H, n_res)
        # The active set (Bertsekas 1982, projected Newton): a joint on a limit whose own cost
        # would fall by pushing it further out is held there; one the cost pulls back inside
        # moves. (Masking every joint on a limit, as a clip's derivative does, held a joint
        # that had reached its limit there for good: the plan could never pull it back.)
        slope = jnp.einsum("tri,tr->ti", jac, r)  # d (|r_t|^2 / 2) / d q_t
        held = (((qs >= hi - on_bound) & (slope < 0)) | ((qs <= lo + on_bound) & (slope > 0)))
        return (jac * (~held).astype(dtype)[:, None, :], r,
                jnp.sum(r**2) + w_e * jnp.sum(plan**2))

    def body(carry, _):
        # One evaluation of the chain an iteration: the trial point's residuals and Jacobian
        # both decide its acceptance and, if accepted, give the next step.
        plan, jac, r, c, lam, trial = carry
        jac_t, r_t, c_t = evaluate(trial)
        better = c_t < c
        # Accept a step that lowers the cost and trust the model more; else keep the iterate
        # and damp harder (Nocedal & Wright 2006, section 10.3).
        pick = lambda a, b: jnp.where(better, a, b)  # noqa: E731
        plan, jac, r, c = pick(trial, plan), pick(jac_t, jac), pick(r_t, r), pick(c_t, c)
        lam = jnp.where(better, lam / 3.0, lam * 4.0)
        blocks = suffix(jnp.einsum("tri,trj->tij", jac, jac))  # (H, 10, 10)
        hess = (dt**2 * blocks[later]).transpose(0, 2, 1, 3).reshape(n, n)
        hess = hess + w_e * jnp.eye(n, dtype=dtype)
        grad = (dt * suffix(jnp.einsum("tri,tr->ti", jac, r)) + w_e * plan).reshape(n)
        # Marquardt's scaling: damping proportional to the curvature of each variable.
        lhs = hess + lam * jnp.diag(jnp.diagonal(hess))
        step = -jax.scipy.linalg.solve(lhs, grad, assume_a="pos").reshape(horizon, n_joints)
        trial = project(plan + config.step_size * step)
        return (plan, jac, r, c, lam, trial), None

    start = project(plan0)
    # The first iteration evaluates the start and always accepts it (against an infinite
    # cost), which divides the damping by 3: start from three times the setting.
    lam0 = 3.0 * jnp.asarray(config.damping, dtype)
    init = (start, jnp.zeros((horizon, n_res, n_joints), dtype), jnp.zeros((horizon, n_res), dtype),
            jnp.asarray(jnp.inf, dtype), lam0, start)
    (plan, *_), _ = jax.lax.scan(body, init, None, config.n_iters)
    return plan


def _solve_adam(cost, plan0, vmax, config):
    """Adam from the warm start, projected onto the box after each step, the step falling
    linearly to a tenth."""
    dtype = plan0.dtype
    grad = jax.grad(cost)
    adam = optax.scale_by_adam()
    step0 = jnp.asarray(config.step_size, dtype)
    n = config.n_iters
    vmax = vmax[None]

    def body(carry, i):
        plan, opt_state = carry
        updates, opt_state = adam.update(grad(plan), opt_state, plan)
        lr = step0 * (1.0 - 0.9 * i / max(n - 1, 1))
        plan = jnp.clip(plan - lr * updates, -vmax, vmax)
        return (plan, opt_state), None

    start = jnp.clip(plan0, -vmax, vmax)
    (plan, _), _ = jax.lax.scan(body, (start, adam.init(start)), jnp.arange(n, dtype=dtype))
    return plan


def mpc_plan(
    q: ArrayLike,
    warm_plan: ArrayLike,
    params: HumanParams | None,
    coupling_state: CouplingState,
    coupling_config: CouplingConfig,
    goal_position: ArrayLike,
    goal_rotation: ArrayLike,
    q_star: ArrayLike,
    alpha: ArrayLike,
    config: HumanMPCConfig,
    follower_bias: ArrayLike | None = None,
    leader: LeaderConfig | None = None,
) -> Float[Array, "horizon 10"]:
    """One re-plan of the simulated human (the paper's Eq. 8): joint velocities (H, 10).

    Args:
        q: the person's posture now (rad), (10,).
        warm_plan: the starting guess (rad/s), (H, 10): the last plan through ``mpc_shift``,
            or zeros.
        params: the person's ``HumanParams`` (None: the default person).
        coupling_state: the clutch and references (``CouplingState``); disengaged, the goal
            term does not depend on the plan and the person only moves toward ``q*``.
        coupling_config: the ``CouplingConfig``.
        goal_position: the follower's goal (m, follower base frame), (3,).
        goal_rotation: its rotation, (3, 3).
        q_star: the suggested posture (rad), (10,).
        alpha: the acceptance of the suggestion, in [0, 1], ().
        config: the ``HumanMPCConfig``.
        follower_bias: the follower's tracking error (actual minus commanded position, m,
            follower base frame), (3,); None for zero.
        leader: the ``LeaderConfig`` whose workspace the grip should stay in; None for no
            workspace term.

    Returns:
        The plan (H, 10), within ``+-qdot_max``; ``mpc_rollout`` gives its postures.

    Raises:
        ValueError: naming an argument of the wrong shape.

    Example:
        >>> import jax.numpy as jnp
        >>> from teleop import CouplingConfig, coupling_init
        >>> from kinematics import hand_pose
        >>> q0 = jnp.radians(jnp.array([5., 0, 0, 20, 10, 0, 90, 0, 0, 0]))
        >>> p, R = hand_pose(q0)
        >>> st = coupling_init(p, R, p, R)
        >>> plan = mpc_plan(q0, jnp.zeros((10, 10)), None, st, CouplingConfig(), p + 0.05, R,
        ...                 q0, 0.5, HumanMPCConfig())
        >>> plan.shape
        (10, 10)
    """
    q = _check_shape("q", q, (N_JOINTS,))
    dtype = q.dtype
    plan0 = _check_plan("warm_plan", warm_plan, config).astype(dtype)
    vmax = jnp.asarray(config.qdot_max, dtype)
    residual = _posture_residual_fn(params, coupling_state, coupling_config, goal_position,
                                    goal_rotation, q_star, alpha, config, follower_bias, leader,
                                    dtype)
    if config.method == "gauss_newton":
        return _solve_gauss_newton(residual, _n_residuals(leader), q, plan0, vmax, config,
                                   params)
    cost = lambda plan: _total_cost(plan, q, residual, config, params)  # noqa: E731
    return _solve_adam(cost, plan0, vmax, config)
