"""The real-data study's design: who is development and who held out, and its settings.

``Settings`` holds the three estimators' configurations for one run; ``SETTINGS`` is the one
fixed on the development participant ADL001 (``tuning`` compares it with its alternatives) and
run unchanged on the held-out ADL002 and ADL003.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from estimation import (
    WORKING_POSTURE,
    NullSpaceSpread,
    ObservationNoise,
    OnlineIKConfig,
    ParticleFilterConfig,
    RestoringForce,
    TrajIKConfig,
)

from ..common.calibration import INTERVAL_LEVELS, rula_default_person
from ..common.estimators import toward
from ..common.report import per_joint_list

DEVELOPMENT = "ADL001"  # the only participant settings and learned postures may come from
PARTICIPANTS = {DEVELOPMENT: "development", "ADL002": "held out", "ADL003": "held out"}
TRIALS = tuple(f"{task}{side}1" for task in "ACDF" for side in "RL")  # of every participant


def trunk_arm(trunk: float, arm: float) -> np.ndarray:
    """A per-joint value (10,): ``trunk`` on the three trunk joints, ``arm`` on the seven others."""
    return np.asarray([trunk] * 3 + [arm] * 7, np.float64)


def prior_std(trunk_deg: float) -> np.ndarray:
    """The filter's default prior spread (rad, (10,)) with ``trunk_deg`` on the trunk."""
    prior = np.asarray(ParticleFilterConfig().prior_std, np.float64).copy()
    prior[:3] = math.radians(trunk_deg)
    return prior


_REST_POSTURES = {"neutral": np.zeros(10), "working": WORKING_POSTURE}
REST_POSTURES = (*_REST_POSTURES, "learned")


@dataclasses.dataclass(frozen=True)
class Settings:
    """The three estimators' configurations for one run of the study.

    Attributes:
        pf: the particle filter's; its prior mean and rest posture are replaced by the one
            ``rest_posture`` names (``configs``).
        online_ik: Online-IK's.
        traj_ik: Offline-TrajIK's.
        rest_posture: the filter's prior and rest posture: "neutral", "working"
            (``WORKING_POSTURE``) or "learned", the development participant's
            (``learned_rests``), known only once its reference postures are fitted.
    """

    pf: ParticleFilterConfig
    online_ik: OnlineIKConfig
    traj_ik: TrajIKConfig
    rest_posture: str = "neutral"

    def __post_init__(self):
        if self.rest_posture not in REST_POSTURES:
            raise ValueError(f"Settings.rest_posture must be one of {REST_POSTURES}, "
                             f"got {self.rest_posture!r}")

    def with_noise(self, noise: ObservationNoise) -> Settings:
        """The same settings with observation noise ``noise`` for all three estimators."""
        return dataclasses.replace(
            self, pf=dataclasses.replace(self.pf, noise=noise),
            online_ik=dataclasses.replace(self.online_ik, noise=noise),
            traj_ik=dataclasses.replace(self.traj_ik, noise=noise))

    def with_spring(self, rest_posture: str, spring: RestoringForce) -> Settings:
        """The same settings with the filter's restoring force ``spring`` toward ``rest_posture``
        (the spring's own ``rest_posture`` is replaced, see ``configs``)."""
        return dataclasses.replace(self, rest_posture=rest_posture,
                                   pf=dataclasses.replace(self.pf, restoring=spring))


