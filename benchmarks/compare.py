"""Run benchmarks on a base commit and on the current tree, alternately, and print both.

``python benchmarks/compare.py --base <commit> bench_fk.py ["bench_rula.py --rows 1500000" ...]``

Each benchmark is a script name under ``benchmarks/``, optionally with its own arguments in the
same (quoted) word. The base commit is checked out into a temporary ``git worktree``; every
round runs each benchmark once in each tree, alternating which tree goes first, with the same
interpreter as this script, ``PYTHONPATH`` set to that tree and the tree as working directory,
and prints its output under a label naming the tree and its commit. The current tree is the
working tree this script lives in, uncommitted changes included (its label then says so). The
temporary worktree is removed at the end, also after an error or an interrupt.

On a shared machine timings drift with the load: compare the two trees' figures within one
round, and the rounds with each other, before calling a difference real.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path


def _git(*args: str, cwd: Path) -> str:
    return subprocess.run(["git", *args], cwd=cwd, check=True, capture_output=True,
                          text=True).stdout.strip()


def current_label(here: Path) -> str:
    """``current <short HEAD>``, with `` + changes`` when tracked files differ from it."""
    head = _git("rev-parse", "--short", "HEAD", cwd=here)
    dirty = bool(_git("status", "--porcelain", "--untracked-files=no", cwd=here))
    return f"current {head}{' + changes' if dirty else ''}"


@contextlib.contextmanager
def base_worktree(rev: str):
    """``(checkout root, short commit of rev, a temporary detached worktree of rev)``; the
    worktree is removed at the end, also after an error or an interrupt."""
    here = Path(_git("rev-parse", "--show-toplevel", cwd=Path(__file__).resolve().parent))
    try:
        base = _git("rev-parse", "--short", rev + "^{commit}", cwd=here)
    except subprocess.CalledProcessError:
        raise SystemExit(f"--base: {rev!r} is not a commit of this repository") from None
    with tempfile.TemporaryDirectory(prefix="bench-base-") as tmp:
        tree = Path(tmp) / "tree"
        _git("worktree", "add", "--detach", str(tree), base, cwd=here)
        try:
            yield here, base, tree
        finally:
            _git("worktree", "remove", "--force", str(tree), cwd=here)


def _run(tree: Path, label: str, words: list[str]) -> None:
    script = tree / "benchmarks" / words[0]
    print(f"===== {words[0]} on {label}: {shlex.join(words)}", flush=True)
    if not script.is_file():
        print(f"(no {script.relative_to(tree)} in this tree)\n", flush=True)
        return
    env = dict(os.environ, PYTHONPATH=str(tree))
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, str(script), *words[1:]], cwd=tree, env=env,
                         capture_output=True, text=True)
    print(out.stdout.rstrip())
    if out.returncode != 0:
        print(f"(exit status {out.returncode}; stderr follows)")
        print(out.stderr.rstrip())
    print(f"----- {time.perf_counter() - t0:.0f} s\n", flush=True)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--base", required=True, help="commit (or any git revision) to compare with")
    ap.add_argument("--rounds", type=int, default=2, help="runs of each benchmark per tree")
    ap.add_argument("benchmarks", nargs="+",
                    help='script names under benchmarks/, each optionally with its arguments, '
                         'e.g. "bench_rula.py --rows 1500000"')
    args = ap.parse_args()
    specs = [shlex.split(b) for b in args.benchmarks]
    with base_worktree(args.base) as (here, base, base_tree):
        labels = {"base": f"base {base}", "current": current_label(here)}
        print(f"# {labels['base']} vs {labels['current']}; {args.rounds} round(s); "
              f"{sys.executable}; load average {os.getloadavg()[0]:.1f}\n", flush=True)
        trees = {"base": base_tree, "current": here}
        for r in range(args.rounds):
            order = ("base", "current") if r % 2 == 0 else ("current", "base")
            for words in specs:
                for which in order:
                    _run(trees[which], f"{labels[which]} (round {r + 1})", words)
    print(f"# load average at the end {os.getloadavg()[0]:.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
