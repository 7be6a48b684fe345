"""The kinematic chain, once: every frame, joint position, joint axis and the grip twist.

Each joint is a rotation about one principal axis of its parent frame, so composing it touches
only two columns of the running rotation. Rotations are carried as three columns of three scalars
and combined elementwise, so every quantity of the chain is one array over the batch and XLA
fuses the whole chain into a few elementwise loops, with no tiny batched matrix products (the
layout matters far more than the flop count here, docs/design.md section 9). The same code
serves one posture (``q`` (10,), what ``_fk``'s per-posture functions call, vmapped by their
callers) and a structure-of-arrays batch (``q`` (10, n_particles), the particle filter's cloud).

Chain (docs/design.md section 3; world = chair frame, x forward, y left, z up; right arm):

    R_trunk = Rz(base_yaw) Ry(q0) Rx(-q1) Rz(q2)              at the hip (base_position)
    shoulder = hip + R_trunk (0, -shoulder_offset, trunk_height)
    R_upper = R_trunk Ry(-q3) Rx(-q4) Rz(q5),   elbow = shoulder - upper_arm * R_upper e_z
    R_fore  = R_upper Ry(-q6) Rz(q7),           wrist = elbow - forearm * R_fore e_z
    R_hand  = R_fore Rx(q8) Ry(q9),             grip  = wrist - hand * R_hand e_z

At q = 0 every segment frame is aligned with the trunk frame and the arm hangs along -z.

Twist in the same pass: joint ``i`` turns about the world axis ``a_i`` (the column of its own
rotation axis in the frame it turns, which that rotation leaves unchanged), so the grip moves
with ``omega = sum_i qdot_i a_i`` and ``v = sum_i qdot_i a_i x (grip - pivot_i)``, the pivots
being the hip (trunk joints), shoulder, elbow and wrist. These equal ``dp/dt`` and
``vee(dR/dt R^T)`` of the grip pose exactly (checked against ``jax.jvp`` in the tests), and the
columns ``(a_i x (grip - pivot_i), a_i)`` are the geometric Jacobian.

Entries that are structurally 0 or 1 (the trunk frame's identity, the twist's running sums) are
Python floats while the chain is built, so multiplications by them are dropped when the program
is traced rather than left to XLA (which keeps ``x * 0.0`` for floats, as it is NaN for
non-finite ``x``): that made ``dula_jax.score_joints`` about 2x faster. The chair frame's base
rotation ``Rz(base_yaw)`` is the exception, kept as arrays with its zeros: dropping them made
the particle filter's fused program (``benchmarks/bench_pf.py``, fusion emitters on) about 10%
slower in CPU time, for fewer flops; XLA's fusion, not the flop count, sets the speed here.
Every returned leaf is a full ``(*batch)`` array.
"""

from __future__ import annotations

import functools
import math
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from ._limits import N_JOINTS
from ._params import HumanParams, params_or_default

SEGMENT_NAMES = ("trunk", "upper_arm", "forearm", "hand", "grip")
JOINT_POSITION_NAMES = ("hip", "shoulder", "elbow", "wrist", "grip", "neck_base")
FRAMES = ("chair", "trunk")

# (axis, sign) of every joint, in JOINT_NAMES order: joint i rotates by sign * q[i] about the
# given axis of the frame it attaches to. The signs make flexion, abduction, internal rotation,
# pronation, ulnar deviation and bending/rotating to the left positive.
JOINT_AXES = (
    ("y", +1.0),  # trunk_flexion: shoulders move forward
    ("x", -1.0),  # trunk_lateral_bend: shoulders move left
    ("z", +1.0),  # trunk_axial_rotation: chest turns left
    ("y", -1.0),  # shoulder_flexion: arm swings forward
    ("x", -1.0),  # shoulder_abduction: right arm swings out to the right (-y)
    ("z", +1.0),  # shoulder_rotation: internal, forearm (elbow bent) turns toward the belly
    ("y", -1.0),  # elbow_flexion: forearm swings forward from the hanging arm
    ("z", +1.0),  # forearm_pronation: thumb turns from forward toward the midline
    ("x", +1.0),  # wrist_flexion: hand moves toward the palm (medially at q = 0)
    ("y", +1.0),  # wrist_deviation: ulnar, hand moves toward the little finger (backward)
)

