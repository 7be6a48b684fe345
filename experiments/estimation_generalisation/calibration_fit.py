"""The user default's spread floor on the tuning sets of every source: how it covers, and the
floor fitted to them.

The default a user gets (``candidates.user_default``, locked on at the first sample) is run
once on each source's tuning set with the keys of the tuning stage (so its estimates are that
stage's), recording its cloud's covariance per step (``common.floor_fit.run_capturing``). Then,
offline: the 2-sd coverage of the shipped floor per source and joint, and the per-joint std
whose coverage, averaged over the sources (each counts alike, whatever its frames), is the
target on every joint (``common.floor_fit.fit_floor``, every direction as shipped). No
held-out set is read. ``--calibration-fit`` of the study writes calibration_fit.json / .md.
"""

from __future__ import annotations

import os
from pathlib import Path

import jax
import numpy as np
from tqdm import tqdm

from kinematics import JOINT_NAMES

from ..common import floor_fit
from ..common.report import to_json, write_files
from .candidates import candidates
from .run import KEY_SEED, QUICK, split_trials
from .sources import SOURCES

TARGET = 0.935  # the estimation studies' fitting target: the middle of the goal's 85-98%


def _source_data(trials, config_for, key, steps) -> floor_fit.FloorData:
    parts = []
    for i, tr in enumerate(tqdm(trials, leave=False)):
        obs, q = tr.obs, tr.q
        if steps is not None:
            obs, q = jax.tree.map(lambda a: a[:steps], obs), q[:steps]
        cfg = config_for(tr)
        outputs, cov = floor_fit.run_capturing(jax.random.fold_in(key, i), obs, tr.params, cfg)
        parts.append(floor_fit.floor_data(q, outputs, cov, tr.params, cfg.noise,
                                          cfg.spread.n_free, cfg.spread.std))
    return floor_fit.pool(parts)


def calibration_fit(out: Path, *, quick: bool = False, sources=SOURCES, n_particles: int = 2000,
                    data=None, target: float = TARGET) -> dict:
    """The default on the tuning sets, its floor's coverage per source and the fitted floor."""
    n_particles = QUICK["particles"] if quick else n_particles
    steps = QUICK["steps"] if quick else None
    trials, sizes, motion, loo = split_trials("tuning", sources, quick, data)
    every = candidates(motion, n_particles)["working"]
    per_group = {g: candidates(m, n_particles)["working"] for g, m in loo.items()}
    config_for = lambda tr: per_group[tr.group] if tr.group else every  # noqa: E731
    spread = every.spread
    shipped = np.broadcast_to(np.asarray(spread.std, float), (len(JOINT_NAMES),))
    key = jax.random.key(KEY_SEED["tuning"])  # the tuning stage's: the same estimates
    report = {"split": "tuning", "quick": quick, "n_particles": n_particles, "target": target,
              "load": f"{os.getloadavg()[0]:.1f}", "n_free": spread.n_free,
              "shipped_std_deg": np.degrees(shipped).tolist(), "sources": {}}
    sets = {}
    for src in sources:
        sets[src] = _source_data(trials[src], config_for, key, steps)
        report["sources"][src] = {
            "set": sizes[src], "trials": len(trials[src]), "frames": int(sets[src].err.shape[0]),
            "check": sets[src].check(),
            "shipped_coverage": floor_fit.coverage(sets[src], shipped).tolist()}
        write_files(out, {"calibration_fit.json": to_json(report),
                          "calibration_fit.md": fit_markdown(report)})
    fit = floor_fit.fit_floor([sets[s] for s in sources], target)
    report["fit"] = {**fit, "per_source": dict(zip(sources, fit["per_set"], strict=True))}
    write_files(out, {"calibration_fit.json": to_json(report),
                      "calibration_fit.md": fit_markdown(report)})
    return report


def _inside(cov) -> int:
    lo, hi = floor_fit.BAND
    return int(np.sum((np.asarray(cov) >= lo) & (np.asarray(cov) <= hi)))


def fit_markdown(report: dict) -> str:
    """calibration_fit.md: the shipped floor's 2-sd coverage per source, and the fitted one."""
    pct = lambda v: ", ".join(f"{100 * c:.0f}" for c in v)  # noqa: E731
    lines = ["# Calibration of the user default on the tuning sets", "",
             f"The default filter (`dula estimate`: `WORKING_POSTURE_FILTER`, "
             f"{report['n_particles']} particles, locked on) on each source's tuning set, run "
             f"once with the tuning stage's keys, recording its cloud's covariance; the 2-sd "
             f"coverage of its reported std per joint (%) for the shipped floor (n_free "
             f"{report['n_free']}), and for the floor fitted offline to "
             f"{100 * report['target']:.1f}% on every joint, averaged over the sources "
             f"(`experiments.common.floor_fit`). No held-out set is read. Load average at the "
             f"start {report['load']}." + (" Quick run: not a result." if report["quick"] else ""),
             "", "Shipped floor (deg): " + ", ".join(f"{s:.1f}" for s in
                                                     report["shipped_std_deg"]) + ".", "",
             "| source | tuning set | frames | offline vs filter std (median / p95, %) | "
             "shipped floor: coverage per joint (%) | inside 85-98 | fitted floor: coverage "
             "per joint (%) | inside 85-98 |", "|---|---|---|---|---|---|---|---|"]
    fit = report.get("fit")
    for src, rec in report["sources"].items():
        got = fit["per_source"][src] if fit else None
        lines.append(
            f"| {src} | {rec['set']} | {rec['frames']} | {100 * rec['check']['median']:.2f} / "
            f"{100 * rec['check']['p95']:.2f} | {pct(rec['shipped_coverage'])} | "
            f"{_inside(rec['shipped_coverage'])} | " + (f"{pct(got)} | {_inside(got)} |" if fit
                                                         else "(running) | |"))
    if fit:
        lines += ["", "Fitted floor (deg): " + ", ".join(f"{s:.1f}" for s in fit["std_deg"])
                  + f"; mean coverage over the sources {pct(fit['coverage'])}, largest miss "
                  f"{100 * fit['miss']:.1f} points, {fit['rounds']} rounds."]
    lines += ["", "Joints in order: " + ", ".join(JOINT_NAMES) + "."]
    return "\n".join(lines) + "\n"
