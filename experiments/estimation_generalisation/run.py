"""Running the study: the candidates on the tuning sets, the choice, the held-out run.

``tune``: every candidate (``candidates``) on the tuning set of every source; ``choose`` picks
the default by ``CHOICE_RULE`` and ``tune`` writes it, dated, to chosen.json. ``held_out``:
the user default of today and the chosen one (read from chosen.json, never from held-out
numbers) on the held-out sets, once. Each writes its JSON and Markdown after every
(candidate, source), so an interrupted run keeps what it finished; the figure at the end.

Deviation: the absolute difference of each joint angle from the truth, in degrees, pooled over
the frames of a source's trials (``common.statistics``, the synthetic study's names).
"""

from __future__ import annotations

import datetime
import os
import time
from collections.abc import Callable
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)  # as the estimation studies: float64

import numpy as np  # noqa: E402
from tqdm import tqdm  # noqa: E402

from estimation import ParticleFilterConfig, run_particle_filter  # noqa: E402
from kinematics import JOINT_NAMES  # noqa: E402

from ..common.calibration import sd_coverage  # noqa: E402
from ..common.data import ue_adl_dir  # noqa: E402
from ..common.report import per_joint_list, to_json, write_files  # noqa: E402
from ..common.statistics import deviation_stats  # noqa: E402
from ..estimation_mocap.settings import DEVELOPMENT, TRIALS  # noqa: E402
from ..estimation_study.report import STAT_KEYS  # noqa: E402
from .candidates import candidate_names, candidates  # noqa: E402
from .replay import HEIGHTS, reference_postures  # noqa: E402
from .report import deviation_figure, markdown  # noqa: E402
from .rest_model import LearnedMotion, learn_motion  # noqa: E402
from .sources import (  # noqa: E402
    ADL_PARTICIPANTS,
    REACH_SEEDS,
    SOURCES,
    SYNTHETIC_SEEDS,
    Trial,
    reach_trials,
    replay_trials,
    synthetic_trials,
)

MED, Q3 = STAT_KEYS
GOAL = {MED: 5.0, Q3: 15.0}  # deg: the goal on every source
CHOICE_RULE = ("of the candidates whose upper quartile is under 15 deg on every tuning source, "
               "the one with the lowest worst-source median (none qualifying: the lowest "
               "worst-source median)")
KEY_SEED = {"tuning": 11, "held_out": 10}  # the filters' keys, the same for every candidate
# The quick run: 1 trial per source (2 ADL001 trials to learn from), 200 steps and 1000
# particles, the shapes of tests/test_lock_on_grip_within_5mm_after_0_2s.py, so that a test run
# compiles the filter once for both.
QUICK = {"trials": 1, "adl_codes": 2, "heights": HEIGHTS[1:2], "steps": 200, "particles": 1000}


def evaluate(config_for: Callable[[Trial], ParticleFilterConfig], trials: list[Trial], key,
             steps: int | None = None, desc: str = "") -> tuple[list[np.ndarray], list[np.ndarray]]:
    """Per trial, the absolute deviation (deg, (n, 10)) of the filter's posterior mean and its
    reported std (deg, (n, 10)); trial ``i`` gets ``fold_in(key, i)``; ``steps`` cuts every
    trial (quick runs)."""
    devs, stds = [], []
    for i, tr in enumerate(tqdm(trials, desc=desc, leave=False)):
        obs, q = tr.obs, tr.q
        if steps is not None:
            obs, q = jax.tree.map(lambda a: a[:steps], obs), q[:steps]
        _, out = run_particle_filter(jax.random.fold_in(key, i), obs, tr.params, config_for(tr))
        devs.append(np.degrees(np.abs(np.asarray(out.mean)[: q.shape[0]] - q)))
        stds.append(np.degrees(np.asarray(out.std)[: q.shape[0]]))
    return devs, stds


def _stats(devs: list[np.ndarray]) -> dict:
    return deviation_stats(np.concatenate(devs), JOINT_NAMES, STAT_KEYS)


