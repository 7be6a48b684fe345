"""The filters compared: the default a user gets today, and defaults learned from ADL001.

``user_default`` is the particle filter ``python -m estimation`` (``dula estimate``) runs with
no options: ``estimation.WORKING_POSTURE_FILTER`` at 2000 particles, locked on at the first
sample with the working posture as the IK's start, the default observation noise (the RULA
risk function and the flags only change what is reported, not the estimate). The candidates
keep everything of it but the motion model's posture and spring:

- ``working``: the user default itself (rest posture ``estimation.WORKING_POSTURE``, the spring
  tuned on the synthetic study's tuning participants);
- ``adl_rest``: the same spring toward the rest posture learned from ADL001 (``rest_model``);
- ``adl_rest_spring``: toward that posture with the spring whose stationary spread is ADL001's
  (``rest_model.spring_for_spread``), at ``SPREAD_SCALES`` times that spread.

The prior mean and the lock-on's start are the candidate's rest posture too.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from estimation import (
    WORKING_POSTURE,
    WORKING_POSTURE_FILTER,
    LockOn,
    ParticleFilterConfig,
    RestoringForce,
)

from ..estimation_study.synthetic_motion import DT
from .rest_model import LearnedMotion, spring_for_spread

SPREAD_SCALES = (1.0, 0.25)  # the learned spring's stationary sd, times ADL001's spread


def user_default(n_particles: int = 2000) -> ParticleFilterConfig:
    """What ``python -m estimation`` runs by default (module docstring)."""
    return dataclasses.replace(WORKING_POSTURE_FILTER, n_particles=n_particles,
                               lock_on=LockOn(start=WORKING_POSTURE))


def around(config: ParticleFilterConfig, posture, spring: RestoringForce | None = None
           ) -> ParticleFilterConfig:
    """``config`` with prior mean, lock-on start and rest posture ``posture`` (rad, (10,)), and
    the spring ``spring`` (None: ``config``'s own)."""
    posture = np.asarray(posture, np.float64)
    spring = config.restoring if spring is None else spring
    return dataclasses.replace(
        config, prior_mean=posture, lock_on=LockOn(start=posture),
        restoring=dataclasses.replace(spring, rest_posture=posture))


def learned_spring(motion: LearnedMotion, scale: float, config: ParticleFilterConfig
                   ) -> RestoringForce:
    """The critically damped spring whose stationary sd is ``scale`` times ``motion.spread``,
    under ``config``'s acceleration and posture noise at 100 Hz."""
    k = spring_for_spread(scale * motion.spread, config.accel_std, config.q_std, DT)
    return RestoringForce.critically_damped(k, motion.rest_posture)


def candidate_names() -> tuple[str, ...]:
    return ("working", "adl_rest", *(f"adl_rest_spring_{s:g}" for s in SPREAD_SCALES))


def candidates(motion: LearnedMotion, n_particles: int = 2000) -> dict[str, ParticleFilterConfig]:
    """Every candidate (``candidate_names``) with the rest posture and spread of ``motion``."""
    base = user_default(n_particles)
    out = {"working": base, "adl_rest": around(base, motion.rest_posture)}
    for s in SPREAD_SCALES:
        out[f"adl_rest_spring_{s:g}"] = around(base, motion.rest_posture,
                                               learned_spring(motion, s, base))
    return out