_AXIS = {"x": 0, "y": 1, "z": 2}
# The joints of each segment and the point they pivot about.
_GROUPS = ((range(0, 3), 0), (range(3, 6), 1), (range(6, 8), 2), (range(8, 10), 3))


# Cody-Waite split of pi: the first part has few mantissa bits, so k * _PI_HI is exact in float32.
_PI_HI = np.float32(3.140625)
_PI_LO = np.float32(math.pi - 3.140625)


def _cos_sin(x):
    """``(cos x, sin x)``; in float32 by a polynomial, 10x faster than XLA's CPU cos and sin.

    XLA's CPU ``cos`` and ``sin`` of the 50,000 joint angles of a 5,000-particle cloud took most
    of the likelihood's time. In float32, ``x = y + k pi`` with ``|y| <= pi / 2`` and the Taylor
    polynomials of degree 11 (sin) and 12 (cos), whose truncation error there is below 6e-8;
    the measured error against the exact values is 1.8e-7 (1.5 float32 ulps; jnp.cos: 3e-8) for
    ``|x| <= pi``. Other dtypes use ``jnp.cos`` / ``jnp.sin``.
    """
    if x.dtype != jnp.float32:
        return jnp.cos(x), jnp.sin(x)
    k = jnp.round(x * np.float32(1.0 / math.pi))
    y = (x - k * _PI_HI) - k * _PI_LO
    y2 = y * y
    sin_c = [(-1.0) ** i / math.factorial(2 * i + 1) for i in range(6)]
    cos_c = [(-1.0) ** i / math.factorial(2 * i) for i in range(7)]
    horner = lambda coeffs: functools.reduce(lambda acc, c: acc * y2 + np.float32(c),
                                             coeffs[::-1])
    s = y * horner(sin_c)
    c = horner(cos_c)
    # (-1)^k from the parity of k.
    sign = np.float32(1.0) - np.float32(2.0) * jnp.remainder(jnp.abs(k), np.float32(2.0))
    return sign * c, sign * s


# Scalars of the chain while it is built: arrays, or the Python floats 0.0 and 1.0 for entries
# that are structurally constant.


def _mul(a, x):
    for u, v in ((a, x), (x, a)):
        if isinstance(u, float):
            if u == 0.0:
                return 0.0
            if u == 1.0:
                return v
            if u == -1.0:
                return _neg(v)
    return a * x


def _plus(x, y):
    if isinstance(x, float) and x == 0.0:
        return y
    if isinstance(y, float) and y == 0.0:
        return x
    return x + y


def _neg(x):
    return -x if not isinstance(x, float) or x != 0.0 else 0.0


def _lin(a, u, b, v):
    """``a u + b v`` for 3-vectors ``u``, ``v``."""
    return tuple(_plus(_mul(a, ui), _mul(b, vi)) for ui, vi in zip(u, v, strict=True))


def _add(p, a, u):
    """``p + a u``."""
    return tuple(_plus(pi, _mul(a, ui)) for pi, ui in zip(p, u, strict=True))


def _minus(x, y):
    if isinstance(y, float) and y == 0.0:
        return x
    if isinstance(x, float) and x == 0.0:
        return _neg(y)
    return x - y


def _sub(p, u):
    return tuple(_minus(pi, ui) for pi, ui in zip(p, u, strict=True))


def _cross(a, b):
    return tuple(_minus(_mul(a[i], b[j]), _mul(a[j], b[i])) for i, j in ((1, 2), (2, 0), (0, 1)))


def _dot(a, b):
    return functools.reduce(_plus, (_mul(x, y) for x, y in zip(a, b, strict=True)))


def _rotate(rot, axis: int, c, s):
    """``rot @ R_axis(angle)`` given ``c = cos(angle)`` and ``s = sin(angle)``."""
    cx, cy, cz = rot
    if axis == 0:
        return (cx, _lin(c, cy, s, cz), _lin(_neg(s), cy, c, cz))
    if axis == 1:
        return (_lin(c, cx, _neg(s), cz), cy, _lin(s, cx, c, cz))
    return (_lin(c, cx, s, cy), _lin(_neg(s), cx, c, cy), cz)


