"""Whether a change alters the compiled programs: XLA's optimised HLO of a base commit and of
the current tree, side by side, for the hot programs the benchmarks time.

``python benchmarks/compare_hlo.py --base <commit> [--programs rula,valid,pf]``

A timing comparison on a shared 2-core machine moves 10-20% between rounds; when a change only
reorganises Python (a ``jax.jit`` around a helper that is then inlined into its callers) the
sharper question is whether XLA compiles the same program. Each program is lowered and compiled
in a fresh process per tree (the base checked out into a temporary ``git worktree`` by
``compare.base_worktree``, removed at the end), its optimised HLO text normalised (metadata,
source locations, instruction and parameter names dropped; instruction lines sorted) and the
two compared. Programs, float32:

- ``rula``: ``jit(score_joints(q).grand)`` on (1000, 10) postures (bench_rula's path);
- ``valid``: ``jit(vmap(is_valid))`` on (1000, 10);
- ``pf``: ``jit(run_particle_filter)`` at 5,000 particles with the RULA histogram, 20 steps
  (bench_pf's ``--risk`` program).

Prints per program the normalised line count and the number of differing lines; exit status 1
when any differ.
"""

from __future__ import annotations

import argparse
import difflib
import os
import re
import subprocess
import sys
from pathlib import Path

from compare import base_worktree, current_label

_DUMP = r'''
import sys, jax, jax.numpy as jnp
import dula_jax as D, kinematics as K
from estimation import ParticleFilterConfig, run_particle_filter, simulate_observations
p = K.default_params(jnp.float32)
x = jnp.zeros((1000, 10), jnp.float32)
name = sys.argv[1]
if name == "rula":
    c = jax.jit(lambda q: D.score_joints(q, p).grand).lower(x).compile()
elif name == "valid":
    c = jax.jit(jax.vmap(lambda q: K.is_valid(q, p))).lower(x).compile()
else:
    t = jnp.arange(20, dtype=jnp.float32) / 100
    q0 = jnp.radians(jnp.asarray([5, 0, 0, 30, 10, 10, 80, 10, 5, 0], jnp.float32))
    qs = q0[None] + 0.2 * jnp.sin(t)[:, None]
    qd = 0.2 * jnp.cos(t)[:, None] * jnp.ones((1, 10), jnp.float32)
    obs = simulate_observations(qs, qd, 0.01, p)
    cfg = ParticleFilterConfig(n_particles=5000, risk_fn=lambda q: D.score_joints(q, p).grand)
    c = jax.jit(lambda k, o: run_particle_filter(k, o, p, cfg)).lower(
        jax.random.key(0), obs).compile()
sys.stdout.write(c.as_text())
'''


def normalise(hlo: str) -> list[str]:
    """The computations of an HLO text, names and metadata dropped, lines sorted."""
    lines, on = [], False
    for line in hlo.splitlines():
        on = on or line.startswith(("%", "ENTRY"))
        if not on:
            continue
        line = re.sub(r", metadata=\{[^}]*\}", "", line)
        line = re.sub(r"%[A-Za-z0-9_.-]*", "%x", line)
        line = re.sub(r"\.[0-9]+", "", line)
        line = re.sub(r"[a-z_]*[0-9]*: ", "p: ", line)
        lines.append(line)
    return sorted(lines)


def dump(tree: Path, program: str) -> str:
    env = dict(os.environ, PYTHONPATH=str(tree))
    out = subprocess.run([sys.executable, "-c", _DUMP, program], cwd=tree, env=env,
                         check=True, capture_output=True, text=True)
    return out.stdout


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", required=True, help="commit (or any git revision) to compare with")
    ap.add_argument("--programs", default="rula,valid,pf")
    args = ap.parse_args(argv)
    programs = [p for p in args.programs.split(",") if p]
    unknown = set(programs) - {"rula", "valid", "pf"}
    if unknown:
        ap.error(f"--programs: unknown {sorted(unknown)} (choose from rula, valid, pf)")
    differ = False
    with base_worktree(args.base) as (here, base, base_tree):
        label = current_label(here)
        for program in programs:
            a, b = normalise(dump(here, program)), normalise(dump(base_tree, program))
            n = sum(1 for d in difflib.ndiff(a, b) if d[:1] in "+-")
            differ |= n > 0
            print(f"{program:6s} {label} {len(a)} lines, base {base} {len(b)} lines: "
                  f"{n} differ", flush=True)
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
