"""Joint names, fixed joint limits and the posture-dependent shoulder validity."""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike
from jaxtyping import Array, Float

from ._params import HumanParams

JOINT_NAMES = (
    "trunk_flexion",
    "trunk_lateral_bend",
    "trunk_axial_rotation",
    "shoulder_flexion",
    "shoulder_abduction",
    "shoulder_rotation",
    "elbow_flexion",
    "forearm_pronation",
    "wrist_flexion",
    "wrist_deviation",
)
N_JOINTS = len(JOINT_NAMES)

_d = math.radians

# Average active ranges of motion of healthy adults, in degrees, from the American Academy of
# Orthopaedic Surgeons' tables (Greene & Heckman, "The Clinical Measurement of Joint Motion",
# AAOS 1994): thoracolumbar flexion 80 / extension 25, lateral bending 35, rotation 45;
# shoulder flexion 180 / extension 60, abduction 180, internal rotation 70 / external 90;
# elbow flexion 150; forearm pronation 80 / supination 80; wrist flexion 80 / extension 70,
# ulnar deviation 30 / radial 20. Shoulder adduction across the front of the body (negative
# abduction in this model's flexion-then-abduction sequence) is limited to 45 degrees, the upper
# end of Kapandji's 30-45 degrees ("The Physiology of the Joints", vol. 1, 6th ed., 2007).
_LIMITS_DEG = {
    "trunk_flexion": (-25.0, 80.0),
    "trunk_lateral_bend": (-35.0, 35.0),
    "trunk_axial_rotation": (-45.0, 45.0),
    "shoulder_flexion": (-60.0, 180.0),
    "shoulder_abduction": (-45.0, 180.0),
    "shoulder_rotation": (-90.0, 70.0),
    "elbow_flexion": (0.0, 150.0),
    "forearm_pronation": (-80.0, 80.0),
    "wrist_flexion": (-70.0, 80.0),
    "wrist_deviation": (-20.0, 30.0),
}


def joint_limits(
    params: HumanParams | None = None,
) -> tuple[Float[Array, "10"], Float[Array, "10"]]:
    """Fixed joint limits ``(lower, upper)`` in radians, each (10,), in ``JOINT_NAMES`` order.

    ``params`` is accepted so that person-specific limits can be added without changing callers;
    the published averages do not depend on segment lengths. The dtype follows ``params``.

    Example:
        >>> lo, hi = joint_limits()
        >>> bool((lo <= 0).all() and (hi >= 0).all())
        True
    """
    if params is not None and not isinstance(params, HumanParams):
        raise TypeError(f"params must be a HumanParams or None, got {type(params).__name__}")
    dtype = None if params is None else jnp.asarray(params.upper_arm).dtype
    lo = jnp.asarray([_d(_LIMITS_DEG[n][0]) for n in JOINT_NAMES], dtype)
    hi = jnp.asarray([_d(_LIMITS_DEG[n][1]) for n in JOINT_NAMES], dtype)
    return lo, hi


# Posture-dependent shoulder range. Elevating the humerus in abduction far above the horizontal
# needs external rotation, so that the greater tubercle clears the acromion; with the humerus
# internally rotated, abduction is limited to roughly 60 degrees (Levangie & Norkin, "Joint
# Structure and Function", 5th ed. 2011, ch. 7; Kapandji 2007, vol. 1). We encode this as a
# piecewise-linear ceiling on shoulder abduction as a function of shoulder rotation: 180 degrees
# with 30 degrees or more of external rotation, 120 degrees at neutral rotation, falling linearly
# to 60 degrees at the full 70 degrees of internal rotation. The anchor values are read off
# those descriptions, not fitted to data.
_ABD_CEILING_KNOTS_DEG = ((-30.0, 180.0), (0.0, 120.0), (70.0, 60.0))