_IDENTITY = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))


class ChainState(NamedTuple):
    """Everything the chain computes, in structure-of-arrays layout.

    Every scalar is one array of the trailing shape ``*batch`` of ``q``; a point or vector is a
    3-tuple ``(x, y, z)`` of them; a rotation is a 3-tuple of its columns (the frame's x, y, z
    axes), so ``rotation[j][i]`` is entry ``(i, j)`` of the 3x3 matrix. ``jnp.stack(point)`` is
    (3, *batch) and ``jnp.stack([jnp.stack(c) for c in rotation], 1)`` is (3, 3, *batch).

    Attributes:
        points: the joint positions in ``JOINT_POSITION_NAMES`` order (hip, shoulder, elbow,
            wrist, grip, neck base), 6 points.
        rotations: the segment frames in ``SEGMENT_NAMES`` order (trunk, upper arm, forearm,
            hand, grip; the grip frame is the hand's), 5 rotations.
        axes: the unit axis of every joint in ``JOINT_NAMES`` order, signed so that a positive
            rate turns the chain about it by the right-hand rule, 10 vectors.
        linear_velocity: the grip's velocity ``dp/dt`` (m/s), a vector, or None without qdot.
        angular_velocity: the grip frame's angular velocity (rad/s), a vector, or None.
    """

    points: tuple
    rotations: tuple
    axes: tuple
    linear_velocity: tuple | None
    angular_velocity: tuple | None


class GripState(NamedTuple):
    """The grip's pose and twist, in ``ChainState``'s structure-of-arrays layout.

    Attributes:
        position: (x, y, z), each (*batch) (m).
        rotation: 3 columns of 3 entries, each (*batch); ``rotation[j][i]`` is entry ``(i, j)``
            of the matrix that ``hand_pose`` returns.
        linear_velocity: (x, y, z), each (*batch) (m/s).
        angular_velocity: (x, y, z), each (*batch) (rad/s).
    """

    position: tuple
    rotation: tuple
    linear_velocity: tuple
    angular_velocity: tuple


def _check_batch(q, qdot):
    q = jnp.asarray(q)
    if q.ndim < 1 or q.shape[0] != N_JOINTS:
        raise ValueError(f"q must have shape ({N_JOINTS}, *batch) (joint axis leading), "
                         f"got {q.shape}")
    if not jnp.issubdtype(q.dtype, jnp.floating):
        raise ValueError(f"q must be a floating-point array, got dtype {q.dtype}")
    if qdot is not None:
        qdot = jnp.asarray(qdot)
        if qdot.shape != q.shape:
            raise ValueError(f"qdot must have the shape of q, {q.shape}, got {qdot.shape}")
        qdot = qdot.astype(q.dtype)
    return q, qdot


