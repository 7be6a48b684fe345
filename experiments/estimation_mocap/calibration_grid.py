"""``--calibration-grid``: the filter's calibration variants on the development participant only.

The study's ``SETTINGS`` without the spread floor, then the same with one change each
(``VARIANTS``): a tempered likelihood (observation noise x 2) or the spread floor along the free
directions (``estimation.NullSpaceSpread``) at multiples of the unchanged filter's per-joint RMS
deviation from ADL001's reference. Every row is a run of the study on ADL001's eight trials
(``run.run_study``, the learned rest posture leave-one-out as in the study); ADL002 and ADL003
are never read. Writes calibration_grid.json / .md after every row.

``--calibration-fit`` (``calibration_fit``) sizes the floor instead: the study's filter run
once on ADL001 recording its cloud's covariance, then the per-joint std whose 2-sd coverage is
the target searched for offline (``common.floor_fit``) per number of floor directions; the
settings ship the fit over every direction.
"""

from __future__ import annotations

import dataclasses
import os
import time
from pathlib import Path

import numpy as np

from estimation import NullSpaceSpread, ObservationNoise
from kinematics import JOINT_NAMES

from ..common.calibration import coverage_table
from ..common.report import to_json, write_files
from .run import STAT_KEYS, run_study
from .settings import DEVELOPMENT, SETTINGS, TRIALS


def _noise_times(settings, factor):
    n = settings.pf.noise
    return settings.with_noise(ObservationNoise(
        position=factor * n.position, orientation=factor * n.orientation,
        linear_velocity=factor * n.linear_velocity, angular_velocity=factor * n.angular_velocity))


def _floor(scale):
    def change(settings, rms):
        return dataclasses.replace(settings, pf=dataclasses.replace(
            settings.pf, spread=NullSpaceSpread(std=scale * rms)))
    return change


VARIANTS = {
    "today": ("the study's settings without a floor", lambda s, r: s),
    "tempered x4": ("likelihood tempered: every observation noise x 2",
                    lambda s, r: _noise_times(s, 2.0)),
    "floor 1.0": ("spread floor, std = 1.0 x the unchanged filter's RMS deviation", _floor(1.0)),
    "floor 1.5": ("spread floor, std = 1.5 x RMS deviation", _floor(1.5)),
    "floor 2.0": ("spread floor, std = 2.0 x RMS deviation", _floor(2.0)),
}


def _row(results: dict) -> dict:
    r = results["participants"][DEVELOPMENT]
    series = [v for (pid, _), v in results["_series"].items() if pid == DEVELOPMENT]
    err = np.concatenate([v["particle_filter"] - v["reference"] for v in series])
    return {**r["stats"]["particle_filter"]["overall"], "calibration": r["calibration"],
            "rms_rad": np.sqrt(np.mean(err ** 2, axis=0)).tolist()}


def grid_markdown(report: dict) -> str:
    lines = ["# Calibration: the filter's variants on the development participant (ADL001)", "",
             f"{report['trials']} trials of ADL001; ADL002 and ADL003 not read. Load average "
             f"at the start {report['load']}.", "",
             "| variant | what | median / Q3 (deg) | 2-sd coverage min-max over joints (%) | "
             "overall 50 / 90 / 2 sd (%) | RULA in 90% set (%) | run (s) |",
             "|---|---|---|---|---|---|---|"]
    for r in report["rows"]:
        c = r["calibration"]
        per = [c["per_joint"][n]["2sd"] for n in JOINT_NAMES]
        o = c["overall"]
        lines.append(f"| {r['variant']} | {r['what']} | {r[STAT_KEYS[0]]:.2f} / "
                     f"{r[STAT_KEYS[1]]:.2f} | {100 * min(per):.0f}-{100 * max(per):.0f} | "
                     f"{100 * o['50%']:.0f} / {100 * o['90%']:.0f} / {100 * o['2sd']:.0f} | "
                     f"{100 * c['rula_90_set_hit']:.0f} | {r['seconds']:.0f} |")
    lines += ["", "Per joint, 50% / 90% / 2-sd coverage (%):", ""]
    lines += coverage_table({r["variant"]: r["calibration"] for r in report["rows"]},
                            JOINT_NAMES)
    return "\n".join(lines) + "\n"


