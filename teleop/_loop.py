"""The closed loop: a simulated person teleoperates the follower through the leader while the
ergonomic system, seeing only the leader, estimates the posture and suggests a better one.

One control period (``control_dt``, 100 Hz by default) is

1. the person moves: ``q += qdot dt`` with ``qdot`` the first velocity of the current MPC plan
   (the paper's Eq. 8, :func:`teleop.mpc_plan`), clipped into the joint limits;
2. the leader reads the grip's pose and twist (:func:`teleop.leader_reading`, with its noise);
3. the ergonomic system filters that reading (``estimation.filter_step``, the streaming
   particle filter; skipped in the ``"true"`` posture mode, the paper's setting);
4. the coupling turns the reading into the follower's command (:func:`teleop.follower_command`)
   and the follower tracks it for one period (``Follower.step``: MuJoCo MJX by default);
5. the current goal counts as reached once the tool is within its tolerance for the task's
   dwell time; then the next goal is the target.

Every ``steps_per_plan`` periods (10 Hz by default) the system suggests ``q*`` (Eq. 5 on its
belief, :mod:`teleop._suggest`) and the person re-plans toward the current goal with acceptance
``alpha``. With the estimate in the loop, the suggestion is shown only while the belief explains
the leader's reading (its grip pose within ``LoopConfig.belief_tolerance`` of it); a belief that
does not is a posture the person is not in, and the person then plans with acceptance 0.
The periods are an inner ``lax.scan`` inside an outer scan over plans, so one run is
one XLA program, and ``vmap`` over ``alpha``, people (``HumanParams``), seeds and tasks of equal
goal count batches it.

Two corrections beyond the suggestion, each off by default (``None``; the loop is then the
program it was, bit for bit):

- ``LoopConfig.reconfigure`` (:class:`teleop.PauseConfig`, ``teleop._pause``): interface
  reconfiguration, the paper's Eq. 7 online. The system scores its belief by exact RULA each
  control period; held high risk pauses the task at the next plan period (the clutch pressed,
  the follower holding, the task's progress frozen), the person moves to the resume posture
  (Eq. 7 on the rest of the task), and the clutch re-engages, re-indexed, when the belief is
  there. ``TeleopRun.engaged`` and ``n_pauses`` record it; the pauses take time on the clock.
- ``LoopConfig.correction`` (:class:`teleop.CorrectionConfig`, ``teleop._correction``): the
  system chooses the coupling's scale and offset for the rest of the task at the start and at
  each reached goal; the scale is applied by re-indexing, the offset by a bounded-rate drift
  of the leader reference. ``TeleopRun.scale`` and ``n_corrections`` record it.

Their solvers run inside the scan only at the plan periods that need them (a one-trip
``lax.while_loop``, which under ``vmap`` runs when some run of the batch needs it); their counts
(``max_pauses``, ``max_corrections``) are traced, so runs with and without either share one
compiled program.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike
from jaxtyping import Array

import dula_jax as D
import estimation as E
import kinematics as K
import optimize as O
from estimation._xla import no_fusion_emitters
from kinematics._checks import check_count, check_number

from ._correction import CorrectionConfig, choose_correction, drift_step
from ._coupling import (
    CouplingConfig,
    CouplingState,
    coupling_engage,
    coupling_init,
    coupling_update,
    follower_command,
    follower_pose_command,
)
from ._follower_api import Follower
from ._human import HumanMPCConfig, mpc_plan, mpc_shift
from ._leader import LeaderConfig, leader_reading
from ._pause import (
    PauseConfig,
    PauseState,
    pause_init,
    resume_posture,
    should_pause,
    should_resume,
    watch_update,
)
from ._rest_path import rest_path_twists
from ._suggest import Suggestion, no_suggestion
from ._task import (
    FollowerTask,
    current_goal,
    goal_error,
    task_progress_init,
    task_progress_update,
)

__all__ = [
    "LoopConfig", "TeleopRun", "default_filter", "simulate", "simulate_batch", "simulate_jit",
]

_static = dict(static=True)


def default_filter(n_particles: int = 1000) -> E.ParticleFilterConfig:
    """The streaming filter of the loop: ``estimation.WORKING_POSTURE_FILTER`` locked on the
    first reading, ``n_particles`` particles (1000 keep a 100 Hz step within a few ms), without
    its reported-spread floor (``spread=None``): the loop acts on the posterior mean, which the
    floor leaves unchanged (it costs 1-4% of a step where the cloud is narrower than it, and a
    10 x 10 covariance where not: 5,000 particles, ``bench_pf --floor``). ``TeleopRun.q_std`` is
    then the cloud's own spread."""
    return dataclasses.replace(E.WORKING_POSTURE_FILTER, n_particles=n_particles,
                               lock_on=E.LockOn(start=E.WORKING_POSTURE), spread=None)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class LoopConfig:
    """Settings of :func:`simulate`. Counts, modes and callables are static; numbers traced.

    Attributes:
        n_plans: number of plan periods simulated (static); the run lasts
            ``n_plans * steps_per_plan * control_dt`` seconds.
        steps_per_plan: control periods per re-plan and suggestion (static); 10 at 100 Hz is
            the paper's 10 Hz.
        control_dt: control period (s), > 0.
        posture: what the ergonomic system believes the posture is (static): ``"estimate"``
            (the particle filter on the leader's readings, as a deployed system) or ``"true"``
            (the simulated person's posture, the paper's setting).
        suggest: the suggestion strategy ``suggest(key, q, params, target) -> Suggestion``
            (static; :func:`teleop.gradient_suggestion`, :func:`teleop.cem_suggestion`,
            :func:`teleop.no_suggestion` or a user's own).
        filter: the particle filter's configuration (used with ``posture="estimate"``).
        mpc: the simulated person's MPC.
        coupling: scale and frames of the leader-follower coupling.
        leader: the leader device (workspace, sensing noise).
        position_scale, rotation_scale, epsilon: the suggestion's ``optimize.PoseTarget``
            tolerance around the leader's reading (m, rad, ()).
        belief_tolerance: with ``posture="estimate"``, a suggestion is shown only at plan
            periods where the belief explains the leader's reading: its grip pose within
            ``belief_tolerance * epsilon`` of the reading in the target's weighted squared
            error (``optimize.pose_error``; 1 is the suggestion's own tolerance, 1 cm alone or
            0.1 rad alone by default). Beyond it the filter has lost the posture, and the
            person plans with acceptance 0 (``TeleopRun.suggestion_shown`` False). Default 4
            (2 cm alone, 0.2 rad alone); ``inf`` shows every suggestion. Unused with the true
            posture, which explains the reading by construction.
        reconfigure: interface reconfiguration (the paper's Eq. 7, :class:`teleop.PauseConfig`):
            clutch on held high risk, move to a resume posture, re-engage; None (default) for
            none, the paper's comparison. None and a config are different programs.
        correction: the automatic coupling correction (:class:`teleop.CorrectionConfig`): the
            system chooses the coupling's scale and offset for the rest of the task; None
            (default) for none.
    """

    n_plans: int = dataclasses.field(default=200, metadata=_static)
    steps_per_plan: int = dataclasses.field(default=10, metadata=_static)
    control_dt: float | Array = 0.01
    posture: str = dataclasses.field(default="estimate", metadata=_static)
    suggest: Callable = dataclasses.field(default=no_suggestion, metadata=_static)
    filter: E.ParticleFilterConfig = dataclasses.field(default_factory=default_filter)
    mpc: HumanMPCConfig = dataclasses.field(default_factory=HumanMPCConfig)
    coupling: CouplingConfig = dataclasses.field(default_factory=CouplingConfig)
    leader: LeaderConfig = dataclasses.field(default_factory=LeaderConfig)
    position_scale: float | Array = 0.01
    rotation_scale: float | Array = 0.1
    epsilon: float | Array = 1.0
    belief_tolerance: float | Array = 4.0
    reconfigure: PauseConfig | None = None
    correction: CorrectionConfig | None = None

    def __post_init__(self):
        check_count("LoopConfig", "n_plans", self.n_plans)
        if self.reconfigure is not None and not isinstance(self.reconfigure, PauseConfig):
            raise TypeError(f"LoopConfig.reconfigure must be a PauseConfig or None, got "
                            f"{self.reconfigure!r}")
        if self.correction is not None and not isinstance(self.correction, CorrectionConfig):
            raise TypeError(f"LoopConfig.correction must be a CorrectionConfig or None, got "
                            f"{self.correction!r}")
        check_count("LoopConfig", "steps_per_plan", self.steps_per_plan)
        for name in ("control_dt", "position_scale", "rotation_scale", "epsilon"):
            check_number("LoopConfig", name, getattr(self, name))
        check_number("LoopConfig", "belief_tolerance", self.belief_tolerance, allow_inf=True)
        if self.posture not in ("estimate", "true"):
            raise ValueError(f"LoopConfig.posture must be 'estimate' or 'true', "
                             f"got {self.posture!r}")
        if not callable(self.suggest):
            raise TypeError(f"LoopConfig.suggest must be callable, got {self.suggest!r}")

    @property
    def duration(self) -> float:
        """Simulated time of one run (s)."""
        return self.n_plans * self.steps_per_plan * float(self.control_dt)


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class TeleopRun:
    """One simulated run. ``n_steps = n_plans * steps_per_plan`` control periods.

    Attributes:
        t: time at the end of each period (s), (n_steps,).
        q: the person's posture, (n_steps, 10).
        q_belief: what the ergonomic system believed (the filter's mean, or ``q``), (n_steps, 10).
        q_std: the filter's posterior spread per joint, (n_steps, 10) (zeros with the truth).
        q_star: the suggestion in force during each period, (n_steps, 10).
        suggestion_feasible: the suggestion kept the pose within tolerance, (n_steps,).
        suggestion_shown: the suggestion was shown to the person (the belief explained the
            reading, ``LoopConfig.belief_tolerance``), (n_steps,) bool; always True with the
            true posture.
        grip: the grip (leader handle) position, (n_steps, 3).
        tool: the follower's tool position, (n_steps, 3).
        command: the follower's commanded tool position, (n_steps, 3).
        command_rotation: the commanded tool rotation, (n_steps, 3, 3).
        goal: index of the current goal (``n_goals`` once all are reached), (n_steps,) int32.
        goal_position_error, goal_rotation_error: distance of the tool to the current goal
            (m, rad), (n_steps,).
        robot_q: the follower's joints, (n_steps, n_robot_joints).
        engaged: the clutch is released (the follower follows the leader), (n_steps,) bool;
            always True without ``LoopConfig.reconfigure``.
        n_pauses: reconfiguration pauses begun so far, (n_steps,) int32.
        q_resume: the resume posture of the last pause (NaN before the first), (n_steps, 10).
        scale: the coupling's scale in force, (n_steps, 3).
        n_corrections: coupling corrections applied so far, (n_steps,) int32.
    """

    t: ArrayLike
    q: ArrayLike
    q_belief: ArrayLike
    q_std: ArrayLike
    q_star: ArrayLike
    suggestion_feasible: ArrayLike
    suggestion_shown: ArrayLike
    grip: ArrayLike
    tool: ArrayLike
    command: ArrayLike
    command_rotation: ArrayLike
    goal: ArrayLike
    goal_position_error: ArrayLike
    goal_rotation_error: ArrayLike
    robot_q: ArrayLike
    engaged: ArrayLike
    n_pauses: ArrayLike
    q_resume: ArrayLike
    scale: ArrayLike
    n_corrections: ArrayLike


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class _Corrections:
    """What the loop carries for the reconfiguration and the coupling correction.

    Attributes:
        coupling: the clutch and references, now changing (``CouplingState``).
        scale: the coupling's scale in force, (3,).
        drift: the offset still to drift into the leader reference (m, chair frame), (3,).
        pause: the watch and the pause (``PauseState``), None without reconfiguration.
        n_corrections: corrections applied, () int32.
        last_goal: the goal at the last correction attempt (-1 before the first), () int32.
    """

    coupling: CouplingState
    scale: Array
    drift: Array
    pause: PauseState | None
    n_corrections: Array
    last_goal: Array


