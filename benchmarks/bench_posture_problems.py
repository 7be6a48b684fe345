"""Initial postural optimisation (Eq. 6) on a 10 s task at 100 Hz: solve time after compile.

The task: a simulated participant of the synthetic estimation study (seed 0, the first person,
the circle task, 1000 steps at 100 Hz); the twists are the chain's twists of the simulated
postures. Prints, best of a few runs after one compile, the seconds of

- the baseline: one replay of the task (``optimize.replay``, jitted), and the same replay as a
  naive Python loop over a jitted step;
- ``optimize.optimize_initial_posture`` (L-BFGS through the replay on DULA): with the zoom line
  search at full rate (the earlier default), and the backtracking one at full rate and on the
  coarse replay (``coarse_steps_gradient``: the default's, and those of ``--gradient-coarse``);
- ``optimize.optimize_initial_posture_cem`` (CEM on exact RULA) on the full-rate replay (the
  earlier default) and at 10 dt (``coarse_steps_cem``, the default);

each also as a multiple of one replay, with the quality of each answer at full rate (summed
exact RULA of the replay, summed and largest twist error over epsilon, feasibility), how far
the coarse replay is from the full-rate one, and the 1-minute load average (the machine is
shared). Goal: Eq. 6 within 1 s after compile.
``--tasks circle,line_x,blocks,line_y`` adds the answers' quality on more tasks (the same
compiled solvers). Run: ``.venv/bin/python benchmarks/bench_posture_problems.py [--repeats 3]``.
"""

from __future__ import annotations

import argparse
import os
import platform
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import dula_jax  # noqa: E402
import kinematics as K  # noqa: E402
import optimize as O  # noqa: E402
from benchmarks._timing import best_of  # noqa: E402
from experiments.estimation_study.synthetic_motion import (  # noqa: E402
    DT,
    make_participants,
    simulate_trial,
)
from optimize._replay import coarse_replay, coarsen, replay_step  # noqa: E402

TASKS = {"circle": 0, "line_x": 1, "blocks": 2, "line_y": 3}  # task: participant (seed 0)


