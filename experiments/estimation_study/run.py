"""Running the synthetic study: every trial, the six estimators, the statistics, the outputs.

Each trial is simulated (``synthetic_motion``), observed at 100 Hz with encoder-like noise and
dropouts, and estimated by the six estimators (``estimators``). Per method: the absolute
deviation from the true joint angles, pooled over the trials (median and upper quartile, per
joint and overall), the agreement of each trial's maximum RULA grand score with the truth's,
and for the filters how often the truth lies within two posterior standard deviations. Beside
them the null-space reference (``null_space``) toward four rest postures.
"""

from __future__ import annotations

import time
from pathlib import Path
from typing import NamedTuple

import jax

jax.config.update("jax_enable_x64", True)  # as ``estimators``: float64

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from tqdm import tqdm  # noqa: E402

import dula_jax  # noqa: E402
from estimation import (  # noqa: E402
    WORKING_POSTURE,
    ParticleFilterConfig,
    run_particle_filter,  # noqa: E402
)
from kinematics import JOINT_NAMES  # noqa: E402

from ..common.calibration import calibration_record, coverage_table, reliability_png  # noqa: E402
from ..common.report import per_joint_list, to_json, write_files  # noqa: E402
from ..common.statistics import deviation_stats, rula_agreement  # noqa: E402
from .estimators import (  # noqa: E402
    FILTERS,
    METHODS,
    PRIORS,
    _rula_default_person,
    estimator_configs,
    run_methods,
)
from .null_space import nearest_to_rest  # noqa: E402
from .plots import deviation_boxplot, max_rula_plot  # noqa: E402
from .report import LABELS, REFERENCES, STAT_KEYS, markdown  # noqa: E402
from .rest_model import learned_rest_posture, rest_scale  # noqa: E402
from .synthetic_motion import (  # noqa: E402
    N_STEPS,
    POPULATION_POSTURE,
    TASKS,
    add_sensor_noise,
    make_participants,
    simulate_trial,
)
from .tuning import TUNE_SEED  # noqa: E402

_FLOOR_EVERY = 10  # frames between null-space reference solves


class StudyRun(NamedTuple):
    """What ``run_study`` returns.

    Attributes:
        results: the record written to results.json (plain numbers and strings).
        devs: method -> list over trials of absolute deviations (deg), (n_steps, 10).
        floor: the null-space reference toward the working posture, the same way, every
            ``_FLOOR_EVERY``-th frame.
    """

    results: dict
    devs: dict[str, list[np.ndarray]]
    floor: list[np.ndarray]


# The truth's grand score per frame, scored as the filters' risk histograms score their particles
# (the default person's segment lengths, ``estimators._rula_default_person``), so the credible
# sets are compared with the score of the same scorer.
_rula_frames = jax.jit(jax.vmap(_rula_default_person))


def calibration_summary(parts: list[tuple]) -> dict:
    """``calibration_record`` of one filter over trials: ``parts`` holds per trial
    ``(q_true (n_steps, 10), ParticleFilterOutput, true RULA (n_steps,))``."""
    cat = lambda f: np.concatenate([f(p) for p in parts])
    return calibration_record(
        cat(lambda p: p[0]), cat(lambda p: np.asarray(p[1].mean)),
        cat(lambda p: np.asarray(p[1].std)), cat(lambda p: np.asarray(p[1].quantiles)),
        JOINT_NAMES, cat(lambda p: np.asarray(p[1].risk_histogram)), cat(lambda p: p[2]))


def _max_rula(q, params) -> int:
    return int(np.max(np.asarray(dula_jax.score_joints(jnp.asarray(q), params).grand)))


def _stats_block(d: np.ndarray) -> dict:
    """Deviation statistics of (n_frames, 10) deviations, overall first, as results.json has."""
    stats = deviation_stats(d, JOINT_NAMES, STAT_KEYS)
    return {"overall": stats["overall"], "per_joint": stats["per_joint"]}


def _rula_record(rows: list[dict], method: str) -> dict:
    a = rula_agreement([r["max_rula_true"] for r in rows], [r[f"max_rula_{method}"] for r in rows])
    return {"trials": a.n_trials, "true_above_2": a.reference_above_2,
            "identified_above_2": a.identified_above_2, "same_band": a.same_action_level,
            "same_score": a.exact}


def _rest_record(config: ParticleFilterConfig) -> dict:
    """The rest-posture filter's motion model for results.json, per joint."""
    spread = config.spread
    return {"stiffness": per_joint_list(config.restoring.stiffness),
            "damping": per_joint_list(config.restoring.damping),
            "accel_std": float(config.accel_std),
            "spread_std_deg": (None if spread is None
                               else np.degrees(per_joint_list(spread.std)).tolist()),
            "spread_n_free": None if spread is None else spread.n_free}


