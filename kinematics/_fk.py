"""Forward kinematics of the seated 10-DOF chain for one posture, written for speed under ``vmap``.

The chain itself (its equations, the rotation layout and the joint axes) is ``_chain``'s: these
functions run it for one posture ``q`` (10,) and stack its scalars into arrays. Under ``vmap``
every quantity of the chain is one array over the batch and XLA fuses the whole chain into a few
elementwise loops (docs/design.md section 9). ``kinematic_chain`` and ``grip_state`` give the same
quantities for a (10, *batch) structure-of-arrays batch without the stacking.

At q = 0 every segment frame is aligned with the trunk frame and the arm hangs along -z.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
from jax.typing import ArrayLike
from jaxtyping import Array, Float

from ._chain import ChainState, _chain_arrays, _jacobian_columns
from ._limits import N_JOINTS
from ._params import HumanParams, params_or_default


def _check_q(q) -> jax.Array:
    # Public functions annotate q loosely and check it here, so that a user gets a ValueError
    # naming the argument rather than a type-checker's message.
    q = jnp.asarray(q)
    if q.shape != (N_JOINTS,):
        raise ValueError(
            f"q must have shape ({N_JOINTS},) (one posture; vmap for batches), got {q.shape}"
        )
    if not jnp.issubdtype(q.dtype, jnp.floating):
        raise ValueError(f"q must be a floating-point array, got dtype {q.dtype}")
    return q


def _chain(q, params: HumanParams | None, qdot=None, with_axes: bool = False) -> ChainState:
    """The chain of one posture, every leaf a () array."""
    return _chain_arrays(_check_q(q), qdot, params_or_default(params), "chair", with_axes)


def _vec(p) -> jax.Array:
    return jnp.stack(p)


def _mat(rot) -> jax.Array:
    # Columns are the frame's axes, so stack them along the last axis.
    return jnp.stack([jnp.stack(col) for col in rot], axis=-1)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class SegmentFrames:
    """World-frame pose of every segment, in ``SEGMENT_NAMES`` order.

    Attributes:
        position: origin of each segment frame (its proximal joint; the grip point for
            ``grip``), (5, 3).
        rotation: orientation of each segment frame, columns are its axes, (5, 3, 3).
    """

    position: Array  # (5, 3)
    rotation: Array  # (5, 3, 3)


def forward_kinematics(q: ArrayLike, params: HumanParams | None = None) -> SegmentFrames:
    """Every segment frame of the posture ``q`` (10,), in the chair frame.

    Example:
        >>> import jax.numpy as jnp
        >>> from kinematics import default_params
        >>> frames = forward_kinematics(jnp.zeros(10), default_params())
        >>> frames.rotation.shape
        (5, 3, 3)
    """
    s = _chain(q, params)
    # Segment origins: hip, shoulder, elbow, wrist and the grip point (points 0 to 4).
    return SegmentFrames(
        position=jnp.stack([_vec(p) for p in s.points[:5]]),
        rotation=jnp.stack([_mat(r) for r in s.rotations]),
    )


def hand_pose(
    q: ArrayLike, params: HumanParams | None = None
) -> tuple[Float[Array, "3"], Float[Array, "3 3"]]:
    """Pose of the grip point (the interaction point): ``(position (3,), rotation (3, 3))``.

    Example:
        >>> import jax.numpy as jnp
        >>> from kinematics import default_params
        >>> p, R = hand_pose(jnp.zeros(10), default_params())
        >>> bool(jnp.allclose(R, jnp.eye(3)))
        True
    """
    s = _chain(q, params)
    return _vec(s.points[4]), _mat(s.rotations[4])


def grip_position(q: ArrayLike, params: HumanParams | None = None) -> Float[Array, "3"]:
    """Position of the grip point only, (3,)."""
    return _vec(_chain(q, params).points[4])


def joint_positions(q: ArrayLike, params: HumanParams | None = None) -> Float[Array, "6 3"]:
    """Skeleton points for drawing, (6, 3): hip, shoulder, elbow, wrist, grip, neck base."""
    return jnp.stack([_vec(p) for p in _chain(q, params).points])


def hand_velocity(
    q: Float[Array, "10"], qdot: ArrayLike, params: HumanParams | None = None
) -> tuple[Float[Array, "3"], Float[Array, "3"]]:
    """Linear and angular velocity of the grip frame in the chair frame, each (3,).

    ``v = dp/dt`` and ``omega = vee(dR/dt R^T)`` of :func:`hand_pose`, computed in the same pass
    of the chain from the joint axes (``_chain``'s docstring; the tests check it against
    ``jax.jvp`` of :func:`hand_pose`).
    """
    q = _check_q(q)
    qdot = jnp.asarray(qdot)
    if qdot.shape != (N_JOINTS,):
        raise ValueError(f"qdot must have shape ({N_JOINTS},), got {qdot.shape}")
    s = _chain(q, params, qdot.astype(q.dtype))
    return _vec(s.linear_velocity), _vec(s.angular_velocity)


def hand_jacobian(q: ArrayLike, params: HumanParams | None = None) -> Float[Array, "6 10"]:
    """Geometric Jacobian of the grip frame, (6, 10): rows are linear then angular velocity.

    Column ``j`` is :func:`hand_velocity` for a unit rate of joint ``j``:
    ``(a_j x (grip - pivot_j), a_j)`` with ``a_j`` the joint's world axis.
    """
    cols = _jacobian_columns(_chain(q, params, with_axes=True))
    return jnp.stack([jnp.stack(c) for c in cols], axis=1)
