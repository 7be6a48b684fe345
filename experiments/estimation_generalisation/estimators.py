"""``--estimators``: the chosen default beside the paper's estimators on a split, with its
calibration.

Per source of the split (default the held-out sets), three estimators on every trial:

- the default fixed on the tuning sets (``chosen.json``), as the held-out stage runs it (the same
  keys), here with its weighted quantiles and RULA distribution on (``common.calibration``:
  coverage of the central 50% / 90% intervals and of mean +- 2 sd per joint, the share of
  frames whose true RULA is in the 90% credible set, the reliability diagram);
- the paper's filter (constant velocity, acceleration noise 0.5 rad/s^2, prior around the
  neutral posture: the synthetic study's ``PF``);
- Online-IK (3 restarts from the neutral posture: the synthetic study's).

Deviation as the study's (``run.source_record``). Nothing is chosen here: the default was fixed
before (``chosen.json``), and a held-out run of this adds estimators and measures to it. Writes
``{split}_estimators.json`` / ``.md`` after every source and ``{split}_reliability.png`` at the
end.
"""

from __future__ import annotations

import dataclasses
import os
import time
from pathlib import Path

import jax
import numpy as np
from tqdm import tqdm

from estimation import OnlineIKConfig, ParticleFilterConfig, online_ik, run_particle_filter
from kinematics import JOINT_NAMES

from ..common.calibration import (
    INTERVAL_LEVELS,
    calibration_record,
    coverage_table,
    reliability_png,
    rula_default_person,
)
from ..common.report import to_json, write_files
from .candidates import candidates
from .report import SOURCE_LABELS
from .run import KEY_SEED, MED, Q3, QUICK, read_chosen, source_record, split_trials
from .sources import SOURCES, Trial

ESTIMATORS = {"default": "the default (chosen.json)", "paper_pf": "paper's PF",
              "online_ik": "Online-IK"}
PAPER_PF_ACCEL = 0.5  # rad/s^2, the synthetic study's paper filter


def _true_rula():
    return jax.jit(jax.vmap(rula_default_person))


def run_trial(i: int, tr: Trial, key, configs: dict, steps: int | None, score) -> dict:
    """The three estimators on one trial: deviations (deg) and seconds (the first trial's
    include compiling), and for the default its std, quantiles (deg), RULA distribution and
    the true RULA per frame."""
    obs, q = tr.obs, tr.q
    if steps is not None:
        obs, q = jax.tree.map(lambda a: a[:steps], obs), q[:steps]
    n = q.shape[0]
    k = jax.random.fold_in(key, i)
    seconds, estimates = {}, {}
    for name, run in (("default", run_particle_filter), ("paper_pf", run_particle_filter),
                      ("online_ik", online_ik)):
        t = time.perf_counter()
        estimates[name] = jax.block_until_ready(run(k, obs, tr.params, configs[name]))
        seconds[name] = time.perf_counter() - t
    out = estimates["default"][1]
    mean = np.asarray(out.mean)[:n]
    return {"dev": {"default": np.degrees(np.abs(mean - q)),
                    "paper_pf": np.degrees(np.abs(np.asarray(estimates["paper_pf"][1].mean)[:n]
                                                  - q)),
                    "online_ik": np.degrees(np.abs(np.asarray(estimates["online_ik"].q)[:n]
                                                   - q))},
            "seconds": seconds,
            "truth": np.degrees(q), "mean": np.degrees(mean),
            "std": np.degrees(np.asarray(out.std)[:n]),
            "quantiles": np.degrees(np.asarray(out.quantiles)[:n]),
            "probs": np.asarray(out.risk_histogram)[:n],
            "true_rula": np.asarray(score(q))}