def _when(pred, fn, default):
    """``fn()`` where ``pred`` (a boolean ()), else ``default`` (the same pytree structure).

    A ``lax.while_loop`` of at most one trip rather than ``lax.cond``: under ``vmap`` a
    ``cond`` on a batched predicate computes both branches for every element at every call,
    where the loop runs ``fn`` only at the calls where some element of the batch needs it.
    """
    def body(carry):
        out = fn()
        return jnp.zeros((), bool), jax.tree.map(lambda a, d: a.astype(d.dtype), out, default)

    return jax.lax.while_loop(lambda c: c[0], body, (jnp.asarray(pred, bool), default))[1]


def _pick(flag, a, b):
    return jax.tree.map(lambda x, y: jnp.where(flag, x, y), a, b)


def _twist(q, qdot, params):
    v, w = K.hand_velocity(q, qdot, params)
    return jnp.concatenate([v, w])


def simulate(
    key: Array,
    q0,
    params: K.HumanParams,
    task: FollowerTask,
    alpha,
    follower: Follower,
    config: LoopConfig | None = None,
    follower_start=None,
) -> TeleopRun:
    """Simulate one teleoperation run (module docstring). Jit-able (``config`` and
    ``follower`` carry their static parts); vmap over ``key``, ``q0``, ``params``, ``alpha``.

    Args:
        key: PRNG key (sensing noise, the filter, stochastic suggestions).
        q0: the person's posture at the start, (10,) rad.
        params: the person (``HumanParams``; None for the default person).
        task: the follower's goals (:class:`teleop.FollowerTask`), world frame.
        alpha: acceptance of the suggestion in [0, 1], (); a concrete value outside it (or
            a non-finite ``q0``) raises ``ValueError`` naming it.
        follower: the follower robot (:func:`teleop.mjx_follower`, :func:`teleop.ideal_follower`).
        config: :class:`LoopConfig`; None for the defaults.
        follower_start: where the follower starts, ``follower.start_at(model, position,
            rotation)`` of the task's start pose (joints of the robot); None for its home.

    Returns:
        :class:`TeleopRun`.
    """
    config = LoopConfig() if config is None else config
    _check_rates(config)
    _check_start(q0, alpha, batched=False)
    params = K.default_params() if params is None else params
    q0 = jnp.asarray(q0)
    if q0.shape != (K.N_JOINTS,):
        raise ValueError(f"simulate: q0 must have shape ({K.N_JOINTS},), got {q0.shape}")
    dt = jnp.asarray(config.control_dt, q0.dtype)
    lo, hi = (jnp.asarray(b, q0.dtype) for b in K.joint_limits())
    q0 = jnp.clip(q0, lo, hi)
    alpha = jnp.asarray(alpha, q0.dtype)
    k_read, k_filter, k_suggest = jax.random.split(key, 3)
    estimate = config.posture == "estimate"

    def read(q, qdot, step):
        pos, rot = K.hand_pose(q, params)
        return leader_reading(jax.random.fold_in(k_read, step), pos, rot,
                              _twist(q, qdot, params), config.leader)

    def observation(reading):
        pos, rot, tw = reading
        return E.GripObservation(pos, rot, tw[:3], tw[3:], dt)

    fstate = follower.init(follower.model, follower_start)
    tool0 = follower.tool_pose(follower.model, fstate)
    reading0 = read(q0, jnp.zeros_like(q0), 0)
    coupling = coupling_init(reading0[0], reading0[1], tool0[0], tool0[1])
    if estimate:
        filt = E.filter_init(k_filter, observation(reading0), params, config.filter)
        filt, out = E.filter_step(filt, observation(reading0), params, config.filter)
        belief, spread = out.mean, out.std
    else:
        filt, belief, spread = None, q0, jnp.zeros_like(q0)
    plan0 = jnp.zeros((config.mpc.horizon, K.N_JOINTS), q0.dtype)
    reconf, corr = config.reconfigure, config.correction
    # Without either correction the program is the loop as it was: the coupling is a constant
    # of the run and nothing below the ``ext is None`` branches is traced.
    scale0 = jnp.broadcast_to(jnp.asarray(config.coupling.scale, q0.dtype), (3,))
    if reconf is None and corr is None:
        ext0 = None
    else:
        ext0 = _Corrections(coupling=coupling, scale=scale0, drift=jnp.zeros(3, q0.dtype),
                            pause=None if reconf is None else pause_init(q0.dtype),
                            n_corrections=jnp.zeros((), jnp.int32),
                            last_goal=jnp.full((), -1, jnp.int32))
    # New streams folded from the run's key, so the three split above are unchanged.
    k_pause, k_correct = jax.random.fold_in(key, 7001), jax.random.fold_in(key, 7002)

    def mapping(ext):
        """The coupling state and config in force."""
        if ext is None:
            return coupling, config.coupling
        return ext.coupling, CouplingConfig(scale=ext.scale,
                                            leader_to_follower=config.coupling.leader_to_follower)

    def extra_record(ext):
        if ext is None:
            return dict(engaged=jnp.asarray(True), n_pauses=jnp.zeros((), jnp.int32),
                        q_resume=jnp.full((K.N_JOINTS,), jnp.nan, q0.dtype), scale=scale0,
                        n_corrections=jnp.zeros((), jnp.int32))
        return dict(engaged=ext.coupling.engaged,
                    n_pauses=(jnp.zeros((), jnp.int32) if ext.pause is None
                              else ext.pause.n_pauses),
                    q_resume=(jnp.full((K.N_JOINTS,), jnp.nan, q0.dtype) if ext.pause is None
                              else ext.pause.q_resume),
                    scale=ext.scale, n_corrections=ext.n_corrections)

    def control(carry, inputs):
        step, qdot = inputs
        q, fstate, progress, filt, belief, spread, q_star, feasible, shown, _, ext = carry
        q = jnp.clip(q + qdot * dt, lo, hi)
        reading = read(q, qdot, step)
        if estimate:
            filt, out = E.filter_step(filt, observation(reading), params, config.filter)
            belief, spread = out.mean, out.std
        else:
            belief = q
        if ext is not None and corr is not None:
            # The offset drifts into the leader reference while engaged (teleop._correction).
            delta, left = drift_step(ext.drift, dt, corr.drift_speed)
            on = ext.coupling.engaged
            delta = jnp.where(on, delta, 0.0)
            ext = dataclasses.replace(
                ext, drift=jnp.where(on, left, ext.drift),
                coupling=dataclasses.replace(
                    ext.coupling, leader_position=ext.coupling.leader_position + delta))
        cstate, cconfig = mapping(ext)
        cmd = follower_command(cstate, *reading, cconfig)
        fstate = follower.step(follower.model, fstate, *cmd)
        tool = follower.tool_pose(follower.model, fstate)
        e_pos, e_rot = goal_error(task, progress.goal, *tool)
        moved = task_progress_update(task, progress, *tool, dt)
        if ext is not None and reconf is not None:
            # Paused, the task's progress and dwell stand still; the watch scores the belief.
            progress = _pick(cstate.engaged, moved, progress)
            grand = D.score_joints(belief, params, reconf.solver.task, reconf.solver.rula).grand
            ext = dataclasses.replace(ext, pause=watch_update(ext.pause, grand, cstate.engaged,
                                                              dt, reconf))
        else:
            progress = moved
        record = dict(t=step * dt, q=q, q_belief=belief, q_std=spread, q_star=q_star,
                      suggestion_feasible=feasible, suggestion_shown=shown,
                      grip=reading[0], tool=tool[0],
                      command=cmd[0], command_rotation=cmd[1],
                      goal=progress.goal + progress.done,
                      goal_position_error=e_pos, goal_rotation_error=e_rot,
                      robot_q=follower.joints(follower.model, fstate), **extra_record(ext))
        carry = (q, fstate, progress, filt, belief, spread, q_star, feasible, shown, reading,
                 ext)
        return carry, record

    def decide(ext, k, belief, progress, reading):
        """The plan period's reconfiguration and coupling-correction decisions."""
        cstate, cconfig = mapping(ext)
        goal = progress.goal + progress.done.astype(jnp.int32)
        if reconf is not None:
            ps = ext.pause
            resume = should_resume(ps, belief, reconf)
            # Re-engage at the leader's reading and the held command: no jump in the command.
            cstate = coupling_update(cstate, cstate.engaged | resume, reading[0], reading[1],
                                     cstate.hold_position, cstate.hold_rotation)
            ps = dataclasses.replace(ps, paused=ps.paused & ~resume,
                                     high_s=jnp.where(resume, 0.0, ps.high_s))
            attempt = should_pause(ps, cstate.engaged, progress.done, dt, reconf)
            cmd_p, cmd_r = follower_pose_command(cstate, reading[0], reading[1], cconfig)

            def solve():
                tw, dt_rest, _ = rest_path_twists(task, goal, cmd_p, cmd_r, cconfig, reconf.path)
                q_res, improved, _ = resume_posture(jax.random.fold_in(k_pause, k), belief,
                                                    params, tw, dt_rest, config.leader, reconf)
                return q_res, improved

            q_res, improved = _when(attempt, solve, (belief, jnp.asarray(False)))
            keep = attempt & improved
            # Pressing the clutch holds the command where it is.
            cstate = coupling_update(cstate, cstate.engaged & ~keep, reading[0], reading[1],
                                     cmd_p, cmd_r)
            ps = dataclasses.replace(
                ps, since_attempt_s=jnp.where(attempt, 0.0, ps.since_attempt_s),
                n_pauses=ps.n_pauses + keep.astype(jnp.int32), paused=ps.paused | keep,
                pause_s=jnp.where(keep, 0.0, ps.pause_s),
                q_resume=jnp.where(keep, q_res, ps.q_resume))
            ext = dataclasses.replace(ext, coupling=cstate, pause=ps)
        if corr is not None:
            cmd_p, cmd_r = follower_pose_command(cstate, reading[0], reading[1], cconfig)
            attempt = (cstate.engaged & ~progress.done & (progress.goal != ext.last_goal)
                       & (ext.n_corrections < corr.max_corrections))

            def choose():
                res = choose_correction(jax.random.fold_in(k_correct, k), belief, params, task,
                                        goal, cmd_p, cmd_r, cconfig, config.leader, corr)
                return res.scale, res.offset, res.improved

            scale, offset, improved = _when(attempt, choose, (ext.scale, jnp.zeros_like(
                ext.drift), jnp.asarray(False)))
            apply = attempt & improved
            # The new scale from the current reading and command on: no jump in the command.
            indexed = coupling_engage(cstate, reading[0], reading[1], cmd_p, cmd_r)
            ext = dataclasses.replace(
                ext, coupling=_pick(apply, indexed, cstate),
                scale=jnp.where(apply, scale, ext.scale),
                drift=jnp.where(apply, offset, ext.drift),
                n_corrections=ext.n_corrections + apply.astype(jnp.int32),
                last_goal=jnp.where(attempt, progress.goal, ext.last_goal).astype(jnp.int32))
        return ext

    def plan_period(carry, k):
        q, plan, fstate, progress, filt, belief, spread, reading, ext = carry
        target = O.PoseTarget(reading[0], reading[1], config.position_scale,
                              config.rotation_scale, config.epsilon)
        sug: Suggestion = config.suggest(jax.random.fold_in(k_suggest, k), belief, params,
                                         target)
        tool = follower.tool_pose(follower.model, fstate)
        if ext is not None:
            ext = decide(ext, k, belief, progress, reading)
        cstate, cconfig = mapping(ext)
        cmd = follower_command(cstate, *reading, cconfig)
        goal_p, goal_r = current_goal(task, progress)
        q_star, accept = sug.q, alpha
        shown = jnp.asarray(True)
        if estimate:
            # A belief that does not reproduce the reading is a posture the person is not in
            # (the filter lost them, e.g. in a fast turn): a suggestion built on it pulls the
            # person toward that posture, against the goal. Show nothing then.
            shown = (O.pose_error(belief, params, target)
                     <= config.belief_tolerance * config.epsilon)
            accept = jnp.where(shown, alpha, jnp.zeros_like(alpha))
        if ext is not None and reconf is not None:
            # Paused, the person moves to the resume posture; the follower term is constant.
            q_star = jnp.where(ext.pause.paused, ext.pause.q_resume, sug.q)
            accept = jnp.where(ext.pause.paused, jnp.ones_like(alpha), accept)
        plan = mpc_plan(q, mpc_shift(plan, config.mpc.replan_steps), params, cstate,
                        cconfig, goal_p, goal_r, q_star, accept, config.mpc,
                        follower_bias=tool[0] - cmd[0], leader=config.leader)
        steps = k * config.steps_per_plan + 1 + jnp.arange(config.steps_per_plan)
        # The plan's velocity in force at each control period (the MPC's own step is longer).
        index = jnp.minimum(jnp.floor(jnp.arange(config.steps_per_plan) * dt
                                      / config.mpc.dt + 1e-9).astype(jnp.int32),
                            config.mpc.horizon - 1)
        inner = (q, fstate, progress, filt, belief, spread, sug.q, sug.feasible, shown, reading,
                 ext)
        inner, record = jax.lax.scan(control, inner, (steps, plan[index]))
        q, fstate, progress, filt, belief, spread, _, _, _, reading, ext = inner
        return (q, plan, fstate, progress, filt, belief, spread, reading, ext), record

    carry = (q0, plan0, fstate, task_progress_init(q0.dtype), filt, belief, spread, reading0,
             ext0)
    _, record = jax.lax.scan(plan_period, carry, jnp.arange(config.n_plans))
    n_steps = config.n_plans * config.steps_per_plan
    record = jax.tree.map(lambda x: x.reshape((n_steps, *x.shape[2:])), record)
    return TeleopRun(**record)