def _build(q, qdot, params: HumanParams, frame: str, with_axes: bool) -> ChainState:
    """The chain of a checked ``q`` (10, *batch); leaves may be Python floats (see above)."""
    dt = q.dtype
    length = {n: jnp.asarray(getattr(params, n)).astype(dt)
              for n in ("trunk_height", "shoulder_offset", "upper_arm", "forearm", "hand")}
    want_axes = with_axes or qdot is not None
    axes = [None] * N_JOINTS
    # cos and sin of a block of joints in one call rather than joint by joint: one elementwise
    # op over (n_block, *batch) made joint_positions and dula_jax.score_joints 1.4 to 2x faster
    # under vmap/jit on the CPU. The trunk frame's arm needs joints 3 to 9 only; its trunk
    # block (for the trunk joints' axes) is then left out by XLA when unused.
    spans = ((0, N_JOINTS),) if frame == "chair" else ((0, 3), (3, N_JOINTS))
    blocks = {}

    def cos_sin(i):
        start, stop = next(sp for sp in spans if sp[0] <= i < sp[1])
        if start not in blocks:
            blocks[start] = _cos_sin(q[start:stop])
        c, s = blocks[start]
        return c[i - start], s[i - start]

    def joint(rot, i):
        axis, sign = JOINT_AXES[i]
        k = _AXIS[axis]
        c, s = cos_sin(i)
        # ``sign * s``, not ``-s``: XLA compiles them differently, and this keeps jitted results
        # bit for bit those of the earlier chains (float64 poses, the float32 grip model),
        # which solvers and their tests amplify from an ulp.
        rot = _rotate(rot, k, c, sign * s)
        if want_axes:
            # Turning about its own axis leaves that column unchanged: it is the joint's axis.
            axes[i] = rot[k] if sign > 0 else tuple(_neg(x) for x in rot[k])
        return rot

    if frame == "chair":
        yaw = jnp.asarray(params.base_yaw).astype(dt)
        cyaw, syaw = jnp.cos(yaw), jnp.sin(yaw)
        # Arrays, zeros included, not Python floats: see the module docstring.
        zero, one = jnp.zeros((), dt), jnp.ones((), dt)
        rot = ((cyaw, syaw, zero), (-syaw, cyaw, zero), (zero, zero, one))
        base = jnp.asarray(params.base_position).astype(dt)
        hip = tuple(base[i] for i in range(3))
        for i in range(3):
            rot = joint(rot, i)
        r_trunk = rot
    else:
        # The trunk frame: R_trunk = I and the hip at the origin. The trunk joints' axes are
        # R_trunk^T a_i, from their own chain in the base-yaw-free frame.
        if want_axes:
            r = _IDENTITY
            for i in range(3):
                r = joint(r, i)
            axes[:3] = [tuple(_dot(col, a) for col in r) for a in axes[:3]]
        rot = r_trunk = _IDENTITY
        hip = (0.0, 0.0, 0.0)
    neck = _add(hip, length["trunk_height"], r_trunk[2])
    shoulder = _add(neck, -length["shoulder_offset"], r_trunk[1])
    for i in range(3, 6):
        rot = joint(rot, i)
    r_upper = rot
    elbow = _add(shoulder, -length["upper_arm"], r_upper[2])
    for i in range(6, 8):
        rot = joint(rot, i)
    r_fore = rot
    wrist = _add(elbow, -length["forearm"], r_fore[2])
    for i in range(8, 10):
        rot = joint(rot, i)
    r_hand = rot
    grip = _add(wrist, -length["hand"], r_hand[2])
    v = omega = None
    if qdot is not None:
        pivots = (hip, shoulder, elbow, wrist)
        v = omega = (0.0, 0.0, 0.0)
        for joints, pivot in _GROUPS:
            w = (0.0, 0.0, 0.0)
            for i in joints:
                w = _add(w, qdot[i], axes[i])
            omega = _add(omega, 1.0, w)
            v = _add(v, 1.0, _cross(w, _sub(grip, pivots[pivot])))
    return ChainState(
        points=(hip, shoulder, elbow, wrist, grip, neck),
        rotations=(r_trunk, r_upper, r_fore, r_hand, r_hand),
        axes=tuple(axes) if want_axes else (),
        linear_velocity=v,
        angular_velocity=omega,
    )


def _full(tree, shape, dtype):
    """Every scalar leaf (array or Python float) of nested tuples as a ``shape`` array."""
    if isinstance(tree, tuple):
        parts = [_full(t, shape, dtype) for t in tree]
        return type(tree)(*parts) if hasattr(tree, "_fields") else tuple(parts)
    if tree is None:
        return None
    return jnp.broadcast_to(jnp.asarray(tree, dtype), shape)


@functools.partial(jax.jit, static_argnums=(3, 4))
def _chain_arrays(q, qdot, params: HumanParams, frame: str, with_axes: bool) -> ChainState:
    """``_build`` of a checked ``q`` (10, *batch) and checked ``params``, every leaf a full
    ``(*batch)`` array.

    Jitted, so that a program that traces the chain many times (a solver's iterations, a
    filter's steps, their gradients and batches) traces it once per shape: the chain is a few
    hundred scalar operations, and JAX keeps the trace of a jitted function and of its
    derivatives and batched forms. XLA inlines the call; the optimised programs are not
    identical to those of the chain traced inline (a few more instructions), but ran at the same
    speed within noise (``results/benchmarks_compare/compare_1208dd5_chain_jit.txt``). The
    Python-float constants of ``_build`` stay inside.
    """
    return _full(_build(q, qdot, params, frame, with_axes), q.shape[1:], q.dtype)


