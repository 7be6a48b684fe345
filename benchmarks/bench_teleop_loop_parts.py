"""Where one scenario of the closed teleoperation loop spends its time, piece by piece.

Each piece of ``teleop.simulate``'s step is compiled on its own, as a ``lax.scan`` over as many
calls as one simulated second makes (100 control periods, 10 plan periods), each call fed the
previous one's result so that XLA cannot hoist it out of the loop, under the CPU options of the
loop (``estimation._xla.no_fusion_emitters``), in float64 as the loop runs:

- the streaming particle filter's step (``estimation.filter_step``, 100 Hz),
- the MJX follower's control step (``Follower.step``, 10 physics substeps, 100 Hz) and its
  tool pose (``Follower.tool_pose``, read after each step); the model is closed over, a
  constant of this program (``teleop.simulate_jit`` takes it as an input),
- the leader reading and the coupling's command (100 Hz),
- the person's MPC re-plan (``teleop.mpc_plan``, 10 Hz),
- the gradient suggestion and the CEM suggestion (10 Hz).

Printed: compile time, milliseconds per call and milliseconds per simulated second of each, and
their sum beside one second of the whole loop (``benchmarks/bench_teleop_loop.py`` measures
that); what the sum misses is the loop's own overhead (the scans' bookkeeping, the records).

``python benchmarks/bench_teleop_loop_parts.py [--particles N] [--parts filter,follower,...]``
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

import jax
import jax.numpy as jnp

import estimation as E
import kinematics as K
import optimize as O
import teleop as T
from estimation._xla import no_fusion_emitters
from experiments.common.cache import use_compilation_cache


def _uptime() -> str:
    return subprocess.run(["uptime"], capture_output=True, text=True, check=False).stdout.strip()


def _timed(fn, *args, repeats=3):
    """(compile s, best run s) of the jitted ``fn(*args)``."""
    t0 = time.perf_counter()
    jax.block_until_ready(fn(*args))
    first = time.perf_counter() - t0
    best = float("inf")
    for _ in range(repeats):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        best = min(best, time.perf_counter() - t0)
    return first - best, best


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="bench_teleop_loop_parts")
    ap.add_argument("--particles", type=int, default=1000)
    ap.add_argument("--parts", default="filter,follower,reading,mpc,gradient,cem")
    args = ap.parse_args(argv)
    jax.config.update("jax_enable_x64", True)
    use_compilation_cache()
    jit = lambda f: jax.jit(f, compiler_options=no_fusion_emitters())  # noqa: E731

    params = K.params_from_height(1.71)
    follower = T.mjx_follower()
    cfg = T.LoopConfig(filter=T.default_filter(args.particles))
    q0 = jnp.asarray(E.WORKING_POSTURE)
    dt = jnp.asarray(cfg.control_dt)
    pos0, rot0 = K.hand_pose(q0, params)
    fstate0 = follower.init(follower.model, None)
    tool0 = follower.tool_pose(follower.model, fstate0)
    coupling = T.coupling_init(pos0, rot0, tool0[0], tool0[1])
    # A hand moving 5 cm/s along y: the readings change from call to call.
    wobble = jnp.array([0.0, 0.05, 0.0])
    n_fast, n_slow = 100, 10  # calls per simulated second at 100 Hz and 10 Hz

    def obs(i):
        return E.GripObservation(pos0 + wobble * i * dt, rot0, wobble, jnp.zeros(3), dt)

    def filter_part():
        s0 = E.filter_init(jax.random.key(0), obs(0), params, cfg.filter)

        @jit
        def run(s):
            def body(s, i):
                s, out = E.filter_step(s, obs(i), params, cfg.filter)
                return s, out.mean
            return jax.lax.scan(body, s, jnp.arange(n_fast))[1]
        return run, (s0,), n_fast

    def follower_part():
        @jit
        def run(fs):
            def body(fs, i):
                p = tool0[0] + wobble * i * dt
                fs = follower.step(follower.model, fs, p, tool0[1], jnp.zeros(6))
                return fs, follower.tool_pose(follower.model, fs)[0]
            return jax.lax.scan(body, fs, jnp.arange(n_fast))[1]
        return run, (fstate0,), n_fast

    def reading_part():
        @jit
        def run(q):
            def body(q, i):
                qdot = jnp.full((10,), 0.01)
                q = q + qdot * dt
                p, r = K.hand_pose(q, params)
                v, w = K.hand_velocity(q, qdot, params)
                rd = T.leader_reading(jax.random.key(i), p, r, jnp.concatenate([v, w]),
                                      cfg.leader)
                cmd = T.follower_command(coupling, *rd, cfg.coupling)
                return q, cmd[0]
            return jax.lax.scan(body, q, jnp.arange(n_fast))[1]
        return run, (q0,), n_fast

    goal_p, goal_r = tool0[0] + jnp.array([0.05, 0.05, -0.05]), tool0[1]

    def mpc_part():
        @jit
        def run(q):
            def body(carry, i):
                q, plan = carry
                plan = T.mpc_plan(q, T.mpc_shift(plan, cfg.mpc.replan_steps), params,
                                  coupling, cfg.coupling, goal_p, goal_r, q0, 0.75, cfg.mpc,
                                  follower_bias=jnp.zeros(3), leader=cfg.leader)
                q = q + cfg.mpc.replan_period * plan[0]
                return (q, plan), plan[0]
            plan0 = jnp.zeros((cfg.mpc.horizon, K.N_JOINTS))
            return jax.lax.scan(body, (q, plan0), jnp.arange(n_slow))[1]
        return run, (q0,), n_slow

    def suggestion_part(suggest):
        def build():
            @jit
            def run(q):
                def body(q, i):
                    target = O.PoseTarget(pos0 + wobble * i * 0.1, rot0, cfg.position_scale,
                                          cfg.rotation_scale, cfg.epsilon)
                    sug = suggest(jax.random.key(i), q, params, target)
                    # the next call starts near, not at, this one's answer
                    return 0.5 * (q + sug.q), sug.q
                return jax.lax.scan(body, q, jnp.arange(n_slow))[1]
            return run, (q0,), n_slow
        return build

    parts = {"filter": ("particle filter step (100 Hz)", filter_part),
             "follower": ("MJX follower step + tool pose (100 Hz)", follower_part),
             "reading": ("leader reading + coupling (100 Hz)", reading_part),
             "mpc": ("person's MPC re-plan (10 Hz)", mpc_part),
             "gradient": ("gradient suggestion (10 Hz)", suggestion_part(T.gradient_suggestion())),
             "cem": ("CEM suggestion, 2000 x 10 (10 Hz)", suggestion_part(T.cem_suggestion()))}
    print(f"bench_teleop_loop_parts: {args.particles} particles, float64; "
          f"{jax.devices()[0].device_kind}\nuptime: {_uptime()}")
    print(f"{'piece':44s} {'compile s':>9s} {'ms/call':>8s} {'ms per sim s':>12s}", flush=True)
    total = 0.0
    for name in filter(None, args.parts.split(",")):
        label, build = parts[name]
        run, inputs, calls = build()
        compile_s, run_s = _timed(run, *inputs)
        total += 1e3 * run_s if name not in ("gradient", "cem") else 0.0
        print(f"{label:44s} {compile_s:9.1f} {1e3 * run_s / calls:8.2f} {1e3 * run_s:12.1f}",
              flush=True)
    print(f"sum without a suggestion: {total:.1f} ms per simulated second\nuptime: {_uptime()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