def _concrete(value):
    """``value`` as a NumPy array when it is concrete (not a tracer), else None."""
    if isinstance(value, jax.core.Tracer):
        return None
    try:
        return np.asarray(value, np.float64)
    except (TypeError, ValueError, jax.errors.ConcretizationTypeError):
        return None


def _check_start(q0, alpha, batched: bool) -> None:
    """A concrete ``q0`` must be finite and a concrete ``alpha`` a number in [0, 1] (a NaN
    posture would otherwise run silently to NaN everywhere); traced values pass."""
    name = "simulate_batch" if batched else "simulate"
    q = _concrete(q0)
    if q is not None and q.size and not np.all(np.isfinite(q)):
        bad = np.argwhere(~np.isfinite(q))[0].tolist()
        raise ValueError(f"{name}: q0 must be finite, got {q[tuple(bad)]} at index {bad}")
    a = _concrete(alpha)
    if a is not None and not np.all(np.isfinite(a) & (a >= 0.0) & (a <= 1.0)):
        raise ValueError(f"{name}: alpha must be a finite number in [0, 1], got "
                         f"{alpha if a.ndim == 0 else a.tolist()}")


def _check_rates(config: LoopConfig) -> None:
    """The plan period must be the MPC's ``replan_steps`` of its own ``dt`` (when concrete)."""
    try:
        period = config.steps_per_plan * float(config.control_dt)
        mpc = config.mpc.replan_steps * float(config.mpc.dt)
    except (TypeError, jax.errors.ConcretizationTypeError):
        return  # traced: the caller's responsibility
    if abs(period - mpc) > 1e-9 * max(period, mpc):
        raise ValueError(
            f"LoopConfig: a plan period of steps_per_plan * control_dt = {period:g} s must equal "
            f"the MPC's replan_steps * dt = {mpc:g} s (HumanMPCConfig)")


