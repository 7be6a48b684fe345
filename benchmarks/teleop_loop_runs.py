"""Save the single-scenario runs that ``bench_teleop_loop.py`` times, and compare two saves.

``python benchmarks/teleop_loop_runs.py save OUT.npz [--methods none,gradient,cem]`` runs
``teleop.simulate_jit`` on the benchmark's scenario (key 1, its second call: the same program,
read back from the persistent compilation cache after a benchmark run) and writes every field
of each run; ``python benchmarks/teleop_loop_runs.py compare A.npz B.npz`` prints, field by
field, whether two saves are identical and otherwise the largest difference. Run ``save`` with
``PYTHONPATH`` set to each checkout to see whether a change of the loop changed its results.
"""

from __future__ import annotations

import argparse
import sys

import jax
import jax.numpy as jnp
import numpy as np

import estimation as E
import kinematics as K
import teleop as T
from experiments.common.cache import use_compilation_cache


def save(out: str, methods: list[str]) -> None:
    jax.config.update("jax_enable_x64", True)
    use_compilation_cache()
    params = K.params_from_height(1.71)
    variants = {"none": ("true", T.no_suggestion),
                "gradient": ("estimate", T.gradient_suggestion()),
                "cem": ("estimate", T.cem_suggestion())}
    fields = {}
    for name in methods:
        posture, suggest = variants[name]
        cfg = T.LoopConfig(n_plans=100, posture=posture, suggest=suggest,
                           filter=T.default_filter(1000))
        run = T.simulate_jit(jax.random.key(1), jnp.asarray(E.WORKING_POSTURE), params,
                             T.reach_place_task(), 0.75, T.mjx_follower(), cfg)
        fields.update({f"{name}.{k}": np.asarray(v) for k, v in vars(run).items()})
    np.savez(out, **fields)


def compare(a_path: str, b_path: str) -> None:
    a, b = np.load(a_path), np.load(b_path)
    for k in sorted(set(a.files) & set(b.files)):
        x, y = a[k], b[k]
        if np.array_equal(x, y, equal_nan=True):
            print(f"{k:36s} identical")
        else:
            d = np.nanmax(np.abs(x.astype(float) - y.astype(float)))
            print(f"{k:36s} differs, largest difference {d:.3g}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="teleop_loop_runs")
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("save")
    s.add_argument("out")
    s.add_argument("--methods", default="none,gradient,cem")
    c = sub.add_parser("compare")
    c.add_argument("a")
    c.add_argument("b")
    args = ap.parse_args(argv)
    if args.cmd == "save":
        save(args.out, args.methods.split(","))
    else:
        compare(args.a, args.b)
    return 0


if __name__ == "__main__":
    sys.exit(main())