def calibration_grid(data: Path, out: Path, seed: int = 0, variants=None) -> dict:
    """The variants (all of ``VARIANTS``, or the names given) on ADL001."""
    base = dataclasses.replace(SETTINGS, pf=dataclasses.replace(SETTINGS.pf, spread=None))
    plan = {DEVELOPMENT: TRIALS}
    rows = []
    report = {"participant": DEVELOPMENT, "trials": len(TRIALS),
              "load": f"{os.getloadavg()[0]:.1f}", "rows": rows}
    rms = None
    for name in ["today"] + [n for n in (variants or VARIANTS) if n != "today"]:
        what, change = VARIANTS[name]
        settings = change(base, rms)
        t = time.perf_counter()
        results = run_study(data, plan, settings, seed=seed, development_codes=TRIALS)
        row = {"variant": name, "what": what, **_row(results),
               "seconds": time.perf_counter() - t}
        if settings.pf.spread is not None:
            row["spread_std_deg"] = np.degrees(np.broadcast_to(
                np.asarray(settings.pf.spread.std), (10,))).tolist()
        if name == "today":
            rms = np.asarray(row["rms_rad"])
        rows.append(row)
        write_files(out, {"calibration_grid.json": to_json(report),
                          "calibration_grid.md": grid_markdown(report)})
    return report


FIT_N_FREE = (4, 6, 8, 10)  # the floor's directions tried by ``calibration_fit``


def fit_markdown(report: dict) -> str:
    """calibration_fit.md: per ``n_free`` the fitted std and the 2-sd coverage it gives."""
    lines = ["# Calibration: the spread floor fitted to ADL001 (development)", "",
             f"{report['trials']} trials of ADL001 ({report['frames']} frames); ADL002 and "
             f"ADL003 not read. The study's filter was run once, recording its cloud's "
             f"covariance per step (`experiments.common.floor_fit`); for each number of "
             f"floor directions `n_free` the per-joint std whose 2-sd coverage is "
             f"{100 * report['target']:.1f}% on every joint was then searched for offline. "
             f"Offline std of the settings' floor (n_free {report['shipped_n_free']}, the "
             f"filter ran with it) against the filter's reported std: relative "
             f"difference median {100 * report['check']['median']:.2f}%, 95th percentile "
             f"{100 * report['check']['p95']:.2f}% (the offline covariance is the resampled "
             f"cloud's). Load average at the start {report['load']}.", "",
             "| n_free | largest miss (points) | 2-sd coverage per joint (%) | std per joint "
             "(deg) |", "|---|---|---|---|"]
    for r in report["fits"]:
        lines.append(f"| {r['n_free']} | {100 * r['miss']:.1f} | "
                     + ", ".join(f"{100 * c:.0f}" for c in r["coverage"]) + " | "
                     + ", ".join(f"{s:.1f}" for s in r["std_deg"]) + " |")
    lines += ["", "Joints in order: " + ", ".join(JOINT_NAMES) + "."]
    return "\n".join(lines) + "\n"


def calibration_fit(data: Path, out: Path, seed: int = 0, target: float = 0.935) -> dict:
    """The study's filter on ADL001 once, then the floor fitted offline per ``FIT_N_FREE``.

    The trials, keys and leave-one-out rest postures are ``run.run_study``'s, so the estimates
    are the study's. Writes calibration_fit.json / .md.
    """
    import jax
    from tqdm import tqdm

    from ..common import floor_fit
    from .run import PAD, pad_steps, participants_table, prepare
    from .settings import configs, learned_rests

    height = float(participants_table(data)[DEVELOPMENT]["Height"])
    preps = {c: prepare(data, DEVELOPMENT, c, height)
             for c in tqdm(TRIALS, desc=f"{DEVELOPMENT} reference")}
    _, loo = learned_rests({c: p["fit"].q for c, p in preps.items()})
    key = jax.random.key(seed)
    runs = []
    for code in tqdm(TRIALS, desc=f"{DEVELOPMENT} filter", unit="trial"):
        key, sub = jax.random.split(key)
        k_pf = jax.random.split(sub)[0]  # ``common.estimators.run_estimators``'s filter key
        cfg = configs(SETTINGS, loo[code])[0]
        prep = preps[code]
        outputs, cov = floor_fit.run_capturing(k_pf, pad_steps(prep["obs"], PAD),
                                               prep["params"], cfg)
        runs.append((prep["fit"].q, outputs, cov, prep["params"], cfg))
    spread = SETTINGS.pf.spread
    report = {"participant": DEVELOPMENT, "trials": len(TRIALS), "target": target,
              "load": f"{os.getloadavg()[0]:.1f}", "shipped_std_deg": np.degrees(
                  np.broadcast_to(np.asarray(spread.std), (10,))).tolist(),
              "shipped_n_free": spread.n_free, "fits": []}
    pooled = lambda n_free, own=None: floor_fit.pool(
        [floor_fit.floor_data(q, o, c, p, cfg.noise, n_free, own) for q, o, c, p, cfg in runs])
    shipped = pooled(spread.n_free, spread.std)
    report.update(check=shipped.check(), frames=int(shipped.err.shape[0]),
                  shipped_coverage=floor_fit.coverage(shipped, spread.std).tolist())
    for n_free in FIT_N_FREE:
        report["fits"].append({"n_free": n_free,
                               **floor_fit.fit_floor(pooled(n_free), target)})
        write_files(out, {"calibration_fit.json": to_json(report),
                          "calibration_fit.md": fit_markdown(report)})
    return report
