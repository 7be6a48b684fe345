"""``python -m experiments.estimation_study [--quick] [--tune] [--seed S] [--spread-scale X]``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .estimators import PRIORS
from .report import markdown
from .run import run_study, write_outputs
from .tuning import TUNE_SEED, tune, tune_score

OUT = Path(__file__).resolve().parents[2] / "results" / "estimation_study"


def main(argv=None) -> int:
    """The study (or with ``--tune`` its settings grid); outputs under ``--out``."""
    ap = argparse.ArgumentParser(prog="python -m experiments.estimation_study")
    ap.add_argument("--quick", action="store_true", help="2 participants x 2 tasks, 500 particles")
    ap.add_argument("--particles", type=int, default=2000)
    ap.add_argument("--steps", type=int, default=None,
                    help="keep only the first STEPS samples of each trial (a smoke run; "
                         "default: the whole 10 s at 100 Hz)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--prior", choices=sorted(PRIORS), default="neutral",
                    help="prior posture of the PF and Online-IK's first start")
    ap.add_argument("--accel-std", type=float, default=0.5, help="PF acceleration noise, rad/s^2")
    ap.add_argument("--spread-scale", type=float, default=1.0,
                    help="scale of the participants' preferred-posture spread (sensitivity)")
    ap.add_argument("--tune", action="store_true",
                    help=f"the PF + rest posture's settings grid on the participants of seed "
                         f"{TUNE_SEED} -> tuning.json / tuning.md (about 12 min)")
    ap.add_argument("--calibration-grid", nargs="*", metavar="VARIANT", default=None,
                    help="the calibration variants (all, or those named) on the tuning "
                         f"participants of seed {TUNE_SEED} -> calibration_grid.json / .md")
    ap.add_argument("--grid-filters", nargs="+", choices=("working", "learned"),
                    default=["working"], help="the filters --calibration-grid runs")
    ap.add_argument("--calibration-only", action="store_true",
                    help="only the rest-posture filters, their calibration -> calibration.json "
                         "/ .md / reliability.png (the study's other files are left alone)")
    ap.add_argument("--calibration-fit", action="store_true",
                    help="fit the spread floor's std to 2-sd coverage on the tuning participants "
                         f"of seed {TUNE_SEED} (one run per filter, then offline) -> "
                         "calibration_fit.json / .md")
    args = ap.parse_args(argv)
    from ..common.cache import use_compilation_cache

    use_compilation_cache()
    if args.calibration_only:
        from .run import run_calibration

        run_calibration(args.out, args.seed, args.particles)
        print((args.out / "calibration.md").read_text())
        return 0
    if args.calibration_fit:
        from .calibration_grid import calibration_fit, fit_markdown

        print(fit_markdown(calibration_fit(args.out, args.particles)))
        return 0
    if args.calibration_grid is not None:
        from .calibration_grid import VARIANTS, calibration_grid, grid_markdown

        unknown = set(args.calibration_grid) - set(VARIANTS)
        if unknown:
            raise ValueError(f"unknown calibration variants {sorted(unknown)}; "
                             f"known: {sorted(VARIANTS)}")
        report = calibration_grid(args.out, args.particles, args.calibration_grid or None,
                                  tuple(args.grid_filters))
        print(grid_markdown(report))
        return 0
    if args.tune:
        report = tune(args.out, args.particles)
        best = min(report["grid"], key=tune_score)
        print(f"best (lowest median + upper quartile): {best}; wrote {args.out / 'tuning.md'}")
        return 0
    run = run_study(seed=args.seed, quick=args.quick, n_particles=args.particles,
                    prior=args.prior, accel_std=args.accel_std, spread_scale=args.spread_scale,
                    n_steps=args.steps)
    write_outputs(run, args.out)
    print(markdown(run.results).split("\n## Trials")[0])
    return 0


if __name__ == "__main__":
    try:
        sys.exit(main())
    except (ValueError, OSError) as exc:
        print(f"estimation_study: error: {exc}", file=sys.stderr)
        sys.exit(1)
