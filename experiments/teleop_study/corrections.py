"""The teleop study's comparison of corrections: none, postural suggestion, interface
reconfiguration (Eq. 7 in the loop) and the automatic coupling correction, on the same tasks and
people.

``python -m experiments.teleop_study --corrections [--quick] [--posture true|estimate]
[--follower ideal|mjx]`` writes ``corrections.md``, ``corrections.json`` and
``corrections.png`` (time-averaged exact RULA of the applied posture and completion time per
correction, per task) under ``--out``.

Every correction is one setting of one program: the loop is compiled once with the CEM
suggestion, ``LoopConfig.reconfigure`` and ``LoopConfig.correction`` all present, and each
correction turns them on or off by traced numbers (``alpha``, ``PauseConfig.max_pauses``,
``CorrectionConfig.max_corrections``, arguments of the compiled ``teleop.simulate_batch``). Each
correction is one batch of every task and person (the same shapes, so no new compile), so that
a batch's solvers run only at the plan periods where its own runs need them. The people start
as in the main study (the hand where the task's path is centred in the leader's workspace, the
posture nearest their preferred one), with the same keys under every correction.
"""

from __future__ import annotations

import dataclasses
import os
import time

import jax
import jax.numpy as jnp
import numpy as np

import dula_jax as D
import teleop as T

from ..common.plotting import png, pyplot
from ..common.report import to_json, write_files
from ..estimation_study.synthetic_motion import make_participants
from .report import _clean
from .run import TASKS, batch_inputs, make_follower, make_tasks

# name: (alpha, max_pauses, max_corrections, the pause's RULA threshold)
CORRECTIONS = {
    "none": (0.0, 0, 0, 5.0),
    "suggestion": (0.75, 0, 0, 5.0),
    "reconfiguration": (0.0, 3, 0, 5.0),
    "reconfiguration-4": (0.0, 3, 0, 4.0),
    "coupling": (0.0, 0, 8, 5.0),
    "suggestion+reconfiguration-4": (0.75, 3, 0, 4.0),
    "suggestion+coupling": (0.75, 0, 8, 5.0),
}
LABEL = {"none": "none (alpha 0)", "suggestion": "suggestion (alpha 0.75)",
         "reconfiguration": "reconfiguration (Eq. 7, RULA >= 5)",
         "reconfiguration-4": "reconfiguration (Eq. 7, RULA >= 4)",
         "coupling": "coupling scale/offset",
         "suggestion+reconfiguration-4": "suggestion + reconfiguration (RULA >= 4)",
         "suggestion+coupling": "suggestion + coupling"}


@dataclasses.dataclass(frozen=True)
class CorrectionsConfig:
    """What the comparison runs."""

    tasks: tuple[str, ...] = TASKS
    corrections: tuple[str, ...] = tuple(CORRECTIONS)
    posture: str = "true"
    n_people: int = 2
    n_plans: int = 120  # 12 s
    n_particles: int = 300
    cem_samples: int = 1000
    cem_iters: int = 8
    follower: str = "ideal"
    hold_s: float = 0.5
    seed: int = 0

    @classmethod
    def quick(cls) -> CorrectionsConfig:
        return cls(tasks=("reach_place",), n_people=1, n_plans=60)

    def __post_init__(self):
        unknown = [c for c in self.corrections if c not in CORRECTIONS]
        if unknown:
            raise ValueError(f"unknown corrections {unknown} (choose from {list(CORRECTIONS)})")
        if self.posture not in ("true", "estimate"):
            raise ValueError(f"posture must be 'true' or 'estimate', got {self.posture!r}")


def loop_config(cfg: CorrectionsConfig, correction: str) -> T.LoopConfig:
    """The loop's settings for one correction (one program for all of them)."""
    _, pauses, corrections, threshold = CORRECTIONS[correction]
    return T.LoopConfig(
        n_plans=cfg.n_plans, posture=cfg.posture,
        suggest=T.cem_suggestion(cfg.cem_samples, cfg.cem_iters),
        filter=T.default_filter(cfg.n_particles),
        reconfigure=T.PauseConfig(max_pauses=pauses, risk_threshold=threshold,
                                  hold_s=cfg.hold_s),
        correction=T.CorrectionConfig(max_corrections=corrections))


