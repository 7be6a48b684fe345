"""The rest of a task as a hand path: the twists the person's grip must make so that the
follower, through the coupling, visits the goals still ahead.

The ergonomic system's corrections in the loop (``teleop._pause``: the resume posture of an
interface reconfiguration, the paper's Eq. 7; ``teleop._correction``: the coupling's scale and
offset) score the postures of the **rest of the task**. The system does not know how the person
will move, so the rest is a nominal path: straight segments from the follower's commanded pose
to the current goal and then from goal to goal, each at a nominal speed,

    T_i = max(|p_i - p_{i-1}| / speed, angle(R_{i-1}, R_i) / angular_speed, min_segment_s),

mapped back through the coupling (``teleop._coupling``: ``v_f = R_lf (S * v_l)``,
``w_f = R_lf w_l``) into the hand's displacements in the chair frame,

    d_l = (R_lf^T d_f) / S,    phi_l = R_lf^T phi_f,

``phi`` the rotation vector of ``R_i R_{i-1}^T`` (fixed frame). An optional ``lead`` (3,)
displacement of the hand (chair frame) comes first, at ``speed`` (the coupling correction's
offset, which the hand makes while the follower holds its path).

The path is sampled with a **fixed number of steps** (``RestPathConfig.n_steps``, static) over
its whole duration ``T = sum_i T_i``: ``dt = T / n_steps``, so every remaining goal is in the
path whatever its length, and one program serves every task of the same goal count. Step ``j``'s
twist is the displacement between ``j dt`` and ``(j + 1) dt`` divided by ``dt`` (the path's
displacement is piecewise linear in time), so ``optimize.replay`` at that ``dt`` carries the grip
exactly along the path wherever it tracks. A task already done has ``T = 0``: zero twists,
``dt = min_segment_s / n_steps``.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
from jax.typing import ArrayLike
from jaxtyping import Array, Float

from kinematics._checks import check_count, check_number

from ._coupling import CouplingConfig
from ._leader import _check_shape
from ._task import FollowerTask

__all__ = ["RestPathConfig", "rest_path_twists", "rotation_vector"]


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class RestPathConfig:
    """The nominal rest-of-task path (module docstring). ``n_steps`` is static, the rest traced.

    Attributes:
        n_steps: steps the whole rest of the task is sampled with (static, >= 2).
        speed: the follower's nominal speed along the path (m/s), () (> 0); the ``lead``
            displacement of the hand is taken at the same speed.
        angular_speed: its nominal turning rate (rad/s), () (> 0).
        min_segment_s: the shortest a segment lasts (s), () (> 0).
    """

    n_steps: int = dataclasses.field(default=48, metadata=dict(static=True))
    speed: float | Array = 0.1
    angular_speed: float | Array = 0.8
    min_segment_s: float | Array = 0.2

    def __post_init__(self):
        check_count("RestPathConfig", "n_steps", self.n_steps, minimum=2)
        for name in ("speed", "angular_speed", "min_segment_s"):
            check_number("RestPathConfig", name, getattr(self, name))


def rotation_vector(rotation: ArrayLike) -> Float[Array, "3"]:
    """The rotation vector (3,) of a rotation matrix (3, 3) with angle below pi (rad).

    ``theta / (2 sin theta) vee(R - R^T)``, ``theta = atan2(|vee| / 2, (tr R - 1) / 2)``; the
    ratio is 1/2 at zero angle (double-where, finite gradient there).
    """
    r = _check_shape("rotation", rotation, (3, 3))
    w = jnp.stack([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    sq = jnp.sum(w**2)
    small = sq < 1e-18
    sin = 0.5 * jnp.sqrt(jnp.where(small, 1.0, sq))
    theta = jnp.arctan2(sin, 0.5 * (jnp.trace(r) - 1.0))
    return jnp.where(small, 0.5, theta / (2.0 * jnp.where(small, 1.0, sin))) * w


def _segments(task, goal, start_position, start_rotation, coupling, path, lead, dtype):
    """Hand displacements (n_seg, 6) and durations (n_seg,) of the lead and every goal
    segment (those before ``goal`` last 0 s)."""
    positions = jnp.asarray(task.positions, dtype)
    rotations = jnp.asarray(task.rotations, dtype)
    n = positions.shape[0]
    index = jnp.arange(n)
    first = index == goal
    prev_p = jnp.where(first[:, None], start_position[None],
                       jnp.concatenate([start_position[None], positions[:-1]]))
    prev_r = jnp.where(first[:, None, None], start_rotation[None],
                       jnp.concatenate([start_rotation[None], rotations[:-1]]))
    active = index >= goal
    d_f = positions - prev_p
    phi_f = jax.vmap(lambda a, b: rotation_vector(b @ a.T))(prev_r, rotations)
    length = jnp.sqrt(jnp.sum(d_f**2, axis=1) + 1e-30)
    angle = jnp.sqrt(jnp.sum(phi_f**2, axis=1) + 1e-30)
    speed = jnp.asarray(path.speed, dtype)
    t_min = jnp.asarray(path.min_segment_s, dtype)
    duration = jnp.maximum(jnp.maximum(length / speed,
                                       angle / jnp.asarray(path.angular_speed, dtype)), t_min)
    duration = jnp.where(active, duration, 0.0)
    s = jnp.asarray(coupling.scale, dtype)
    r_lf = jnp.asarray(coupling.leader_to_follower, dtype)
    d_l = (d_f @ r_lf) / s[None]  # rows: R_lf^T d_f, then / S per chair axis
    phi_l = phi_f @ r_lf
    disp = jnp.where(active[:, None], jnp.concatenate([d_l, phi_l], axis=1), 0.0)
    lead_len = jnp.sqrt(jnp.sum(lead**2) + 1e-30)
    lead_t = jnp.where(lead_len > 1e-9, lead_len / speed, 0.0)
    disp = jnp.concatenate([jnp.concatenate([lead, jnp.zeros(3, dtype)])[None], disp])
    return disp, jnp.concatenate([lead_t[None], duration])


def rest_path_twists(
    task: FollowerTask,
    goal: ArrayLike,
    start_position: ArrayLike,
    start_rotation: ArrayLike,
    coupling: CouplingConfig,
    path: RestPathConfig,
    lead: ArrayLike | None = None,
) -> tuple[Float[Array, "n_steps 6"], Float[Array, ""], Float[Array, ""]]:
    """The hand twists of the rest of a task (module docstring).

    Args:
        task: the ``FollowerTask`` (goals in the follower's base frame).
        goal: the index of the goal being approached, an integer () (traced; ``n_goals`` or
            more for a task already done).
        start_position: where the follower's path continues from (m, follower base frame),
            (3,): its commanded position.
        start_rotation: the commanded rotation, (3, 3).
        coupling: the ``CouplingConfig`` whose scale and frame map the path to the hand.
        path: the ``RestPathConfig``.
        lead: a hand displacement made first (m, chair frame), (3,); None for none.

    Returns:
        ``(twists (n_steps, 6), dt (), duration ())``: the grip's ``(v, omega)`` per step in
        the chair frame, linear first (``optimize.replay``'s convention), the step (s) and the
        path's whole duration (s).

    Example:
        >>> from teleop import line_x_task, FOLLOWER_HOME_POSITION, FOLLOWER_HOME_ROTATION
        >>> tw, dt, total = rest_path_twists(line_x_task(repetitions=1), 0,
        ...     jnp.asarray(FOLLOWER_HOME_POSITION), jnp.asarray(FOLLOWER_HOME_ROTATION),
        ...     CouplingConfig(), RestPathConfig(n_steps=36))
        >>> round(float(total), 3), round(float(dt), 3), round(float(jnp.max(tw[:, 0])), 3)
        (3.6, 0.1, 0.1)
    """
    p0 = _check_shape("start_position", start_position, (3,))
    dtype = p0.dtype
    r0 = _check_shape("start_rotation", start_rotation, (3, 3)).astype(dtype)
    lead = jnp.zeros(3, dtype) if lead is None else _check_shape("lead", lead, (3,)).astype(dtype)
    goal = jnp.asarray(goal, jnp.int32)
    disp, duration = _segments(task, goal, p0, r0, coupling, path, lead, dtype)
    ends = jnp.cumsum(duration)
    total = ends[-1]
    starts = ends - duration
    dt = jnp.maximum(total, jnp.asarray(path.min_segment_s, dtype)) / path.n_steps
    t = dt * jnp.arange(path.n_steps + 1, dtype=dtype)
    # The share of each segment done by each time, (n_steps + 1, n_seg): piecewise linear.
    share = jnp.clip((t[:, None] - starts[None]) / jnp.where(duration > 0, duration, 1.0)[None],
                     0.0, 1.0)
    share = jnp.where(duration[None] > 0, share, 0.0)
    x = share @ disp  # (n_steps + 1, 6)
    return jnp.diff(x, axis=0) / dt, dt, total