def estimators_on_split(out: Path, split: str = "held_out", *, quick: bool = False,
                        sources=SOURCES, n_particles: int = 2000, data=None) -> dict:
    """The default of ``chosen.json`` beside the paper's PF and Online-IK on ``split``'s
    trials (module docstring); returns the record written to ``{split}_estimators.json``."""
    chosen = read_chosen(out, quick)
    n_particles = QUICK["particles"] if quick else n_particles
    steps = QUICK["steps"] if quick else None
    load0, t0 = os.getloadavg()[0], time.perf_counter()
    trials, sizes, motion, loo = split_trials(split, sources, quick, data)
    name = chosen["chosen"]

    def calibrated(m) -> ParticleFilterConfig:  # the chosen candidate with its RULA and quantiles
        return dataclasses.replace(candidates(m, n_particles)[name], risk_fn=rula_default_person,
                                   quantile_levels=INTERVAL_LEVELS)

    every, per_group = calibrated(motion), {g: calibrated(m) for g, m in loo.items()}

    paper = ParticleFilterConfig(n_particles=n_particles, prior_mean=np.zeros(10),
                                 accel_std=PAPER_PF_ACCEL)
    ik = OnlineIKConfig(n_restarts=3, initial_q=np.zeros(10))
    key, score = jax.random.key(KEY_SEED[split]), _true_rula()
    record = {"split": split, "quick": quick, "n_particles": n_particles, "steps": steps,
              "chosen": chosen, "estimators": ESTIMATORS, "load_start": load0,
              "sources": {}}
    curves = {}
    for src in sources:
        t = time.perf_counter()
        rows = [run_trial(i, tr, key, {"default": per_group[tr.group] if tr.group else every,
                                       "paper_pf": paper,
                                       "online_ik": ik}, steps, score)
                for i, tr in enumerate(tqdm(trials[src], desc=f"estimators {src}",
                                            leave=False))]
        cat = {k: np.concatenate([r[k] for r in rows])
               for k in ("truth", "mean", "std", "quantiles", "probs", "true_rula")}
        calib = calibration_record(cat["truth"], cat["mean"], cat["std"], cat["quantiles"],
                                   JOINT_NAMES, cat["probs"], cat["true_rula"])
        record["sources"][src] = {
            "set": sizes[src], "seconds": time.perf_counter() - t,
            "estimators": {e: source_record(trials[src], [r["dev"][e] for r in rows],
                                            sum(r["seconds"][e] for r in rows))
                           for e in ESTIMATORS},
            "calibration": calib}
        curves[SOURCE_LABELS[src]] = calib["reliability"]
        record["seconds"], record["load_end"] = time.perf_counter() - t0, os.getloadavg()[0]
        write_files(out, {f"{split}_estimators.json": to_json(record),
                          f"{split}_estimators.md": markdown(record)})
    write_files(out, {f"{split}_reliability.png": reliability_png(
        curves, f"{split.replace('_', '-')} sets, the default ({name})")})
    return record


def markdown(record: dict) -> str:
    """The report of ``estimators_on_split``'s record."""
    split, srcs = record["split"], list(record["sources"])
    sets = {"tuning": "tuning sets", "held_out": "held-out sets"}[split]
    lines = [f"# Estimators on the {sets}, and the default's calibration", "",
             f"{record['n_particles']} particles; {record['seconds']:.0f} s, load average "
             f"{record['load_start']:.1f} -> {record['load_end']:.1f}. The default: "
             f"**{record['chosen']['chosen']}**, fixed on the tuning sets "
             f"({record['chosen']['fixed_on']}, `chosen.json`); the paper's PF (constant "
             f"velocity, {PAPER_PF_ACCEL} rad/s^2, prior around the neutral posture) and "
             "Online-IK (3 restarts from the neutral posture) beside it. Nothing was chosen "
             "from this run.", "",
             "Sources: " + "; ".join(f"{SOURCE_LABELS[s]} ({record['sources'][s]['set']})"
                                     for s in srcs) + ".", "",
             "## Absolute deviation from the truth, median / upper quartile (deg)", "",
             "| estimator | " + " | ".join(SOURCE_LABELS[s] for s in srcs) + " |",
             "|---" * (len(srcs) + 1) + "|"]
    for e, label in ESTIMATORS.items():
        cells = [record["sources"][s]["estimators"][e]["overall"] for s in srcs]
        lines.append(f"| {label} | " + " | ".join(f"{c[MED]:.2f} / {c[Q3]:.2f}"
                                                  for c in cells) + " |")
    for s in srcs:
        recs = record["sources"][s]["estimators"]
        lines += ["", f"## {SOURCE_LABELS[s]}: per joint, median / upper quartile (deg)", "",
                  "| joint | " + " | ".join(ESTIMATORS.values()) + " |",
                  "|---" * (len(ESTIMATORS) + 1) + "|"]
        for j in [*JOINT_NAMES, "overall"]:
            cells = [recs[e]["overall"] if j == "overall" else recs[e]["per_joint"][j]
                     for e in ESTIMATORS]
            lines.append(f"| {j} | " + " | ".join(f"{c[MED]:.1f} / {c[Q3]:.1f}"
                                                  for c in cells) + " |")
    lines += ["", "## The default's calibration", "",
              "Coverage (%) of the central 50% / 90% intervals (the cloud's weighted quantiles, "
              "the spread floor's jitter included) and of mean +- 2 reported sd per joint, and "
              "the share of frames whose true RULA (`rula_default_person` of the truth) is in "
              "the 90% credible set. Goal of the calibration: 2 sd 85-98 on every joint, RULA "
              "in the 90% set on >= 90% of frames. Reliability diagram: "
              f"`{split}_reliability.png`.", ""]
    lines += coverage_table({SOURCE_LABELS[s]: record["sources"][s]["calibration"]
                             for s in srcs}, JOINT_NAMES)
    return "\n".join(lines) + "\n"
