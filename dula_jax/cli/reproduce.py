"""``dula reproduce [--quick] [--out DIR] [--only A,B] [--jobs N]``: every study, one report.

Runs the studies in ``experiments/``, each as ``python -m experiments.NAME`` in its own process
(a study that fails is reported and the others still run), each writing into ``OUT/NAME/``, and
then writes ``OUT/REPORT.md``: per study its status, run time, headline results and figures, and
a table of the paper's numbers beside ours. ``OUT`` is ``results/`` of the checkout, or
``results/quick/`` with ``--quick`` (every study's smoke run), so a quick run never replaces the
full results.

``--jobs N`` runs up to N studies at once, the longest first; each line a study writes to stderr
is then prefixed with its name (a progress bar shows its last state once its line ends). Most of
a smoke run is XLA compiling, one core per program, so ``--quick`` runs as many studies at once
as there are cores (at most 2 by default); a full run runs one at a time by default, so the
timings a study reports are its own. Every study keeps its compiled programs in the user's
persistent compilation cache (``experiments/common/cache.py``), so a second run compiles little.

The studies come with the source checkout, not with the installed package: the command finds
them beside the package (an editable install or a clone on ``PYTHONPATH``) and otherwise stops
with one line saying so. The real-data study needs the UE_ADL recordings (``docs/data.md``);
without them it is reported as skipped.
"""

from __future__ import annotations

import codecs
import json
import os
import subprocess
import sys
import threading
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

from ._common import CliError, check_output_dir

DESCRIPTION = "Run every study of the project and write REPORT.md beside their results."

# (folder and module name, --quick help, whether it needs the recordings)
STUDIES = (
    ("estimation_study", "the particle filter against IK on simulated participants", False),
    ("estimation_mocap", "the estimators against motion capture (UE_ADL)", True),
    ("estimation_generalisation",
     "the filter's defaults on motion and bodies it was not tuned on", True),
    ("posture_study", "the three posture problems on synthetic and UE_ADL trials", False),
    ("teleop_study", "postural correction in the simulated teleoperation", False),
)
# Seconds of each study's --quick run on a new machine (2026-12-22, 2 cores, quiet, one at a
# time): with --jobs, the longest start first.
QUICK_SECONDS = {"estimation_study": 163, "estimation_mocap": 72, "estimation_generalisation": 64,
                 "posture_study": 129, "teleop_study": 384}
_STDERR_LOCK = threading.Lock()


def add_parser(subparsers) -> None:
    """Register ``reproduce`` on the ``dula`` subparsers."""
    p = subparsers.add_parser("reproduce", help="run every study and write results/REPORT.md",
                              description=DESCRIPTION)
    p.add_argument("--quick", action="store_true",
                   help="every study's smoke run, into results/quick/ (5 to 8 minutes on 2 cores)")
    p.add_argument("--out", default=None, help="output folder (default results/ of the "
                   "checkout, results/quick/ with --quick)")
    p.add_argument("--only", default=None,
                   help="comma-separated subset of: " + ", ".join(s[0] for s in STUDIES))
    p.add_argument("--jobs", type=_jobs, default=None,
                   help="studies run at once (default: the cores, at most 2, with --quick; "
                   "1 otherwise, so each study's own timings are not shared)")
    p.set_defaults(func=run)


def _jobs(text: str) -> int:
    import argparse

    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1, got {text!r}")
    return value


def checkout_root() -> Path:
    """The source checkout holding ``experiments/`` beside the installed ``dula_jax``."""
    root = Path(__file__).resolve().parents[2]
    if not (root / "experiments" / "__init__.py").is_file():
        raise CliError("the studies (experiments/) come with the source checkout, not with the "
                       "installed package: run `dula reproduce` from a clone of the repository "
                       "installed with `pip install -e .`")
    return root


def _select(only: str | None) -> list[tuple[str, str, bool]]:
    if only is None:
        return list(STUDIES)
    names = [n.strip() for n in only.split(",") if n.strip()]
    known = {s[0]: s for s in STUDIES}
    unknown = [n for n in names if n not in known]
    if unknown or not names:
        raise CliError(f"--only: unknown study {', '.join(unknown) or repr(only)} "
                       f"(choose from {', '.join(known)})")
    return [known[n] for n in names]


def run(args) -> int:
    root = checkout_root()
    out = Path(args.out) if args.out else root / "results" / ("quick" if args.quick else "")
    check_output_dir(str(out), "--out")
    studies = _select(args.only)
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [str(root), env.get("PYTHONPATH")]))
    jobs = args.jobs or (min(2, os.cpu_count() or 1) if args.quick else 1)
    parallel = jobs > 1 and len(studies) > 1

    def one(study) -> dict:
        name, what, needs_data = study
        cmd = [sys.executable, "-m", f"experiments.{name}", "--out", str(out / name)]
        if args.quick:
            cmd.append("--quick")
        _say(f"[reproduce] {name}: {what}")
        t0 = time.perf_counter()
        returncode, last = _run_teeing_stderr(cmd, root, env, tag=name if parallel else None)
        seconds = time.perf_counter() - t0
        status = "ok" if returncode == 0 else (
            "skipped (no recordings)" if needs_data and returncode == 2 else
            f"failed (exit {returncode}): {last}")
        _say(f"[reproduce] {name}: {status} in {seconds:.0f} s")
        return dict(name=name, what=what, status=status, seconds=seconds, folder=out / name)

    if parallel:
        longest_first = sorted(studies, key=lambda st: -QUICK_SECONDS.get(st[0], 0))
        with ThreadPoolExecutor(max_workers=jobs) as pool:
            done = {r["name"]: r for r in pool.map(one, longest_first)}
        records = [done[st[0]] for st in studies]
    else:
        records = [one(st) for st in studies]
    from dula_jax.files import write_atomic

    out.mkdir(parents=True, exist_ok=True)
    report = out / "REPORT.md"
    write_atomic(report, markdown(records, out, quick=args.quick))
    print(f"wrote {report}")
    return 0 if all(r["status"] == "ok" or r["status"].startswith("skipped")
                    for r in records) else 1


