"""``--calibration-grid``: ways of making the rest-posture filter's posterior honest, compared
on the tuning participants only (seed ``TUNE_SEED``; the reported study uses other people).

Each variant changes ``estimation.WORKING_POSTURE_FILTER`` as it was before the spread floor
(``spread=None``) in one way (``VARIANTS``): a tempered likelihood (every observation noise
doubled: the log-likelihood divided by 4), more direct posture noise, more acceleration noise,
or the spread floor along the free directions (``estimation.NullSpaceSpread``) at multiples of
the unchanged filter's own per-joint RMS error on the same trials. Per variant: coverage per
joint of the 50% / 90% / 2-sd intervals, the share of frames whose true RULA is in the 90%
credible set, the median and upper quartile of the deviation, and the filter's time per step.
The chosen variant is the one whose 2-sd coverage is inside 85-98% on every joint with the
highest 90%-set hit rate and no worse median and upper quartile: the floor on the reported
posterior.

``--calibration-fit`` (``calibration_fit``) then sizes that floor: each rest-posture filter run
once per cohort of ``FIT_SEEDS`` recording its cloud's covariance, and the per-joint std whose
2-sd coverage is the target searched for offline (``common.floor_fit``), per number of floor
directions; ``WORKING_POSTURE_FILTER`` ships the fit over every direction.
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)  # as the study: float64

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from tqdm import tqdm  # noqa: E402

from estimation import (  # noqa: E402
    WORKING_POSTURE_FILTER,
    NullSpaceSpread,
    ObservationNoise,
    run_particle_filter,
)
from kinematics import JOINT_NAMES  # noqa: E402

from ..common.calibration import INTERVAL_LEVELS, coverage_table  # noqa: E402
from ..common.estimators import toward  # noqa: E402
from ..common.report import to_json, write_files  # noqa: E402
from ..common.statistics import pooled  # noqa: E402
from .estimators import _rula_default_person  # noqa: E402
from .report import STAT_KEYS  # noqa: E402
from .rest_model import learned_rest_posture  # noqa: E402
from .run import calibration_summary  # noqa: E402
from .synthetic_motion import TASKS, add_sensor_noise, make_participants, simulate_trial  # noqa: E402
from .tuning import TUNE_SEED  # noqa: E402

GRID_TASKS = TASKS[1::2]  # line_y and blocks: every tuning participant, half the tasks


def _noise_times(cfg, factor):
    n = cfg.noise
    return dataclasses.replace(cfg, noise=ObservationNoise(
        position=factor * n.position, orientation=factor * n.orientation,
        linear_velocity=factor * n.linear_velocity, angular_velocity=factor * n.angular_velocity))


# name -> (what it is, cfg, rms (10,) rad -> cfg)
VARIANTS = {
    "today": ("the filter as shipped before (no floor)", lambda c, r: c),
    "tempered x4": ("likelihood tempered: every observation noise x 2",
                    lambda c, r: _noise_times(c, 2.0)),
    "q_std 0.02": ("direct posture noise 0.02 rad (4x)",
                   lambda c, r: dataclasses.replace(c, q_std=0.02)),
    "accel_std 4": ("acceleration noise 4 rad/s^2 (2x)",
                    lambda c, r: dataclasses.replace(c, accel_std=4.0)),
    "floor 1.0": ("spread floor, std = 1.0 x the unchanged filter's RMS error",
                  lambda c, r: dataclasses.replace(c, spread=NullSpaceSpread(std=1.0 * r))),
    "floor 1.5": ("spread floor, std = 1.5 x RMS error",
                  lambda c, r: dataclasses.replace(c, spread=NullSpaceSpread(std=1.5 * r))),
    "floor 2.0": ("spread floor, std = 2.0 x RMS error",
                  lambda c, r: dataclasses.replace(c, spread=NullSpaceSpread(std=2.0 * r))),
}
_rula_frames = jax.jit(jax.vmap(_rula_default_person))


def _trials():
    participants = make_participants(TUNE_SEED)
    out = []
    for i, (person, task) in enumerate([(p, t) for p in participants for t in TASKS]):
        if task not in GRID_TASKS:
            continue
        q, _, obs = simulate_trial(person, task, seed=1000 * TUNE_SEED + i)
        out.append((person, q, add_sensor_noise(obs, np.random.default_rng(i)),
                    np.asarray(_rula_frames(jnp.asarray(q)))))
    return out


def _run_variant(cfg, trials, key):
    devs, parts, seconds = [], [], []
    for i, (person, q, obs, rula) in enumerate(trials):
        t = time.perf_counter()
        _, post = run_particle_filter(jax.random.fold_in(key, i), obs, person.params, cfg)
        post = jax.device_get(post)
        seconds.append((time.perf_counter() - t) / q.shape[0])
        devs.append(np.degrees(np.abs(np.asarray(post.mean) - q)))
        parts.append((q, post, rula))
    err = np.concatenate([np.radians(d) for d in devs])
    row = {**pooled(np.concatenate(devs), STAT_KEYS),
           "calibration": calibration_summary(parts),
           "ms_per_step_median": 1e3 * float(np.median(seconds[1:] if len(seconds) > 1
                                                        else seconds)),
           "rms_rad": np.sqrt(np.mean(err ** 2, axis=0)).tolist()}
    return row


def grid_markdown(report: dict) -> str:
    rows = report["rows"]
    lines = ["# Calibration: the rest-posture filter's variants on the tuning participants", "",
             f"Seed {report['seed']} ({report['trials']} trials: every participant, tasks "
             f"{', '.join(report['tasks'])}), {report['n_particles']} particles, "
             f"load average at the start {report['load']}. The reported study uses other "
             "people.", "", "| variant | filter | what | median / Q3 (deg) | 2-sd coverage "
             "min-max over joints (%) | overall 50 / 90 / 2 sd (%) | RULA in 90% set (%) | "
             "ms per step |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        c = r["calibration"]
        per = [c["per_joint"][n]["2sd"] for n in JOINT_NAMES]
        o = c["overall"]
        lines.append(
            f"| {r['variant']} | {r['filter']} | {r['what']} | {r[STAT_KEYS[0]]:.2f} / "
            f"{r[STAT_KEYS[1]]:.2f} | {100 * min(per):.0f}-{100 * max(per):.0f} | "
            f"{100 * o['50%']:.0f} / {100 * o['90%']:.0f} / {100 * o['2sd']:.0f} | "
            f"{100 * c['rula_90_set_hit']:.0f} | {r['ms_per_step_median']:.2f} |")
    lines += ["", "Per joint, 50% / 90% / 2-sd coverage (%):", ""]
    lines += coverage_table({f"{r['variant']} ({r['filter']})": r["calibration"] for r in rows},
                            JOINT_NAMES)
    return "\n".join(lines) + "\n"


def calibration_grid(out: Path, n_particles: int = 2000, variants=None,
                     filters=("working",)) -> dict:
    """Every variant of ``VARIANTS`` (or the names in ``variants``) on the tuning trials, for
    each filter of ``filters`` ("working": ``WORKING_POSTURE_FILTER``; "learned": the same
    toward the learned rest posture); writes calibration_grid.json / .md after each row."""
    import os

    trials = _trials()
    key = jax.random.key(TUNE_SEED)
    base = dataclasses.replace(WORKING_POSTURE_FILTER, n_particles=n_particles, spread=None,
                               risk_fn=_rula_default_person, quantile_levels=INTERVAL_LEVELS)
    bases = {"working": base, "learned": toward(base, learned_rest_posture(TUNE_SEED))}
    names = list(VARIANTS) if variants is None else list(variants)
    rows, rms = [], {}
    report = {"seed": TUNE_SEED, "tasks": list(GRID_TASKS), "trials": len(trials),
              "n_particles": n_particles, "load": f"{os.getloadavg()[0]:.1f}", "rows": rows}
    previous = out / "calibration_grid.json"
    if previous.is_file():  # a resumed grid: keep the rows done (same trials and particles)
        old = json.loads(previous.read_text())
        if (old["seed"], old["trials"], old["n_particles"]) == (TUNE_SEED, len(trials),
                                                                 n_particles):
            rows += old["rows"]
            report["load"] = old["load"] + f", resumed at {report['load']}"
    done = {(r["variant"], r["filter"]) for r in rows}
    for kind in filters:
        # The RMS error of the unchanged filter sizes the floor variants.
        if ("today", kind) not in done:
            today = _run_variant(bases[kind], trials, key)
            rows.append({"variant": "today", "filter": kind, "what": VARIANTS["today"][0],
                         **today})
            write_files(out, {"calibration_grid.json": to_json(report),
                              "calibration_grid.md": grid_markdown(report)})
        rms[kind] = np.asarray(next(r for r in rows if (r["variant"], r["filter"])
                                    == ("today", kind))["rms_rad"])
        for name in tqdm([n for n in names if n != "today" and (n, kind) not in done],
                         desc=f"variants ({kind})"):
            what, change = VARIANTS[name]
            # One floor for both filters: sized from the shipped (working-posture) filter.
            cfg = change(bases[kind], rms.get("working", rms[kind]))
            row = {"variant": name, "filter": kind, "what": what,
                   **_run_variant(cfg, trials, key)}
            if cfg.spread is not None:
                row["spread_std_deg"] = np.degrees(np.broadcast_to(
                    np.asarray(cfg.spread.std), (10,))).tolist()
            rows.append(row)
            write_files(out, {"calibration_grid.json": to_json(report),
                              "calibration_grid.md": grid_markdown(report)})
    return report


FIT_N_FREE = (4, 10)  # the floor's directions tried by ``calibration_fit``
# The cohorts the floor is fitted on: the tuning participants and three more cohorts made for
# this fit alone (no other study or page uses them); the reported cohorts (0, 2, 3, 4) are not.
FIT_SEEDS = (TUNE_SEED, 5, 6, 7)


def fit_markdown(report: dict) -> str:
    """calibration_fit.md: per ``n_free`` the fitted std and the 2-sd coverage per set."""
    labels = report["sets"]
    lines = ["# Calibration: the spread floor fitted to the tuning cohorts", "",
             f"Seeds {', '.join(map(str, report['seeds']))} ({report['trials']} trials each: "
             f"8 participants x every task), {report['n_particles']} particles: seed "
             f"{TUNE_SEED} is the tuning participants, the others cohorts made for this fit "
             f"alone; the reported cohorts (0, 2, 3, 4) were not run. Each rest-posture filter "
             f"({', '.join(report['filters'])}) was run once per cohort with the shipped "
             f"floor, recording its cloud's covariance per step (`experiments.common."
             f"floor_fit`); for each number of floor directions `n_free` the per-joint std (one "
             f"for both filters) whose 2-sd coverage, averaged over the {len(labels)} "
             f"cohort-filter sets, is {100 * report['target']:.1f}% on every joint was then "
             f"searched for offline. Offline std of the shipped floor against the filters' "
             f"reported std, relative difference over every frame-joint pair: median "
             f"{100 * report['check']['median']:.2f}%, 95th percentile "
             f"{100 * report['check']['p95']:.2f}% (the offline covariance is the resampled "
             f"cloud's). Load average at the start {report['load']}. Run {report['seconds']:.0f} "
             f"s.", ""]
    shipped = {"n_free": f"{report['shipped_n_free']}, the floor shipped when this ran",
               "per_set": report["shipped_coverage"], "std_deg": report["shipped_std_deg"]}
    for r in [shipped] + report["fits"]:
        per = np.asarray(r["per_set"])
        lines += [f"## n_free {r['n_free']}", "", "std per joint (deg): "
                  + ", ".join(f"{v:.1f}" for v in r["std_deg"]) + ".", "",
                  "| set | " + " | ".join(JOINT_NAMES) + " |",
                  "|---|" + "---|" * len(JOINT_NAMES)]
        for label, row in zip(labels, per, strict=True):
            lines.append(f"| {label} | " + " | ".join(f"{100 * v:.0f}" for v in row) + " |")
        lines.append("| **mean** | " + " | ".join(f"{100 * v:.1f}" for v in per.mean(axis=0))
                     + " |")
        lines.append("| min-max | " + " | ".join(
            f"{100 * a:.0f}-{100 * b:.0f}" for a, b in zip(per.min(0), per.max(0), strict=True))
            + " |")
        lines.append("")
    lines += ["2-sd coverage per joint (%), each cohort and filter: the spread between "
              "cohorts of 8 people is what a floor fitted on some cohorts meets on another "
              "(`calibration_fit.png`: one point per set, the mean as a bar, 85-98% shaded)."]
    return "\n".join(lines) + "\n"


def _fit_trials(seed):
    """``run.cohort_trials`` without the task names: ``(person, true q, observations)``."""
    from .run import cohort_trials

    return [(person, q, obs) for person, _task, q, obs in cohort_trials(seed)]


def calibration_fit(out: Path, n_particles: int = 2000, target: float = 0.935,
                    seeds=FIT_SEEDS) -> dict:
    """The rest-posture filters on every trial of the cohorts ``seeds`` once (the keys of
    ``run.run_calibration``), then one floor for both fitted offline per ``FIT_N_FREE``;
    writes calibration_fit.json / .md."""
    import os

    from ..common import floor_fit
    from .run import estimator_configs

    t0 = time.perf_counter()
    configs = estimator_configs(n_particles=n_particles,
                                learned_rest=learned_rest_posture(TUNE_SEED))
    filters = {"working": "particle_filter_rest", "learned": "particle_filter_learned"}
    spread = configs["particle_filter_rest"].spread
    runs, labels = [], []
    report = {"seeds": list(seeds), "trials": len(TASKS) * 8, "n_particles": n_particles,
              "filters": list(filters), "target": target, "load": f"{os.getloadavg()[0]:.1f}"}
    for seed in seeds:
        trials = _fit_trials(seed)
        key = jax.random.key(seed)
        for kind, name in filters.items():
            cfg = dataclasses.replace(configs[name], risk_fn=None, quantile_levels=())
            part = []
            for i, (person, q, obs) in enumerate(tqdm(trials, desc=f"seed {seed} {kind}")):
                k_pf, _ = jax.random.split(jax.random.fold_in(key, i))  # ``run_methods``'s
                outputs, cov = floor_fit.run_capturing(k_pf, obs, person.params, cfg)
                part.append((q, outputs, cov, person.params, cfg.noise))
            runs.append(part)
            labels.append(f"seed {seed} {kind}")
    report.update({"sets": labels, "shipped_std_deg": np.degrees(np.broadcast_to(
        np.asarray(spread.std), (10,))).tolist(), "shipped_n_free": spread.n_free, "fits": []})
    for n_free in sorted(set(FIT_N_FREE) | {spread.n_free}):
        own = spread.std if n_free == spread.n_free else None
        sets = [floor_fit.pool([floor_fit.floor_data(*r, n_free, own) for r in part])
                for part in runs]
        if own is not None:
            report["check"] = floor_fit.pool(sets).check()
            report["shipped_coverage"] = [floor_fit.coverage(d, own).tolist() for d in sets]
        if n_free in FIT_N_FREE:
            report["fits"].append({"n_free": n_free, **floor_fit.fit_floor(sets, target)})
        report["seconds"] = time.perf_counter() - t0
        if "check" in report:
            write_files(out, {"calibration_fit.json": to_json(report),
                              "calibration_fit.md": fit_markdown(report),
                              "calibration_fit.png": fit_png(report)})
    return report


def fit_png(report: dict) -> bytes:
    """calibration_fit.png: 2-sd coverage per joint and cohort-filter set, per floor."""
    from ..common.floor_fit import coverage_png

    panels = [(f"the floor shipped when this ran (n_free {report['shipped_n_free']})",
               report["shipped_coverage"])]
    panels += [(f"fitted, n_free {r['n_free']}: std " + ", ".join(
        f"{v:.1f}" for v in r["std_deg"]) + " deg", r["per_set"]) for r in report["fits"]]
    return coverage_png(panels, report["sets"], JOINT_NAMES, report["target"])
