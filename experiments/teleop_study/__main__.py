"""``python -m experiments.teleop_study [--quick] [--out DIR] [--seed S] [--no-video]``, and
``--corrections [--posture true|estimate] [--follower ideal|mjx]``: the comparison of the
corrections (``corrections.py``) in place of the main study."""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
import time
from pathlib import Path

OUT = Path(__file__).resolve().parents[2] / "results" / "teleop_study"


def main(argv=None) -> int:
    """The study; outputs under ``--out``. Exit status 0; bad input: one line, status 2."""
    ap = argparse.ArgumentParser(prog="python -m experiments.teleop_study")
    ap.add_argument("--quick", action="store_true",
                    help="smoke run: the reach/place task, alpha 0 and 0.75, the estimate in the "
                         "loop, one person, 10 s runs, no suggestion timing")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--people", type=int, default=None, help="simulated people (default 2)")
    ap.add_argument("--no-video", action="store_true", help="skip the rendered video")
    ap.add_argument("--corrections", action="store_true",
                    help="compare the corrections (none, suggestion, reconfiguration, coupling) "
                         "-> corrections.md/json/png")
    ap.add_argument("--posture", choices=("true", "estimate"), default="true",
                    help="with --corrections: the posture the system sees (default true)")
    ap.add_argument("--follower", choices=("ideal", "mjx"), default="ideal",
                    help="with --corrections: the follower (default ideal)")
    args = ap.parse_args(argv)
    if args.people is not None and args.people < 1:
        print("teleop_study: error: --people must be >= 1", file=sys.stderr)
        return 2
    if args.corrections:
        return _corrections(args)

    from ..common.cache import use_compilation_cache
    from .report import figures, summarise, write_outputs
    from .run import StudyConfig, run_study, study_info, suggestion_timing

    use_compilation_cache()

    cfg = StudyConfig.quick() if args.quick else StudyConfig()
    cfg = dataclasses.replace(cfg, seed=args.seed,
                              **({} if args.people is None else {"n_people": args.people}))
    t0 = time.perf_counter()

    def partial(rows, walls):
        """After each condition: the results so far (a long run keeps what it finished)."""
        info = dict(study_info(cfg), quick=args.quick, seconds=time.perf_counter() - t0,
                    load_average_1min=os.getloadavg()[0], partial=True)
        write_outputs(summarise(rows, cfg, walls, {}, info), {}, args.out)

    try:
        rows, walls, info = run_study(cfg, on_condition=partial)
        timing = {} if args.quick else suggestion_timing(cfg, n=20)
    except (ValueError, OSError) as exc:
        print(f"teleop_study: error: {exc}", file=sys.stderr)
        return 2
    info.update(quick=args.quick, seconds=time.perf_counter() - t0,
                load_average_1min=os.getloadavg()[0])
    summary = summarise(rows, cfg, walls, timing, info)
    paths = write_outputs(summary, figures(rows, cfg, timing), args.out)
    print("wrote " + ", ".join(str(p) for p in paths))
    if not args.no_video:
        from .video import render_run_video

        print(render_run_video(rows, cfg, args.out / "teleop_run.mp4", seconds=10.0))
    return 0


def _corrections(args) -> int:
    from ..common.cache import use_compilation_cache
    from . import corrections as C

    use_compilation_cache()
    cfg = C.CorrectionsConfig.quick() if args.quick else C.CorrectionsConfig()
    cfg = dataclasses.replace(cfg, seed=args.seed, posture=args.posture, follower=args.follower,
                              **({} if args.people is None else {"n_people": args.people}))
    try:
        paths = C.main(cfg, args.out, args.quick)
    except (ValueError, OSError) as exc:
        print(f"teleop_study: error: {exc}", file=sys.stderr)
        return 2
    print("wrote " + ", ".join(str(p) for p in paths))
    return 0


if __name__ == "__main__":
    sys.exit(main())
