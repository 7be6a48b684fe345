"""Observations of the interaction point, and the IK baselines' residual of them.

The robot observes the interaction (grip) point: its position, orientation, linear velocity and
angular velocity, all in the chair frame (``GripObservation``). The model prediction for a state
``(q, qdot)`` is ``kinematics.hand_pose`` and ``kinematics.hand_velocity``; the residual is
whitened by one standard deviation per component (``ObservationNoise``), so the particle
filter's Gaussian log-likelihood (``_cloud_model.cloud_log_likelihood``, the same model on a
whole cloud) is ``-0.5 * |r|^2`` (``tests/test_pf_cloud_model_matches_kinematics.py``).

Orientation error is chordal: ``(R - R_obs) / sqrt(2)`` flattened to 9 numbers, whose squared norm
is ``2 (1 - cos theta)``, ``theta`` the geodesic angle. It equals ``theta^2`` to second order, is
smooth everywhere (no ``arccos`` or ``sqrt``) and, unlike ``vee(R_obs^T R - R^T R_obs)``, grows
monotonically up to ``theta = pi``, so a hand turned upside down is never a second mode.

Missing data: a component whose observation has any non-finite entry is left out of the residual
(its whitened residual is set to zero and its mask entry is False), so dropouts (NaN rows) mean
"predict without updating" and never produce NaN, values or gradients.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike
from jaxtyping import Array, Bool, Float

from kinematics import N_JOINTS, HumanParams, default_params, grip_state

COMPONENTS = ("position", "orientation", "linear_velocity", "angular_velocity")
RESIDUAL_SIZES = (3, 9, 3, 3)
RESIDUAL_DIM = sum(RESIDUAL_SIZES)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class GripObservation:
    """One observation of the interaction point, or ``n_steps`` of them stacked on axis 0.

    Any field may contain NaN where that component was not observed.

    Attributes:
        position: grip position in the chair frame (m), (3,) or (n_steps, 3).
        rotation: grip orientation, columns are the frame's axes, (3, 3) or (n_steps, 3, 3).
        linear_velocity: (m/s), (3,) or (n_steps, 3).
        angular_velocity: world-frame angular velocity (rad/s), (3,) or (n_steps, 3).
        dt: time since the previous observation (s), () or (n_steps,).
    """

    position: ArrayLike
    rotation: ArrayLike
    linear_velocity: ArrayLike
    angular_velocity: ArrayLike
    dt: ArrayLike

    @property
    def n_steps(self) -> int:
        """Length of the leading (time) axis; raises if this is a single observation."""
        shape = np.shape(self.position)
        if len(shape) != 2:
            raise ValueError(f"observation is not a trajectory (position shape {shape})")
        return shape[0]


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class ObservationNoise:
    """Standard deviation of each observed component; all traced (sweeping does not recompile).

    The inverse of each standard deviation is that component's weight in the likelihood and in
    the IK least-squares costs. Defaults match a haptic device's encoders after a stylus-to-hand
    offset: 5 mm, 3 degrees, 2 cm/s and 0.1 rad/s.

    Attributes:
        position: (m), ().
        orientation: geodesic angle (rad), ().
        linear_velocity: (m/s), ().
        angular_velocity: (rad/s), ().
    """

    position: ArrayLike = 0.005
    orientation: ArrayLike = math.radians(3.0)
    linear_velocity: ArrayLike = 0.02
    angular_velocity: ArrayLike = 0.1


def check_joint_fields(config, *, postures=(), per_joint=(), prefix="config") -> None:
    """Raise ``ValueError`` naming the field if a config's joint-indexed fields have bad shapes.

    ``postures``: field names that must be (10,); ``per_joint``: names that may be () or (10,);
    ``prefix``: how the message names ``config``.
    """
    for name in postures:
        if np.shape(getattr(config, name)) != (N_JOINTS,):
            raise ValueError(f"{prefix}.{name} must have shape ({N_JOINTS},), "
                             f"got {np.shape(getattr(config, name))}")
    for name in per_joint:
        if np.shape(getattr(config, name)) not in ((), (N_JOINTS,)):
            raise ValueError(f"{prefix}.{name} must be a scalar or ({N_JOINTS},), "
                             f"got {np.shape(getattr(config, name))}")


def check_observation(obs: GripObservation, *, batched: bool) -> None:
    """Raise ``ValueError`` naming the field if ``obs`` has the wrong shapes (trace time)."""
    if not isinstance(obs, GripObservation):
        raise TypeError(f"obs must be a GripObservation, got {type(obs).__name__}")
    lead = (np.shape(obs.position)[0],) if batched and np.ndim(obs.position) >= 1 else ()
    want = {"position": (3,), "rotation": (3, 3), "linear_velocity": (3,),
            "angular_velocity": (3,), "dt": ()}
    for name, tail in want.items():
        shape = np.shape(getattr(obs, name))
        if shape != lead + tail:
            kind = "(n_steps, ...)" if batched else "one step"
            raise ValueError(f"obs.{name} must have shape {lead + tail} ({kind}), got {shape}")


def resolve_params(params: HumanParams | None) -> HumanParams:
    """``params``, or the default person (``kinematics.default_params``) for None."""
    return default_params() if params is None else params


def predict_observation(
    q: Float[Array, "10"], qdot: Float[Array, "10"], params: HumanParams | None = None
) -> tuple[Float[Array, "3"], Float[Array, "3 3"], Float[Array, "3"], Float[Array, "3"]]:
    """Predicted ``(position (3,), rotation (3, 3), v (3,), omega (3,))`` of ``(q, qdot)``.

    The values of ``kinematics.hand_pose`` and ``kinematics.hand_velocity``, computed in one
    pass of the chain (``kinematics.grip_state``) rather than a pose pass plus a
    ``jax.jvp`` pass: the IK solvers differentiate this with ``jax.jacfwd``, and forward mode
    through a jvp made their programs several times larger and slower to compile.
    """
    q, qdot = _check_state(q, qdot)
    pos, rot, v, omega = grip_state(q, qdot, resolve_params(params))
    rotation = jnp.stack([jnp.stack(col) for col in rot], axis=-1)
    return jnp.stack(pos), rotation, jnp.stack(v), jnp.stack(omega)


def _check_state(q, qdot):
    q = jnp.asarray(q)
    if q.shape != (N_JOINTS,) or not jnp.issubdtype(q.dtype, jnp.floating):
        raise ValueError(f"q must be a floating-point array of shape ({N_JOINTS},), "
                         f"got {q.shape} {q.dtype}")
    qdot = jnp.asarray(qdot)
    if qdot.shape != (N_JOINTS,):
        raise ValueError(f"qdot must have shape ({N_JOINTS},), got {qdot.shape}")
    return q, qdot.astype(q.dtype)


def _finite_or_zero(x: jax.Array) -> tuple[jax.Array, jax.Array]:
    """``(x with non-finite rows zeroed, all-finite flag ())`` for one component."""
    ok = jnp.all(jnp.isfinite(x))
    return jnp.where(ok, x, jnp.zeros_like(x)), ok


def whitened_residual(
    q: Float[Array, "10"],
    qdot: Float[Array, "10"],
    obs: GripObservation,
    params: HumanParams | None,
    noise: ObservationNoise,
) -> tuple[Float[Array, "18"], Bool[Array, "4"]]:
    """Whitened residual of one observation and the mask of observed components.

    Args:
        q: joint angles (rad), (10,).
        qdot: joint velocities (rad/s), (10,).
        obs: one ``GripObservation`` (unbatched).
        params: the human model; None is the default person.
        noise: per-component standard deviations.

    Returns:
        ``(r, mask)``: ``r`` (18,) is position (3), chordal orientation (9), linear velocity (3)
        and angular velocity (3), each divided by its standard deviation, and zero for an
        unobserved component; ``mask`` (4,) says which components were observed, in
        ``COMPONENTS`` order.

    Example:
        >>> import jax.numpy as jnp
        >>> from kinematics import default_params
        >>> p = default_params()
        >>> pos, rot, v, w = predict_observation(jnp.zeros(10), jnp.zeros(10), p)
        >>> obs = GripObservation(pos, rot, v, w, jnp.asarray(0.01))
        >>> r, mask = whitened_residual(jnp.zeros(10), jnp.zeros(10), obs, p, ObservationNoise())
        >>> float(jnp.abs(r).max()), bool(mask.all())
        (0.0, True)
    """
    dtype = jnp.asarray(q).dtype
    pos, rot, v, omega = predict_observation(q, qdot, params)
    parts, masks = [], []
    for pred, name, std in (
        (pos, "position", noise.position),
        (rot, "rotation", noise.orientation),
        (v, "linear_velocity", noise.linear_velocity),
        (omega, "angular_velocity", noise.angular_velocity),
    ):
        target, ok = _finite_or_zero(jnp.asarray(getattr(obs, name), dtype))
        diff = pred - target
        if name == "rotation":
            diff = diff.reshape(9) / math.sqrt(2.0)
        parts.append(jnp.where(ok, diff / jnp.asarray(std, dtype), jnp.zeros_like(diff)))
        masks.append(ok)
    return jnp.concatenate(parts), jnp.stack(masks)


def quaternion_to_rotation(quat: Float[Array, "*batch 4"]) -> Float[Array, "*batch 3 3"]:
    """Rotation matrices of scalar-first unit quaternions ``(w, x, y, z)``, (..., 3, 3).

    The quaternion is normalised first (a zero or NaN quaternion gives NaN, i.e. "missing").
    """
    quat = jnp.asarray(quat)
    norm2 = jnp.sum(quat * quat, axis=-1, keepdims=True)
    safe = jnp.where(norm2 > 0, norm2, jnp.ones_like(norm2))
    quat = jnp.where(norm2 > 0, quat / jnp.sqrt(safe), jnp.full_like(quat, jnp.nan))
    w, x, y, z = (quat[..., i] for i in range(4))
    rows = [
        [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
        [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
        [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
    ]
    return jnp.stack([jnp.stack(r, axis=-1) for r in rows], axis=-2)


@jax.jit  # one program per shape: called eagerly it ran as about 20 compiled operations
def rotation_to_quaternion(rot: Float[Array, "*batch 3 3"]) -> Float[Array, "*batch 4"]:
    """Scalar-first unit quaternions ``(w, x, y, z)`` with ``w >= 0`` of rotation matrices.

    Shepperd's method: the largest of the four candidate denominators is used, so the square
    root's argument is at least 1 and the division is always safe.
    """
    rot = jnp.asarray(rot)
    m = lambda i, j: rot[..., i, j]
    tr = m(0, 0) + m(1, 1) + m(2, 2)
    cands = jnp.stack([tr, m(0, 0), m(1, 1), m(2, 2)], axis=-1)
    k = jnp.argmax(cands, axis=-1)
    s = 2.0 * jnp.sqrt(jnp.maximum(1.0 + 2.0 * jnp.max(cands, axis=-1) - tr, 1e-12))
    q0 = jnp.stack([s / 4, (m(2, 1) - m(1, 2)) / s, (m(0, 2) - m(2, 0)) / s,
                    (m(1, 0) - m(0, 1)) / s], axis=-1)
    q1 = jnp.stack([(m(2, 1) - m(1, 2)) / s, s / 4, (m(0, 1) + m(1, 0)) / s,
                    (m(0, 2) + m(2, 0)) / s], axis=-1)
    q2 = jnp.stack([(m(0, 2) - m(2, 0)) / s, (m(0, 1) + m(1, 0)) / s, s / 4,
                    (m(1, 2) + m(2, 1)) / s], axis=-1)
    q3 = jnp.stack([(m(1, 0) - m(0, 1)) / s, (m(0, 2) + m(2, 0)) / s,
                    (m(1, 2) + m(2, 1)) / s, s / 4], axis=-1)
    quat = jnp.choose(k[..., None], [q0, q1, q2, q3], mode="clip")
    return jnp.where(quat[..., :1] < 0, -quat, quat)


def simulate_observations(
    qs: Float[Array, "n_steps 10"], qdots: Float[Array, "n_steps 10"], dt: float,
    params: HumanParams | None = None,
) -> GripObservation:
    """Noise-free observations of a joint trajectory, a batched ``GripObservation``.

    Args:
        qs: joint angles per step (rad), (n_steps, 10).
        qdots: joint velocities per step (rad/s), (n_steps, 10).
        dt: sampling interval (s).
        params: the human model; None is the default person.

    Returns:
        A ``GripObservation`` with leading axis n_steps (``dt`` (n_steps,) in the dtype of
        ``qs``).

    Example:
        >>> import jax.numpy as jnp
        >>> obs = simulate_observations(jnp.zeros((3, 10)), jnp.zeros((3, 10)), 0.01)
        >>> obs.position.shape, obs.rotation.shape, obs.n_steps
        ((3, 3), (3, 3, 3), 3)
    """
    params = resolve_params(params)
    pos, rot, v, w = jax.vmap(lambda q, qd: predict_observation(q, qd, params))(qs, qdots)
    return GripObservation(pos, rot, v, w, jnp.full(qs.shape[:1], dt, qs.dtype))
