"""Exact, vectorised RULA (McAtamney and Corlett 1993) from RULA body angles.

The worksheet is integer binning of each body angle followed by one flat gather per table
(``_rula_tables``). Everything is elementwise, so ``score`` accepts any common batch shape and
runs unchanged under ``jit`` and ``vmap``. The thresholds live in ``RulaConfig`` as traced
leaves: changing one does not recompile.

Conventions (docs/design.md section 4), all fields of ``RulaConfig``:

- A value exactly on a band boundary belongs to the lower (less severe) band, except that the
  lower arm scores 1 on the closed range 60 to 100 degrees.
- Trunk and neck within 5 degrees of upright count as upright / not extended; trunk extension
  beyond that scores 2 (1 when the trunk is well supported while seated, the paper's "hip-trunk
  angle of 90 degrees or more"), neck extension beyond it scores 4.
- Wrist neutral within 5 degrees; deviation counts over 10 degrees; wrist twist is "at or near
  the end of range" over 45 degrees from mid-range; upper arm abducted over 20 degrees; neck and
  trunk twisted or side-bent over 10 degrees.
- Load (paper, Fig. 5): 0 for less than 2 kg intermittent; 1 for 2 to 10 kg intermittent; 2
  for 2 to 10 kg static or repeated, and for more than 10 kg intermittent; 3 for more than 10 kg
  static or repeated, and for shocks. The 2-10 kg band is closed: the paper's lightest band is
  "less than 2 kg", so exactly 2 kg scores in the 2-10 kg band, and exactly 10 kg is still in it
  ("more than 10 kg" is the next). Muscle use adds 1 (the flag stands for "static for over 1
  minute or repeated 4 or more times a minute").
- Scores C and D are capped at 8 and 7 before Table C.

Input domain (``INPUT_DOMAIN``; the reasons are in ``docs/contracts.md``, "Scoring inputs"):
every angle on a closed range that holds every posture a person can take, flags exactly 0 or
1, ``load_kg`` finite and non-negative, ``load_pattern`` one of 0, 1, 2. A row outside it (NaN
and infinities included) is not ``valid`` and scores 0 everywhere: the worksheet does not define
it. A field of the wrong type or shape raises ``ValueError`` naming it.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
from jax.typing import ArrayLike

from ._domain import Angle, Category, Flag, Kind, Load, check_fields, domain_mask
from ._rula_tables import SCORE_C_CAP, SCORE_D_CAP, TABLE_A, TABLE_B, TABLE_C

_d = math.radians

#: The readings of the upper arm's direction that ``RulaConfig.upper_arm_reading`` accepts.
UPPER_ARM_READINGS = ("elevation", "sagittal")


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class RulaInputs:
    """The RULA worksheet's inputs, every field an array of a common batch shape ``(*batch,)``.

    Scalars broadcast against the batch. Angles are in radians and signed (flexion +,
    extension -); twist, deviation and side bend count by magnitude; abduction is signed
    (adduction, negative, is not "abducted"). Flags are booleans (or numbers exactly 0 or 1).
    Every default is neutral: ``RulaInputs()`` scores 1 in every step.

    Each field has a domain (``INPUT_DOMAIN``, in degrees below; reasons in
    ``docs/contracts.md``): a row with any field outside it, or not finite, is not ``valid``.
    Angle fields and ``load_kg`` take integer or floating-point arrays, flags also bools; any
    other type raises ``ValueError`` naming the field.

    Attributes:
        upper_arm_flexion: upper-arm flexion, from hanging down, forward positive (extension
            negative), (*batch,); ``score_joints`` reads it as ``RulaConfig.upper_arm_reading``
            says (default: the humeral elevation). [-90, 270] deg: one turn of the arm's
            direction in the window of the sagittal reading (an arm raised overhead and past
            vertical stays "flexed"); extension beyond 90 deg is anatomically impossible
            (AAOS: 60 deg).
        upper_arm_abduction: upper-arm elevation out to the side, (*batch,). [-90, 180] deg:
            up to 180 admits frontal-plane abduction with the arm overhead (the elevation
            reading gives the elevation of an arm raised in a lateral plane).
        shoulder_raised: shoulder elevated (shrugged), (*batch,). {0, 1}.
        arm_supported: arm supported or person leaning, (*batch,). {0, 1}.
        lower_arm_flexion: elbow flexion, 0 with the arm straight, (*batch,); default 80 deg.
            [-30, 180] deg: hyperextension past 30 deg is a dislocation; 180 is the forearm
            folded onto the upper arm (AAOS flexion: 150 deg).
        lower_arm_out: arm working across the midline or out to the side, (*batch,). {0, 1}.
        wrist_flexion: wrist flexion (+) / extension (-), (*batch,). [-120, 120] deg (AAOS:
            80 / 70 deg).
        wrist_deviation: radial or ulnar deviation, (*batch,). [-90, 90] deg (AAOS: 20 / 30).
        wrist_twist: forearm rotation from mid-range, (*batch,). [-180, 180] deg: a half turn
            (AAOS: 80 deg each way), so sources that fold shoulder rotation in still fit.
        neck_flexion: neck flexion (+) / extension (-), (*batch,). [-90, 90] deg (AAOS: 45).
        neck_twist: neck rotation, (*batch,). [-120, 120] deg (AAOS: 60).
        neck_side_bend: neck lateral bend, (*batch,). [-90, 90] deg (AAOS: 45).
        trunk_flexion: trunk flexion (+) / extension (-), (*batch,). [-180, 180] deg: the
            trunk's orientation includes hip flexion and reclining, so only a half turn bounds
            it.
        trunk_twist: trunk axial rotation, (*batch,). [-90, 90] deg (AAOS: 45).
        trunk_side_bend: trunk lateral bend, (*batch,). [-90, 90] deg (AAOS: 35; 90 is lying
            on the side).
        trunk_supported: seated with the trunk well supported, (*batch,). {0, 1}.
        legs_supported: legs and feet supported, weight evenly balanced, (*batch,); default True.
            {0, 1}.
        muscle_use: posture mainly static (> 1 min) or repeated 4 or more times a minute,
            (*batch,). {0, 1}.
        load_kg: load or force in kilograms, (*batch,). Finite and >= 0 (the worksheet's top
            band, more than 10 kg, is open).
        load_pattern: 0 intermittent, 1 static or repeated, 2 shock or rapid build-up,
            (*batch,). Exactly one of 0, 1, 2 (a 1.4 or a 5 is not a pattern).

    Example:
        >>> import jax.numpy as jnp
        >>> inputs = RulaInputs(upper_arm_flexion=jnp.radians(jnp.array([10.0, 60.0, -500.0])))
        >>> r = score(inputs)
        >>> r.upper_arm.tolist(), r.valid.tolist()
        ([1, 3, 0], [True, True, False])
    """

    upper_arm_flexion: ArrayLike = 0.0
    upper_arm_abduction: ArrayLike = 0.0
    shoulder_raised: ArrayLike = False
    arm_supported: ArrayLike = False
    lower_arm_flexion: ArrayLike = _d(80.0)
    lower_arm_out: ArrayLike = False
    wrist_flexion: ArrayLike = 0.0
    wrist_deviation: ArrayLike = 0.0
    wrist_twist: ArrayLike = 0.0
    neck_flexion: ArrayLike = 0.0
    neck_twist: ArrayLike = 0.0
    neck_side_bend: ArrayLike = 0.0
    trunk_flexion: ArrayLike = 0.0
    trunk_twist: ArrayLike = 0.0
    trunk_side_bend: ArrayLike = 0.0
    trunk_supported: ArrayLike = False
    legs_supported: ArrayLike = True
    muscle_use: ArrayLike = False
    load_kg: ArrayLike = 0.0
    load_pattern: ArrayLike = 0


#: The domain of every ``RulaInputs`` field (see the class docstring and docs/contracts.md).
#: Angle ranges are closed, in degrees; the bounds come from the AAOS average ranges of motion
#: (Greene & Heckman 1994, the source of ``kinematics.joint_limits``) with a wide margin, or
#: from the geometry of the angle, so that no posture a person can take is rejected, while a
#: value off by a turn or by a unit (degrees passed as radians) is.
INPUT_DOMAIN: dict[str, Kind] = {
    "upper_arm_flexion": Angle(-90.0, 270.0),
    "upper_arm_abduction": Angle(-90.0, 180.0),
    "shoulder_raised": Flag(),
    "arm_supported": Flag(),
    "lower_arm_flexion": Angle(-30.0, 180.0),
    "lower_arm_out": Flag(),
    "wrist_flexion": Angle(-120.0, 120.0),
    "wrist_deviation": Angle(-90.0, 90.0),
    "wrist_twist": Angle(-180.0, 180.0),
    "neck_flexion": Angle(-90.0, 90.0),
    "neck_twist": Angle(-120.0, 120.0),
    "neck_side_bend": Angle(-90.0, 90.0),
    "trunk_flexion": Angle(-180.0, 180.0),
    "trunk_twist": Angle(-90.0, 90.0),
    "trunk_side_bend": Angle(-90.0, 90.0),
    "trunk_supported": Flag(),
    "legs_supported": Flag(),
    "muscle_use": Flag(),
    "load_kg": Load(),
    "load_pattern": Category(3),
}

#: Fields of ``RulaInputs`` that are angles in radians (the CLI reads them as ``NAME_deg``).
ANGLE_FIELDS = tuple(k for k, v in INPUT_DOMAIN.items() if isinstance(v, Angle))


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class RulaConfig:
    """Every threshold of the RULA conventions, as traced scalars (radians, metres, kg).

    A posture is in the more severe band only when strictly beyond a threshold, except the
    lower-arm band, which is the closed range ``[lower_arm_min, lower_arm_max]``, and the
    load's lower edge, where ``load_light`` itself is in the 2-10 kg band. All fields
    are traced: a new value does not recompile a jitted caller.

    Attributes:
        upper_arm_extension: extension beyond this scores upper arm 2 (paper: 20 deg).
        upper_arm_flexion_1: flexion beyond this scores 2 (paper: 20 deg).
        upper_arm_flexion_2: flexion beyond this scores 3 (paper: 45 deg).
        upper_arm_flexion_3: flexion beyond this scores 4 (paper: 90 deg).
        upper_arm_abduction: abduction beyond this adds 1 (docs/design.md: 20 deg).
        lower_arm_min, lower_arm_max: lower arm scores 1 on this closed range (60, 100 deg).
        wrist_neutral: wrist flexion/extension within this is neutral, 1 (docs/design.md: 5 deg).
        wrist_flexion: wrist flexion/extension beyond this scores 3 (paper: 15 deg).
        wrist_deviation: deviation beyond this adds 1 (docs/design.md: 10 deg).
        wrist_twist: twist beyond this is "near the end of range", 2 (docs/design.md: 45 deg).
        neck_upright: neck extension beyond this scores 4 (docs/design.md: 5 deg).
        neck_flexion_1: neck flexion beyond this scores 2 (paper: 10 deg).
        neck_flexion_2: neck flexion beyond this scores 3 (paper: 20 deg).
        neck_twist, neck_side_bend: beyond these add 1 each (docs/design.md: 10 deg).
        trunk_upright: trunk within this of upright scores 1 (docs/design.md: 5 deg).
        trunk_flexion_1: trunk flexion beyond this scores 3 (paper: 20 deg).
        trunk_flexion_2: trunk flexion beyond this scores 4 (paper: 60 deg).
        trunk_twist, trunk_side_bend: beyond these add 1 each (docs/design.md: 10 deg).
        load_light: a load of this (kg) or more counts as 2 to 10 kg; below it the load
            scores 0 (paper: "less than 2 kg", so the default 2 kg is in the 2-10 kg band; the
            one threshold where the value on the edge goes to the more severe band).
        load_heavy: a load beyond this (kg) counts as more than 10 kg (paper: 10 kg; exactly
            10 kg is still in the 2-10 kg band).
        midline_margin: for ``score_joints``: the grip point is across the midline when it is
            more than this (m) to the left of the trunk's midline (default 0 m).
        out_to_side: for ``score_joints``: the grip point is out to the side when it is more
            than this (m) to the right of the shoulder, in the trunk frame. RULA gives no
            number; 0.10 m (about a hand's length) is this project's default.
        upper_arm_lateral_plane: for ``score_joints`` with the ``"elevation"`` reading: the arm
            is abducted when its plane of elevation is more than this from the sagittal plane,
            outward, and it is in extension only when that plane is within this of straight
            backward (docs/design.md section 4; this project: 45 deg, halfway between the
            sagittal and the frontal plane). Traced.
        upper_arm_reading: for ``score_joints`` and the DULA encoding, static: how the upper
            arm's direction becomes RULA's upper-arm flexion and abduction
            (``UPPER_ARM_READINGS``). ``"elevation"`` (default): flexion is the humeral
            elevation, the angle between the upper arm and the trunk's downward axis (ISO
            11226:2000's upper-arm elevation), negative (extension) when the arm is behind the
            trunk's frontal plane, below the shoulder and within ``upper_arm_lateral_plane`` of
            straight backward; abduction is the elevation when the plane of elevation is
            lateral beyond ``upper_arm_lateral_plane``, else 0. ``"sagittal"``: the literal
            projection on the trunk's sagittal plane and the elevation out of it (degenerate
            for an arm raised to the side). Another value raises ``ValueError``.

    Example:
        >>> import math
        >>> cfg = RulaConfig(wrist_neutral=math.radians(3.0))
        >>> round(math.degrees(cfg.wrist_neutral), 6)
        3.0
    """

    upper_arm_extension: ArrayLike = _d(20.0)
    upper_arm_flexion_1: ArrayLike = _d(20.0)
    upper_arm_flexion_2: ArrayLike = _d(45.0)
    upper_arm_flexion_3: ArrayLike = _d(90.0)
    upper_arm_abduction: ArrayLike = _d(20.0)
    lower_arm_min: ArrayLike = _d(60.0)
    lower_arm_max: ArrayLike = _d(100.0)
    wrist_neutral: ArrayLike = _d(5.0)
    wrist_flexion: ArrayLike = _d(15.0)
    wrist_deviation: ArrayLike = _d(10.0)
    wrist_twist: ArrayLike = _d(45.0)
    neck_upright: ArrayLike = _d(5.0)
    neck_flexion_1: ArrayLike = _d(10.0)
    neck_flexion_2: ArrayLike = _d(20.0)
    neck_twist: ArrayLike = _d(10.0)
    neck_side_bend: ArrayLike = _d(10.0)
    trunk_upright: ArrayLike = _d(5.0)
    trunk_flexion_1: ArrayLike = _d(20.0)
    trunk_flexion_2: ArrayLike = _d(60.0)
    trunk_twist: ArrayLike = _d(10.0)
    trunk_side_bend: ArrayLike = _d(10.0)
    load_light: ArrayLike = 2.0
    load_heavy: ArrayLike = 10.0
    midline_margin: ArrayLike = 0.0
    out_to_side: ArrayLike = 0.10
    upper_arm_lateral_plane: ArrayLike = _d(45.0)
    upper_arm_reading: str = dataclasses.field(default="elevation", metadata=dict(static=True))

    def __post_init__(self):
        if self.upper_arm_reading not in UPPER_ARM_READINGS:
            raise ValueError(f"RulaConfig.upper_arm_reading must be one of "
                             f"{UPPER_ARM_READINGS}, got {self.upper_arm_reading!r}")


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class RulaResult:
    """Every step score of the worksheet, int32 arrays of the batch shape ``(*batch,)``.

    Rows whose inputs hold a NaN, an infinity or any value outside the field's domain
    (``INPUT_DOMAIN``) have ``valid`` False and 0 in every score.

    Attributes:
        upper_arm: step 1, 1-6.      lower_arm: step 2, 1-3.      wrist: step 3, 1-4.
        wrist_twist: step 4, 1-2.    table_a: step 5, 1-9.        muscle: steps 6/13, 0-1.
        load: steps 7/14, 0-3.       score_c: step 8, min(A + muscle + load, 8), 1-8.
        neck: step 9, 1-6.           trunk: step 10, 1-6.         legs: step 11, 1-2.
        table_b: step 12, 1-9.       score_d: step 15, min(B + muscle + load, 7), 1-7.
        grand: Table C, 1-7.         action_level: 1 (grand 1-2), 2 (3-4), 3 (5-6), 4 (7).
        valid: every input inside its domain (so finite), bool.
    """

    upper_arm: ArrayLike
    lower_arm: ArrayLike
    wrist: ArrayLike
    wrist_twist: ArrayLike
    table_a: ArrayLike
    muscle: ArrayLike
    load: ArrayLike
    score_c: ArrayLike
    neck: ArrayLike
    trunk: ArrayLike
    legs: ArrayLike
    table_b: ArrayLike
    score_d: ArrayLike
    grand: ArrayLike
    action_level: ArrayLike
    valid: ArrayLike


def _i(x):
    return x.astype(jnp.int32)


def flag(x: jax.Array) -> jax.Array:
    """A boolean from a bool or a 0/1 number."""
    return x if x.dtype == jnp.bool_ else x != 0


def gather(table, flat_index) -> jax.Array:
    """``table.reshape(-1)[flat_index]`` for indices known to be in range, int32."""
    flat = jnp.asarray(table.reshape(-1), dtype=jnp.int32)
    return flat.at[flat_index].get(mode="promise_in_bounds")


def load_score(load_kg, pattern, light, heavy) -> jax.Array:
    """RULA's force/load score from load (kg) and pattern (0, 1, 2), int32, (*batch,).

    Bands: ``load_kg < light`` (0 unless shock), ``light <= load_kg <= heavy``, ``> heavy``.
    Inputs outside the domain (``INPUT_DOMAIN``) give meaningless numbers here; ``score``
    marks their rows invalid.

    Example:
        >>> import jax.numpy as jnp
        >>> load_score(jnp.array([1.9, 2.0, 10.0, 10.1]), 0, 2.0, 10.0).tolist()
        [0, 1, 1, 2]
    """
    load_kg, pattern = jnp.asarray(load_kg), jnp.asarray(pattern)
    band = _i(load_kg >= light) + _i(load_kg > heavy)
    static = _i(pattern == 1)
    return jnp.where(pattern == 2, 3, jnp.where(band == 0, 0, band + static)).astype(jnp.int32)


def score(inputs: RulaInputs, config: RulaConfig | None = None) -> RulaResult:
    """Score postures with the RULA worksheet, elementwise over any batch shape.

    Args:
        inputs: worksheet inputs, every field (*batch,) or scalar.
        config: thresholds; ``None`` means ``RulaConfig()``. Scalar leaves.

    Returns:
        A ``RulaResult`` of int32 arrays (and a bool ``valid``), each (*batch,). A row with
        any field outside ``INPUT_DOMAIN`` (or not finite) has ``valid`` False and 0 in every
        score.

    Raises:
        ValueError: naming the field, when a field is not a real number array (or a bool for a
            flag), or when the fields' shapes do not broadcast to one batch shape.

    Example:
        >>> import jax.numpy as jnp
        >>> r = score(RulaInputs(upper_arm_flexion=jnp.radians(100.0), load_kg=5.0))
        >>> int(r.upper_arm), int(r.load), int(r.score_c), int(r.grand)
        (4, 1, 5, 4)
    """
    v, shape = check_fields(inputs, INPUT_DOMAIN)
    return _score(v, RulaConfig() if config is None else config)


@jax.jit
def _score(v: dict, c: RulaConfig) -> RulaResult:
    # The worksheet of checked fields ``v`` (broadcast to one shape). Jitted, so that a program
    # scoring many times (a solver's iterations, CEM's populations) traces it once per shape
    # and dtypes.
    shape = next(iter(v.values())).shape
    valid = domain_mask(v, shape, INPUT_DOMAIN)

    # Upper arm (step 1): extension beyond the threshold is 2, flexion bands 1-4.
    uaf = v["upper_arm_flexion"]
    ua = jnp.where(
        uaf < -c.upper_arm_extension,
        2,
        1 + _i(uaf > c.upper_arm_flexion_1) + _i(uaf > c.upper_arm_flexion_2)
        + _i(uaf > c.upper_arm_flexion_3),
    )
    ua = ua + _i(flag(v["shoulder_raised"])) + _i(v["upper_arm_abduction"] > c.upper_arm_abduction)
    ua = jnp.clip(ua - _i(flag(v["arm_supported"])), 1, 6)

    laf = v["lower_arm_flexion"]
    la = 2 - _i((laf >= c.lower_arm_min) & (laf <= c.lower_arm_max)) + _i(flag(v["lower_arm_out"]))

    wf = jnp.abs(v["wrist_flexion"])
    wr = 1 + _i(wf > c.wrist_neutral) + _i(wf > c.wrist_flexion)
    wr = wr + _i(jnp.abs(v["wrist_deviation"]) > c.wrist_deviation)
    wt = 1 + _i(jnp.abs(v["wrist_twist"]) > c.wrist_twist)

    nf = v["neck_flexion"]
    nk = jnp.where(
        nf < -c.neck_upright, 4, 1 + _i(nf > c.neck_flexion_1) + _i(nf > c.neck_flexion_2)
    )
    nk = nk + _i(jnp.abs(v["neck_twist"]) > c.neck_twist)
    nk = nk + _i(jnp.abs(v["neck_side_bend"]) > c.neck_side_bend)

    tf = v["trunk_flexion"]
    flexed = 1 + _i(tf > c.trunk_upright) + _i(tf > c.trunk_flexion_1) + _i(tf > c.trunk_flexion_2)
    extended = jnp.where(flag(v["trunk_supported"]), 1, 2)
    tr = jnp.where(tf < -c.trunk_upright, extended, flexed)
    tr = tr + _i(jnp.abs(v["trunk_twist"]) > c.trunk_twist)
    tr = tr + _i(jnp.abs(v["trunk_side_bend"]) > c.trunk_side_bend)

    legs = 2 - _i(flag(v["legs_supported"]))
    muscle = _i(flag(v["muscle_use"]))
    load = load_score(v["load_kg"], v["load_pattern"], c.load_light, c.load_heavy)

    # One flat gather per table; every index is in range by construction (NaN compares False);
    # rows outside the domain are zeroed below whatever they index.
    ta = gather(TABLE_A, ((ua - 1) * 3 + (la - 1)) * 8 + (wr - 1) * 2 + (wt - 1))
    tb = gather(TABLE_B, (nk - 1) * 12 + (tr - 1) * 2 + (legs - 1))
    sc = jnp.minimum(ta + muscle + load, SCORE_C_CAP)
    sd = jnp.minimum(tb + muscle + load, SCORE_D_CAP)
    grand = gather(TABLE_C, (sc - 1) * SCORE_D_CAP + (sd - 1))
    action = 1 + _i(grand > 2) + _i(grand > 4) + _i(grand > 6)

    steps = dict(
        upper_arm=ua, lower_arm=la, wrist=wr, wrist_twist=wt, table_a=ta, muscle=muscle,
        load=load, score_c=sc, neck=nk, trunk=tr, legs=legs, table_b=tb, score_d=sd,
        grand=grand, action_level=action,
    )
    steps = {k: jnp.where(valid, jnp.broadcast_to(s, shape), 0).astype(jnp.int32)
             for k, s in steps.items()}
    return RulaResult(**steps, valid=valid)
