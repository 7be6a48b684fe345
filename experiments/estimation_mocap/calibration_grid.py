"""``--calibration-grid``: the filter's calibration variants on the development participant only.

The study's ``SETTINGS`` without the spread floor, then the same with one change each
(``VARIANTS``): a tempered likelihood (observation noise x 2) or the spread floor along the free
directions (``estimation.NullSpaceSpread``) at multiples of the unchanged filter's per-joint RMS
deviation from ADL001's reference. Every row is a run of the study on ADL001's eight trials
(``run.run_study``, the learned rest posture leave-one-out as in the study); ADL002 and ADL003
are never read. Writes calibration_grid.json / .md after every row.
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
