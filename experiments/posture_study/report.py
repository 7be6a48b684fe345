"""The posture study's results.md, box plots and RULA-over-time figures."""

from __future__ import annotations

import io
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from ..common.report import to_json, write_files  # noqa: E402
from .run import CONDITIONS  # noqa: E402

LABELS = {"performed": "as performed", "replay": "replay from recorded start",
          "start_gradient": "optimised start (gradient, DULA)",
          "start_cem": "optimised start (CEM, RULA)", "reconfigured": "reconfigured (clutch)"}


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    plt.close(fig)
    return buf.getvalue()


def markdown(results: dict) -> str:
    s = results["settings"]
    lines = ["# Posture study: initial posture (Eq. 6) and interface reconfiguration (Eq. 7)", "",
             "Exact RULA grand score per step (default `TaskParams`), per trial mean and maximum,",
             "then averaged over the trials of each group. Made by `python -m "
             "experiments.posture_study" + (" --quick" if s["quick"] else "") + "`.", "",
             f"Settings (fixed before any run): {s['n_steps']} steps per trial; "
             f"replay {s['replay']}; gradient: {s['gradient_steps']} L-BFGS steps on DULA"
             + (f" ({s['gradient_line_search']['kind']} line search, at most "
                f"{s['gradient_line_search']['max_steps']} steps)"
                if "gradient_line_search" in s else "") + " "
             f"(weights sha256 {s['dula_card']}...); CEM {s['cem']}; reconfiguration "
             f"{s['reconfiguration']}. ADL001 is development data; ADL002 and ADL003 are held "
             "out and were run once with these settings; nothing was tuned on any participant.",
             f"Run time {s['seconds']:.0f} s on a shared 2-core CPU (1-min load average "
             f"{s['load_average_1min']:.1f} at the end).", "",
             "| group | trials | " + " | ".join(LABELS[c] for c in CONDITIONS)
             + " | pauses per trial | feasible (gradient / CEM / clutch) |",
             "|---|---:|" + "---:|" * len(CONDITIONS) + "---:|---|"]
    for group, b in results["summary"].items():
        cells = [f"{b[c]['mean']:.2f} / {b[c]['max']:.2f}" for c in CONDITIONS]
        feas = " / ".join(f"{b[c]['feasible_share']:.0%}"
                          for c in ("start_gradient", "start_cem", "reconfigured"))
        lines.append(f"| {group} | {b['n_trials']} | " + " | ".join(cells)
                     + f" | {b['reconfigured']['pauses']:.2f} | {feas} |")
    lines += ["", "Cells: mean over trials of the per-trial mean / maximum RULA. Feasible: every "
              "step within the twist tolerance (the Eq. 6 / 7 constraint), valid postures.", "",
              "## Trials", "",
              "| trial | group | s | performed | replay | start grad | start CEM | reconfigured"
              " | pauses (s) | max twist err grad / CEM |",
              "|---|---|---:|---:|---:|---:|---:|---:|---|---|"]
    for r in results["trials"]:
        cells = [f"{r[c]['mean']:.2f} / {r[c]['max']}" for c in CONDITIONS]
        pauses = ", ".join(f"{t:.1f}" for t in r["reconfigured"]["pause_times_s"]) or "-"
        lines.append(f"| {r['participant']} {r['task']} | {r['group']} | "
                     f"{r['duration_s']:.1f} | " + " | ".join(cells) + f" | {pauses} | "
                     f"{r['start_gradient']['max_twist_error']:.2f} / "
                     f"{r['start_cem']['max_twist_error']:.2f} |")
    return "\n".join(lines) + "\n"


def boxplot_figure(results: dict) -> bytes:
    groups = list(results["summary"])
    fig, axes = plt.subplots(1, len(groups), figsize=(4.2 * len(groups), 3.8), squeeze=False)
    for ax, group in zip(axes[0], groups, strict=True):
        rs = [r for r in results["trials"] if r["group"] == group]
        ax.boxplot([[r[c]["mean"] for r in rs] for c in CONDITIONS])
        ax.set_xticks(range(1, len(CONDITIONS) + 1),
                      ["performed", "replay", "start\ngrad", "start\nCEM", "clutch"])
        ax.set_title(f"{group} ({len(rs)} trials)")
        ax.set_ylabel("per-trial mean RULA")
        ax.set_ylim(0.5, 7.5)
    return _png(fig)


def timeline_figure(series: list[dict], picks: list[int]) -> bytes:
    fig, axes = plt.subplots(len(picks), 1, figsize=(8, 2.6 * len(picks)), squeeze=False)
    for ax, i in zip(axes[:, 0], picks, strict=True):
        s = series[i]
        t = np.arange(len(s["performed"])) * s["dt"]
        for c in CONDITIONS:
            ax.step(t, s[c], where="post", label=LABELS[c], lw=1.2)
        for p in s["pause_steps"]:
            ax.axvline(p * s["dt"], color="k", ls=":", lw=1)
        ax.set_title(s["label"] + ("  (dotted: pauses)" if s["pause_steps"] else ""))
        ax.set_ylabel("RULA")
        ax.set_ylim(0.5, 7.5)
    axes[-1, 0].set_xlabel("time (s)")
    axes[0, 0].legend(fontsize=7, loc="upper right")
    return _png(fig)


def write_outputs(results: dict, series: list[dict], out: Path, quick: bool = False):
    """results.json, results.md, rula_boxplot.png, rula_over_time.png (``quick_`` prefixed)."""
    prefix = "quick_" if quick else ""
    first = {}
    for i, r in enumerate(results["trials"]):
        first.setdefault(r["source"], i)
    # Besides the first trial of each source, the trial with the most pauses.
    most = max(range(len(series)), key=lambda i: len(series[i]["pause_steps"]))
    picks = list(dict.fromkeys([*first.values(), most]))
    return write_files(out, {
        f"{prefix}results.json": to_json(results),
        f"{prefix}results.md": markdown(results),
        f"{prefix}rula_boxplot.png": boxplot_figure(results),
        f"{prefix}rula_over_time.png": timeline_figure(series, picks),
    })