def kinematic_chain(
    q: ArrayLike,
    params: HumanParams | None = None,
    qdot: ArrayLike | None = None,
    *,
    frame: str = "chair",
) -> ChainState:
    """Every segment frame, joint position and joint axis, and the grip twist, elementwise.

    Batched by design, joint axis leading: ``q`` is (10, *batch), e.g. (10,) for one posture
    or (10, n_particles) for a structure-of-arrays cloud, and every result is in the layout of
    ``ChainState``: tuples of ``(*batch)`` arrays. For ``(n, 10)`` rows, pass ``q.T``.

    Args:
        q: joint angles (rad), (10, *batch).
        params: the human model, scalar leaves; None for ``default_params()``.
        qdot: joint velocities (rad/s), (10, *batch), or None for no twist.
        frame: ``"chair"`` (the world frame) or ``"trunk"``: every quantity expressed in the
            trunk segment's frame with the hip as origin, i.e. ``R_trunk^T (p - hip)`` for a
            point, ``R_trunk^T R`` for a rotation and ``R_trunk^T x`` for an axis or a velocity;
            these do not depend on the base pose. Static.

    Returns:
        ``ChainState``; ``linear_velocity`` and ``angular_velocity`` are None without ``qdot``.

    Example:
        >>> import jax.numpy as jnp
        >>> state = kinematic_chain(jnp.zeros((10, 4)))
        >>> state.points[4][2].shape  # grip z of 4 postures
        (4,)
        >>> s = kinematic_chain(jnp.zeros(10), frame="trunk")
        >>> [round(float(x), 3) for x in s.points[1]]  # the shoulder, relative to the hip
        [0.0, -0.219, 0.487]
    """
    if frame not in FRAMES:
        raise ValueError(f"frame must be one of {FRAMES}, got {frame!r}")
    q, qdot = _check_batch(q, qdot)
    return _chain_arrays(q, qdot, params_or_default(params), frame, True)


def grip_state(
    q: ArrayLike, qdot: ArrayLike, params: HumanParams | None = None
) -> GripState:
    """Grip pose and twist in one pass of the chain, in ``GripState``'s layout.

    Batched by design, joint axis leading: ``q`` and ``qdot`` are (10, *batch), e.g. (10,)
    or (10, n_particles); every result leaf is a (*batch) array. The values of ``hand_pose`` and
    ``hand_velocity`` (which call the same chain), without their stacking.

    Args:
        q: joint angles (rad), (10, *batch).
        qdot: joint velocities (rad/s), (10, *batch).
        params: the human model, scalar leaves; None for ``default_params()``.

    Returns:
        ``GripState(position, rotation, linear_velocity, angular_velocity)``, in the chair frame.

    Example:
        >>> import jax.numpy as jnp
        >>> g = grip_state(jnp.zeros((10, 3)), jnp.zeros((10, 3)))
        >>> g.rotation[2][2].tolist()  # entry (2, 2) of each grip rotation
        [1.0, 1.0, 1.0]
    """
    q, qdot = _check_batch(q, qdot)
    if qdot is None:
        raise ValueError("qdot must be an array of the shape of q, got None")
    s = _chain_arrays(q, qdot, params_or_default(params), "chair", True)
    return GripState(s.points[4], s.rotations[4], s.linear_velocity, s.angular_velocity)


def _jacobian_columns(state: ChainState) -> list:
    """Column ``i`` of the grip's geometric Jacobian, ``(a_i x (grip - pivot_i), a_i)``."""
    grip = state.points[4]
    cols = [None] * N_JOINTS
    for joints, pivot in _GROUPS:
        arm = _sub(grip, state.points[pivot])
        for i in joints:
            cols[i] = _cross(state.axes[i], arm) + state.axes[i]
    return cols
