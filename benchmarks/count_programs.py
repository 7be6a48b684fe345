"""A pytest plugin that counts the XLA programs a test run compiles or loads, by call site.

The suite's time is mostly per program (tracing, lowering, reading the persistent cache), so the
number of distinct programs, and where the project asks for them, is what to reduce. Run:

    PYTHONPATH=benchmarks .venv/bin/python -m pytest -n auto -p count_programs [tests...]
    .venv/bin/python benchmarks/count_programs.py [--top 40]   # the table, from the files

Each pytest process writes ``$COUNT_PROGRAMS_OUT.<worker>`` (default ``/tmp/count_programs``):
rows of (test file, program name, innermost project frame, count). The call site is the
innermost frame in this checkout outside the virtual environment, so an eager ``jnp`` operation
is charged to the library line (or test line) that ran it.
"""

from __future__ import annotations

import argparse
import collections
import glob
import json
import os
import traceback
from pathlib import Path

ROOT = str(Path(__file__).resolve().parents[1]) + os.sep
OUT = os.environ.get("COUNT_PROGRAMS_OUT", "/tmp/count_programs")
_COUNTS: collections.Counter = collections.Counter()
_CURRENT = {"test": "(outside a test)"}


def _site() -> str:
    for frame in reversed(traceback.extract_stack(limit=80)):
        f = frame.filename
        if f.startswith(ROOT) and f"{os.sep}.venv{os.sep}" not in f and f != __file__:
            return f"{f[len(ROOT):]}:{frame.lineno} {frame.name}"
    return "?"


def pytest_configure(config):
    import jax._src.compiler as compiler

    original = compiler.compile_or_get_cached

    def counted(backend, computation, *args, **kwargs):
        try:
            name = computation.operation.attributes["sym_name"].value
        except (KeyError, AttributeError):
            name = "?"
        _COUNTS[(_CURRENT["test"], name, _site())] += 1
        return original(backend, computation, *args, **kwargs)

    compiler.compile_or_get_cached = counted


def pytest_runtest_setup(item):
    _CURRENT["test"] = item.nodeid.split("::")[0]


def pytest_unconfigure(config):
    worker = os.environ.get("PYTEST_XDIST_WORKER", "main")
    Path(f"{OUT}.{worker}").write_text(json.dumps([[*k, v] for k, v in _COUNTS.items()]))


def main() -> None:
    ap = argparse.ArgumentParser(description="Print the counts the plugin wrote.")
    ap.add_argument("--top", type=int, default=40)
    args = ap.parse_args()
    if args.top < 1:
        ap.error(f"--top must be at least 1, got {args.top}")
    rows = [r for path in glob.glob(f"{OUT}.*") for r in json.loads(Path(path).read_text())]
    if not rows:
        raise SystemExit(f"no {OUT}.* files: run pytest with -p count_programs first")
    by_site, by_file = collections.Counter(), collections.Counter()
    for test, _name, site, n in rows:
        by_site[site] += n
        by_file[test] += n
    print(f"{sum(by_site.values())} programs compiled or loaded")
    for title, counter in (("call site", by_site), ("test file", by_file)):
        print(f"\n{'programs':>8}  {title}")
        for key, n in counter.most_common(args.top):
            print(f"{n:8d}  {key}")


if __name__ == "__main__":
    main()
