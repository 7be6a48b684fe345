"""``python -m experiments.estimation_generalisation [--quick] [--stage tune|held-out|all]``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .run import held_out, tune
from .sources import SOURCES

OUT = Path(__file__).resolve().parents[2] / "results" / "estimation_generalisation"


def main(argv=None) -> int:
    """The tuning stage (every candidate, the choice), the held-out stage, or both."""
    ap = argparse.ArgumentParser(prog="python -m experiments.estimation_generalisation")
    ap.add_argument("--quick", action="store_true",
                    help="1 trial per source (2 ADL001 trials, 1 height), 200 steps, "
                         "1000 particles")
    ap.add_argument("--stage", choices=("tune", "held-out", "all"), default="all")
    ap.add_argument("--null-space", action="store_true",
                    help="only the null-space reference on the tuning sets -> null_space.md "
                         "(with --stage held-out: on the held-out sets -> "
                         "null_space_held_out.md)")
    ap.add_argument("--null-space-rests", action="store_true",
                    help="only the null-space reference toward generic rest postures on the "
                         "tuning sets -> null_space_rests.md")
    ap.add_argument("--estimators", action="store_true",
                    help="only the chosen default beside the paper's PF and Online-IK, with the "
                         "default's calibration and reliability diagram, on the held-out sets "
                         "(with --stage tune: the tuning sets) -> held_out_estimators.md")
    ap.add_argument("--calibration-fit", action="store_true",
                    help="only the default's floor on the tuning sets: its 2-sd coverage per "
                         "source and the floor fitted to them -> calibration_fit.md")
    ap.add_argument("--sources", nargs="+", choices=SOURCES, default=list(SOURCES))
    ap.add_argument("--particles", type=int, default=2000)
    ap.add_argument("--data", type=Path, default=None,
                    help="UE_ADL folder (default: $DULA_DATA_DIR or the download cache)")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    if args.particles < 1:
        raise ValueError(f"--particles must be at least 1, got {args.particles}")
    from ..common.cache import use_compilation_cache

    use_compilation_cache()
    kw = dict(quick=args.quick, sources=tuple(args.sources), n_particles=args.particles,
              data=args.data)
    if args.calibration_fit:
        from .calibration_fit import calibration_fit

        calibration_fit(args.out, **kw)
        print((args.out / "calibration_fit.md").read_text())
        return 0
    if args.estimators:
        from .estimators import estimators_on_split

        split = "tuning" if args.stage == "tune" else "held_out"
        estimators_on_split(args.out, split, **kw)
        parts = (args.out / f"{split}_estimators.md").read_text().split("\n## ")
        print("## " + parts[1] + "\n## " + parts[-1])  # the deviations, the calibration
        return 0
    if args.null_space_rests:
        from .null_space import null_space_rests, rest_candidates
        from .run import split_trials

        trials, _, motion, _ = split_trials("tuning", tuple(args.sources), args.quick, args.data)
        null_space_rests(args.out, trials, rest_candidates(trials, motion))
        print((args.out / "null_space_rests.md").read_text())
        return 0
    if args.null_space:
        from .null_space import null_space_floor
        from .run import split_trials

        split = "held_out" if args.stage == "held-out" else "tuning"
        trials = split_trials(split, tuple(args.sources), args.quick, args.data)[0]
        null_space_floor(args.out, trials, split)
        name = "null_space" if split == "tuning" else "null_space_held_out"
        print((args.out / f"{name}.md").read_text())
        return 0
    if args.stage in ("tune", "all"):
        tune(args.out, **kw)
        print((args.out / "tuning.md").read_text().split("\n## ")[0])
    if args.stage in ("held-out", "all"):
        held_out(args.out, **kw)
        print((args.out / "held_out.md").read_text().split("\n## ")[0])
    return 0


def run_cli(argv=None) -> int:
    """:func:`main` with its errors as one line on stderr: missing recordings exit with status 2
    (``dula reproduce`` then reports the study as skipped), other bad input with status 1."""
    from ..common.data import DataUnavailable

    try:
        return main(argv)
    except DataUnavailable as exc:
        print(f"estimation_generalisation: error: {exc}", file=sys.stderr)
        return 2
    except (ValueError, OSError) as exc:
        print(f"estimation_generalisation: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    sys.exit(run_cli())
