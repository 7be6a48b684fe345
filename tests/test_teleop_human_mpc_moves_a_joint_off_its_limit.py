"""The simulated person's MPC takes a joint off a fixed limit when the goal needs it back inside,
and its plans stop at the limits rather than pushing past them.

A joint the person had driven onto a limit used to stay there for good: the solver's Jacobian
masked every joint on a limit (the clip's derivative), so no plan could pull it back, and a task
that needed it back (the two-blocks task's return turn) stalled.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

import kinematics as K
import teleop as T

PARAMS = K.default_params()
CONFIG = T.HumanMPCConfig()
COUPLING = T.CouplingConfig()
LO, HI = (np.asarray(b) for b in K.joint_limits())
BASE = np.radians([5.0, 0, 0, 20, 10, 0, 90, 0, 0, 0])
N_REPLANS = 20  # 2 s


def _with(joint: str, value):
    q = BASE.copy()
    q[K.JOINT_NAMES.index(joint)] = value
    return q


# (start on a limit, the posture whose follower pose is the goal): wrist deviation from its
# upper limit back to 10 degrees, elbow flexion from its lower limit (arm straight) to 30.
CASES = [
    (_with("wrist_deviation", HI[9]), _with("wrist_deviation", np.radians(10.0))),
    (_with("elbow_flexion", LO[6]), _with("elbow_flexion", np.radians(30.0))),
]


def _run(q_start, q_goal):
    p, r = K.hand_pose(q_start, PARAMS)
    state = T.coupling_init(p, r, jnp.asarray(T.FOLLOWER_HOME_POSITION),
                            jnp.asarray(T.FOLLOWER_HOME_ROTATION))
    goal_p, goal_r = T.follower_pose_command(state, *K.hand_pose(q_goal, PARAMS), COUPLING)

    def replan(carry, _):
        q, warm = carry
        plan = T.mpc_plan(q, warm, PARAMS, state, COUPLING, goal_p, goal_r, q, 0.0, CONFIG)
        raw = q[None] + CONFIG.dt * jnp.cumsum(plan, axis=0)  # unclipped
        q = T.mpc_rollout(q, plan, CONFIG)[CONFIG.replan_steps - 1]
        return (q, T.mpc_shift(plan, CONFIG.replan_steps)), (q, raw)

    (q, _), (qs, raws) = jax.lax.scan(replan, (q_start, jnp.zeros((CONFIG.horizon, 10))), None,
                                      N_REPLANS)
    tool = T.follower_pose_command(state, *K.hand_pose(q, PARAMS), COUPLING)
    task = T.FollowerTask(goal_p[None], goal_r[None])
    return qs, raws, T.goal_error(task, 0, *tool)


RUN = jax.jit(jax.vmap(_run))


def test_a_joint_on_its_limit_comes_back_inside_and_the_goal_is_reached():
    starts = jnp.asarray(np.stack([c[0] for c in CASES]))
    goals = jnp.asarray(np.stack([c[1] for c in CASES]))
    qs, raws, (e_pos, e_rot) = jax.tree.map(np.asarray, RUN(starts, goals))
    for i, (joint, inward) in enumerate((("wrist_deviation", -1), ("elbow_flexion", 1))):
        j = K.JOINT_NAMES.index(joint)
        start = CASES[i][0][j]
        # Off the limit by more than 5 degrees within the first 0.5 s.
        assert inward * (qs[i, 4, j] - start) > np.radians(5.0), (joint, np.degrees(qs[i, :5, j]))
        assert e_pos[i] < 0.01 and e_rot[i] < np.radians(5.0), (joint, e_pos[i], e_rot[i])
        # The plans stop at the limits: their unclipped integration stays inside.
        assert np.all(raws[i] >= LO - 1e-9) and np.all(raws[i] <= HI + 1e-9), joint