def run_study(seed: int = 0, quick: bool = False, n_particles: int = 2000,
              prior: str = "neutral", accel_std: float = 0.5,
              spread_scale: float = 1.0, n_steps: int | None = None) -> StudyRun:
    """The study on the participants of ``seed`` (``quick``: 2 of them x 2 tasks, 500 particles).

    ``prior`` names the paper filter's prior posture and Online-IK's first start (``PRIORS``);
    ``accel_std`` is the paper filter's acceleration noise (rad/s^2); ``spread_scale`` scales
    the participants' preferred-posture spread (``synthetic_motion.make_participants``);
    ``n_steps`` keeps only each trial's first samples (a smoke run; ``None``: all of them).
    """
    if n_steps is not None and not (isinstance(n_steps, int) and 2 <= n_steps <= N_STEPS):
        raise ValueError(f"n_steps must be a whole number in [2, {N_STEPS}], got {n_steps!r}")
    participants = make_participants(seed, spread_scale=spread_scale)
    tasks = TASKS
    if quick:
        participants, tasks, n_particles = participants[:2], TASKS[::2], 500
    trials = [(p, t) for p in participants for t in tasks]
    devs = {m: [] for m in METHODS}
    floors = {tag: [] for tag in REFERENCES}
    covered = {m: [] for m in FILTERS}  # |error| <= 2 posterior sd
    calib = {m: [] for m in FILTERS}  # (truth, filter output, true RULA) per trial
    learned = learned_rest_posture(TUNE_SEED)
    configs = estimator_configs(n_particles=n_particles, prior_mean=PRIORS[prior],
                                accel_std=accel_std, learned_rest=learned)
    rest_filter = configs["particle_filter_rest"]
    rows = []
    key = jax.random.key(seed)
    t0 = time.perf_counter()
    for i, (person, task) in enumerate(tqdm(trials, desc="trials")):
        q, _, obs = simulate_trial(person, task, seed=1000 * seed + i)
        if n_steps is not None:
            q, obs = q[:n_steps], jax.tree.map(lambda a: a[:n_steps], obs)
        obs = add_sensor_noise(obs, np.random.default_rng(i))
        est = run_methods(jax.random.fold_in(key, i), obs, person.params, configs)
        true_rula = np.asarray(_rula_frames(jnp.asarray(q)))
        row = {"participant": person.name, "height_m": person.height, "task": task,
               "max_rula_true": _max_rula(q, person.params), "seconds": est.seconds}
        for m in METHODS:
            d = np.degrees(np.abs(est.q[m] - q))
            devs[m].append(d)
            row[f"max_rula_{m}"] = _max_rula(est.q[m], person.params)
            row[f"median_deg_{m}"] = float(np.median(d))
        for m, out in est.filters.items():
            tag = m.replace("particle_filter", "pf")
            hist = np.asarray(out.risk_histogram)
            row[f"{tag}_risk_p_above_2"] = float(np.max(hist[:, 2:].sum(axis=1)))
            row[f"{tag}_min_ess"] = float(np.min(np.asarray(out.ess)))
            row[f"{tag}_skipped_steps"] = int(np.sum(np.asarray(out.degenerate)))
            covered[m].append(np.abs(est.q[m] - q) <= 2.0 * np.asarray(out.std))
            calib[m].append((q, jax.device_get(out), true_rula))
        frames = q[::_FLOOR_EVERY]
        rests = {"rest": WORKING_POSTURE, "learned": learned, "population": POPULATION_POSTURE,
                 "own": person.q_pref}
        for tag in REFERENCES:
            near = nearest_to_rest(frames, person.params, rests[tag],
                                   rest_scale(rest_filter.restoring))
            floors[tag].append(np.degrees(np.abs(near - frames)))
        rows.append(row)
    elapsed = time.perf_counter() - t0

    summary = {}
    for m in METHODS:
        summary[m] = {**_stats_block(np.concatenate(devs[m])),  # (n_trials * n_steps, 10)
                      "max_rula": _rula_record(rows, m)}
        if m in covered:  # how often the truth is within 2 posterior sd (0.95 if calibrated)
            summary[m]["coverage_2sd"] = float(np.mean(np.concatenate(covered[m])))
            summary[m]["calibration"] = calibration_summary(calib[m])
    null_space = {tag: _stats_block(np.concatenate(v)) for tag, v in floors.items()}
    results = {"settings": {"participants": len(participants), "tasks": list(tasks),
                            "n_particles": n_particles, "rate_hz": 100.0, "seed": seed,
                            "n_steps": N_STEPS if n_steps is None else n_steps,
                            "quick": quick, "seconds": elapsed, "prior": prior,
                            "accel_std": accel_std,
                            "rest_model": _rest_record(rest_filter),
                            "spread_scale": spread_scale,
                            "rest_posture_deg": np.degrees(WORKING_POSTURE).tolist(),
                            "learned_rest_posture_deg": np.degrees(learned).tolist()},
               "summary": summary, "null_space_reference": null_space, "trials": rows}
    return StudyRun(results=results, devs=devs, floor=floors["rest"])