# -- summaries -------------------------------------------------------------------------------


def completion_time(run: TeleopRun, n_goals: int) -> float:
    """Time at which the last goal was reached (s), NaN if the run ended first."""
    goal = np.asarray(run.goal)
    done = np.flatnonzero(goal >= n_goals)
    return float(np.asarray(run.t)[done[0]]) if done.size else float("nan")


def rula_series(q, params, task: D.TaskParams | None = None) -> np.ndarray:
    """Exact RULA grand score of each posture of ``q`` (n_steps, 10), int."""
    return np.asarray(D.score_joints(jnp.asarray(q), params, task).grand)


def _batched(key, q0, params, task, alpha, follower, config, follower_start):
    return jax.vmap(simulate, in_axes=(0, 0, 0, 0, 0, None, None, 0))(
        key, q0, params, task, alpha, follower, config, follower_start)


# MJX's kernels run over a hundredfold slower under the CPU fusion emitters of jaxlib < 0.11, and
# the lock-on IK compiles faster without them (estimation._xla): a whole-program option.
_simulate_jit = jax.jit(simulate, compiler_options=no_fusion_emitters())
_simulate_batch = jax.jit(_batched, compiler_options=no_fusion_emitters())


def simulate_jit(key, q0, params, task, alpha, follower, config=None,
                 follower_start=None) -> TeleopRun:
    """:func:`simulate` compiled as one program with the CPU options MJX needs (the same
    arguments; a new ``config`` or ``follower`` structure compiles again)."""
    config = LoopConfig() if config is None else config
    _check_rates(config)
    _check_start(q0, alpha, batched=False)
    return _simulate_jit(key, q0, params, task, alpha, follower, config, follower_start)


def simulate_batch(key, q0, params, task, alpha, follower, config=None,
                   follower_start=None) -> TeleopRun:
    """A batch of runs in one program: :func:`simulate` vmapped over ``key`` (n,), ``q0``
    (n, 10), ``params`` (leaves with a leading n), ``task`` (leaves with a leading n) and
    ``alpha`` (n,), and ``follower_start`` (leaves with a leading n, or None), with one
    ``follower`` and ``config``. Returns a :class:`TeleopRun` whose every field has a leading
    n. ``config``'s numbers are traced: a batch with other numbers (e.g. ``max_pauses`` 0 or
    3) reuses the program."""
    config = LoopConfig() if config is None else config
    _check_rates(config)
    _check_start(q0, alpha, batched=True)
    return _simulate_batch(key, q0, params, task, alpha, follower, config, follower_start)
