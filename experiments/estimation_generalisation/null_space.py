"""``--null-space``: how far the hand alone pins each source's postures.

Per source, the synthetic study's null-space reference (``estimation_study.null_space``): every
``EVERY``-th frame, the posture nearest a rest posture (joints weighed as the user default's
spring weighs them, ``estimation_study.rest_model.rest_scale``) that reproduces the true grip
pose exactly. Toward the working posture it is what a hand-only estimator with today's rest
posture reaches with perfect data and a perfect solver; toward the person's own habit (the
generators' preferred posture or habit; for the UE_ADL replay, the median of the trial's own
postures) what even knowing the person leaves open. On the tuning sets (``null_space.md``), or
with ``--stage held-out`` on the held-out sets (``null_space_held_out.md``): a reference
measured there, run after the held-out stage; nothing is chosen from it.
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


def _own(source: str, trials: list[Trial], split: str) -> list[np.ndarray]:
    """Each trial's own habitual posture (rad, (10,)), as the source knows it."""
    import jax

    if source == "synthetic":
        people = make_participants(SYNTHETIC_SEEDS[split])
        return [p.q_pref for p in people for _ in TASKS][: len(trials)]
    if source == "reaches":
        people = make_reachers(jax.random.fold_in(jax.random.key(REACH_SEEDS[split]), 0))
        return [p.habit for p in people for _ in range(REACH_TRIALS)][: len(trials)]
    return [np.median(t.q, axis=0) for t in trials]


def null_space_floor(out: Path, trials: dict[str, list[Trial]], split: str = "tuning") -> dict:
    """The reference toward the working posture and the own habit, per source of the split's
    trials (``"tuning"`` or ``"held_out"``); written to null_space.json / null_space.md under
    ``out`` (null_space_held_out.* for the held-out sets)."""
    scale = rest_scale(WORKING_POSTURE_FILTER.restoring)
    name = "null_space" if split == "tuning" else f"null_space_{split}"
    sets = {"tuning": "the tuning sets", "held_out": "the held-out sets"}[split]
    record = {"split": split, "every": EVERY, "load_start": os.getloadavg()[0], "sources": {}}
    t0 = time.perf_counter()
    for src, trs in trials.items():
        devs = {"working": [], "own": []}
        for tr, own in zip(trs, _own(src, trs, split), strict=True):
            frames = tr.q[::EVERY]
            for tag, rest in (("working", WORKING_POSTURE), ("own", own)):
                near = nearest_to_rest(frames, tr.params, rest, scale)
                devs[tag].append(np.degrees(np.abs(near - frames)))
        record["sources"][src] = {tag: deviation_stats(np.concatenate(d), JOINT_NAMES,
                                                       STAT_KEYS)["overall"]
                                  for tag, d in devs.items()}
        record["seconds"], record["load_end"] = time.perf_counter() - t0, os.getloadavg()[0]
        lines = [f"# Null-space reference on {sets}", "",
                 f"Every {EVERY}th frame; {record['seconds']:.0f} s, load average "
                 f"{record['load_start']:.1f} -> {record['load_end']:.1f}. Deviation from the "
                 "truth of the posture nearest a rest posture that reproduces the true grip pose "
                 "exactly, median / upper quartile (deg).", "",
                 "| source | toward the working posture | toward the person's own habit |",
                 "|---|---|---|"]
        lines += [f"| {SOURCE_LABELS[s]} | {r['working'][STAT_KEYS[0]]:.2f} / "
                  f"{r['working'][STAT_KEYS[1]]:.2f} | {r['own'][STAT_KEYS[0]]:.2f} / "
                  f"{r['own'][STAT_KEYS[1]]:.2f} |" for s, r in record["sources"].items()]
        write_files(out, {f"{name}.json": to_json(record),
                          f"{name}.md": "\n".join(lines) + "\n"})
    return record


def rest_candidates(trials: dict[str, list[Trial]], motion) -> dict[str, np.ndarray]:
    """Generic rest postures (rad, (10,)) for ``--null-space-rests``: the working posture,
    ADL001's median (``motion.rest_posture``, the tuning stage's learned rest posture), each
    source's per-joint median of its tuning trials' true postures (the best a generic posture
    can know of that source; the UE_ADL replay's is ADL001's again, from its 100 Hz replay),
    and the mean of those medians over the sources."""
    medians = {f"{src}_median": np.median(np.concatenate([t.q for t in trs]), axis=0)
               for src, trs in trials.items()}
    return {"working": np.asarray(WORKING_POSTURE), "adl001_median": motion.rest_posture,
            **medians, "sources_median": np.mean(list(medians.values()), axis=0)}


def null_space_rests(out: Path, trials: dict[str, list[Trial]], rests: dict) -> dict:
    """The reference toward each generic rest posture of ``rests`` on the tuning sets; written
    to null_space_rests.json / .md under ``out``."""
    scale = rest_scale(WORKING_POSTURE_FILTER.restoring)
    record = {"every": EVERY, "load_start": os.getloadavg()[0],
              "rests_deg": {k: np.degrees(v).tolist() for k, v in rests.items()}, "rests": {}}
    t0 = time.perf_counter()
    for tag, rest in rests.items():
        record["rests"][tag] = {}
        for src, trs in trials.items():
            devs = [np.degrees(np.abs(nearest_to_rest(tr.q[::EVERY], tr.params, rest, scale)
                                      - tr.q[::EVERY])) for tr in trs]
            record["rests"][tag][src] = deviation_stats(np.concatenate(devs), JOINT_NAMES,
                                                        STAT_KEYS)["overall"]
    record["seconds"], record["load_end"] = time.perf_counter() - t0, os.getloadavg()[0]
    srcs = list(trials)
    lines = ["# Null-space reference toward generic rest postures, tuning sets", "",
             f"Every {EVERY}th frame; {record['seconds']:.0f} s, load average "
             f"{record['load_start']:.1f} -> {record['load_end']:.1f}. Median / upper quartile "
             "(deg) of the posture nearest each rest posture that reproduces the true grip pose "
             "exactly.", "",
             "| rest posture (deg) | " + " | ".join(SOURCE_LABELS[s] for s in srcs)
             + " | worst median |", "|---" * (len(srcs) + 2) + "|"]
    for tag, rec in record["rests"].items():
        deg = ", ".join(f"{v:.0f}" for v in record["rests_deg"][tag])
        cells = [f"{rec[s][STAT_KEYS[0]]:.2f} / {rec[s][STAT_KEYS[1]]:.2f}" for s in srcs]
        worst = max(rec[s][STAT_KEYS[0]] for s in srcs)
        lines.append(f"| {tag} ({deg}) | " + " | ".join(cells) + f" | {worst:.2f} |")
    write_files(out, {"null_space_rests.json": to_json(record),
                      "null_space_rests.md": "\n".join(lines) + "\n"})
    return record
