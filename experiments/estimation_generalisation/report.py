"""The study's Markdown and its figure of per-source deviation distributions."""

from __future__ import annotations

import numpy as np

from kinematics import JOINT_NAMES

from ..common.plotting import joint_boxplots, png, pyplot
from ..common.report import deviation_rows
from ..estimation_study.report import STAT_KEYS

MED, Q3 = STAT_KEYS
SOURCE_LABELS = {"synthetic": "today's generator", "adl_replay": "UE_ADL replay",
                 "reaches": "joint-space reaches"}
_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple")


def _cell(overall: dict, goal: dict) -> str:
    ok = overall[MED] < goal[MED] and overall[Q3] < goal[Q3]
    return f"{overall[MED]:.2f} / {overall[Q3]:.2f}" + ("" if ok else " (goal missed)")


def markdown(record: dict) -> str:
    """``{split}.md``: median / upper quartile per candidate and source, then per joint."""
    split, summary = record["split"], record["summary"]
    sources = list(record["sources"])
    title = {"tuning": "tuning sets", "held_out": "held-out sets"}[split]
    lines = [f"# Generalisation of the posture filter: {title}", "",
             f"{record['n_particles']} particles"
             + (f", trials cut to {record['steps']} steps (quick)" if record["steps"] else "")
             + f"; {record.get('seconds', 0.0):.0f} s, load average "
             f"{record['load_start']:.1f} -> {record.get('load_end', record['load_start']):.1f}.",
             "", "Sources: " + "; ".join(
                 f"{SOURCE_LABELS[s]} ({v['trials']} trials, {v['set']})"
                 for s, v in record["sources"].items()) + ".", "",
             "Absolute deviation of the posterior mean from the true joint angles, pooled over "
             "every frame and joint (degrees), median / upper quartile. Goal: under "
             f"{record['goal'][MED]:g} / {record['goal'][Q3]:g} on every source.", "",
             "| candidate | " + " | ".join(SOURCE_LABELS[s] for s in sources) + " |",
             "|---|" + "---|" * len(sources)]
    for name, per in summary.items():
        lines.append(f"| {name} | " + " | ".join(
            _cell(per[s]["overall"], record["goal"]) if s in per else "" for s in sources)
            + " |")
    if "chosen" in record:
        c = record["chosen"]
        lines += ["", f"Chosen on the tuning sets ({c['fixed_on']}, before this run): "
                  f"**{c['chosen']}** ({c['rule']})."]
    for name, per in summary.items():
        done = [s for s in sources if s in per]
        lines += ["", f"## {name}: per joint, median / upper quartile (deg)", "",
                  "| joint | " + " | ".join(SOURCE_LABELS[s] for s in done) + " |",
                  "|---|" + "---|" * len(done)]
        lines += deviation_rows([per[s] for s in done], JOINT_NAMES, STAT_KEYS)
        heights = per.get("adl_replay", {}).get("by_height")
        if heights:
            lines += ["", "UE_ADL replay by body height: " + ", ".join(
                f"{h} m {v[MED]:.2f} / {v[Q3]:.2f}" for h, v in heights.items()) + "."]
        covered = [s for s in done if "sd2_coverage_pct" in per[s]]
        if covered:
            lines += ["", f"## {name}: 2-sd coverage per joint (%)", "",
                      "Share of frames whose true angle is within 2 reported posterior sd of "
                      "the mean (the spread floor's std included). Goal of the calibration: "
                      "85-98 on every joint.", "",
                      "| joint | " + " | ".join(SOURCE_LABELS[s] for s in covered) + " |",
                      "|---|" + "---|" * len(covered)]
            for j in (*JOINT_NAMES, "overall"):
                cells = []
                for s in covered:
                    v = per[s]["sd2_coverage_pct"][j]
                    miss = j != "overall" and not 85.0 <= round(v) <= 98.0
                    cells.append(f"**{v:.0f}**" if miss else f"{v:.0f}")
                lines.append(f"| {j} | " + " | ".join(cells) + " |")
    learned = record["learned_from_adl001"]
    lines += ["", "## Learned from ADL001", "",
              "Rest posture (per-joint median, deg): "
              + ", ".join(f"{v:.1f}" for v in learned["rest_posture_deg"]) + ".", "",
              "Spread (per-joint sd, deg): "
              + ", ".join(f"{v:.1f}" for v in learned["spread_deg"]) + ".", "",
              "| candidate | rest posture (deg) | stiffness (1/s^2) |", "|---|---|---|"]
    for name, c in learned["candidates"].items():
        lines.append(f"| {name} | " + ", ".join(f"{v:.0f}" for v in c["rest_posture_deg"])
                     + " | " + ", ".join(f"{v:.3g}" for v in c["stiffness"]) + " |")
    return "\n".join(lines) + "\n"


def deviation_figure(devs: dict, names, sources, split: str) -> bytes:
    """Box plots (whiskers 1.5 IQR, no fliers) of the pooled deviation per source and
    candidate, with the goal's median and upper-quartile lines."""
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(2.2 + 2.2 * len(sources), 4.2))
    series = [(n, _COLOURS[i % len(_COLOURS)],
               [np.concatenate(devs[(n, s)]).ravel() for s in sources])
              for i, n in enumerate(names)]
    joint_boxplots(ax, series)
    ax.axhline(5.0, color="0.4", ls="--", lw=0.8, label="goal: median 5 deg")
    ax.axhline(15.0, color="0.4", ls=":", lw=0.8, label="goal: upper quartile 15 deg")
    ax.set_xticks(np.arange(len(sources)), [SOURCE_LABELS[s] for s in sources])
    ax.set_ylabel("|estimate - truth| per frame and joint (deg)")
    ax.set_title(f"Posture filter, {split.replace('_', '-')} sets")
    ax.legend(fontsize=7, loc="upper left")
    fig.tight_layout()
    return png(fig, 120)