def sd2_coverage(devs: list[np.ndarray], stds: list[np.ndarray]) -> dict:
    """Share (%) of frames whose truth is within 2 reported sd of the posterior mean, per joint
    and over every frame and joint (``common.calibration.sd_coverage``'s measure)."""
    d, s = np.concatenate(devs), np.concatenate(stds)
    per = sd_coverage(d, np.zeros_like(d), s)  # the deviation is |truth - mean|
    # Every joint has the same frames, so the pooled share is the mean of the joints' shares.
    return {**{j: 100.0 * float(v) for j, v in zip(JOINT_NAMES, per, strict=True)},
            "overall": 100.0 * float(np.mean(per))}


def source_record(trials: list[Trial], devs: list[np.ndarray], seconds: float,
                  stds: list[np.ndarray] | None = None) -> dict:
    """Statistics of one candidate on one source: pooled, per joint, per trial, per height,
    and with ``stds`` the 2-sd coverage."""
    rec = {**_stats(devs), "trials": len(trials), "frames": int(sum(len(d) for d in devs)),
           "seconds": seconds,
           "trial_median_deg": {t.name: float(np.median(d)) for t, d in zip(trials, devs,
                                                                            strict=True)}}
    heights = sorted({t.name.split("@")[1] for t in trials if "@" in t.name})
    if heights:
        rec["by_height"] = {h: _stats([d for t, d in zip(trials, devs, strict=True)
                                       if t.name.endswith("@" + h)])["overall"] for h in heights}
    if stds is not None:
        rec["sd2_coverage_pct"] = sd2_coverage(devs, stds)
    return rec


def meets_goal(overall: dict) -> bool:
    return overall[MED] < GOAL[MED] and overall[Q3] < GOAL[Q3]


def choose(summary: dict) -> str:
    """``CHOICE_RULE`` over ``summary``: candidate -> source -> record (every source run)."""
    def worst(name):
        return max(rec["overall"][MED] for rec in summary[name].values())

    ok = [n for n in summary if all(r["overall"][Q3] < GOAL[Q3] for r in summary[n].values())]
    return min(ok or list(summary), key=worst)


def _motion_record(motion: LearnedMotion, configs: dict) -> dict:
    return {"rest_posture_deg": np.degrees(motion.rest_posture).tolist(),
            "spread_deg": np.degrees(motion.spread).tolist(),
            "candidates": {n: {"rest_posture_deg": np.degrees(per_joint_list(
                c.restoring.rest_posture)).tolist(),
                "stiffness": per_joint_list(c.restoring.stiffness),
                "damping": per_joint_list(c.restoring.damping),
                "accel_std": per_joint_list(c.accel_std), "q_std": per_joint_list(c.q_std),
                "n_particles": c.n_particles} for n, c in configs.items()}}


def split_trials(split: str, sources, quick: bool, data) -> tuple[dict, dict, LearnedMotion, dict]:
    """The split's trials per source, and the motion learned from ADL001 (all, leave-one-out)."""
    lim = QUICK["trials"] if quick else None
    codes = TRIALS[: QUICK["adl_codes"]] if quick else TRIALS
    folder = ue_adl_dir(data, (DEVELOPMENT, *ADL_PARTICIPANTS[split]) if "adl_replay" in sources
                        else (DEVELOPMENT,))
    dev_fits = reference_postures(folder, DEVELOPMENT, codes)
    motion, loo = learn_motion(dev_fits)
    out, sizes = {}, {}
    heights = QUICK["heights"] if quick else HEIGHTS
    for src in sources:
        if src == "synthetic":
            out[src] = synthetic_trials(split, lim)
            sizes[src] = f"seed {SYNTHETIC_SEEDS[split]}"
        elif src == "reaches":
            out[src] = reach_trials(split, lim)
            sizes[src] = f"seed {REACH_SEEDS[split]}"
        else:
            pids = ADL_PARTICIPANTS[split]
            fits = {(DEVELOPMENT, c): q for c, q in dev_fits.items()} if split == "tuning" else {
                (p, c): q for p in pids
                for c, q in reference_postures(folder, p, codes[:1] if quick else codes).items()}
            out[src] = replay_trials(fits, development=split == "tuning", heights=heights)
            sizes[src] = f"{', '.join(pids)} at {', '.join(f'{h:.2f}' for h in heights)} m"
    return out, sizes, motion, loo