def _task(name: str, seed: int = 0):
    person = make_participants(seed)[TASKS[name]]
    q, _, _ = simulate_trial(person, name, seed=seed * 1000 + TASKS[name])
    params = jax.tree_util.tree_map(lambda x: jnp.asarray(x, jnp.float32), person.params)
    q = jnp.asarray(q, jnp.float32)
    return q[0], O.chain_twists(q, DT, params), params


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--tasks", default="circle",
                    help=f"comma-separated, from {', '.join(TASKS)} (the timing is the first "
                         "task's; the others add answer quality, one compile serves all)")
    ap.add_argument("--seed", type=int, default=0,
                    help="the synthetic study's cohort and trial seed (0: the posture study's "
                         "own trials; choose settings on another)")
    ap.add_argument("--gradient-coarse", default="",
                    help="comma-separated coarse factors k of extra gradient rows (search at "
                         "k dt)")
    args = ap.parse_args(argv)
    names = [n.strip() for n in args.tasks.split(",") if n.strip()]
    if not names or any(n not in TASKS for n in names):
        ap.error(f"--tasks: choose from {', '.join(TASKS)}, got {args.tasks!r}")
    try:
        extra_k = {int(c) for c in args.gradient_coarse.split(",") if c.strip()}
    except ValueError:
        extra_k = {0}
    if any(c < 1 for c in extra_k):
        ap.error(f"--gradient-coarse: comma-separated integers >= 1, got "
                 f"{args.gradient_coarse!r}")
    inputs = [_task(n, args.seed) for n in names]  # (q0, twists, params) per task
    q0, tw, params = inputs[0]
    dt = jnp.asarray(DT, jnp.float32)
    dula = dula_jax.load_dula()

    rep = jax.jit(lambda x: O.replay(x, tw, dt, params).q)
    cfg = O.ReplayConfig()
    lo, hi = (x.astype(jnp.float32) for x in K.joint_limits(params))
    step = jax.jit(lambda x, t: replay_step(x, t, dt, params, cfg, lo, hi)[0])

    def loop():
        x = q0
        for t in tw:
            x = step(x, t)
        return jax.block_until_ready(x)

    new = O.InitialPostureConfig()
    k = new.coarse_steps_cem
    # (solver, what, config, is the library default)
    configs = (
        ("gradient", f"{new.n_steps_gradient} L-BFGS steps, zoom line search, full rate "
                     "(earlier default)",
         O.InitialPostureConfig(line_search="zoom", max_linesearch_steps=20), False),
        *(("gradient", f"{new.n_steps_gradient} L-BFGS steps, backtracking, "
                       + (f"search at {c} x dt" if c > 1 else "full rate")
                       + (" (default)" if c == new.coarse_steps_gradient else ""),
           O.InitialPostureConfig(coarse_steps_gradient=c), c == new.coarse_steps_gradient)
          for c in sorted({1, new.coarse_steps_gradient} | extra_k)),
        ("cem", f"CEM {new.cem.n_samples} x {new.cem.n_iters}, full-rate search "
                "(earlier default)", O.InitialPostureConfig(coarse_steps_cem=1), False),
        ("cem", f"CEM {new.cem.n_samples} x {new.cem.n_iters}, search at {k} x dt (default)",
         new, True),
    )
    key = jax.random.key(0)
    t_rep = best_of(lambda: jax.block_until_ready(rep(q0)), args.repeats)
    t_loop = best_of(loop, 1)
    rows = []
    default_seconds = {}
    for solver, what, c, is_default in configs:
        if solver == "gradient":
            fn = jax.jit(lambda x, t, p, c=c: O.optimize_initial_posture(
                x, t, dt, p, lambda y: dula(y), c))
        else:
            fn = jax.jit(lambda x, t, p, c=c: O.optimize_initial_posture_cem(key, x, t, dt, p,
                                                                            c))
        t0 = time.perf_counter()
        jax.block_until_ready(fn(q0, tw, params))
        t_first = time.perf_counter() - t0
        t = best_of(lambda f=fn: jax.block_until_ready(f(q0, tw, params)), args.repeats,
                    warmup=False)
        answers = [fn(*x) for x in inputs]
        rows.append((what, t, t_first - t, answers))
        if is_default:
            default_seconds[solver] = t
    # How close the coarse replay is: its postures against the full-rate ones at the same times.
    tw_c, _, dt_c = coarsen(tw, jnp.ones(tw.shape[0], bool), dt, k)
    q_f = O.replay(q0, tw, dt, params).q[::k]
    gap_euler = float(jnp.max(jnp.abs(O.replay(q0, tw_c, dt_c, params).q - q_f)))
    gap_mid = float(jnp.max(jnp.abs(coarse_replay(q0, tw_c, dt_c, params).q - q_f)))
    load = os.getloadavg()[0]
    print(f"Eq. 6, {tw.shape[0]} steps ({tw.shape[0] * DT:.0f} s at {1 / DT:.0f} Hz), "
          f"float32, {platform.processor() or platform.machine()}, "
          f"{os.cpu_count()} CPUs, 1-min load average {load:.1f}; timed on {names[0]}")
    print(f"tasks of the synthetic study's seed {args.seed} (one participant each)")
    print(f"{'what':72s} {'seconds':>8s} {'x replay':>9s} {'compile':>8s}")
    print(f"{'baseline: one replay (lax.scan, jit)':72s} {t_rep:8.3f} {1.0:9.1f}")
    print(f"{'baseline: replay as a Python loop of steps':72s} {t_loop:8.3f} "
          f"{t_loop / t_rep:9.1f}")
    for what, t, t_c, _ in rows:
        print(f"{what:72s} {t:8.3f} {t / t_rep:9.1f} {t_c:8.1f}")
    eps = float(new.replay.epsilon)
    print("quality at full rate (replay of the answer): summed exact RULA / summed e_t/eps / "
          "max e_t/eps / feasible")
    for i, name in enumerate(names):
        print(f"  {name} (participant {TASKS[name]}), recorded start: "
              f"{int(rows[0][3][i].rula_before.sum())}")
        for what, _, _, answers in rows:
            r = answers[i]
            e = r.replay.twist_error / eps
            print(f"    {what:70s} {int(r.rula_after.sum()):6d} {float(e.sum()):9.3f} "
                  f"{float(e.max()):7.3f} {bool(r.feasible)}")
    print(f"coarse replay ({k} x dt) vs the full-rate one from the recorded start, largest "
          f"joint-angle gap: midpoint (the solvers') {gap_mid:.4f} rad, Euler {gap_euler:.4f} rad")
    t_grad, t_cem = default_seconds["gradient"], default_seconds["cem"]
    print(f"goal: <= 1 s after compile (default settings); gradient "
          f"{'met' if t_grad <= 1 else 'not met'} ({t_grad:.2f} s), CEM "
          f"{'met' if t_cem <= 1 else 'not met'} ({t_cem:.2f} s); earlier gradient default "
          f"{rows[0][1]:.2f} s ({rows[0][1] / t_grad:.1f}x the new one)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
