"""Exact, vectorised REBA (Hignett and McAtamney 2000), in the same shape as ``rula``.

Binning follows the paper's Tables 1 and 2 (body-part scores), the load/force, coupling and
activity scores, then one flat gather per table (``_reba_tables``). The boundary convention is
RULA's (docs/design.md section 4): a value exactly on a band boundary belongs to the less severe
band, except the lower arm, which scores 1 on the closed range 60 to 100 degrees, and the load,
whose middle band is the closed range 5 to 10 kg (paper, Table 1: "< 5 kg" 0, "5-10 kg" 1,
"> 10 kg" 2, +1 for shock or a rapid build-up of force); trunk and neck within 5 degrees of
upright count as upright / not extended.

Scores: trunk 1-5, neck 1-3, legs 1-4 (Table A, 3x5x4); upper arm 1-6, lower arm 1-2,
wrist 1-3 (Table B, 6x2x3); score A = Table A + load (0-3), score B = Table B + coupling (0-3),
Table C (12x12), REBA = Table C + activity (0-3), 1-15. Action levels (paper, Table 6):
0 negligible (1), 1 low (2-3), 2 medium (4-7), 3 high (8-10), 4 very high (11-15).

Input domain (``INPUT_DOMAIN``, reasons in ``docs/contracts.md``, "Scoring inputs"): the angle
ranges of ``rula.INPUT_DOMAIN`` for the fields the two worksheets share, flags exactly 0 or 1,
``load_kg`` finite and non-negative, ``coupling`` one of 0, 1, 2, 3. A row outside it (NaN and
infinities included) is not ``valid`` and scores 0 everywhere; a field of the wrong type or
shape raises ``ValueError`` naming it.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
from jax.typing import ArrayLike

from ._domain import Angle, Category, Flag, Kind, Load, check_fields, domain_mask
from ._reba_tables import TABLE_A, TABLE_B, TABLE_C
from .rula import INPUT_DOMAIN as _RULA_DOMAIN
from .rula import flag, gather

_d = math.radians


def _i(x):
    return x.astype(jnp.int32)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class RebaInputs:
    """REBA's inputs, every field an array of a common batch shape ``(*batch,)`` or a scalar.

    Angles in radians, signed (flexion +, extension -); twist, side bend and deviation count by
    magnitude. Flags are booleans or numbers exactly 0 or 1. Defaults are neutral
    (``RebaInputs()`` scores 1). Each field has a domain (``INPUT_DOMAIN``, written in degrees
    below; reasons in ``docs/contracts.md``); a row with any field outside it, or not finite, is
    not ``valid``. Fields of another type (strings, complex numbers, bools for numbers) raise
    ``ValueError`` naming the field.

    Attributes:
        trunk_flexion, trunk_twist, trunk_side_bend: trunk angles, (*batch,); [-180, 180],
            [-90, 90], [-90, 90] deg (as in ``RulaInputs``).
        neck_flexion, neck_twist, neck_side_bend: neck angles, (*batch,); [-90, 90],
            [-120, 120], [-90, 90] deg.
        legs_unilateral: unilateral or feather weight bearing, or an unstable posture, (*batch,).
        knee_flexion: knee flexion, (*batch,); adds 1 over 30 deg, 2 over 60 deg unless seated.
            [-30, 180] deg: hyperextension past 30 deg is a dislocation (AAOS flexion: 135).
        seated: the person sits (no knee adjustment, paper Table 1), (*batch,).
        load_kg: load or force in kilograms, (*batch,); finite and >= 0.
        shock: shock or rapid build-up of force, (*batch,).
        upper_arm_flexion, upper_arm_abduction, upper_arm_rotation: upper-arm angles, (*batch,);
            [-90, 270], [-90, 180] (as in ``RulaInputs``) and [-180, 180] deg (a half turn;
            AAOS: 70 internal, 90 external).
        shoulder_raised, arm_supported: flags ("supported" includes leaning and
            gravity-assisted), (*batch,).
        lower_arm_flexion: elbow flexion, (*batch,); default 80 deg; [-30, 180] deg.
        wrist_flexion, wrist_deviation, wrist_twist: wrist angles, (*batch,); [-120, 120],
            [-90, 90], [-180, 180] deg.
        coupling: 0 good, 1 fair, 2 poor, 3 unacceptable, (*batch,); exactly one of these.
        static_posture: a body part held for more than 1 minute, (*batch,).
        repeated_actions: small-range actions repeated more than 4 times a minute, (*batch,).
        rapid_changes: rapid large changes in posture or an unstable base, (*batch,).
        Every flag is {0, 1}.

    Example:
        >>> import jax.numpy as jnp
        >>> score(RebaInputs(trunk_flexion=jnp.radians(jnp.array([0.0, 30.0])))).trunk.tolist()
        [1, 3]
    """

    trunk_flexion: ArrayLike = 0.0
    trunk_twist: ArrayLike = 0.0
    trunk_side_bend: ArrayLike = 0.0
    neck_flexion: ArrayLike = 0.0
    neck_twist: ArrayLike = 0.0
    neck_side_bend: ArrayLike = 0.0
    legs_unilateral: ArrayLike = False
    knee_flexion: ArrayLike = 0.0
    seated: ArrayLike = False
    load_kg: ArrayLike = 0.0
    shock: ArrayLike = False
    upper_arm_flexion: ArrayLike = 0.0
    upper_arm_abduction: ArrayLike = 0.0
    upper_arm_rotation: ArrayLike = 0.0
    shoulder_raised: ArrayLike = False
    arm_supported: ArrayLike = False
    lower_arm_flexion: ArrayLike = _d(80.0)
    wrist_flexion: ArrayLike = 0.0
    wrist_deviation: ArrayLike = 0.0
    wrist_twist: ArrayLike = 0.0
    coupling: ArrayLike = 0
    static_posture: ArrayLike = False
    repeated_actions: ArrayLike = False
    rapid_changes: ArrayLike = False


_R = _RULA_DOMAIN
#: The domain of every ``RebaInputs`` field: RULA's for the fields the worksheets share (see
#: ``rula.INPUT_DOMAIN``), and the REBA-only fields as in the class docstring.
INPUT_DOMAIN: dict[str, Kind] = {
    "trunk_flexion": _R["trunk_flexion"],
    "trunk_twist": _R["trunk_twist"],
    "trunk_side_bend": _R["trunk_side_bend"],
    "neck_flexion": _R["neck_flexion"],
    "neck_twist": _R["neck_twist"],
    "neck_side_bend": _R["neck_side_bend"],
    "legs_unilateral": Flag(),
    "knee_flexion": Angle(-30.0, 180.0),
    "seated": Flag(),
    "load_kg": Load(),
    "shock": Flag(),
    "upper_arm_flexion": _R["upper_arm_flexion"],
    "upper_arm_abduction": _R["upper_arm_abduction"],
    "upper_arm_rotation": Angle(-180.0, 180.0),
    "shoulder_raised": Flag(),
    "arm_supported": Flag(),
    "lower_arm_flexion": _R["lower_arm_flexion"],
    "wrist_flexion": _R["wrist_flexion"],
    "wrist_deviation": _R["wrist_deviation"],
    "wrist_twist": _R["wrist_twist"],
    "coupling": Category(4),
    "static_posture": Flag(),
    "repeated_actions": Flag(),
    "rapid_changes": Flag(),
}

#: Fields of ``RebaInputs`` that are angles in radians (the CLI reads them as ``NAME_deg``).
ANGLE_FIELDS = tuple(k for k, v in INPUT_DOMAIN.items() if isinstance(v, Angle))


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class RebaConfig:
    """Every REBA threshold, as traced scalars (radians, kg); strictly-beyond semantics except
    the lower-arm range (closed) and ``load_light`` (a load equal to it is in the 5-10 kg band).

    Attributes:
        trunk_upright: trunk within this is upright, 1 (docs/design.md: 5 deg).
        trunk_flexion_1: flexion or extension beyond this scores 3 (paper: 20 deg).
        trunk_flexion_2: flexion beyond this scores 4 (paper: 60 deg).
        trunk_twist, trunk_side_bend: beyond either adds 1 (docs/design.md: 10 deg).
        neck_upright: neck extension beyond this scores 2 (docs/design.md: 5 deg).
        neck_flexion: neck flexion beyond this scores 2 (paper: 20 deg).
        neck_twist, neck_side_bend: beyond either adds 1 (docs/design.md: 10 deg).
        knee_flexion_1, knee_flexion_2: knee flexion beyond these adds 1 / 2 (paper: 30, 60 deg).
        load_light: a load of this (kg) or more scores 1 (paper: "5-10 kg" 1, "< 5 kg" 0, so
            exactly 5 kg scores 1; the one edge that goes to the more severe band).
        load_heavy: a load beyond this (kg) scores 2 (paper: "> 10 kg"; exactly 10 kg is 1).
        upper_arm_extension, upper_arm_flexion_1/2/3: as in ``RulaConfig`` (20; 20, 45, 90 deg).
        upper_arm_abduction: abduction beyond this adds 1 (docs/design.md: 20 deg).
        upper_arm_rotation: rotation beyond this counts as "rotated" (project default 45 deg,
            the paper gives no number).
        lower_arm_min, lower_arm_max: lower arm scores 1 on this closed range (60, 100 deg).
        wrist_flexion: wrist flexion/extension beyond this scores 2 (paper: 15 deg).
        wrist_deviation, wrist_twist: beyond either adds 1 (docs/design.md: 10, 45 deg).

    Example:
        >>> cfg = RebaConfig(load_light=4.0)
        >>> float(cfg.load_light)
        4.0
    """

    trunk_upright: ArrayLike = _d(5.0)
    trunk_flexion_1: ArrayLike = _d(20.0)
    trunk_flexion_2: ArrayLike = _d(60.0)
    trunk_twist: ArrayLike = _d(10.0)
    trunk_side_bend: ArrayLike = _d(10.0)
    neck_upright: ArrayLike = _d(5.0)
    neck_flexion: ArrayLike = _d(20.0)
    neck_twist: ArrayLike = _d(10.0)
    neck_side_bend: ArrayLike = _d(10.0)
    knee_flexion_1: ArrayLike = _d(30.0)
    knee_flexion_2: ArrayLike = _d(60.0)
    load_light: ArrayLike = 5.0
    load_heavy: ArrayLike = 10.0
    upper_arm_extension: ArrayLike = _d(20.0)
    upper_arm_flexion_1: ArrayLike = _d(20.0)
    upper_arm_flexion_2: ArrayLike = _d(45.0)
    upper_arm_flexion_3: ArrayLike = _d(90.0)
    upper_arm_abduction: ArrayLike = _d(20.0)
    upper_arm_rotation: ArrayLike = _d(45.0)
    lower_arm_min: ArrayLike = _d(60.0)
    lower_arm_max: ArrayLike = _d(100.0)
    wrist_flexion: ArrayLike = _d(15.0)
    wrist_deviation: ArrayLike = _d(10.0)
    wrist_twist: ArrayLike = _d(45.0)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class RebaResult:
    """Every step score of the REBA worksheet, int32 arrays (*batch,); invalid rows are 0.

    Attributes:
        trunk: 1-5.  neck: 1-3.  legs: 1-4.  table_a: 1-9.  load: 0-3.  score_a: 1-12.
        upper_arm: 1-6.  lower_arm: 1-2.  wrist: 1-3.  table_b: 1-9.  coupling: 0-3.
        score_b: 1-12.  table_c: 1-12.  activity: 0-3.  grand: the REBA score, 1-15.
        action_level: 0-4.  valid: every input inside its domain (``INPUT_DOMAIN``, so finite),
        bool; a row not valid is 0 in every score.
    """

    trunk: ArrayLike
    neck: ArrayLike
    legs: ArrayLike
    table_a: ArrayLike
    load: ArrayLike
    score_a: ArrayLike
    upper_arm: ArrayLike
    lower_arm: ArrayLike
    wrist: ArrayLike
    table_b: ArrayLike
    coupling: ArrayLike
    score_b: ArrayLike
    table_c: ArrayLike
    activity: ArrayLike
    grand: ArrayLike
    action_level: ArrayLike
    valid: ArrayLike


def score(inputs: RebaInputs, config: RebaConfig | None = None) -> RebaResult:
    """Score postures with the REBA worksheet, elementwise over any batch shape.

    Args:
        inputs: REBA inputs, every field (*batch,) or scalar.
        config: thresholds; ``None`` means ``RebaConfig()``. Scalar leaves.

    Returns:
        A ``RebaResult`` of int32 arrays (and a bool ``valid``), each (*batch,). A row with any
        field outside ``INPUT_DOMAIN`` (or not finite) has ``valid`` False and 0 everywhere.

    Raises:
        ValueError: naming the field, when a field is not a real number array (or a bool for a
            flag), or when the fields' shapes do not broadcast to one batch shape.

    Example:
        >>> import jax.numpy as jnp
        >>> r = score(RebaInputs(trunk_flexion=jnp.radians(30.0), load_kg=8.0))
        >>> int(r.trunk), int(r.table_a), int(r.score_a), int(r.grand)
        (3, 2, 3, 2)
    """
    v, shape = check_fields(inputs, INPUT_DOMAIN)
    return _score(v, RebaConfig() if config is None else config)


@jax.jit
def _score(v: dict, c: RebaConfig) -> RebaResult:
    # The worksheet of checked fields ``v`` (broadcast to one shape), jitted as
    # ``rula._score`` is.
    shape = next(iter(v.values())).shape
    valid = domain_mask(v, shape, INPUT_DOMAIN)

    tf = v["trunk_flexion"]
    tr = jnp.where(
        tf < -c.trunk_upright,
        2 + _i(tf < -c.trunk_flexion_1),
        1 + _i(tf > c.trunk_upright) + _i(tf > c.trunk_flexion_1) + _i(tf > c.trunk_flexion_2),
    )
    tr = tr + _i((jnp.abs(v["trunk_twist"]) > c.trunk_twist)
                 | (jnp.abs(v["trunk_side_bend"]) > c.trunk_side_bend))

    nf = v["neck_flexion"]
    nk = 1 + _i((nf > c.neck_flexion) | (nf < -c.neck_upright))
    nk = nk + _i((jnp.abs(v["neck_twist"]) > c.neck_twist)
                 | (jnp.abs(v["neck_side_bend"]) > c.neck_side_bend))

    kf = v["knee_flexion"]
    knee = jnp.where(flag(v["seated"]), 0, _i(kf > c.knee_flexion_1) + _i(kf > c.knee_flexion_2))
    legs = 1 + _i(flag(v["legs_unilateral"])) + knee

    load = _i(v["load_kg"] >= c.load_light) + _i(v["load_kg"] > c.load_heavy)
    load = load + _i(flag(v["shock"]))

    uaf = v["upper_arm_flexion"]
    ua = jnp.where(
        uaf < -c.upper_arm_extension,
        2,
        1 + _i(uaf > c.upper_arm_flexion_1) + _i(uaf > c.upper_arm_flexion_2)
        + _i(uaf > c.upper_arm_flexion_3),
    )
    ua = ua + _i((v["upper_arm_abduction"] > c.upper_arm_abduction)
                 | (jnp.abs(v["upper_arm_rotation"]) > c.upper_arm_rotation))
    ua = ua + _i(flag(v["shoulder_raised"]))
    ua = jnp.clip(ua - _i(flag(v["arm_supported"])), 1, 6)

    laf = v["lower_arm_flexion"]
    la = 2 - _i((laf >= c.lower_arm_min) & (laf <= c.lower_arm_max))
    wr = 1 + _i(jnp.abs(v["wrist_flexion"]) > c.wrist_flexion)
    wr = wr + _i((jnp.abs(v["wrist_deviation"]) > c.wrist_deviation)
                 | (jnp.abs(v["wrist_twist"]) > c.wrist_twist))

    # Outside {0, 1, 2, 3} the row is invalid; the clip only keeps the gather index in range.
    coupling = jnp.clip(_i(v["coupling"]), 0, 3)
    activity = (_i(flag(v["static_posture"])) + _i(flag(v["repeated_actions"]))
                + _i(flag(v["rapid_changes"])))

    ta = gather(TABLE_A, (nk - 1) * 20 + (tr - 1) * 4 + (legs - 1))
    tb = gather(TABLE_B, (ua - 1) * 6 + (la - 1) * 3 + (wr - 1))
    sa = ta + load
    sb = tb + coupling
    tc = gather(TABLE_C, (sa - 1) * 12 + (sb - 1))
    grand = tc + activity
    action = _i(grand > 1) + _i(grand > 3) + _i(grand > 7) + _i(grand > 10)

    steps = dict(
        trunk=tr, neck=nk, legs=legs, table_a=ta, load=load, score_a=sa, upper_arm=ua,
        lower_arm=la, wrist=wr, table_b=tb, coupling=coupling, score_b=sb, table_c=tc,
        activity=activity, grand=grand, action_level=action,
    )
    steps = {k: jnp.where(valid, jnp.broadcast_to(s, shape), 0).astype(jnp.int32)
             for k, s in steps.items()}
    return RebaResult(**steps, valid=valid)
