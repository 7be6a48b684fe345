"""``python -m experiments.estimation_mocap [--data DIR] [--out DIR] [--quick] [--tune]
[--overlay-only]``."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from . import __doc__ as STUDY_DOC

DEFAULT_OUT = Path(__file__).resolve().parents[2] / "results" / "estimation_mocap"


def _fail(msg: str) -> None:
    print(f"estimation_mocap: error: {msg}", file=sys.stderr)
    raise SystemExit(2)


def main(argv: list[str] | None = None) -> int:
    """The study on UE_ADL (or with ``--tune`` the settings grid on ADL001); exit status 0.

    Bad input (no recordings, a malformed file) exits with status 2 and one line on stderr.
    """
    ap = argparse.ArgumentParser(prog="python -m experiments.estimation_mocap",
                                 description=STUDY_DOC.split("\n\n")[0])
    ap.add_argument("--data", type=Path, default=None,
                    help="a local copy: the ue_adl folder or a folder holding mocap/ue_adl "
                    "(default: $DULA_DATA_DIR, else downloaded into the user cache)")
    ap.add_argument("--out", type=Path, default=DEFAULT_OUT, help="output folder")
    ap.add_argument("--quick", action="store_true",
                    help="one development trial (ADL001 DR1), outputs prefixed quick_")
    ap.add_argument("--tune", action="store_true", help="settings grid on ADL001 only")
    ap.add_argument("--overlay-only", action="store_true",
                    help="only skeleton_overlay.png, drawn from the development participant "
                         "(ADL001 DR1 and CR1); no held-out trial is run")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--calibration-grid", nargs="*", metavar="VARIANT", default=None,
                    help="the filter's calibration variants (all, or those named) on ADL001 "
                         "only -> calibration_grid.json / .md")
    ap.add_argument("--calibration-fit", action="store_true",
                    help="fit the spread floor's std to 2-sd coverage on ADL001 only "
                         "(one filter run, then offline) -> calibration_fit.json / .md")
    args = ap.parse_args(argv)
    from ..common.cache import use_compilation_cache

    use_compilation_cache()

    from ..common.data import DataUnavailable, ue_adl_dir
    from .recording import MocapError

    try:
        from ..common.report import to_json, write_files
        from .report import skeleton_figure, write_outputs
        from .run import run_study
        from .settings import DEVELOPMENT, PARTICIPANTS, SETTINGS, TRIALS
        from .tuning import run_tuning

        t0 = time.perf_counter()
        grid = args.calibration_grid is not None
        needed = ((DEVELOPMENT,) if (args.tune or args.quick or grid or args.overlay_only
                                     or args.calibration_fit)
                  else tuple(PARTICIPANTS))
        data = ue_adl_dir(args.data, needed)
        if args.calibration_fit:
            from .calibration_grid import calibration_fit, fit_markdown

            print(fit_markdown(calibration_fit(data, args.out, args.seed)))
            return 0
        if grid:
            from .calibration_grid import VARIANTS, calibration_grid, grid_markdown

            unknown = set(args.calibration_grid) - set(VARIANTS)
            if unknown:
                raise ValueError(f"unknown calibration variants {sorted(unknown)}")
            report = calibration_grid(data, args.out, args.seed, args.calibration_grid or None)
            print(grid_markdown(report))
            return 0
        if args.tune:
            report = run_tuning(data, TRIALS, SETTINGS, seed=args.seed)
            for path in write_files(args.out, {"tuning.json": to_json(report)}):
                print(f"wrote {path}")
            return 0
        if args.overlay_only:
            # The trials the full run draws for ADL002 and ADL003 (DR1, CR1), of ADL001.
            results = run_study(data, {DEVELOPMENT: ("DR1", "CR1")}, SETTINGS, seed=args.seed,
                                development_codes=TRIALS)
            figure = skeleton_figure(results, list(results["_series"]))
            for path in write_files(args.out, {"skeleton_overlay.png": figure}):
                print(f"wrote {path}")
            return 0
        plan = {DEVELOPMENT: ("DR1",)} if args.quick else {p: TRIALS for p in PARTICIPANTS}
        results = run_study(data, plan, SETTINGS, seed=args.seed, development_codes=TRIALS)
        results["runtime_s"] = time.perf_counter() - t0
        for path in write_outputs(results, args.out, quick=args.quick):
            print(f"wrote {path}")
    except (MocapError, DataUnavailable) as e:
        _fail(str(e))
    except (OSError, ValueError) as e:
        _fail(f"{type(e).__name__}: {e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
