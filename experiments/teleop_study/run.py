"""Running the teleoperation study: every task, acceptance, suggestion method and posture source,
batched per (method, posture source) into one compiled program.

Tasks of different lengths are padded to a common goal count by repeating their last goal, so
the five tasks share one program; a task's completion time is when its own last goal was
reached (``TeleopRun.goal`` passing it), so the padding changes no number.
"""

from __future__ import annotations

import dataclasses
import time

import jax
import jax.numpy as jnp
import numpy as np
from tqdm import tqdm

import dula_jax as D
import kinematics as K
import teleop as T

from ..estimation_study.synthetic_motion import make_participants

ALPHAS = (0.0, 0.25, 0.5, 0.75, 1.0)
METHODS = ("cem", "gradient")
POSTURES = ("estimate", "true")
TASKS = ("reach_place", "line_x", "line_y", "circle", "blocks")


@dataclasses.dataclass(frozen=True)
class StudyConfig:
    """What the study runs. ``quick``: a smoke run of every piece in a few minutes."""

    tasks: tuple[str, ...] = TASKS
    alphas: tuple[float, ...] = ALPHAS
    methods: tuple[str, ...] = METHODS
    postures: tuple[str, ...] = POSTURES
    n_people: int = 2
    n_plans: int = 200  # 20 s at 10 Hz re-planning
    n_particles: int = 500
    cem_samples: int = 2000
    cem_iters: int = 10
    follower: str = "mjx"  # or "ideal": the tool exactly where commanded (tests)
    seed: int = 0

    @classmethod
    def quick(cls) -> StudyConfig:
        return cls(tasks=("reach_place",), alphas=(0.0, 0.75), postures=("estimate",),
                   n_people=1, n_plans=100, n_particles=300)


# Where each task's goals are centred in the follower's base frame: 0.58 m forward, 0.35 m up,
# the tool pointing down. Every task's range then stays between the LWR-4's folded limit (the
# wrist centre at least 0.395 m from the shoulder joint with the elbow at its 120 degree limit)
# and its stretched one (0.79 m).
FOLLOWER_TASK_CENTRE = np.array([0.58, 0.0, 0.35])


def make_tasks(names) -> tuple[T.FollowerTask, list[int], list[np.ndarray]]:
    """The tasks stacked along a leading axis (padded to the longest), and their goal counts.
    Each task starts where its goals are centred on ``FOLLOWER_TASK_CENTRE``."""
    build = {"reach_place": T.reach_place_task, "line_x": T.line_x_task,
             "line_y": T.line_y_task,
             "circle": lambda **kw: T.circle_task(repetitions=1, points_per_turn=12, **kw),
             "blocks": T.two_blocks_task}
    tasks, starts = [], []
    for n in names:
        offsets = np.vstack([np.asarray(build[n]().positions) - T.FOLLOWER_HOME_POSITION,
                             np.zeros(3)])
        start = FOLLOWER_TASK_CENTRE - 0.5 * (offsets.min(axis=0) + offsets.max(axis=0))
        tasks.append(build[n](start_position=start))
        starts.append(start)
    counts = [int(t.n_goals) for t in tasks]
    n = max(counts)

    def pad(a):
        a = np.asarray(a)
        return np.concatenate([a, np.repeat(a[-1:], n - len(a), axis=0)])

    padded = [T.FollowerTask(pad(t.positions), pad(t.rotations), t.position_tolerance,
                             t.rotation_tolerance, t.dwell_time) for t in tasks]
    # a pytree map stacks the leaves without the constructor's one-task shape check
    stacked = jax.tree.map(lambda *xs: np.stack([np.asarray(x, float) for x in xs]), *padded)
    return stacked, counts, starts


def workspace_centre(leader: T.LeaderConfig | None = None) -> np.ndarray:
    """The centre of the leader's workspace box in the chair frame (m), (3,)."""
    leader = T.LeaderConfig() if leader is None else leader
    yaw = float(leader.base_yaw)
    rz = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0],
                   [0.0, 0.0, 1.0]])
    centre = 0.5 * (np.asarray(leader.workspace_lower) + np.asarray(leader.workspace_upper))
    return np.asarray(leader.base_position) + rz @ centre


