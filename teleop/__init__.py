"""Teleoperation simulation: the seated human at a haptic leader, a KUKA LWR-4 follower in
MuJoCo MJX, the coupling between them, the simulated human of the paper's Eq. 8 and the
ergonomic system in the loop (docs/design.md section 6b).

Uses ``kinematics``, ``estimation``, ``optimize`` and ``dula_jax``; the solvers know nothing of it.

Corrections in the loop beside the suggestion: interface reconfiguration (``PauseConfig``, the
paper's Eq. 7: clutch, resume posture, re-engage) and the automatic coupling correction
(``CorrectionConfig``: the system's choice of scale and offset), both scored on the rest of the
task's nominal hand path (``RestPathConfig``, ``rest_path_twists``).

The scene (``scene_spec``, ``scene_model``, ``scene_mjcf``) and its pictures
(``render_posture``, ``render_frames``, ``write_video``, ``posture_figure``) are MuJoCo models
and offscreen renderings. ``_render`` is imported first: it chooses MuJoCo's OpenGL back end,
which MuJoCo fixes when it is first imported.
"""

# isort: off
from ._render import (
    LEADER_REACH,
    STEP_SCORES,
    RenderUnavailable,
    posture_figure,
    render_frames,
    render_posture,
    score_color,
    step_scores,
    write_video,
)
# isort: on
from ._correction import (
    CorrectionConfig,
    CorrectionResult,
    choose_correction,
    correction_cost,
    drift_step,
)
from ._coupling import (
    CouplingConfig,
    CouplingState,
    coupling_disengage,
    coupling_engage,
    coupling_init,
    coupling_update,
    follower_command,
    follower_pose_command,
)
from ._follower import (
    FollowerModel,
    FollowerState,
    follower_init,
    follower_step,
    follower_tool_pose,
    make_follower_model,
    orientation_error,
)
from ._follower_api import (
    Follower,
    home_configuration,
    ideal_follower,
    mjx_follower,
)
from ._follower_batch import (
    FollowerTrajectory,
    follower_rollout,
    follower_rollout_batch,
    follower_rollout_sharded,
)
from ._follower_c import (
    CRollout,
    follower_rollout_c,
)
from ._follower_config import (
    FollowerConfig,
)
from ._human import (
    HumanMPCConfig,
    mpc_cost,
    mpc_plan,
    mpc_rollout,
    mpc_shift,
)
from ._kuka import (
    LWR4_BASE_BODY,
    LWR4_DH,
    LWR4_JOINT_LIMITS,
    LWR4_JOINT_NAMES,
    LWR4_LINK_COM,
    LWR4_LINK_MASS,
    LWR4_TOOL_SITE,
    LWR4_VELOCITY_LIMITS,
    N_ROBOT_JOINTS,
    lwr4_dh_pose,
    lwr4_mjcf,
)
from ._leader import (
    LeaderConfig,
    clamp_to_workspace,
    in_workspace,
    leader_reading,
    so3_exp,
    to_device_frame,
    workspace_distance,
)
from ._loop import (
    LoopConfig,
    TeleopRun,
    completion_time,
    default_filter,
    rula_series,
    simulate,
    simulate_batch,
    simulate_jit,
)
from ._pause import (
    PauseConfig,
    PauseState,
    pause_init,
    resume_posture,
    watch_update,
    workspace_bounds,
)
from ._rest_path import (
    RestPathConfig,
    rest_path_twists,
    rotation_vector,
)
from ._scene import (
    CAMERAS,
    FOLLOWER_BASE_POSITION,
    FOLLOWER_BASE_YAW,
    SCORED_PARTS,
    SEAT_HEIGHT,
    default_leader_base,
    scene_mjcf,
    scene_model,
    scene_spec,
    table_height,
)
from ._suggest import (
    Suggestion,
    cem_suggestion,
    gradient_suggestion,
    no_suggestion,
)
from ._task import (
    FOLLOWER_HOME_POSITION,
    FOLLOWER_HOME_ROTATION,
    FollowerTask,
    TaskProgress,
    circle_task,
    current_goal,
    goal_error,
    goal_reached,
    line_x_task,
    line_y_task,
    reach_place_task,
    rotation_angle,
    task_progress_init,
    task_progress_update,
    two_blocks_task,
)

__all__: list[str] = [
    "CAMERAS",
    "FOLLOWER_BASE_POSITION",
    "FOLLOWER_BASE_YAW",
    "FOLLOWER_HOME_POSITION",
    "FOLLOWER_HOME_ROTATION",
    "LEADER_REACH",
    "LWR4_BASE_BODY",
    "LWR4_DH",
    "LWR4_JOINT_LIMITS",
    "LWR4_JOINT_NAMES",
    "LWR4_LINK_COM",
    "LWR4_LINK_MASS",
    "LWR4_TOOL_SITE",
    "LWR4_VELOCITY_LIMITS",
    "N_ROBOT_JOINTS",
    "SCORED_PARTS",
    "SEAT_HEIGHT",
    "STEP_SCORES",
    "CRollout",
    "CorrectionConfig",
    "CorrectionResult",
    "CouplingConfig",
    "CouplingState",
    "Follower",
    "FollowerConfig",
    "FollowerModel",
    "FollowerState",
    "FollowerTask",
    "FollowerTrajectory",
    "HumanMPCConfig",
    "LeaderConfig",
    "LoopConfig",
    "PauseConfig",
    "PauseState",
    "RenderUnavailable",
    "RestPathConfig",
    "Suggestion",
    "TaskProgress",
    "TeleopRun",
    "cem_suggestion",
    "choose_correction",
    "circle_task",
    "clamp_to_workspace",
    "completion_time",
    "correction_cost",
    "coupling_disengage",
    "coupling_engage",
    "coupling_init",
    "coupling_update",
    "current_goal",
    "default_filter",
    "default_leader_base",
    "drift_step",
    "follower_command",
    "follower_init",
    "follower_pose_command",
    "follower_rollout",
    "follower_rollout_batch",
    "follower_rollout_c",
    "follower_rollout_sharded",
    "follower_step",
    "follower_tool_pose",
    "goal_error",
    "goal_reached",
    "gradient_suggestion",
    "home_configuration",
    "ideal_follower",
    "in_workspace",
    "leader_reading",
    "line_x_task",
    "line_y_task",
    "lwr4_dh_pose",
    "lwr4_mjcf",
    "make_follower_model",
    "mjx_follower",
    "mpc_cost",
    "mpc_plan",
    "mpc_rollout",
    "mpc_shift",
    "no_suggestion",
    "orientation_error",
    "pause_init",
    "posture_figure",
    "reach_place_task",
    "render_frames",
    "render_posture",
    "rest_path_twists",
    "resume_posture",
    "rotation_angle",
    "rotation_vector",
    "rula_series",
    "scene_mjcf",
    "scene_model",
    "scene_spec",
    "score_color",
    "simulate",
    "simulate_batch",
    "simulate_jit",
    "so3_exp",
    "step_scores",
    "table_height",
    "task_progress_init",
    "task_progress_update",
    "to_device_frame",
    "two_blocks_task",
    "watch_update",
    "workspace_bounds",
    "workspace_distance",
    "write_video",
]
