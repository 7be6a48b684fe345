"""Postural optimisation: CEM on exact RULA, a dense SQP for a differentiable risk (DULA), the
quadratic risk surrogates of the literature, and the posture problems of the paper.

Conventions (docs/design.md section 3): SI units, one problem per call (``vmap`` for batches),
and ``params`` a ``kinematics.HumanParams`` or None for the default person.
"""

from ._al import ALConfig, ALResult, optimize_posture_al
from ._cem import CEMConfig, CEMState, cem_init, cem_minimize, cem_update
from ._gradient import (
    DULA_CONTINUATION,
    DULA_CONTINUATION_ITERS,
    DULA_SEARCH_ROUNDS,
    GradientConfig,
    GradientResult,
    optimize_posture_gradient,
)
from ._initial import (
    InitialPostureConfig,
    InitialPostureResult,
    optimize_initial_posture,
    optimize_initial_posture_cem,
)
from ._posture import (
    PoseTarget,
    PostureResult,
    is_feasible,
    min_norm_joint_velocity,
    optimize_posture_cem,
    pose_error,
    pose_residual,
    rula_posture_cost,
    velocity_ratio,
    velocity_ratios,
)
from ._reconfigure import (
    ReconfigurationConfig,
    ReconfigurationResult,
    high_risk_steps,
    plan_reconfiguration,
)
from ._replay import Replay, ReplayConfig, chain_twists, replay
from ._surrogates import busch_reba_quadratic, rahal_rula_quadratic

__all__ = [
    "DULA_CONTINUATION",
    "DULA_CONTINUATION_ITERS",
    "DULA_SEARCH_ROUNDS",
    "ALConfig",
    "ALResult",
    "CEMConfig",
    "CEMState",
    "GradientConfig",
    "GradientResult",
    "InitialPostureConfig",
    "InitialPostureResult",
    "PoseTarget",
    "PostureResult",
    "ReconfigurationConfig",
    "ReconfigurationResult",
    "Replay",
    "ReplayConfig",
    "busch_reba_quadratic",
    "cem_init",
    "cem_minimize",
    "cem_update",
    "chain_twists",
    "high_risk_steps",
    "is_feasible",
    "min_norm_joint_velocity",
    "optimize_initial_posture",
    "optimize_initial_posture_cem",
    "optimize_posture_al",
    "optimize_posture_cem",
    "optimize_posture_gradient",
    "plan_reconfiguration",
    "pose_error",
    "pose_residual",
    "rahal_rula_quadratic",
    "replay",
    "rula_posture_cost",
    "velocity_ratio",
    "velocity_ratios",
]