def _say(line: str) -> None:
    with _STDERR_LOCK:
        print(line, file=sys.stderr, flush=True)


def _run_teeing_stderr(cmd, cwd, env, tag: str | None = None) -> tuple[int, str]:
    """Run ``cmd``; its stdout passes through, and so does its stderr: as it comes (progress bars
    stay live), or with ``tag`` line by line under that prefix, a progress bar's line as its
    last state. The last non-empty stderr line is kept for the report."""
    decode = codecs.getincrementaldecoder("utf-8")(errors="replace")
    pending, last = "", ""

    def finished(lines):
        nonlocal last
        for line in lines:
            final = line.rsplit("\r", 1)[-1].strip()  # a progress bar's last state
            if final:
                last = final
                if tag is not None:
                    _say(f"[{tag}] {final}")

    with subprocess.Popen(cmd, cwd=cwd, env=env, stderr=subprocess.PIPE) as proc:
        while chunk := proc.stderr.read1(65536):
            text = decode.decode(chunk)
            if tag is None:
                sys.stderr.write(text)
                sys.stderr.flush()
            *lines, pending = (pending + text).split("\n")
            finished(lines)
        finished([pending + decode.decode(b"", final=True)])
    return proc.returncode, last


def _load(folder: Path) -> dict | None:
    for name in ("results.json", "quick_results.json", "held_out.json"):
        path = folder / name
        if path.is_file():
            try:
                return json.loads(path.read_text())
            except (OSError, ValueError):
                return None
    return None


def _get(record, *keys):
    for k in keys:
        if not isinstance(record, dict) or k not in record:
            return None
        record = record[k]
    return record


def _deg(x) -> str:
    return "n/a" if x is None else f"{x:.1f} deg"


def paper_rows(out: Path) -> list[tuple[str, str, str]]:
    """(claim, the paper's number, ours) from the studies' results.json files."""
    rows = []
    est = _load(out / "estimation_study")
    pf = _get(est, "summary", "particle_filter_rest", "overall") or _get(
        est, "summary", "particle_filter", "overall")
    rows.append(("posture estimation, synthetic (median / upper quartile)", "< 5 / < 15 deg",
                 f"{_deg(_get(pf, 'median_deg'))} / {_deg(_get(pf, 'upper_quartile_deg'))}"
                 if pf else "n/a"))
    mocap = _load(out / "estimation_mocap")
    for p in ("ADL002", "ADL003"):
        st = _get(mocap, "participants", p, "stats", "particle_filter", "overall")
        rows.append((f"posture estimation, UE_ADL {p} (held out)", "< 5 / < 15 deg",
                     f"{_deg(_get(st, 'median_deg'))} / {_deg(_get(st, 'upper_quartile_deg'))}"
                     if st else "n/a"))
    gen = _load(out / "estimation_generalisation")
    chosen = _get(gen, "chosen", "chosen")
    for source, st in (_get(gen, "summary", chosen) or {}).items():
        o = st["overall"]
        rows.append((f"posture estimation, {source} (held out, the defaults a user gets)",
                     "< 5 / < 15 deg (the paper's goal on its own data)",
                     f"{_deg(o['median_deg'])} / {_deg(o['upper_quartile_deg'])}"))
    posture = _load(out / "posture_study")
    syn = _get(posture, "summary", "synthetic")
    if syn:
        rows.append(("initial posture (Eq. 6) lowers the task's mean RULA", "shown qualitatively",
                     f"{syn['performed']['mean']:.2f} performed -> "
                     f"{syn['start_gradient']['mean']:.2f} gradient / "
                     f"{syn['start_cem']['mean']:.2f} CEM"))
    tele = _load(out / "teleop_study")
    for row in (_get(tele, "paper_claims") or []):
        rows.append((row["claim"], row["paper"], row["ours"]))
    return rows


def markdown(records: list[dict], out: Path, quick: bool) -> str:
    lines = ["# dula-jax: every study", "",
             f"Written by `dula reproduce{' --quick' if quick else ''}` on "
             f"{time.strftime('%Y-%m-%d %H:%M')}" + (" (smoke runs: small sizes; the numbers "
                                                     "are not the studies' results)" if quick
                                                     else "") + ".", "",
             "| study | what | status | run time |", "|---|---|---|---:|"]
    for r in records:
        lines.append(f"| {r['name']} | {r['what']} | {r['status']} | {r['seconds']:.0f} s |")
    lines += ["", "## The paper's numbers beside ours", "", "| claim | paper | ours |",
              "|---|---|---|"]
    lines += [f"| {c} | {p} | {o} |" for c, p, o in paper_rows(out)]
    for r in records:
        folder: Path = r["folder"]
        lines += ["", f"## {r['name']}", "", f"{r['what']}: {r['status']}.", ""]
        md = next((folder / n for n in ("results.md", "quick_results.md", "held_out.md")
                   if (folder / n).is_file()), None)
        if md is not None:
            head = md.read_text().split("\n## Trials")[0].strip().splitlines()
            lines += [f"From `{md.relative_to(out)}`:", ""] + [
                "> " + ln if ln else ">" for ln in head[:60]] + [""]
        for png in sorted(folder.glob("*.png")) if folder.is_dir() else []:
            lines.append(f"![{png.stem}]({png.relative_to(out)})")
    return "\n".join(lines) + "\n"