def run_corrections(cfg: CorrectionsConfig, on_correction=None) -> tuple[list[dict], dict]:
    """Every task x person for each correction, one batch per correction (the same program:
    every batch has the same shapes), so that a batch's solvers run only where its own runs
    need them. Returns per-run summaries and the wall time per correction (s, the first
    includes the compile). ``on_correction(rows, walls)`` is called after each batch."""
    people = make_participants(seed=cfg.seed, n=max(cfg.n_people, 1))[:cfg.n_people]
    tasks, counts, starts = make_tasks(cfg.tasks)
    follower = make_follower(_as_study(cfg))
    grid = [(i, k) for i in range(len(cfg.tasks)) for k in range(len(people))]
    it = np.array([i for i, _ in grid])
    kp = np.array([k for _, k in grid])
    params_b, task_b, q0, f_start = batch_inputs(people, tasks, counts, starts, follower, it, kp)
    # The same key for a (task, person) under every correction: the same sensing noise and
    # suggestion samples, so the corrections differ only by what they do.
    keys = jnp.stack([jax.random.fold_in(jax.random.key(cfg.seed), i * 100 + k)
                      for i, k in grid])
    score = jax.jit(jax.vmap(lambda q, p: D.score_joints(q, p).grand, in_axes=(0, None)))
    dt = 0.01
    rows, walls = [], {}
    for c in cfg.corrections:
        alpha = jnp.full(len(grid), CORRECTIONS[c][0])
        t0 = time.perf_counter()
        runs = jax.block_until_ready(T.simulate_batch(keys, q0, params_b, task_b, alpha,
                                                      follower, loop_config(cfg, c), f_start))
        walls[c] = time.perf_counter() - t0
        runs = jax.tree.map(np.asarray, runs)
        for n, (i, k) in enumerate(grid):
            run = jax.tree.map(lambda x, n=n: x[n], runs)
            applied = np.asarray(score(run.q, people[k].params))
            done = T.completion_time(run, counts[i])
            until = np.asarray(run.t) <= (done if np.isfinite(done) else np.inf)
            rows.append(dict(
                task=cfg.tasks[i], correction=c, person=people[k].name,
                height=people[k].height, completion_time=done, completed=bool(np.isfinite(done)),
                goals_reached=int(min(np.max(run.goal), counts[i])), n_goals=counts[i],
                rula_applied_mean=float(np.mean(applied[until])),
                share_above_4=float(np.mean(applied[until] > 4)),
                n_pauses=int(run.n_pauses[-1]),
                paused_s=float(np.sum(~run.engaged[until]) * dt),
                n_corrections=int(run.n_corrections[-1]),
                final_scale=[float(x) for x in run.scale[-1]],
                estimation_median_deg=float(np.degrees(np.median(np.abs(run.q_belief
                                                                        - run.q))))))
        print(f"corrections: {c}: {walls[c]:.0f} s", flush=True)
        if on_correction is not None:
            on_correction(rows, walls)
    return rows, walls


def _as_study(cfg: CorrectionsConfig):
    from .run import StudyConfig

    return StudyConfig(follower=cfg.follower, seed=cfg.seed)


def summarise(rows: list[dict], cfg: CorrectionsConfig, walls: dict, info: dict) -> dict:
    """Per (task, correction) and per correction over tasks: means over people."""
    def block(rs):
        done = [r["completion_time"] for r in rs if r["completed"]]
        return dict(runs=len(rs), completed=float(np.mean([r["completed"] for r in rs])),
                    rula_applied_mean=float(np.mean([r["rula_applied_mean"] for r in rs])),
                    share_above_4=float(np.mean([r["share_above_4"] for r in rs])),
                    completion_time_mean=float(np.mean(done)) if done else float("nan"),
                    n_pauses=float(np.mean([r["n_pauses"] for r in rs])),
                    paused_s=float(np.mean([r["paused_s"] for r in rs])),
                    n_corrections=float(np.mean([r["n_corrections"] for r in rs])))

    done = [c for c in cfg.corrections if any(r["correction"] == c for r in rows)]
    per_task = [dict(task=t, correction=c, **block([r for r in rows if r["task"] == t
                                                    and r["correction"] == c]))
                for t in cfg.tasks for c in done]
    overall = [dict(correction=c, **block([r for r in rows if r["correction"] == c]))
               for c in done]
    return dict(settings=info, wall_s=walls, overall=overall, per_task=per_task, runs=rows)


def _f(x, digits=2):
    return "n/a" if x is None or not np.isfinite(x) else f"{x:.{digits}f}"