@jax.jit  # one program per shape (eagerly, the interpolation runs as many small operations)
def shoulder_abduction_ceiling(rotation: Float[Array, "*batch"]) -> Float[Array, "*batch"]:
    """Highest admissible shoulder abduction (rad) for a given shoulder rotation (rad).

    ``jnp.interp(rotation, xs, ys)`` of the knots, value for value (its segment choice and its
    arithmetic, written out for the two segments): ``jnp.interp`` finds the segment by a
    binary search that XLA's CPU backend compiles to a loop with gathers, about 4% of a
    particle filter step's work at 5,000 particles. ``tests/test_joint_limits_and_validity.py``
    compares the two.
    """
    rotation = jnp.asarray(rotation)
    dtype = jnp.result_type(rotation, float)
    xs = [jnp.asarray(_d(k[0]), dtype) for k in _ABD_CEILING_KNOTS_DEG]
    ys = [jnp.asarray(_d(k[1]), dtype) for k in _ABD_CEILING_KNOTS_DEG]
    x = rotation.astype(dtype)
    upper = x >= xs[1]  # jnp.interp's segment: searchsorted(xs, x, "right") clipped to 1..2
    x0, x1 = jnp.where(upper, xs[1], xs[0]), jnp.where(upper, xs[2], xs[1])
    f0, f1 = jnp.where(upper, ys[1], ys[0]), jnp.where(upper, ys[2], ys[1])
    f = f0 + ((x - x0) / (x1 - x0)) * (f1 - f0)
    # Constant beyond the end knots, also at +-inf; a non-finite rotation has no ceiling (NaN),
    # so it cannot pass for a valid or plausible posture.
    f = jnp.where(x < xs[0], ys[0], f)
    f = jnp.where(x > xs[2], ys[2], f)
    return jnp.where(jnp.isfinite(x), f, jnp.nan)


def _posture(q) -> Array:
    """``q`` as an array if it is one floating-point posture (10,); else ``ValueError`` naming
    it (a (9,) or (n, 10) ``q`` would broadcast against the limits or index the wrong row).
    The public functions annotate ``q`` loosely (as ``_fk`` does) so that this message, not a
    type checker's, is what a caller sees."""
    try:
        q = jnp.asarray(q)
    except TypeError as err:
        raise ValueError(f"q must be a floating-point array of shape ({N_JOINTS},), got "
                         f"{type(q).__name__} ({err})") from None
    if q.shape != (N_JOINTS,):
        raise ValueError(f"q must have shape ({N_JOINTS},) (one posture; vmap for batches), "
                         f"got {q.shape}")
    if not jnp.issubdtype(q.dtype, jnp.floating):
        raise ValueError(f"q must be a floating-point array, got dtype {q.dtype}")
    return q


def shoulder_validity_margin(q: ArrayLike) -> Float[Array, ""]:
    """Signed margin (rad) of the posture-dependent shoulder constraint; >= 0 means valid.

    The margin is ``ceiling(shoulder_rotation) - shoulder_abduction``.
    """
    q = _posture(q)
    return shoulder_abduction_ceiling(q[5]) - q[4]


def is_valid(q: ArrayLike, params: HumanParams | None = None) -> Array:
    """Hard mask: inside the fixed limits and the shoulder validity, a boolean ().

    Raises ``ValueError`` naming ``q`` unless it is one floating-point posture (10,); NaN
    joints are not valid.
    """
    q = _posture(q)
    lo, hi = joint_limits(params)
    lo, hi = lo.astype(q.dtype), hi.astype(q.dtype)
    return jnp.all((q >= lo) & (q <= hi)) & (shoulder_validity_margin(q) >= 0)


def validity_penalty(
    q: ArrayLike, params: HumanParams | None = None, scale: float = math.radians(2.0)
) -> Float[Array, ""]:
    """Smooth penalty: negligible inside the valid set, growing quadratically outside.

    ``sum_k (scale * softplus(-m_k / scale))^2`` over the 20 fixed-limit margins ``m_k`` and the
    shoulder margin (all in rad). At a margin of ``m`` inside, a term is about
    ``scale^2 exp(-2 m / scale)``; outside it tends to ``m^2``. The gradient is smooth and points
    back into the valid set. ``scale`` (rad, traced) sets how soft the wall is; a concrete
    ``scale`` that is not a positive finite number raises ``ValueError`` naming it.
    """
    q = _posture(q)
    try:
        s = np.asarray(scale, float)
    except jax.errors.TracerArrayConversionError:
        s = np.ones(())  # traced: a value, not a configuration, under jit
    except (TypeError, ValueError):
        s = np.full((), np.nan)
    if not (np.all(np.isfinite(s)) and np.all(s > 0)):
        raise ValueError(f"scale must be a positive finite number (rad), got {scale!r}")
    lo, hi = joint_limits(params)
    margins = jnp.concatenate(
        [q - lo.astype(q.dtype), hi.astype(q.dtype) - q, shoulder_validity_margin(q)[None]]
    )
    soft = scale * jnp.logaddexp(0.0, -margins / scale)
    return jnp.sum(soft**2)
