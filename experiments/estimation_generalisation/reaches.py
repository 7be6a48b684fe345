"""A second synthetic generator: point-to-point reaches planned in joint space.

Its structure differs from ``estimation_study.synthetic_motion`` on every point that decides
what the hand leaves open:

- **What is planned.** Today's generator plans the hand (minimum-jerk segments of a task path)
  and lets a resolved-rate IK follow it. Here the *posture* is planned: a sequence of via
  postures, joined by minimum-jerk segments in joint space (Flash & Hogan 1985 applied per
  joint), so the hand's path is whatever the chain makes of it (curved, not straight).
- **The null-space rule.** Today's IK resolves the redundancy by a weighted pull toward a
  drifting preferred posture. Here each via posture is drawn whole: the person's habitual
  posture plus an independent perturbation of every joint (trunk included), kept only when it
  lies inside the joint limits (2 degrees in), satisfies the shoulder validity and puts the
  grip inside the workspace box ``WORKSPACE`` in front of the person. Joint-space segments
  between two valid postures stay valid (the fixed limits are a box and the shoulder ceiling
  bounds a convex set), but the grip may leave the box on the way.
- **The people.** Habitual postures are uniform in ``HABIT_LOW`` .. ``HABIT_HIGH`` (not normal
  around a population mean), heights uniform in 1.50-1.95 m, and every move has its own
  duration and dwell.

Every draw comes from the ``jax.random`` key given (through a NumPy generator seeded with the
key's data and a fixed stream number, ``_generator``: the draws are a few hundred numbers, and
NumPy draws them without compiling anything); a trial is ``N_STEPS`` steps at 100 Hz (10 s, as
today's generator), so both sources share one compiled filter.
"""

from __future__ import annotations

import dataclasses
import math

import jax
import jax.numpy as jnp
import numpy as np

from estimation import GripObservation, simulate_observations
from kinematics import HumanParams, grip_position, is_valid, joint_limits, params_from_height

from ..estimation_study.synthetic_motion import DT, N_STEPS

# The habitual postures' box (deg): a person at a table, from slightly reclined to leaning in,
# the arm forward and out a little, the elbow between half and full bend.
HABIT_LOW = np.radians([-5.0, -8.0, -10.0, 10.0, 0.0, -20.0, 50.0, -30.0, -20.0, -10.0])
HABIT_HIGH = np.radians([20.0, 8.0, 10.0, 60.0, 35.0, 40.0, 120.0, 60.0, 25.0, 15.0])
# How far each via posture strays from the habit, per joint (deg, normal sd).
VIA_SPREAD = np.radians([4.0, 3.0, 5.0, 15.0, 10.0, 15.0, 15.0, 20.0, 12.0, 6.0])
# Where the grip may be at a via posture: chair frame, metres (x forward, y left, z up from the
# hip): in front of the person, from the midline to 45 cm right, table to chest height.
WORKSPACE = np.array([[0.20, -0.45, 0.05], [0.60, 0.05, 0.45]])
HOLD = 0.6  # s, static at the start (the filter's prior assumes a person at rest)
MOVE_S = (0.8, 1.8)  # s, range of a move's duration
DWELL_S = (0.1, 0.6)  # s, range of the pause at a via posture
_MARGIN = math.radians(2.0)
_BATCH = 256  # candidate postures drawn per try


def _generator(key, stream: int) -> np.random.Generator:
    """A NumPy generator determined by ``key`` (a ``jax.random`` key) and ``stream``."""
    return np.random.default_rng([*np.asarray(jax.random.key_data(key)).tolist(), stream])


@dataclasses.dataclass(frozen=True)
class Reacher:
    """One simulated person of this generator: stature and habitual posture (rad, (10,))."""

    name: str
    height: float
    habit: np.ndarray

    @property
    def params(self) -> HumanParams:
        return params_from_height(self.height)


def make_reachers(key, n: int = 8) -> list[Reacher]:
    """``n`` people: heights uniform in 1.50-1.95 m, habits uniform in the habit box."""
    if not (isinstance(n, int) and n >= 1):
        raise ValueError(f"n must be a positive int, got {n!r}")
    rng = _generator(key, 0)
    heights = rng.uniform(1.50, 1.95, size=n)
    u = rng.uniform(size=(n, 10))
    habits = HABIT_LOW + u * (HABIT_HIGH - HABIT_LOW)
    return [Reacher(name=f"R{i + 1}", height=float(heights[i]), habit=habits[i])
            for i in range(n)]


