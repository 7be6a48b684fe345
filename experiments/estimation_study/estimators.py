"""The synthetic study's six estimators: their configurations, and running them on one trial.

The paper's particle filter (PF), the same filter with a restoring force toward a generic
working posture and toward a rest posture learned from other people, Online-IK with and without
a pull toward the working posture, and Offline-TrajIK started from Online-IK.
"""

from __future__ import annotations

import dataclasses

import jax

jax.config.update("jax_enable_x64", True)  # the study runs in float64, the demo does not

import numpy as np  # noqa: E402

import dula_jax  # noqa: E402
from estimation import (  # noqa: E402
    WORKING_POSTURE,
    WORKING_POSTURE_FILTER,
    OnlineIKConfig,
    ParticleFilterConfig,
    TrajIKConfig,
)
from kinematics import default_params  # noqa: E402

from ..common.calibration import INTERVAL_LEVELS  # noqa: E402
from ..common.estimators import Estimates, run_estimators, toward  # noqa: E402
from .rest_model import learned_rest_posture, rest_scale  # noqa: E402

METHODS = ("particle_filter", "particle_filter_rest", "particle_filter_learned", "online_ik",
           "online_ik_rest", "offline_traj_ik")
FILTERS = METHODS[:3]  # the particle filters, whose posterior spread the study also checks
ONLINE = METHODS[3:5]
# ``WORKING_POSTURE`` (estimation) is the same for every participant; nothing of the simulated
# participants' preferred postures goes into it.
PRIORS = {"neutral": np.zeros(10), "working": WORKING_POSTURE}
_DEFAULT = default_params()


def _rula_default_person(q):
    """RULA grand score of one posture for the PF's risk histogram (static ``risk_fn``).

    The default person's segment lengths enter only the "across the midline / out to the side"
    test; using one function for everybody keeps the filter to a single compilation.
    """
    return dula_jax.score_joints(q, _DEFAULT).grand


def estimator_configs(n_particles: int = 2000, n_restarts: int = 3,
                      risk_fn=_rula_default_person, prior_mean=None, accel_std: float = 0.5,
                      learned_rest=None) -> dict:
    """The six estimators' configurations, by name (``METHODS``).

    ``prior_mean`` (10,) is the paper filter's prior mean and Online-IK's first start (default
    neutral); the rest-posture filters are ``estimation.WORKING_POSTURE_FILTER`` (prior and
    restoring force around ``WORKING_POSTURE``) and the same filter around ``learned_rest`` (10,)
    (default ``learned_rest_posture()``); Online-IK + rest posture pulls toward
    ``WORKING_POSTURE`` with the filter's joint weights (``rest_scale``). Every filter reports
    its weighted quantiles at ``INTERVAL_LEVELS`` (the calibration's intervals).
    """
    prior = np.zeros(10) if prior_mean is None else np.asarray(prior_mean, float)
    learned = learned_rest_posture() if learned_rest is None else learned_rest
    rest = dataclasses.replace(WORKING_POSTURE_FILTER, n_particles=n_particles, risk_fn=risk_fn,
                               quantile_levels=INTERVAL_LEVELS)
    return {
        "particle_filter": ParticleFilterConfig(n_particles=n_particles, risk_fn=risk_fn,
                                                prior_mean=prior, accel_std=accel_std,
                                                quantile_levels=INTERVAL_LEVELS),
        "particle_filter_rest": rest,
        "particle_filter_learned": toward(rest, learned),
        "online_ik": OnlineIKConfig(n_restarts=n_restarts, initial_q=prior),
        "online_ik_rest": OnlineIKConfig(n_restarts=n_restarts, initial_q=WORKING_POSTURE,
                                         rest_posture=WORKING_POSTURE,
                                         rest_std=rest_scale(rest.restoring)),
        "offline_traj_ik": TrajIKConfig(),
    }


def run_methods(key, obs, params, configs: dict) -> Estimates:
    """The six estimators on one trajectory (``common.estimators.run_estimators``).

    ``configs``: name -> configuration for every name in ``METHODS`` (``estimator_configs``).
    ``Estimates.q`` holds one (n_steps, 10) array per name in ``METHODS``, ``filters`` the
    ``FILTERS``' outputs. Offline-TrajIK starts from Online-IK.
    """
    return run_estimators(key, obs, params, {m: configs[m] for m in FILTERS},
                          {m: configs[m] for m in ONLINE}, configs["offline_traj_ik"],
                          traj_start="online_ik")