def run_split(split: str, names: tuple[str, ...], out: Path, *, quick: bool = False,
              sources=SOURCES, n_particles: int = 2000, data=None, extra: dict | None = None
              ) -> dict:
    """``names`` (candidates) on ``split``'s trials of ``sources``; writes ``{split}.json`` and
    ``{split}.md`` after every (candidate, source) and ``{split}_deviations.png`` at the end."""
    n_particles = QUICK["particles"] if quick else n_particles
    steps = QUICK["steps"] if quick else None
    load0, t0 = os.getloadavg()[0], time.perf_counter()
    trials, sizes, motion, loo = split_trials(split, sources, quick, data)
    every = candidates(motion, n_particles)
    per_group = {g: candidates(m, n_particles) for g, m in loo.items()}
    record = {"split": split, "quick": quick, "n_particles": n_particles, "steps": steps,
              "sources": {s: {"trials": len(trials[s]), "set": sizes[s]} for s in sources},
              "learned_from_adl001": _motion_record(motion, {n: every[n] for n in names}),
              "goal": GOAL, "load_start": load0, "summary": {}, **(extra or {})}
    devs = {}
    key = jax.random.key(KEY_SEED[split])
    for name in names:
        record["summary"][name] = {}
        for src in sources:
            t = time.perf_counter()
            d, sd = evaluate(
                lambda tr, name=name: (per_group[tr.group] if tr.group else every)[name],
                trials[src], key, steps, desc=f"{name} {src}")
            devs[(name, src)] = d
            record["summary"][name][src] = source_record(trials[src], d,
                                                         time.perf_counter() - t, sd)
            record["load_end"] = os.getloadavg()[0]
            record["seconds"] = time.perf_counter() - t0
            write_files(out, {f"{split}.json": to_json(record), f"{split}.md": markdown(record)})
    write_files(out, {f"{split}_deviations.png": deviation_figure(devs, names, sources, split)})
    return record


def tune(out: Path, **kw) -> dict:
    """Every candidate on the tuning sets; the choice, dated, to chosen.json."""
    record = run_split("tuning", candidate_names(), out, **kw)
    chosen = choose(record["summary"])
    write_files(out, {"chosen.json": to_json({
        "chosen": chosen, "rule": CHOICE_RULE, "fixed_on": datetime.date.today().isoformat(),
        "quick": record["quick"],
        "tuning": {s: r["overall"] for s, r in record["summary"][chosen].items()},
        "settings": record["learned_from_adl001"]["candidates"][chosen]})})
    return record


def read_chosen(out: Path, quick: bool) -> dict:
    """The tuning stage's choice (``out``/chosen.json); a ``ValueError`` naming the file if it
    is missing or was written by a run of other sizes (``quick``)."""
    import json

    path = out / "chosen.json"
    if not path.is_file():
        raise ValueError(f"{path} is missing: run the tuning stage first (--stage tune)")
    chosen = json.loads(path.read_text())
    if chosen["quick"] != quick:
        raise ValueError(f"{path} was written by a run with quick={chosen['quick']}; "
                         "run the tuning stage with the same sizes first")
    return chosen


def held_out(out: Path, **kw) -> dict:
    """Today's user default and the chosen candidate (chosen.json) on the held-out sets."""
    chosen = read_chosen(out, kw.get("quick", False))
    names = tuple(dict.fromkeys(("working", chosen["chosen"])))
    return run_split("held_out", names, out, extra={"chosen": chosen}, **kw)
