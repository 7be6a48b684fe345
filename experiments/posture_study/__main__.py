"""``python -m experiments.posture_study [--quick] [--data DIR] [--out DIR] [--seed S]``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

OUT = Path(__file__).resolve().parents[2] / "results" / "posture_study"


def main(argv=None) -> int:
    """The study; outputs under ``--out`` (``--quick``: prefixed ``quick_``). Exit status 0.

    Missing recordings or bad input: one line on stderr, exit status 2.
    """
    ap = argparse.ArgumentParser(prog="python -m experiments.posture_study")
    ap.add_argument("--quick", action="store_true",
                    help="smoke run: 1 synthetic trial and 1 ADL001 trial of 40 steps, tiny "
                         "solvers (a minute or two)")
    ap.add_argument("--data", type=Path, default=None,
                    help="UE_ADL folder (default: $DULA_DATA_DIR, else the user cache)")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-mocap", action="store_true", help="synthetic trials only")
    args = ap.parse_args(argv)
    from ..common.cache import use_compilation_cache

    use_compilation_cache()

    from ..common.data import DataUnavailable, ue_adl_dir
    from .report import markdown, write_outputs
    from .run import run_study

    try:
        data = None if args.no_mocap else ue_adl_dir(args.data)
        results, series = run_study(data, quick=args.quick, seed=args.seed)
    except (DataUnavailable, ValueError, OSError) as exc:
        print(f"posture_study: error: {exc}", file=sys.stderr)
        return 2
    paths = write_outputs(results, series, args.out, quick=args.quick)
    print(markdown(results).split("\n## Trials")[0])
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


if __name__ == "__main__":
    sys.exit(main())