def learned_rests(fits: dict[str, np.ndarray]) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Rest postures learned from the development participant's reference postures.

    Args:
        fits: trial code -> reference postures (n_steps, 10) of ``DEVELOPMENT``'s trials.

    Returns:
        ``(every, leave_one_out)``: the per-joint median (rad, (10,)) of all the postures, for
        the held-out participants; and per trial code the median of the other trials' postures,
        so a development trial is never scored with a posture learned from itself.
    """
    if len(fits) < 2:
        raise ValueError("a learned rest posture needs at least two development trials")
    every = np.median(np.concatenate(list(fits.values())), axis=0)
    loo = {c: np.median(np.concatenate([q for k, q in fits.items() if k != c]), axis=0)
           for c in fits}
    return every, loo


def configs(settings: Settings, learned_rest=None):
    """The three estimators' configurations, the filter's prior and rest posture resolved.

    ``settings.rest_posture`` "learned" takes ``learned_rest`` (10,).
    """
    posture = {**_REST_POSTURES, "learned": learned_rest}[settings.rest_posture]
    if posture is None:
        raise ValueError("Settings.rest_posture 'learned' needs the learned posture")
    return toward(settings.pf, posture), settings.online_ik, settings.traj_ik


def settings_record(settings: Settings) -> dict:
    """``settings`` as plain numbers for results.json and tuning.json (per-joint values (10,)).

    The observation noise is the filter's (``Settings.with_noise`` sets all three alike).
    """
    pf, noise = settings.pf, settings.pf.noise
    return {
        "noise": {f: float(getattr(noise, f)) for f in ("position", "orientation",
                                                         "linear_velocity",
                                                         "angular_velocity")},
        "pf": {"n_particles": pf.n_particles, "accel_std": per_joint_list(pf.accel_std),
               "q_std": per_joint_list(pf.q_std),
               "prior_std_deg": np.degrees(per_joint_list(pf.prior_std)).tolist(),
               "rest_posture": settings.rest_posture,
               "stiffness": per_joint_list(pf.restoring.stiffness),
               "damping": per_joint_list(pf.restoring.damping),
               "spread_std_deg": (None if pf.spread is None
                                  else np.degrees(per_joint_list(pf.spread.std)).tolist()),
               "spread_n_free": None if pf.spread is None else pf.spread.n_free},
        "online_ik": {
            "n_restarts": settings.online_ik.n_restarts,
            "regularization_std": per_joint_list(settings.online_ik.regularization_std)},
        "traj_ik": {"accel_std": float(settings.traj_ik.accel_std)},
    }


# Fixed on ADL001 (``--tune`` reproduces the comparison; results.md lists it). ``trunk_arm``
# values are (trunk, arm): three trunk joints, then seven arm joints. The trunk gets a tight
# motion model because the trunk moved little in ADL001's reference (a few degrees), and with
# the paper's uniform settings it drifted by 15-30 degrees and dragged the arm with it: the
# hand pose leaves four DOFs (trunk and elbow swivel) unobserved. The observation noise is that
# of the stylus stand-in against the model (on ADL001 the reference's grip frame is 13 degrees
# and 7 mm from the hand-cluster frame, median), not of a haptic device's encoders. The filter's
# restoring force (stiff on the trunk, softer on shoulder and elbow, softer still on the wrist and
# almost none on forearm pronation) pulls toward a rest posture learned from ADL001's reference
# postures (``learned_rests``; each ADL001 trial is scored with the posture of the
# other seven), critically damped (the dampings rounded to 3 decimals). The grid in
# ``tuning.tuning_grid`` (three repeats with common keys) shows the alternatives; it was run
# in rounds around the best setting, and this one was fixed on ADL001 before ADL002 and ADL003
# were run with it. Four earlier settings,
# each chosen the same way, had been run on ADL002 and ADL003 too (the README lists every
# result); no held-out number entered a choice.
SETTINGS = Settings(
    pf=ParticleFilterConfig(
        n_particles=2000, accel_std=trunk_arm(0.1, 10.0), q_std=trunk_arm(0.001, 0.01),
        prior_std=prior_std(3.0),
        restoring=RestoringForce.from_groups(trunk=100.0, arm=20.0, pronation=1.0, wrist=8.8,
                                             damping=(20.0, 8.944, 2.0, 5.933)),
        # Reported, not part of the motion model: the RULA distribution and the quantiles
        # of the calibration measures (``common.calibration``), and the spread floor of the
        # reported posterior (``estimation.NullSpaceSpread``), fixed on ADL001 before the
        # held-out run with it (``--calibration-fit``, results/estimation_mocap/
        # calibration_fit.md): the study's filter run once on ADL001 recording its cloud's
        # covariance, then the per-joint std whose 2-sd coverage is 93.5% on every joint
        # searched for offline (``common.floor_fit``), rounded to 0.1 degree. Over every
        # direction (``n_free=10``): along the 4 the grip pose leaves free, shoulder flexion
        # reached 93.5% only with a floor std of 63 degrees, which leaked through the free
        # directions onto the trunk and shoulder rotation (100%); the model's errors the hand
        # does show (segment lengths, the shoulder girdle) need the other directions.
        risk_fn=rula_default_person, quantile_levels=INTERVAL_LEVELS,
        spread=NullSpaceSpread(std=np.radians([1.3, 1.2, 5.1, 13.7, 9.2, 7.8, 15.6, 11.7, 11.2,
                                               11.5]), n_free=10)),
    online_ik=OnlineIKConfig(n_restarts=4, regularization_std=trunk_arm(0.005, 1.0)),
    traj_ik=TrajIKConfig(accel_std=30.0),
    rest_posture="learned",
).with_noise(ObservationNoise(position=0.03, orientation=math.radians(20.0),
                              linear_velocity=0.12, angular_velocity=0.1 * 20.0 / 3.0))
