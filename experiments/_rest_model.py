"""The synthetic study's restoring-force model for the particle filter ("PF + rest posture").

A damped spring toward a rest posture (``estimation.WORKING_POSTURE``, or one learned from other
people: ``estimation_study.learned_rest_posture``) through ``ParticleFilterConfig``'s
``stiffness`` and ``damping``, with its own stiffness per joint group. Kept apart from the study
so the demo can use the same model without the study's float64 switch.
"""

from __future__ import annotations

import numpy as np

from estimation import restoring_spring

# The filter with a restoring force toward a rest posture (``ParticleFilterConfig``'s
# ``stiffness`` and ``damping``): stiffness ``k_arm`` on the four arm joints, ``trunk_ratio``
# times that on the trunk (seated people move the trunk least) and ``wrist_ratio`` times on the
# forearm and wrist, critically damped (``rest_gains``). Chosen by ``estimation_study --tune`` on
# the participants of seed 1 (its ``TUNE_GRID``; ``results/estimation_study/tuning.md``: the lowest
# median + upper quartile); the reported study uses seed 0, other people.
REST_MODEL = {"k_arm": 4.0, "trunk_ratio": 25.0, "wrist_ratio": 0.44, "accel_std": 2.0}


def _joint_ratios(model: dict) -> np.ndarray:
    """Per-joint stiffness relative to the arm's, (10,): trunk (3), arm (4), forearm and wrist."""
    return restoring_spring(1.0, model["trunk_ratio"], model["wrist_ratio"])["stiffness"]


def rest_gains(model: dict) -> dict:
    """``stiffness`` and ``damping`` (10,) of a rest model, critically damped: c = 2 sqrt(k)
    (``estimation.restoring_spring``), and its ``accel_std``."""
    spring = restoring_spring(model["k_arm"], model["trunk_ratio"], model["wrist_ratio"])
    return {**spring, "accel_std": model["accel_std"]}


def rest_scale(model: dict) -> np.ndarray:
    """Per-joint scale (rad) of the distance to the rest posture that weighs the joints as the
    restoring force does (a spring of stiffness k holds a joint with weight k): 20 degrees on
    the arm, 20 / sqrt(ratio) elsewhere. The null-space reference and Online-IK + rest posture
    use it."""
    return np.radians(20.0) / np.sqrt(_joint_ratios(model))
