"""``--null-space``: how far the hand alone pins each tuning source's postures.

Per source, the synthetic study's null-space reference (``estimation_study.null_space``): every
``EVERY``-th frame, the posture nearest a rest posture (joints weighed as the user default's
spring weighs them, ``estimation_study.rest_model.rest_scale``) that reproduces the true grip
pose exactly. Toward the working posture it is what a hand-only estimator with today's rest
posture reaches with perfect data and a perfect solver; toward the person's own habit (the
generators' preferred posture or habit; for the UE_ADL replay, the median of the trial's own
postures) what even knowing the person leaves open. Tuning sets only.
"""

from __future__ import annotations

import os
import time
from pathlib import Path

import numpy as np

from estimation import WORKING_POSTURE, WORKING_POSTURE_FILTER
from kinematics import JOINT_NAMES

from ..common.report import to_json, write_files
from ..common.statistics import deviation_stats
from ..estimation_study.null_space import nearest_to_rest
from ..estimation_study.report import STAT_KEYS
from ..estimation_study.rest_model import rest_scale
from ..estimation_study.synthetic_motion import TASKS, make_participants
from .reaches import make_reachers
from .report import SOURCE_LABELS
from .sources import REACH_SEEDS, REACH_TRIALS, SYNTHETIC_SEEDS, Trial

EVERY = 10  # frames between solves


def _own(source: str, trials: list[Trial]) -> list[np.ndarray]:
    """Each trial's own habitual posture (rad, (10,)), as the source knows it."""
    import jax

    if source == "synthetic":
        people = make_participants(SYNTHETIC_SEEDS["tuning"])
        return [p.q_pref for p in people for _ in TASKS][: len(trials)]
    if source == "reaches":
        people = make_reachers(jax.random.fold_in(jax.random.key(REACH_SEEDS["tuning"]), 0))
        return [p.habit for p in people for _ in range(REACH_TRIALS)][: len(trials)]
    return [np.median(t.q, axis=0) for t in trials]


def null_space_floor(out: Path, trials: dict[str, list[Trial]]) -> dict:
    """The reference toward the working posture and the own habit, per source; written to
    null_space.json / null_space.md under ``out``."""
    scale = rest_scale(WORKING_POSTURE_FILTER.restoring)
    record = {"every": EVERY, "load_start": os.getloadavg()[0], "sources": {}}
    t0 = time.perf_counter()
    for src, trs in trials.items():
        devs = {"working": [], "own": []}
        for tr, own in zip(trs, _own(src, trs), strict=True):
            frames = tr.q[::EVERY]
            for tag, rest in (("working", WORKING_POSTURE), ("own", own)):
                near = nearest_to_rest(frames, tr.params, rest, scale)
                devs[tag].append(np.degrees(np.abs(near - frames)))
        record["sources"][src] = {tag: deviation_stats(np.concatenate(d), JOINT_NAMES,
                                                       STAT_KEYS)["overall"]
                                  for tag, d in devs.items()}
        record["seconds"], record["load_end"] = time.perf_counter() - t0, os.getloadavg()[0]
        lines = ["# Null-space reference on the tuning sets", "",
                 f"Every {EVERY}th frame; {record['seconds']:.0f} s, load average "
                 f"{record['load_start']:.1f} -> {record['load_end']:.1f}. Deviation from the "
                 "truth of the posture nearest a rest posture that reproduces the true grip pose "
                 "exactly, median / upper quartile (deg).", "",
                 "| source | toward the working posture | toward the person's own habit |",
                 "|---|---|---|"]
        lines += [f"| {SOURCE_LABELS[s]} | {r['working'][STAT_KEYS[0]]:.2f} / "
                  f"{r['working'][STAT_KEYS[1]]:.2f} | {r['own'][STAT_KEYS[0]]:.2f} / "
                  f"{r['own'][STAT_KEYS[1]]:.2f} |" for s, r in record["sources"].items()]
        write_files(out, {"null_space.json": to_json(record),
                          "null_space.md": "\n".join(lines) + "\n"})
    return record
