"""Posture estimation from the interaction point's trajectory (docs/design.md section 6).

- ``run_particle_filter`` (and its pure pieces ``pf_init`` / ``pf_update``): the paper's particle
  filter over ``[q, qdot]``, returning the posterior per step and the RULA-score distribution;
  configured by ``ParticleFilterConfig`` (its motion model's spring: ``RestoringForce``), with
  ``WORKING_POSTURE_FILTER`` the tuned filter around ``WORKING_POSTURE``; ``NullSpaceSpread``
  keeps the cloud's spread honest along the directions the hand leaves free. The observation model
  is the human grip (``GripModel``) unless another ``ObservationModel`` is given.
- ``filter_init`` / ``filter_step`` (``FilterState``): the filter's pure init/step pair, which
  ``run_particle_filter`` scans and ``StreamingEstimator`` (``StreamEstimate``) calls per sample
  of a live stream; ``LockOn`` starts the cloud at an IK solve of the first sample.
- ``side="left"`` and ``mirror_*``: a left arm as the mirror image of a right arm.
- ``load_bag``: trajectories from ROS 1 and ROS 2 bags (``geometry_msgs/PoseStamped``).
- ``online_ik`` and ``offline_traj_ik``: the paper's least-squares baselines.
- ``GripObservation``, ``ObservationNoise``, ``simulate_observations``: what the robot observes.
- ``Trajectory``, ``load_trajectory``, ``save_trajectory``, ``trajectory_to_observations``,
  ``observations_to_trajectory``: reading and writing interaction-point trajectories (CSV / NPZ).

Every ``params`` argument takes None for the default person (``kinematics.default_params``).
Solver and filter internals (least squares, log-weight arithmetic, the grip chain) live in the
private modules.
"""

from ._bags import load_bag
from ._gaps import MAX_DT, bridge_gaps
from ._ik import IKTrajectory, OnlineIKConfig, TrajIKConfig, offline_traj_ik, online_ik
from ._lock_on import LockOn
from ._mirror import (
    mirror_angular_velocities,
    mirror_observations,
    mirror_params,
    mirror_points,
    mirror_posture,
    mirror_quaternions,
    mirror_rotations,
    mirror_trajectory,
)
from ._obs_model import GripModel, ObservationModel
from ._observation import (
    GripObservation,
    ObservationNoise,
    quaternion_to_rotation,
    rotation_to_quaternion,
    simulate_observations,
)
from ._pf import (
    N_RISK_BINS,
    WORKING_POSTURE,
    WORKING_POSTURE_FILTER,
    FilterState,
    ParticleFilterConfig,
    ParticleFilterOutput,
    ParticleState,
    filter_init,
    filter_step,
    pf_init,
    pf_update,
    run_particle_filter,
)
from ._restoring import RestoringForce
from ._spread import NullSpaceSpread
from ._streaming import StreamEstimate, StreamingEstimator
from ._trajectory_io import (
    Trajectory,
    load_trajectory,
    observations_to_trajectory,
    save_trajectory,
    trajectory_to_observations,
)

# isort: split
from ._plausibility import (
    PlausibilityReport,
    PlausibilityThresholds,
    check_plausibility,
    clean_orientations,
    mask_unexplained,
    raise_for_file_problems,
)

__all__ = [
    "N_RISK_BINS",
    "WORKING_POSTURE",
    "WORKING_POSTURE_FILTER",
    "FilterState",
    "GripModel",
    "LockOn",
    "MAX_DT",
    "bridge_gaps",
    "load_bag",
    "StreamEstimate",
    "StreamingEstimator",
    "filter_init",
    "filter_step",
    "mirror_angular_velocities",
    "mirror_observations",
    "mirror_params",
    "mirror_points",
    "mirror_posture",
    "mirror_quaternions",
    "mirror_rotations",
    "mirror_trajectory",
    "GripObservation",
    "IKTrajectory",
    "NullSpaceSpread",
    "ObservationModel",
    "ObservationNoise",
    "OnlineIKConfig",
    "ParticleFilterConfig",
    "ParticleFilterOutput",
    "ParticleState",
    "RestoringForce",
    "TrajIKConfig",
    "Trajectory",
    "load_trajectory",
    "observations_to_trajectory",
    "offline_traj_ik",
    "online_ik",
    "pf_init",
    "pf_update",
    "run_particle_filter",
    "save_trajectory",
    "quaternion_to_rotation",
    "rotation_to_quaternion",
    "simulate_observations",
    "trajectory_to_observations",
    "PlausibilityReport",
    "PlausibilityThresholds",
    "check_plausibility",
    "clean_orientations",
    "mask_unexplained",
    "raise_for_file_problems",
]

# isort: split
from ._plausibility import EstimateCheck, check_estimate  # noqa: E402

__all__ += ["EstimateCheck", "check_estimate"]
