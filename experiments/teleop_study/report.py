"""The teleoperation study's results: results.json, results.md and the figures, written whole."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..common.report import to_json, write_files
from . import plots


def _f(x, digits=2) -> str:
    return "n/a" if x is None or not np.isfinite(x) else f"{x:.{digits}f}"


def _rows(rows, **match):
    return [r for r in rows if all(r[k] == v for k, v in match.items())]


def _mean(rows, key):
    vals = [r[key] for r in rows if np.isfinite(r[key])]
    return float(np.mean(vals)) if vals else float("nan")


def _median(rows, key):
    vals = [r[key] for r in rows if np.isfinite(r[key])]
    return float(np.median(vals)) if vals else float("nan")


def summarise(rows: list[dict], cfg, walls: dict, timing: dict, info: dict) -> dict:
    """Per (method, posture, alpha): means over tasks and people; the paper's claims."""
    table = []
    for method in cfg.methods:
        for posture in cfg.postures:
            for alpha in cfg.alphas:
                rs = _rows(rows, method=method, posture=posture, alpha=float(alpha))
                if not rs:
                    continue
                table.append(dict(
                    method=method, posture=posture, alpha=float(alpha), runs=len(rs),
                    completed=float(np.mean([np.isfinite(r["completion_time"]) for r in rs])),
                    completion_time_median=_median(rs, "completion_time"),
                    rula_applied_mean=_mean(rs, "rula_applied_mean"),
                    rula_suggested_mean=_mean(rs, "rula_suggested_mean"),
                    share_above_4=float(np.mean(np.concatenate(
                        [r["applied"][r["t"] <= (r["completion_time"] if np.isfinite(
                            r["completion_time"]) else np.inf)] > 4 for r in rs]))),
                    suggestion_feasible=_mean(rs, "suggestion_feasible"),
                    suggestion_shown=_mean(rs, "suggestion_shown"),
                    estimation_median_deg=_mean(rs, "estimation_median_deg"),
                    tracking_mean_mm=_mean(rs, "tracking_mean_mm")))
    return dict(settings=info, table=table, wall_s=walls,
                suggestion_ms={m: dict(median=float(np.median(t)), p90=float(np.percentile(t, 90)))
                               for m, t in timing.items()},
                paper_claims=claims(table, timing, cfg),
                runs=[{k: v for k, v in r.items() if not isinstance(v, np.ndarray)}
                      for r in rows])


def _cell(table, **match):
    hits = [r for r in table if all(r[k] == v for k, v in match.items())]
    return hits[0] if hits else None


def claims(table, timing, cfg) -> list[dict]:
    """The paper's statements on its teleoperation study beside what this run measured (the
    estimate in the loop, alpha 0.75 against 0)."""
    out = []
    hi = 0.75 if 0.75 in cfg.alphas else max(cfg.alphas)

    posture = _posture(cfg)

    def pair(method, key):
        a, b = _cell(table, method=method, posture=posture, alpha=0.0), _cell(
            table, method=method, posture=posture, alpha=float(hi))
        return (a[key] if a else float("nan")), (b[key] if b else float("nan"))

    for m in cfg.methods:
        r0, r1 = pair(m, "rula_applied_mean")
        out.append(dict(claim=f"correction lowers the applied posture's RULA ({m}, alpha {hi:g} "
                              f"vs 0, {_posture(cfg)} posture)", paper="lower (figure result1)",
                        ours=f"{_f(r0)} -> {_f(r1)}"))
        t0, t1 = pair(m, "completion_time_median")
        out.append(dict(claim=f"correction lengthens the task ({m})", paper="longer",
                        ours=f"{_f(t0, 1)} s -> {_f(t1, 1)} s (median)"))
    if {"cem", "gradient"} <= set(cfg.methods):
        c = _cell(table, method="cem", posture=_posture(cfg), alpha=float(hi))
        g = _cell(table, method="gradient", posture=_posture(cfg), alpha=float(hi))
        if c and g:
            out.append(dict(claim="gradient-free suggestions have the lower RULA",
                            paper="yes (median)",
                            ours=f"CEM {_f(c['rula_suggested_mean'])} vs gradient "
                                 f"{_f(g['rula_suggested_mean'])} (mean)"))
            out.append(dict(claim="the applied posture is lower with gradient-based suggestions",
                            paper="yes",
                            ours=f"CEM {_f(c['rula_applied_mean'])} vs gradient "
                                 f"{_f(g['rula_applied_mean'])}"))
            out.append(dict(claim="gradient-based avoids postures above RULA 4",
                            paper="yes (figure result1)",
                            ours=f"share of steps above 4: CEM {_f(100 * c['share_above_4'], 1)}%"
                                 f" vs gradient {_f(100 * g['share_above_4'], 1)}%"))
            out.append(dict(claim="gradient-based completes the task sooner", paper="yes",
                            ours=f"CEM {_f(c['completion_time_median'], 1)} s vs gradient "
                                 f"{_f(g['completion_time_median'], 1)} s (median)"))
    if timing:
        parts = [f"{m} {np.median(t):.0f} ms" for m, t in timing.items()]
        out.append(dict(claim="time per suggestion", paper="CEM (10,000 samples): 2.7 min per "
                        "iteration; gradient: tenths of a second", ours=", ".join(parts) +
                        " (median, after compile; CEM at the loop's 2,000 x 10)"))
    return out