def start_grip(task_positions, n_goals: int, start, leader: T.LeaderConfig | None = None):
    """Where the hand starts so that the task's hand path (its goals' displacements from the
    follower's start ``start`` (3,), through the default 1:1 coupling) is centred in the
    leader's workspace."""
    offsets = np.asarray(task_positions)[:n_goals] - np.asarray(start)
    offsets = np.vstack([offsets, np.zeros(3)])  # the start itself
    return workspace_centre(leader) - 0.5 * (offsets.min(axis=0) + offsets.max(axis=0))


@jax.jit
def start_posture(q_pref, params, grip):
    """The person's posture with the grip at ``grip`` (3,), nearest their preferred posture
    ``q_pref`` (10,): damped least squares on the grip position, with the preferred posture
    pulled in along the Jacobian's null space, inside the joint limits (300 iterations)."""
    lo, hi = (jnp.asarray(b) for b in K.joint_limits(params))

    def body(_, q):
        jac = K.hand_jacobian(q, params)[:3]
        inv = jac.T @ jnp.linalg.inv(jac @ jac.T + 1e-4 * jnp.eye(3))
        null = jnp.eye(10) - inv @ jac
        step = inv @ (grip - K.grip_position(q, params)) + 0.1 * null @ (q_pref - q)
        return jnp.clip(q + step, lo, hi)

    return jax.lax.fori_loop(0, 300, body, jnp.clip(q_pref, lo, hi))


def suggestion_for(method: str, cfg: StudyConfig):
    if method == "cem":
        return T.cem_suggestion(cfg.cem_samples, cfg.cem_iters)
    if method == "gradient":
        return T.gradient_suggestion()
    raise ValueError(f"unknown suggestion method {method!r} (cem or gradient)")


def batch_inputs(people, tasks, counts, starts, follower, it, kp):
    """The per-run inputs of a batch whose run ``n`` is task ``it[n]`` by person ``kp[n]``:
    the people's ``HumanParams`` and the tasks stacked per run, the start postures and the
    follower's start joints, ``(params, task, q0, follower_start)``.

    Each person starts with the hand where the task's path fits the leader's workspace, in the
    posture nearest their own preferred one; the follower starts at rest at each task's start
    pose (its joints solved once per task)."""
    params = jax.tree.map(lambda *xs: jnp.stack(xs), *[p.params for p in people])
    params_b = jax.tree.map(lambda x: x[kp], params)
    task_b = jax.tree.map(lambda x: jnp.asarray(x)[it], tasks)
    q0 = jnp.stack([start_posture(jnp.asarray(people[k].q_pref), people[k].params,
                                  jnp.asarray(start_grip(tasks.positions[i], counts[i],
                                                         starts[i])))
                    for i, k in zip(it, kp, strict=True)])
    f_start = [follower.start_at(follower.model, starts[i], T.FOLLOWER_HOME_ROTATION)
               for i in range(len(counts))]
    f_start = jax.tree.map(lambda *xs: jnp.stack([jnp.asarray(x) for x in xs]), *f_start)
    f_start = jax.tree.map(lambda x: x[it], f_start)
    return params_b, task_b, q0, f_start


def make_follower(cfg: StudyConfig):
    if cfg.follower == "mjx":
        return T.mjx_follower()
    if cfg.follower == "ideal":
        return T.ideal_follower(T.FOLLOWER_HOME_POSITION, T.FOLLOWER_HOME_ROTATION)
    raise ValueError(f"unknown follower {cfg.follower!r} (mjx or ideal)")


