"""The study's three sources of motion, each split into a tuning set and a held-out set.

- ``synthetic``: today's generator (``estimation_study.synthetic_motion``), 8 participants x 4
  tasks; tuning the participants of ``estimation_study.tuning.TUNE_SEED`` (1), held out those
  of seed 0 (the synthetic study's reported participants), trial seeds and sensor noise as in
  that study.
- ``adl_replay``: the UE_ADL reference postures replayed on bodies of ``replay.HEIGHTS``
  (``replay``); tuning the development participant ADL001, held out ADL002 and ADL003.
- ``reaches``: the joint-space reach generator (``reaches``), 8 people x 4 trials; tuning
  people of ``REACH_SEEDS["tuning"]``, held out those of ``REACH_SEEDS["held_out"]``.

Every trial carries its truth and its noisy observations, padded to ``N_STEPS``.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import NamedTuple

import jax
import numpy as np

from estimation import GripObservation
from kinematics import HumanParams, params_from_height

from ..estimation_mocap.settings import DEVELOPMENT
from ..estimation_study.synthetic_motion import (
    TASKS,
    add_sensor_noise,
    make_participants,
    simulate_trial,
)
from ..estimation_study.tuning import TUNE_SEED
from .reaches import make_reachers, simulate_reach_trial
from .replay import HEIGHTS, pad_observations, replay_observations, upsample

SOURCES = ("synthetic", "adl_replay", "reaches")
SPLITS = ("tuning", "held_out")
SYNTHETIC_SEEDS = {"tuning": TUNE_SEED, "held_out": 0}
REACH_SEEDS = {"tuning": 1, "held_out": 0}
REACH_TRIALS = 4  # trials per person of the reach generator
ADL_PARTICIPANTS = {"tuning": (DEVELOPMENT,), "held_out": ("ADL002", "ADL003")}


class Trial(NamedTuple):
    """One trial of a source.

    Attributes:
        name: e.g. ``P3/circle``, ``R2/3``, ``ADL001AR1@1.70``.
        group: what a learned model must not have seen: the UE_ADL trial code (``AR1``) of a
            development trial, else "".
        q: the true postures (rad), (n, 10), n <= n_steps.
        obs: the observations, (n_steps,) per field; the steps after n unobserved.
        params: the body the trial was played on.
    """

    name: str
    group: str
    q: np.ndarray
    obs: GripObservation
    params: HumanParams


def synthetic_trials(split: str, limit: int | None = None) -> list[Trial]:
    """Today's generator: the participants of ``SYNTHETIC_SEEDS[split]`` x ``TASKS``."""
    seed = SYNTHETIC_SEEDS[split]
    pairs = [(p, t) for p in make_participants(seed) for t in TASKS][:limit]
    out = []
    for i, (person, task) in enumerate(pairs):
        q, _, obs = simulate_trial(person, task, seed=1000 * seed + i)
        obs = add_sensor_noise(obs, np.random.default_rng(i))
        out.append(Trial(f"{person.name}/{task}", "", q, obs, person.params))
    return out


def reach_trials(split: str, limit: int | None = None) -> list[Trial]:
    """The reach generator: 8 people of ``REACH_SEEDS[split]`` x ``REACH_TRIALS`` trials."""
    key = jax.random.key(REACH_SEEDS[split])
    people = make_reachers(jax.random.fold_in(key, 0))
    pairs = [(p, k) for p in people for k in range(REACH_TRIALS)][:limit]
    out = []
    for i, (person, k) in enumerate(pairs):
        q, _, obs = simulate_reach_trial(jax.random.fold_in(jax.random.fold_in(key, 1), i),
                                         person)
        obs = add_sensor_noise(obs, np.random.default_rng(10_000 + i))
        out.append(Trial(f"{person.name}/{k + 1}", "", q, obs, person.params))
    return out


def replay_trials(fits: dict[tuple[str, str], np.ndarray], development: bool,
                  heights: Iterable[float] = HEIGHTS) -> list[Trial]:
    """Reference postures ``(participant, code) -> (n, 10)`` at 25 Hz, replayed on every height.

    ``development``: the trials are the development participant's, so each is grouped by its
    code (a model learned from them leaves that trial out).
    """
    out = []
    i = 0
    for (pid, code), q_ref in fits.items():
        q, qdot = upsample(q_ref)
        for h in heights:
            params = params_from_height(h)
            obs = pad_observations(add_sensor_noise(replay_observations(q, qdot, params),
                                                    np.random.default_rng(20_000 + i)))
            out.append(Trial(f"{pid}{code}@{h:.2f}", code if development else "", q, obs,
                             params))
            i += 1
    return out