@jax.jit
def _accept(q, params):
    """Which candidate postures (batch, 10) are usable via postures: inside the limits with the
    margin, valid, grip in ``WORKSPACE``."""
    lo, hi = joint_limits(params)
    inside = jnp.all((q >= (lo + _MARGIN)[None]) & (q <= (hi - _MARGIN)[None]), axis=1)
    valid = jax.vmap(lambda x: is_valid(x, params))(q)
    grip = jax.vmap(lambda x: grip_position(x, params))(q)
    box = jnp.asarray(WORKSPACE, q.dtype)
    in_box = jnp.all((grip >= box[:1]) & (grip <= box[1:]), axis=1)
    return inside & valid & in_box


def via_postures(key, person: Reacher, n: int, max_tries: int = 40) -> np.ndarray:
    """``n`` via postures (n, 10) of ``person``: the first accepted candidates drawn around the
    habit (module docstring). Raises ``ValueError`` when ``max_tries`` batches give fewer."""
    params = person.params
    dtype = jnp.asarray(params.upper_arm).dtype
    rng = _generator(key, 1)
    found = []
    for _ in range(max_tries):
        cand = person.habit[None] + rng.normal(size=(_BATCH, 10)) * VIA_SPREAD[None]
        ok = np.asarray(_accept(jnp.asarray(cand, dtype), params))
        found.extend(cand[ok])
        if len(found) >= n:
            return np.stack(found[:n])
    raise ValueError(f"{person.name}: only {len(found)} of {n} via postures found in "
                     f"{max_tries} batches; the habit is out of reach of the workspace")


def _min_jerk(s):
    """Minimum-jerk profile and its derivative in s (both (…)) for s in [0, 1]."""
    return 10 * s**3 - 15 * s**4 + 6 * s**5, 30 * s**2 - 60 * s**3 + 30 * s**4


def joint_path(key, person: Reacher) -> tuple[np.ndarray, np.ndarray]:
    """Postures (N_STEPS, 10) and velocities (N_STEPS, 10) of one trial of ``person``.

    Held at the first via posture for ``HOLD`` seconds, then a minimum-jerk move (duration
    uniform in ``MOVE_S``) to each next via posture, each followed by a dwell (uniform in
    ``DWELL_S``), until ``N_STEPS`` steps are filled.
    """
    duration = N_STEPS * DT
    n_moves = int(math.ceil((duration - HOLD) / (MOVE_S[0] + DWELL_S[0])))
    times = _generator(key, 2).uniform(size=(n_moves, 2))
    moves = MOVE_S[0] + times[:, 0] * (MOVE_S[1] - MOVE_S[0])
    dwells = DWELL_S[0] + times[:, 1] * (DWELL_S[1] - DWELL_S[0])
    via = via_postures(key, person, n_moves + 1)
    t = np.arange(N_STEPS) * DT
    q = np.repeat(via[:1], N_STEPS, axis=0)
    qdot = np.zeros((N_STEPS, 10))
    start = HOLD
    for i in range(n_moves):
        if start >= duration:
            break
        s = np.clip((t - start) / moves[i], 0.0, 1.0)
        g, dg = _min_jerk(s)
        moving = (t >= start) & (t <= start + moves[i])
        after = t >= start
        step = via[i + 1] - via[i]
        q = np.where(after[:, None], via[i][None] + g[:, None] * step[None], q)
        qdot = np.where(moving[:, None], (dg / moves[i])[:, None] * step[None], qdot)
        start += moves[i] + dwells[i]
    return q, qdot


def simulate_reach_trial(key, person: Reacher) -> tuple[np.ndarray, np.ndarray, GripObservation]:
    """Ground truth ``(q (N_STEPS, 10), qdot (N_STEPS, 10))`` and noise-free observations."""
    q, qdot = joint_path(key, person)
    obs = simulate_observations(jnp.asarray(q), jnp.asarray(qdot), DT, person.params)
    return q, qdot, obs