def run_condition(cfg: StudyConfig, method: str, posture: str, follower, progress=None):
    """Every task x alpha x person for one (method, posture): the runs' summaries and the
    per-step series of the first person."""
    people = make_participants(seed=cfg.seed, n=max(cfg.n_people, 1))[:cfg.n_people]
    tasks, counts, starts = make_tasks(cfg.tasks)
    loop = T.LoopConfig(n_plans=cfg.n_plans, posture=posture, suggest=suggestion_for(method, cfg),
                        filter=T.default_filter(cfg.n_particles))
    n_t, n_a, n_p = len(cfg.tasks), len(cfg.alphas), len(people)
    grid = [(i, j, k) for i in range(n_t) for j in range(n_a) for k in range(n_p)]
    it, ja, kp = (np.array(c) for c in zip(*grid, strict=True))
    params_b, task_b, q0, f_start = batch_inputs(people, tasks, counts, starts, follower, it, kp)
    alpha = jnp.asarray(np.asarray(cfg.alphas)[ja])
    keys = jax.random.split(jax.random.key(cfg.seed), len(grid))

    t0 = time.perf_counter()
    runs = jax.block_until_ready(T.simulate_batch(keys, q0, params_b, task_b, alpha, follower,
                                                  loop, f_start))
    wall = time.perf_counter() - t0
    runs = jax.tree.map(np.asarray, runs)
    score = jax.jit(jax.vmap(lambda q, p: D.score_joints(q, p).grand, in_axes=(0, None)))
    rows = []
    for n, (i, j, k) in enumerate(grid):
        p = people[k]
        run = jax.tree.map(lambda x, n=n: x[n], runs)
        applied = np.asarray(score(run.q, p.params))
        suggested = np.asarray(score(run.q_star, p.params))
        done = T.completion_time(run, counts[i])
        until = np.asarray(run.t) <= (done if np.isfinite(done) else np.inf)
        rows.append(dict(
            task=cfg.tasks[i], alpha=float(cfg.alphas[j]), person=p.name, height=p.height,
            method=method, posture=posture, completion_time=done,
            goals_reached=int(min(np.max(run.goal), counts[i])), n_goals=counts[i],
            rula_applied_mean=float(np.mean(applied[until])),
            rula_suggested_mean=float(np.mean(suggested[until])),
            rula_applied_max=int(np.max(applied[until])),
            suggestion_feasible=float(np.mean(run.suggestion_feasible)),
            suggestion_shown=float(np.mean(run.suggestion_shown)),
            estimation_median_deg=float(np.degrees(np.median(np.abs(run.q_belief - run.q)))),
            tracking_mean_mm=float(1e3 * np.mean(np.linalg.norm(run.tool - run.command,
                                                                axis=1))),
            applied=applied, suggested=suggested, t=np.asarray(run.t), q=run.q,
            robot_q=run.robot_q, tool=run.tool, goals=np.asarray(tasks.positions[i])))
        if progress is not None:
            progress.update(1)
    return rows, wall


def study_info(cfg: StudyConfig) -> dict:
    """The settings the report states."""
    return dict(tasks=list(cfg.tasks), alphas=list(cfg.alphas), methods=list(cfg.methods),
                postures=list(cfg.postures), n_people=cfg.n_people,
                heights=[p.height for p in make_participants(seed=cfg.seed, n=max(
                    cfg.n_people, 1))[:cfg.n_people]],
                duration_s=cfg.n_plans * 0.1, control_hz=100.0, plan_hz=10.0,
                n_particles=cfg.n_particles, cem=f"{cfg.cem_samples} x {cfg.cem_iters}",
                follower={"mjx": "KUKA LWR-4 in MuJoCo MJX", "ideal": "ideal"}[cfg.follower])


def run_study(cfg: StudyConfig, on_condition=None):
    """All conditions, the estimate in the loop first; returns the rows, wall times per
    condition (s) and the settings. ``on_condition(rows, walls)`` is called after each
    (method, posture) batch with everything so far, so a long run keeps what it finished."""
    follower = make_follower(cfg)
    rows, walls = [], {}
    n = len(cfg.methods) * len(cfg.postures) * len(cfg.tasks) * len(cfg.alphas) * cfg.n_people
    with tqdm(total=n, desc="teleop runs", unit="run") as bar:
        for posture in cfg.postures:
            for method in cfg.methods:
                r, wall = run_condition(cfg, method, posture, follower, bar)
                rows += r
                walls[f"{method}/{posture}"] = wall
                if on_condition is not None:
                    on_condition(rows, walls)
    return rows, walls, study_info(cfg)




def suggestion_timing(cfg: StudyConfig, n: int = 20) -> dict:
    """Time per suggestion (ms, after compile) of each method on one person's postures."""
    import optimize as O

    p = make_participants(seed=cfg.seed, n=1)[0]
    params = p.params
    out = {}
    rng = np.random.default_rng(cfg.seed)
    qs = p.q_pref[None] + rng.normal(scale=0.1, size=(n, 10))
    for method in cfg.methods:
        fn = jax.jit(suggestion_for(method, cfg))
        times = []
        for i in range(n + 1):
            q = jnp.asarray(qs[i % n])
            target = O.PoseTarget(*K.hand_pose(q, params))
            t0 = time.perf_counter()
            jax.block_until_ready(fn(jax.random.key(i), q, params, target))
            if i:  # the first call compiles
                times.append(1e3 * (time.perf_counter() - t0))
        out[method] = times
    return out
