"""RULA from the model's joint angles ``q``: the documented joint-to-body-angle mapping.

Mapping (``q`` in ``kinematics.JOINT_NAMES`` order, right arm, docs/design.md section 3):

==========================  ===================================================================
RULA input                  source
==========================  ===================================================================
trunk_flexion               q0 trunk_flexion
trunk_side_bend             q1 trunk_lateral_bend (by magnitude)
trunk_twist                 q2 trunk_axial_rotation (by magnitude)
upper_arm_flexion           ``RulaConfig.upper_arm_reading``, default ``"elevation"``: the
                            humeral elevation ``e = atan2(hypot(d_x, d_y), -d_z)`` (the angle
                            between the upper arm and the trunk's downward axis), negated
                            (extension) in the extension region ``E`` below
upper_arm_abduction         ``"elevation"``: ``e`` when the plane of elevation is lateral,
                            ``lat = atan2(-d_y, |d_x|) > upper_arm_lateral_plane``, else 0
lower_arm_flexion           q6 elbow_flexion
lower_arm_out               grip point across the trunk's midline (``p_y > midline_margin``) or
                            out to the side (``p_y < -shoulder_offset - out_to_side``)
wrist_flexion               q8 wrist_flexion
wrist_deviation             q9 wrist_deviation (by magnitude)
wrist_twist                 q7 forearm_pronation, from mid-range (by magnitude)
neck, supports, muscle use  ``TaskParams``
and load
==========================  ===================================================================

``d`` is the upper arm's direction (shoulder to elbow) and ``p`` the grip point relative to the
hip, both in the trunk frame (x forward, y left, z up along the trunk).

The ``"elevation"`` reading (docs/design.md section 4 has the reasoning). ``lat`` is the angle
of the plane of elevation from the sagittal plane, outward (to the right) positive, in [-90, 90]
degrees; it is the same for an arm in front of and behind the frontal plane. The extension
region is ``E = {d_x < 0, d_z < 0, lat <= upper_arm_lateral_plane}``: the arm behind the trunk's
frontal plane, below the shoulder, in a plane within the threshold of straight backward (or
medial). Both fields are continuous in ``d`` except on the boundary of ``E`` for the flexion
(``e`` to ``-e``: the frontal plane on the medial side, where the arm is in or across the trunk;
the arm horizontal behind, extension 90 degrees, beyond the AAOS 60; and the plane
``lat = upper_arm_lateral_plane`` behind the frontal plane) and on ``lat =
upper_arm_lateral_plane`` for the abduction (0 to ``e``: the worksheet's yes/no adjustment).
Nothing jumps at 90 degrees of abduction, and an arm raised in any plane scores by how far it is
raised. The extension band (``-e < -20`` degrees scores 2) equals the first flexion band above
(20 to 45 degrees scores 2), so the score is continuous across the seams of ``E`` up to 45
degrees of elevation.

``"sagittal"``, the literal reading: flexion is the angle of the upper arm's projection on the
trunk's sagittal (x-z) plane, from hanging down, forward positive, ``atan2(d_x, -d_z)``, wrapped
to [-90, 270) degrees so that an arm raised overhead (past vertical, slightly backward) stays
"flexed"; abduction is the elevation out of the sagittal plane to the right, ``atan2(-d_y,
hypot(d_x, d_z))``. For an arm raised to the side the projection is degenerate: pure abduction
of 89 degrees reads flexion 0 and abducted, 90 degrees flips to flexion 180.

The chain's shoulder
"flexion" and "abduction" are Euler coordinates (``Ry(-q3) Rx(-q4)``); with that order
``d = (sin q3 cos q4, -sin q4, -cos q3 cos q4)``, so the sagittal reading's body angles equal
``q3`` and ``q4`` while ``|q4| < 90`` degrees and differ beyond, where the arm is raised above
the shoulder to the side; this is why the body angles are computed from ``d`` rather than read
from ``q``.

``d`` and ``p_y`` come from ``kinematics.kinematic_chain`` in the trunk frame, elementwise (under
jit only the entries they need are computed); ``tests/test_rula_joint_mapping.py`` checks them
against ``kinematics.forward_kinematics``. The trunk-frame quantities do not depend on the base
pose.

Validity (``score_joints``): a row is scored when every joint is finite and inside
``PHYSICAL_JOINT_RANGE_DEG``, a generous range of what a human joint can do, and the task fields
are inside ``rula.INPUT_DOMAIN``; otherwise it is not ``valid`` and scores 0. The physical range
is deliberately wider than ``kinematics.joint_limits`` (the AAOS average active ranges the
model's estimators and optimisers keep to): a posture outside the model's limits but physically
possible (a hyperextended elbow, a wrist flexed 90 degrees) is still scored, because the
worksheet scores the body angles, whoever reached them. Every posture in that range maps to body
angles inside ``rula.INPUT_DOMAIN`` (the joints that feed a body angle directly have that angle's
domain as their range; the upper-arm angles are wrapped into it by construction), so the joint
check and the body-angle check never disagree. ``tests/test_rula_domain_covers_joint_limits.py``
checks both.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
from jax.typing import ArrayLike

import kinematics

from ._domain import mask_result
from .rula import INPUT_DOMAIN, RulaConfig, RulaInputs, RulaResult, score

N_JOINTS = 10

#: Physical range of each joint of ``q`` (degrees, closed), in ``kinematics.JOINT_NAMES`` order,
#: outside which ``score_joints`` reports the row not ``valid``. A joint that feeds one body angle
#: directly takes that angle's domain (``rula.INPUT_DOMAIN``); the shoulder's Euler coordinates
#: take the upper-arm windows (flexion one turn from -90 deg, abduction -90 to 180 deg) and a half
#: turn for rotation (AAOS: 70 internal, 90 external). All contain ``kinematics.joint_limits``.
PHYSICAL_JOINT_RANGE_DEG = (
    (INPUT_DOMAIN["trunk_flexion"].low_deg, INPUT_DOMAIN["trunk_flexion"].high_deg),
    (INPUT_DOMAIN["trunk_side_bend"].low_deg, INPUT_DOMAIN["trunk_side_bend"].high_deg),
    (INPUT_DOMAIN["trunk_twist"].low_deg, INPUT_DOMAIN["trunk_twist"].high_deg),
    (INPUT_DOMAIN["upper_arm_flexion"].low_deg, INPUT_DOMAIN["upper_arm_flexion"].high_deg),
    (INPUT_DOMAIN["upper_arm_abduction"].low_deg, INPUT_DOMAIN["upper_arm_abduction"].high_deg),
    (-180.0, 180.0),
    (INPUT_DOMAIN["lower_arm_flexion"].low_deg, INPUT_DOMAIN["lower_arm_flexion"].high_deg),
    (INPUT_DOMAIN["wrist_twist"].low_deg, INPUT_DOMAIN["wrist_twist"].high_deg),
    (INPUT_DOMAIN["wrist_flexion"].low_deg, INPUT_DOMAIN["wrist_flexion"].high_deg),
    (INPUT_DOMAIN["wrist_deviation"].low_deg, INPUT_DOMAIN["wrist_deviation"].high_deg),
)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class TaskParams:
    """The RULA inputs that the 10-DOF arm model does not give, batchable like ``RulaInputs``.

    Every field is an array of shape (*batch,) or a scalar; defaults are neutral. Units,
    meanings and domains are those of the ``RulaInputs`` fields of the same names (neck angles
    [-90, 90], [-120, 120], [-90, 90] deg; flags {0, 1}; load finite and >= 0 kg; pattern one of
    0, 1, 2): a row outside them is scored as not ``valid``.

    Attributes:
        neck_flexion, neck_twist, neck_side_bend: neck angles in radians, (*batch,).
        shoulder_raised, arm_supported, trunk_supported, legs_supported, muscle_use: flags,
            (*batch,); ``legs_supported`` defaults to True.
        load_kg: load in kilograms, (*batch,).
        load_pattern: 0 intermittent, 1 static or repeated, 2 shock, (*batch,).

    Example:
        >>> task = TaskParams(load_kg=4.0, load_pattern=1)
        >>> float(task.load_kg)
        4.0
    """

    neck_flexion: ArrayLike = 0.0
    neck_twist: ArrayLike = 0.0
    neck_side_bend: ArrayLike = 0.0
    shoulder_raised: ArrayLike = False
    arm_supported: ArrayLike = False
    trunk_supported: ArrayLike = False
    legs_supported: ArrayLike = True
    muscle_use: ArrayLike = False
    load_kg: ArrayLike = 0.0
    load_pattern: ArrayLike = 0


def _check_q(q) -> jax.Array:
    q = jnp.asarray(q)
    if q.ndim < 1 or q.shape[-1] != N_JOINTS:
        raise ValueError(f"q must have shape (*batch, {N_JOINTS}), got {q.shape}")
    if not jnp.issubdtype(q.dtype, jnp.floating):
        raise ValueError(f"q must be a floating-point array, got dtype {q.dtype}")
    return q


def _default_params(params):
    return kinematics.default_params() if params is None else params


def arm_geometry(q, params=None) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array]:
    """Upper-arm direction ``d`` and grip lateral offset in the trunk frame.

    From ``kinematics.kinematic_chain`` in the trunk frame (elementwise over the batch; under
    jit only the entries needed here are computed).

    Args:
        q: joint angles, (*batch, 10).
        params: ``kinematics.HumanParams`` (scalar leaves); ``None`` for the default person.

    Returns:
        ``(d_x, d_y, d_z, p_y)``, each (*batch,): the unit shoulder-to-elbow direction and the
        grip point's y coordinate relative to the hip, in the trunk frame.

    Example:
        >>> import jax.numpy as jnp
        >>> dx, dy, dz, py = arm_geometry(jnp.zeros(10))
        >>> float(dz)
        -1.0
    """
    q = _check_q(q)
    chain = kinematics.kinematic_chain(jnp.moveaxis(q, -1, 0), params, frame="trunk")
    # The upper arm hangs along its frame's -z axis; points[4] is the grip.
    dx, dy, dz = (-x for x in chain.rotations[1][2])
    return dx, dy, dz, chain.points[4][1]


def _wrap(x, low):
    """``x`` wrapped into ``[low, low + 2 pi)``."""
    return jnp.mod(x - low, 2.0 * jnp.pi) + low


def _upper_arm_angles(q3, q4):
    """RULA upper-arm flexion and abduction from the shoulder joints, exactly and cheaply.

    With ``d = (sin q3 cos q4, -sin q4, -cos q3 cos q4)``, ``atan2(d_x, -d_z)`` is ``q3`` when
    ``cos q4 >= 0`` and ``q3 + pi`` otherwise, and ``atan2(-d_y, hypot(d_x, d_z))`` is ``q4``
    folded into [-90, 90] degrees. Writing them this way avoids two ``atan2`` and a ``hypot``
    per posture and keeps a joint angle that sits exactly on a band edge exactly on it; the
    equivalence is tested against the ``atan2`` form.
    """
    half = 0.5 * jnp.pi
    below = jnp.cos(q4) >= 0
    flex = _wrap(jnp.where(below, q3, q3 + jnp.pi), -half)
    a = _wrap(q4, -jnp.pi)
    abd = jnp.where(a > half, jnp.pi - a, jnp.where(a < -half, -jnp.pi - a, a))
    return flex, abd


def _safe_norm2(a, b):
    """``hypot(a, b)`` with a finite gradient at ``a = b = 0`` (double ``where``)."""
    h2 = a * a + b * b
    pos = h2 > 1e-30
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, h2, 1.0)), 0.0)


def elevation_parts(dx, dy, dz) -> tuple[jax.Array, jax.Array, jax.Array]:
    """Humeral elevation, plane of elevation and angle behind the frontal plane of ``d``.

    Args:
        dx, dy, dz: the unit upper-arm direction in the trunk frame (``arm_geometry``),
            (*batch,) each.

    Returns:
        ``(e, lat, behind)``, radians, (*batch,) each: ``e`` in [0, pi] the angle between ``d``
        and the trunk's -z axis; ``lat`` in [-pi/2, pi/2] the angle of the plane of elevation
        from the sagittal plane, outward (-y, to the right) positive, 0 where the plane is
        undefined (``d`` along z); ``behind`` in [-pi/2, pi/2] the angle of ``d`` behind the
        frontal (y-z) plane. Every gradient is finite, also at the poles.

    Example:
        >>> import jax.numpy as jnp, math
        >>> e, lat, behind = elevation_parts(0.0, -1.0, 0.0)  # pure abduction of 90 degrees
        >>> [round(math.degrees(float(x)), 6) for x in (e, lat, behind)]
        [90.0, 90.0, -0.0]
    """
    dx, dy, dz = jnp.asarray(dx), jnp.asarray(dy), jnp.asarray(dz)
    hxy = _safe_norm2(dx, dy)
    e = jnp.arctan2(hxy, -dz)
    # The plane of elevation is undefined at the poles: read it as the sagittal plane there
    # (double where, so that the gradient of atan2 at (0, 0) is never formed).
    pole = hxy <= 1e-15
    ax = jnp.where(pole, 1.0, jnp.abs(dx))
    lat = jnp.where(pole, 0.0, jnp.arctan2(jnp.where(pole, 0.0, -dy), ax))
    behind = jnp.arctan2(-dx, _safe_norm2(dy, dz))
    return e, lat, behind


def upper_arm_angles(q, params=None, config: RulaConfig | None = None
                     ) -> tuple[jax.Array, jax.Array]:
    """RULA's upper-arm flexion and abduction of postures ``q`` under ``config``'s reading.

    Args:
        q: joint angles, (*batch, 10).
        params: ``kinematics.HumanParams``; ``None`` for the default person.
        config: ``RulaConfig`` (its ``upper_arm_reading`` and ``upper_arm_lateral_plane``);
            ``None`` for the defaults.

    Returns:
        ``(flexion, abduction)``, radians, (*batch,) each; the module docstring defines them.

    Example:
        >>> import jax.numpy as jnp, math
        >>> q = jnp.zeros(10).at[4].set(math.radians(91.0))  # the arm raised to the side
        >>> [round(math.degrees(float(a)), 3) for a in upper_arm_angles(q)]
        [91.0, 91.0]
        >>> cfg = RulaConfig(upper_arm_reading="sagittal")
        >>> [round(math.degrees(float(a)), 3) for a in upper_arm_angles(q, None, cfg)]
        [180.0, 89.0]
    """
    q = _check_q(q)
    config = RulaConfig() if config is None else config
    if config.upper_arm_reading == "sagittal":
        return _upper_arm_angles(q[..., 3], q[..., 4])
    dx, dy, dz, _ = arm_geometry(q, _default_params(params))
    return _elevation_reading(dx, dy, dz, config.upper_arm_lateral_plane)


def _elevation_reading(dx, dy, dz, lateral_plane):
    e, lat, _ = elevation_parts(dx, dy, dz)
    lateral = lat > lateral_plane
    extension = (dx < 0) & (dz < 0) & ~lateral
    return jnp.where(extension, -e, e), jnp.where(lateral, e, jnp.zeros_like(e))


def joints_to_inputs(
    q, params=None, task: TaskParams | None = None, config: RulaConfig | None = None
) -> RulaInputs:
    """The ``RulaInputs`` of postures ``q`` through the mapping in this module's docstring.

    Args:
        q: joint angles in ``kinematics.JOINT_NAMES`` order, (*batch, 10).
        params: ``kinematics.HumanParams``; ``None`` for ``kinematics.default_params()``.
        task: task parameters, fields (*batch,) or scalar; ``None`` for ``TaskParams()``.
        config: supplies ``midline_margin``, ``out_to_side`` and the upper-arm reading
            (``upper_arm_reading``, ``upper_arm_lateral_plane``); ``None`` for defaults.

    Returns:
        ``RulaInputs`` with fields (*batch,) (task fields as given).

    Example:
        >>> import jax.numpy as jnp
        >>> inp = joints_to_inputs(jnp.zeros(10).at[3].set(0.5))
        >>> round(float(inp.upper_arm_flexion), 6)
        0.5
    """
    q = _check_q(q)
    task = TaskParams() if task is None else task
    config = RulaConfig() if config is None else config
    return RulaInputs(
        **_posture_fields(q, _default_params(params), config),
        shoulder_raised=task.shoulder_raised,
        arm_supported=task.arm_supported,
        neck_flexion=task.neck_flexion,
        neck_twist=task.neck_twist,
        neck_side_bend=task.neck_side_bend,
        trunk_supported=task.trunk_supported,
        legs_supported=task.legs_supported,
        muscle_use=task.muscle_use,
        load_kg=task.load_kg,
        load_pattern=task.load_pattern,
    )


@jax.jit
def _posture_fields(q, params, config: RulaConfig) -> dict[str, jax.Array]:
    # The fields of ``RulaInputs`` that come from the posture, as one program: called eagerly
    # they were some 60 separately compiled operations per batch shape. The task's fields pass
    # through unchanged (and are checked by ``score``).
    dx, dy, dz, py = arm_geometry(q, params)
    if config.upper_arm_reading == "sagittal":
        flex, abd = _upper_arm_angles(q[..., 3], q[..., 4])
    else:
        flex, abd = _elevation_reading(dx, dy, dz, config.upper_arm_lateral_plane)
    so = jnp.asarray(params.shoulder_offset).astype(q.dtype)
    out = (py > config.midline_margin) | (py < -so - config.out_to_side)
    return dict(upper_arm_flexion=flex, upper_arm_abduction=abd, lower_arm_flexion=q[..., 6],
                lower_arm_out=out, wrist_flexion=q[..., 8], wrist_deviation=q[..., 9],
                wrist_twist=q[..., 7], trunk_flexion=q[..., 0], trunk_twist=q[..., 2],
                trunk_side_bend=q[..., 1])


def score_joints(
    q, params=None, task: TaskParams | None = None, config: RulaConfig | None = None
) -> RulaResult:
    """RULA of postures ``q`` of the 10-DOF model: ``score(joints_to_inputs(...))``.

    Args:
        q: joint angles in ``kinematics.JOINT_NAMES`` order, radians, (*batch, 10).
        params: ``kinematics.HumanParams`` with scalar leaves; ``None`` for the default person.
        task: ``TaskParams``, fields (*batch,) or scalar; ``None`` for ``TaskParams()``.
        config: ``RulaConfig``; ``None`` for the defaults.

    Returns:
        ``RulaResult``, fields (*batch,). A row with a joint angle that is not finite or is
        outside ``PHYSICAL_JOINT_RANGE_DEG``, or a task value outside ``rula.INPUT_DOMAIN``, is
        not ``valid`` and scores 0. Joints outside ``kinematics.joint_limits`` but inside the
        physical range are scored (see the module docstring).

    Raises:
        ValueError: ``q`` not (*batch, 10) floating point, or a task field of the wrong type or
            shape (named).

    Example:
        >>> import jax.numpy as jnp
        >>> r = score_joints(jnp.zeros((2, 10)))
        >>> r.lower_arm.tolist(), r.grand.tolist()
        ([2, 2], [2, 2])
    """
    config = RulaConfig() if config is None else config
    q = _check_q(q)
    return mask_result(score(joints_to_inputs(q, params, task, config), config), joints_in_range(q))


def joints_in_range(q) -> jax.Array:
    """True where every joint of ``q`` is inside ``PHYSICAL_JOINT_RANGE_DEG`` (so finite).

    Args:
        q: joint angles in ``kinematics.JOINT_NAMES`` order, radians, (*batch, 10).

    Returns:
        bool, (*batch,).

    Example:
        >>> import jax.numpy as jnp
        >>> joints_in_range(jnp.zeros((2, 10)).at[1, 6].set(jnp.radians(1000.0))).tolist()
        [True, False]
    """
    return _in_range(_check_q(q))


@jax.jit
def _in_range(q):
    lo = jnp.asarray([math.radians(a) for a, _ in PHYSICAL_JOINT_RANGE_DEG], q.dtype)
    hi = jnp.asarray([math.radians(b) for _, b in PHYSICAL_JOINT_RANGE_DEG], q.dtype)
    lo, hi = jnp.broadcast_to(lo, q.shape), jnp.broadcast_to(hi, q.shape)
    return jnp.all((q >= lo) & (q <= hi), axis=-1)