def write_outputs(run: StudyRun, out: Path) -> list[Path]:
    """results.json, results.md, deviation_boxplot.png and max_rula.png under ``out``."""
    return write_files(out, {
        "results.json": to_json(run.results), "results.md": markdown(run.results),
        "deviation_boxplot.png": deviation_boxplot(run.devs, run.floor),
        "reliability.png": reliability_png(
            {LABELS[m]: run.results["summary"][m]["calibration"]["reliability"]
             for m in FILTERS}, f"RULA distribution, seed {run.results['settings']['seed']}"),
        "max_rula.png": max_rula_plot(run.results["trials"])})



def cohort_trials(seed: int) -> list:
    """Every trial of the participants of ``seed`` x ``TASKS``, as the study makes them:
    ``(person, task, true q, observations with sensor noise)``."""
    out = []
    for i, (person, task) in enumerate([(p, t) for p in make_participants(seed) for t in TASKS]):
        q, _, obs = simulate_trial(person, task, seed=1000 * seed + i)
        out.append((person, task, q, add_sensor_noise(obs, np.random.default_rng(i))))
    return out


def run_calibration(out: Path, seed: int = 0, n_particles: int = 2000,
                    filters=("particle_filter_rest", "particle_filter_learned")) -> dict:
    """The rest-posture filters alone on the participants of ``seed``: their calibration and
    deviation, written to calibration.json / calibration.md / reliability.png under ``out``
    after each filter (the estimates are the study's: the spread floor only reports)."""
    import os

    trials = [(person, task, q, obs, np.asarray(_rula_frames(jnp.asarray(q))))
              for person, task, q, obs in cohort_trials(seed)]
    configs = estimator_configs(n_particles=n_particles, learned_rest=learned_rest_posture(
        TUNE_SEED))
    key = jax.random.key(seed)
    record = {"seed": seed, "n_particles": n_particles, "trials": len(trials),
              "load_start": os.getloadavg()[0],
              **{k: _rest_record(configs["particle_filter_rest"])[k]
                 for k in ("spread_std_deg", "spread_n_free")},
              "filters": {}}
    for m in filters:
        t0 = time.perf_counter()
        parts, devs = [], []
        for i, (person, _task, q, obs, rula) in enumerate(tqdm(trials, desc=m)):
            # The key of ``run_methods``: every filter gets the first half of the trial's key.
            k_pf, _ = jax.random.split(jax.random.fold_in(key, i))
            _, post = run_particle_filter(k_pf, obs, person.params, configs[m])
            post = jax.device_get(post)
            parts.append((q, post, rula))
            devs.append(np.degrees(np.abs(np.asarray(post.mean) - q)))
        record["filters"][m] = {**_stats_block(np.concatenate(devs)),
                                "calibration": calibration_summary(parts),
                                "seconds": time.perf_counter() - t0}
        record["load_end"] = os.getloadavg()[0]
        cal = {LABELS[k]: v["calibration"] for k, v in record["filters"].items()}
        lines = [f"# Calibration of the rest-posture filters, seed {seed}", "",
                 f"{len(trials)} trials, {n_particles} particles, load average "
                 f"{record['load_start']:.1f} -> {record['load_end']:.1f}. Overall deviation "
                 "median / Q3 (deg): " + ", ".join(
                     f"{LABELS[k]} {v['overall'][STAT_KEYS[0]]:.2f} / "
                     f"{v['overall'][STAT_KEYS[1]]:.2f}" for k, v in record["filters"].items())
                 + ".", "", "Per joint, 50% / 90% / 2-sd coverage (%), and the share of frames "
                 "whose true RULA is in the 90% credible set:", ""]
        lines += coverage_table(cal, JOINT_NAMES)
        write_files(out, {"calibration.json": to_json(record),
                          "calibration.md": "\n".join(lines) + "\n",
                          "reliability.png": reliability_png(
                              {k: v["reliability"] for k, v in cal.items()},
                              f"RULA distribution, seed {seed}")})
    return record