def markdown(summary: dict) -> str:
    s = summary["settings"]
    lines = [
        "# Teleoperation study: the corrections compared",
        "",
        f"`python -m experiments.teleop_study --corrections{' --quick' if s['quick'] else ''}`: "
        f"tasks {', '.join(s['tasks'])}; {s['n_people']} simulated people (heights "
        f"{', '.join(f'{h:.2f}' for h in s['heights'])} m); {s['duration_s']:g} s per run at "
        f"100 Hz, re-plans at 10 Hz; posture source: {s['posture']}; follower: {s['follower']}; "
        f"CEM suggestions {s['cem']}. Reconfiguration: pause when the exact RULA of the belief "
        f"stays at or above the threshold for {s['hold_s']:g} s (at most 3 pauses, 2 s apart, "
        f"resume within 5 degrees or after 3 s); coupling: scale 0.5-2 per axis, offset up to "
        f"8 cm per axis, drifting in at 2 cm/s, chosen at the start and at each goal (at most "
        f"8). Run time {s['seconds']:.0f} s (one batch per correction, one compile; load "
        f"average {s['load_average_1min']:.1f}), {s['date']}"
        f"{'; PARTIAL: the corrections not listed are still running' if s['partial'] else ''}.",
        "",
        "Time-averaged exact RULA of the applied posture until the task is done (or the run "
        "ends), and the completion time, which counts the pauses.",
        "",
        "## Per correction (means over tasks and people)",
        "",
        "| correction | runs | completed | applied RULA | steps > 4 | completion (s, mean of "
        "completed) | pauses | paused (s) | coupling corrections |",
        "|---|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in summary["overall"]:
        lines.append(f"| {LABEL[r['correction']]} | {r['runs']} | {100 * r['completed']:.0f}% | "
                     f"{_f(r['rula_applied_mean'])} | {100 * r['share_above_4']:.1f}% | "
                     f"{_f(r['completion_time_mean'], 1)} | {_f(r['n_pauses'], 1)} | "
                     f"{_f(r['paused_s'], 1)} | {_f(r['n_corrections'], 1)} |")
    lines += ["", "## Per task", "",
              "| task | correction | completed | applied RULA | steps > 4 | completion (s) | "
              "pauses | coupling corrections |",
              "|---|---|---:|---:|---:|---:|---:|---:|"]
    for r in summary["per_task"]:
        lines.append(f"| {r['task']} | {LABEL[r['correction']]} | {100 * r['completed']:.0f}% | "
                     f"{_f(r['rula_applied_mean'])} | {100 * r['share_above_4']:.1f}% | "
                     f"{_f(r['completion_time_mean'], 1)} | {_f(r['n_pauses'], 1)} | "
                     f"{_f(r['n_corrections'], 1)} |")
    lines += ["", "![corrections](corrections.png)", ""]
    return "\n".join(lines)


def figure(summary: dict, corrections, tasks) -> bytes:
    """Applied RULA and completion time per correction, grouped by task."""
    plt = pyplot()
    fig, axes = plt.subplots(1, 2, figsize=(12.5, 4.0))
    n_c = len(corrections)
    width = 0.8 / n_c
    x = np.arange(len(tasks))
    colours = plt.get_cmap("tab10")
    for j, c in enumerate(corrections):
        rs = [next(r for r in summary["per_task"] if r["task"] == t and r["correction"] == c)
              for t in tasks]
        for ax, key in zip(axes, ("rula_applied_mean", "completion_time_mean"), strict=True):
            values = [np.nan if r[key] is None else r[key] for r in rs]  # None: from JSON
            ax.bar(x + (j - (n_c - 1) / 2) * width, values, width,
                   color=colours(j), label=LABEL[c])
    axes[0].set_ylabel("time-averaged exact RULA, applied posture")
    axes[1].set_ylabel("completion time (s), completed runs")
    for ax in axes:
        ax.set_xticks(x, tasks)
    axes[0].set_ylim(1, None)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=min(n_c, 4), fontsize=8,
               frameon=False)
    fig.suptitle(f"corrections compared ({summary['settings']['posture']} posture, "
                 f"{summary['settings']['follower']} follower); no bar: no run completed")
    fig.tight_layout(rect=(0, 0.12, 1, 1))
    return png(fig, dpi=110)


def main(cfg: CorrectionsConfig, out, quick: bool) -> list:
    """Run, summarise and write the comparison (after each correction, so a long run keeps
    what it finished); returns the paths written."""
    t0 = time.perf_counter()
    people = make_participants(seed=cfg.seed, n=max(cfg.n_people, 1))[:cfg.n_people]

    def write(rows, walls, partial):
        info = dict(tasks=list(cfg.tasks), corrections=list(cfg.corrections),
                    posture=cfg.posture, n_people=cfg.n_people,
                    heights=[p.height for p in people], duration_s=cfg.n_plans * 0.1,
                    follower={"mjx": "KUKA LWR-4 in MuJoCo MJX", "ideal": "ideal"}[cfg.follower],
                    cem=f"{cfg.cem_samples} x {cfg.cem_iters}", hold_s=cfg.hold_s, quick=quick,
                    seconds=time.perf_counter() - t0,
                    load_average_1min=os.getloadavg()[0], partial=partial,
                    date=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()))
        summary = summarise(rows, cfg, walls, info)
        done = [c for c in cfg.corrections if c in walls]
        return write_files(out, {"corrections.json": to_json(_clean(summary)),
                                 "corrections.md": markdown(summary),
                                 "corrections.png": figure(summary, done, cfg.tasks)})

    rows, walls = run_corrections(cfg, on_correction=lambda r, w: write(r, w, True))
    return write(rows, walls, False)