def markdown(summary: dict) -> str:
    s = summary["settings"]
    lines = ["# Teleoperation study: postural correction in the loop", "",
             f"`python -m experiments.teleop_study{' --quick' if s['quick'] else ''}`: "
             f"tasks {', '.join(s['tasks'])}; alpha {', '.join(f'{a:g}' for a in s['alphas'])}; "
             f"{s['n_people']} simulated people (heights "
             f"{', '.join(f'{h:.2f}' for h in s['heights'])} m); {s['duration_s']:.0f} s per "
             f"run at {s['control_hz']:.0f} Hz, suggestions and re-plans at {s['plan_hz']:.0f} Hz;"
             f" {s['n_particles']} particles; follower: {s['follower']}. Run time "
             f"{s['seconds']:.0f} s (load average {s['load_average_1min']:.1f})."
             + (" **Partial: the conditions finished so far.**" if s.get("partial") else ""),
             "",
             "## The paper's claims beside ours", "", "| claim | paper | ours |", "|---|---|---|"]
    lines += [f"| {c['claim']} | {c['paper']} | {c['ours']} |" for c in summary["paper_claims"]]
    lines += ["", "## Per method, posture source and alpha (means over tasks and people)", "",
              "| method | posture | alpha | runs | completed | completion (s, median) | "
              "applied RULA | suggested RULA | steps > 4 | feasible suggestions | "
              "shown suggestions | estimate median dev | follower tracking |",
              "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|"]
    for r in summary["table"]:
        lines.append(
            f"| {r['method']} | {r['posture']} | {r['alpha']:g} | {r['runs']} | "
            f"{100 * r['completed']:.0f}% | {_f(r['completion_time_median'], 1)} | "
            f"{_f(r['rula_applied_mean'])} | {_f(r['rula_suggested_mean'])} | "
            f"{100 * r['share_above_4']:.1f}% | {100 * r['suggestion_feasible']:.0f}% | "
            f"{_f(100 * r.get('suggestion_shown', float('nan')), 0)}% | "
            f"{_f(r['estimation_median_deg'], 1)} deg | {_f(r['tracking_mean_mm'], 1)} mm |")
    lines += ["", "Time per suggestion (ms, after compile): " + ", ".join(
        f"{m} median {v['median']:.1f} (p90 {v['p90']:.1f})"
        for m, v in summary["suggestion_ms"].items()) + ".", "",
        "Wall time per condition (s, every run of it batched): " + ", ".join(
            f"{k} {v:.0f}" for k, v in summary["wall_s"].items()) + "."]
    return "\n".join(lines) + "\n"


def _posture(cfg) -> str:
    """The posture source the figures show: the estimate in the loop where it was run."""
    return "estimate" if "estimate" in cfg.postures else cfg.postures[0]


def _series(rows, cfg):
    """The first person's first task: RULA over time per method at alpha 0 and the highest."""
    hi = 0.75 if 0.75 in cfg.alphas else max(cfg.alphas)
    posture = _posture(cfg)
    out = {}
    for m in cfg.methods:
        first = [r for r in rows if r["method"] == m and r["posture"] == posture
                 and r["task"] == cfg.tasks[0]]
        if not first:
            continue
        person = first[0]["person"]
        r0 = _rows(first, person=person, alpha=0.0)
        r1 = _rows(first, person=person, alpha=float(hi))
        if not (r0 and r1):
            continue
        out[m] = dict(t=r1[0]["t"], suggested=r1[0]["suggested"], uncorrected=r0[0]["applied"],
                      corrected=r1[0]["applied"], alpha=hi,
                      done=dict(uncorrected=r0[0]["completion_time"],
                                corrected=r1[0]["completion_time"]))
    return out


def figures(rows, cfg, timing) -> dict[str, bytes]:
    hi = 0.75 if 0.75 in cfg.alphas else max(cfg.alphas)
    files = {}
    series = _series(rows, cfg)
    if series:
        files["rula_over_time.png"] = plots.rula_over_time(
            series, f"task {cfg.tasks[0]}, {_posture(cfg)} posture in the loop, first person")
    boxes = {}
    for m in cfg.methods:
        rs = _rows(rows, method=m, posture=_posture(cfg), alpha=float(hi))
        if rs:
            boxes[m] = dict(suggested=np.concatenate([r["suggested"] for r in rs]),
                            applied=np.concatenate([r["applied"] for r in rs]))
    if boxes:
        files["comparison_boxplot.png"] = plots.comparison_boxes(boxes)
    times, rula = {}, {}
    for m in cfg.methods:
        for p in cfg.postures:
            label = f"{m}, {p} posture"
            times[label] = [[r["completion_time"] for r in _rows(rows, method=m, posture=p,
                                                                  alpha=float(a))]
                            for a in cfg.alphas]
            rula[label] = [[r["rula_applied_mean"] for r in _rows(rows, method=m, posture=p,
                                                                   alpha=float(a))]
                           for a in cfg.alphas]
    files["completion_vs_alpha.png"] = plots.completion_against_alpha(list(cfg.alphas), times,
                                                                      rula)
    if timing:
        files["suggestion_time.png"] = plots.suggestion_times(timing)
    return files


def write_outputs(summary: dict, figs: dict[str, bytes], out: Path) -> list[Path]:
    files = {"results.json": to_json(_clean(summary)), "results.md": markdown(summary)}
    files.update(figs)
    return write_files(out, files)


def _clean(x):
    """NaN and inf as null, numpy scalars as numbers: valid JSON."""
    if isinstance(x, dict):
        return {k: _clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_clean(v) for v in x]
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x
