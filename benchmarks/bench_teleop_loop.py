"""The closed teleoperation loop against real time: one scenario, then a batch.

The goal (docs/design.md 6b): one scenario with the particle filter and the suggestion in the
loop (100 Hz control, suggestions at 10 Hz) runs at least at real time. Printed side by side,
after compile, in one run: the loop without the ergonomic system (true posture, no suggestion:
the person, the coupling and the MJX follower alone) as the baseline, then with the streaming
filter and each suggestion method; then the batched throughput (simulated seconds per wall
second) of ``teleop.simulate_batch`` at each batch size of ``--batch`` (the estimate and the
suggestion in the loop, alpha spread over [0, 1]), beside the single scenario's rate. Compile
time is printed apart from run time (the first call minus the best later one).

``python benchmarks/bench_teleop_loop.py [--particles N] [--seconds S] [--repeats 2]
[--batch 1,8,32] [--batch-method gradient] [--save]`` (the best of ``--repeats`` runs of each
single-scenario loop counts: the least disturbed on a shared machine; ``--save`` writes
results/teleop/bench_teleop_loop.txt). The header names the checkout whose ``teleop`` was
imported and its commit: run the script with ``PYTHONPATH`` set to another checkout to time
that one with the same measurement.
Compiling each program takes one to a few minutes on two cores; the programs are kept in JAX's
persistent compilation cache (``experiments/common/cache.py``), so a rerun reads them back.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp

import estimation as E
import kinematics as K
import teleop as T
from dula_jax.files import write_atomic
from experiments.common.cache import use_compilation_cache

ROOT = Path(__file__).resolve().parents[1]


def _time(fn, *args):
    t0 = time.perf_counter()
    jax.block_until_ready(fn(*args))
    return time.perf_counter() - t0


def _uptime() -> str:
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True,
                              check=False).stdout.strip()
    except OSError:
        return f"load average {os.getloadavg()[0]:.2f}"


def _library() -> str:
    """The checkout whose ``teleop`` this process imported, and its commit."""
    tree = Path(T.__file__).resolve().parents[1]
    try:
        head = subprocess.run(["git", "-C", str(tree), "rev-parse", "--short", "HEAD"],
                              capture_output=True, text=True, check=True).stdout.strip()
        dirty = subprocess.run(["git", "-C", str(tree), "status", "--porcelain",
                                "--untracked-files=no"], capture_output=True, text=True,
                               check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return str(tree)
    return f"{tree} at {head}{' + changes' if dirty else ''}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="bench_teleop_loop")
    ap.add_argument("--particles", type=int, default=1000)
    ap.add_argument("--seconds", type=float, default=10.0, help="simulated seconds per run")
    ap.add_argument("--batch", default="1,8,32", help="comma-separated batch sizes ('' none)")
    ap.add_argument("--batch-method", default="gradient", choices=("none", "gradient", "cem"),
                    help="the loop the batches run")
    ap.add_argument("--methods", default="none,gradient,cem",
                    help="comma-separated single-scenario loops ('' none)")
    ap.add_argument("--repeats", type=int, default=2,
                    help="timed runs per single-scenario loop after the first (the best counts)")
    ap.add_argument("--save", action="store_true")
    args = ap.parse_args(argv)
    jax.config.update("jax_enable_x64", True)
    # A program compiled once is read back by later runs (and by a run of another checkout
    # that builds the same program): its "compile s" then measures the cache's read.
    use_compilation_cache()

    params = K.params_from_height(1.71)
    task = T.reach_place_task()
    follower = T.mjx_follower()
    q0 = jnp.asarray(E.WORKING_POSTURE)
    n_plans = int(round(args.seconds * 10))
    lines = [f"bench_teleop_loop: {args.seconds:g} s simulated per run, 100 Hz control, 10 Hz "
             f"suggestions, MJX follower, {args.particles} particles; "
             f"load average {os.getloadavg()[0]:.1f}; {jax.devices()[0].device_kind}",
             f"library: {_library()}",
             f"uptime: {_uptime()}",
             f"{'loop':44s} {'compile s':>9s} {'run s':>7s} {'x real time':>11s}"]
    for line in lines:
        print(line, flush=True)
    variants = {"none": ("true", T.no_suggestion),
                "gradient": ("estimate", T.gradient_suggestion()),
                "cem": ("estimate", T.cem_suggestion())}
    labels = {"none": "baseline: true posture, no suggestion",
              "gradient": "estimate + gradient suggestion (SQP/DULA)",
              "cem": "estimate + CEM suggestion (2000 x 10)"}
    rates = {}
    for name in filter(None, args.methods.split(",")):
        posture, suggest = variants[name]
        cfg = T.LoopConfig(n_plans=n_plans, posture=posture, suggest=suggest,
                           filter=T.default_filter(args.particles))
        first = _time(T.simulate_jit, jax.random.key(0), q0, params, task, 0.75, follower, cfg)
        run = min(_time(T.simulate_jit, jax.random.key(i), q0, params, task, 0.75, follower, cfg)
                  for i in range(1, args.repeats + 1))
        rates[name] = args.seconds / run
        line = f"{labels[name]:44s} {first - run:9.1f} {run:7.2f} {rates[name]:11.2f}"
        lines.append(line)
        print(line, flush=True)

    sizes = [int(b) for b in filter(None, args.batch.split(","))]
    if sizes:
        name = args.batch_method
        posture, suggest = variants[name]
        cfg = T.LoopConfig(n_plans=n_plans, posture=posture, suggest=suggest,
                           filter=T.default_filter(args.particles))
        lines.append(f"simulate_batch ({labels[name]}), uptime: {_uptime()}")
        print(lines[-1], flush=True)
        for n in sizes:
            keys = jax.random.split(jax.random.key(5), n)
            q0s = jnp.tile(q0, (n, 1))
            ps = jax.tree.map(lambda x, n=n: jnp.stack([jnp.asarray(x)] * n), params)
            tasks = jax.tree.map(lambda x, n=n: jnp.stack([jnp.asarray(x)] * n), task)
            alphas = jnp.linspace(0.0, 1.0, n)
            first = _time(T.simulate_batch, keys, q0s, ps, tasks, alphas, follower, cfg)
            run = _time(T.simulate_batch, keys, q0s, ps, tasks, alphas, follower, cfg)
            rate = n * args.seconds / run
            single = (f" ({rate / rates[name]:.2f}x the single scenario's rate)"
                      if name in rates else "")
            line = (f"  batch of {n:3d}: compile {first - run:6.1f} s, run {run:7.2f} s, "
                    f"{rate:7.2f} simulated s per wall s{single}")
            lines.append(line)
            print(line, flush=True)
    lines.append(f"uptime at the end: {_uptime()}")
    print(lines[-1], flush=True)
    if args.save:
        out = ROOT / "results" / "teleop" / "bench_teleop_loop.txt"
        out.parent.mkdir(parents=True, exist_ok=True)
        write_atomic(out, "\n".join(lines) + "\n")
        print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
