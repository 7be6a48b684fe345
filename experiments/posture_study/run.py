"""Running the posture study: trials, the three problems per trial, per-trial statistics."""

from __future__ import annotations

import hashlib
import os
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np
from tqdm import tqdm

import dula_jax
import optimize as O
from dula_jax import score_joints
from dula_jax.weights import WEIGHTS_DIR

N_STEPS = 250  # every trial is resampled to this many steps: one compile per solver
QUICK_STEPS = 40  # --quick: a smoke run of every piece on short trajectories
CONDITIONS = ("performed", "replay", "start_gradient", "start_cem", "reconfigured")
SYNTHETIC_SEED = 0
MOCAP_STEP = 4  # the real-data study's reference fit rate: every fourth 100 Hz frame


# The gradient solver's settings of the recorded run (2026-12-16; ADL002 and ADL003 are held out
# and were run once): the library's default became a backtracking search at 3 dt afterwards
# (chosen on the synthetic study's tuning seed, benchmarks/README.md, Eq. 6), so the study keeps
# the settings its results were made with.
RECORDED_LINE_SEARCH = dict(line_search="zoom", max_linesearch_steps=20, coarse_steps_gradient=1)


def _configs(quick: bool):
    """The solver settings: the library defaults of the recorded run (tiny solvers and one
    pause for --quick)."""
    initial = O.InitialPostureConfig(**RECORDED_LINE_SEARCH)
    if quick:
        initial = O.InitialPostureConfig(n_steps_gradient=2, coarse_steps_cem=4,
                                         cem=O.CEMConfig(n_samples=8, n_elite=2, n_iters=2),
                                         **RECORDED_LINE_SEARCH)
        return initial, O.ReconfigurationConfig(solver=initial, max_pauses=1)
    return initial, O.ReconfigurationConfig(solver=initial)


def resample(q: np.ndarray, twists: np.ndarray, dt: float, n: int = N_STEPS):
    """``q`` (k, 10) and ``twists`` (k, 6) at ``dt``, linearly resampled to ``n`` steps over the
    same duration; returns ``(q, twists, new dt)``."""
    k = q.shape[0]
    t = np.arange(k) * dt
    new_dt = (k - 1) * dt / (n - 1)
    s = np.arange(n) * new_dt
    s[-1] = min(s[-1], t[-1])

    def interp(a):
        return np.stack([np.interp(s, t, a[:, j]) for j in range(a.shape[1])], axis=1)

    return interp(q), interp(twists), float(new_dt)


def _fill(a: np.ndarray) -> np.ndarray:
    """Dropouts (NaN rows) filled by linear interpolation over the finite rows."""
    a = np.array(a, float)
    ok = np.all(np.isfinite(a), axis=1)
    idx = np.arange(a.shape[0])
    for j in range(a.shape[1]):
        a[:, j] = np.interp(idx, idx[ok], a[ok, j])
    return a


def synthetic_trials(quick: bool, seed: int = SYNTHETIC_SEED) -> list[dict]:
    from experiments.estimation_study.synthetic_motion import (
        DT,
        TASKS,
        make_participants,
        simulate_trial,
    )
    people = make_participants(seed)
    plan = [(p, t) for p in people for t in TASKS]
    if quick:
        plan = [(people[0], "line_y")]
    trials = []
    for i, (person, task) in enumerate(tqdm(plan, desc="synthetic trials", unit="trial")):
        q, _, _ = simulate_trial(person, task, seed=1000 * seed + i)
        q = q[::4]
        dt = 4 * DT
        tw = np.asarray(O.chain_twists(jnp.asarray(q), dt, person.params))
        q, tw, dt = resample(q, tw, dt, QUICK_STEPS if quick else N_STEPS)
        trials.append(dict(source="synthetic", group="synthetic", participant=person.name,
                           task=task, q=q, twists=tw, dt=dt, params=person.params))
    return trials


def mocap_trials(data: Path, quick: bool) -> list[dict]:
    from experiments.estimation_mocap.run import participants_table, prepare
    from experiments.estimation_mocap.settings import PARTICIPANTS, TRIALS
    people = participants_table(data)
    plan = [(pid, code) for pid in PARTICIPANTS for code in TRIALS]
    if quick:
        plan = [("ADL001", "DR1")]
    trials = []
    for pid, code in tqdm(plan, desc="UE_ADL reference fits", unit="trial"):
        prep = prepare(data, pid, code, float(people[pid]["Height"]))
        obs = prep["obs"]
        q = _fill(np.asarray(prep["fit"].q))
        tw = _fill(np.concatenate([np.asarray(obs.linear_velocity),
                                   np.asarray(obs.angular_velocity)], axis=1))
        q, tw, dt = resample(q, tw, float(obs.dt[0]), QUICK_STEPS if quick else N_STEPS)
        trials.append(dict(source="UE_ADL", group=f"{pid} ({PARTICIPANTS[pid]})",
                           participant=pid, task=code, q=q, twists=tw, dt=dt,
                           params=prep["params"]))
    return trials


def _stats(grand) -> dict:
    g = np.asarray(grand)
    return {"mean": float(g.mean()), "max": int(g.max())}


def _timed(f, *args):
    t = time.perf_counter()
    out = jax.block_until_ready(f(*args))
    return out, time.perf_counter() - t


def run_study(data: Path | None, quick: bool = False, seed: int = 0):
    """All trials (synthetic, and UE_ADL when ``data`` is given): ``(results, series)``.

    ``series`` holds the per-step RULA of every condition for the figures.
    """
    initial_cfg, reconfig_cfg = _configs(quick)
    dula = dula_jax.load_dula()

    def risk(q):
        return dula(q)

    grad = jax.jit(lambda q0, tw, dt, p: O.optimize_initial_posture(q0, tw, dt, p, risk,
                                                                    initial_cfg))
    cem = jax.jit(lambda k, q0, tw, dt, p: O.optimize_initial_posture_cem(k, q0, tw, dt, p,
                                                                          initial_cfg))
    plan = jax.jit(lambda k, q, tw, dt, p: O.plan_reconfiguration(k, q, tw, dt, p, None,
                                                                  reconfig_cfg))
    rula = jax.jit(lambda q, p: score_joints(q, p).grand)
    replay = jax.jit(lambda q0, tw, dt, p: O.replay(q0, tw, dt, p, initial_cfg.replay)
                     .twist_error / initial_cfg.replay.epsilon)
    trials = synthetic_trials(quick)
    if data is not None:
        trials += mocap_trials(data, quick)
    key = jax.random.key(seed)
    rows, series = [], []
    t_start = time.perf_counter()
    for i, tr in enumerate(tqdm(trials, desc="posture problems", unit="trial")):
        q = jnp.asarray(tr["q"], jnp.float32)
        tw = jnp.asarray(tr["twists"], jnp.float32)
        # One leaf type for every person (float32 arrays), so the solvers compile once.
        params = jax.tree_util.tree_map(lambda x: jnp.asarray(x, jnp.float32), tr["params"])
        dt = jnp.asarray(tr["dt"], jnp.float32)
        dt_s = tr["dt"]
        k1, k2 = jax.random.split(jax.random.fold_in(key, i))
        g, t_grad = _timed(grad, q[0], tw, dt, params)
        c, t_cem = _timed(cem, k1, q[0], tw, dt, params)
        r, t_plan = _timed(plan, k2, q, tw, dt, params)
        per_step = {"performed": np.asarray(rula(q, params)),
                    "replay": np.asarray(c.rula_before),
                    "start_gradient": np.asarray(g.rula_after),
                    "start_cem": np.asarray(c.rula_after),
                    "reconfigured": np.asarray(r.rula_after)}
        row = {k: tr[k] for k in ("source", "group", "participant", "task")}
        row.update(n_steps=int(q.shape[0]), dt=dt_s, duration_s=dt_s * (q.shape[0] - 1))
        for cond, grand in per_step.items():
            row[cond] = _stats(grand)
        row["start_gradient"].update(feasible=bool(g.feasible),
                                     max_twist_error=float(g.max_twist_error),
                                     dula_cost_before=float(g.cost_before),
                                     dula_cost=float(g.cost), seconds=t_grad)
        row["start_cem"].update(feasible=bool(c.feasible),
                                max_twist_error=float(c.max_twist_error), seconds=t_cem)
        row["replay"].update(max_twist_error=float(jnp.max(replay(q[0], tw, dt, params))))
        row["reconfigured"].update(
            n_pauses=int(r.n_pauses), feasible=bool(r.feasible),
            pause_times_s=[float(p) * dt_s for p in np.asarray(r.pause_steps) if p >= 0],
            high_risk_s_before=float(np.sum(np.asarray(r.high_risk_before)) * dt_s),
            high_risk_s_after=float(np.sum(np.asarray(r.high_risk_after)) * dt_s),
            seconds=t_plan)
        rows.append(row)
        series.append({"label": f"{tr['participant']} {tr['task']}", "dt": dt_s,
                       "pause_steps": [int(p) for p in np.asarray(r.pause_steps) if p >= 0],
                       **per_step})
    elapsed = time.perf_counter() - t_start
    results = {
        "settings": {
            "quick": quick, "seed": seed, "n_steps": QUICK_STEPS if quick else N_STEPS,
            "synthetic_seed": SYNTHETIC_SEED,
            "replay": {k: float(getattr(initial_cfg.replay, k)) for k in
                       ("linear_scale", "angular_scale", "damping", "epsilon")},
            "gradient_steps": initial_cfg.n_steps_gradient,
            "gradient_line_search": {"kind": initial_cfg.line_search,
                                     "max_steps": initial_cfg.max_linesearch_steps},
            "coarse_steps": {"cem": initial_cfg.coarse_steps_cem,
                             "gradient": initial_cfg.coarse_steps_gradient},
            "cem": {"n_samples": initial_cfg.cem.n_samples, "n_elite": initial_cfg.cem.n_elite,
                    "n_iters": initial_cfg.cem.n_iters, "init_std": float(initial_cfg.init_std)},
            "reconfiguration": {"risk_threshold": float(reconfig_cfg.risk_threshold),
                                "hold_s": float(reconfig_cfg.hold_s),
                                "min_interval_s": float(reconfig_cfg.min_interval_s),
                                "max_pauses": reconfig_cfg.max_pauses},
            "dula_card": _dula_card(),
            "seconds": elapsed, "load_average_1min": os.getloadavg()[0],
        },
        "summary": summarize(rows),
        "trials": rows,
    }
    return results, series


def _dula_card() -> str:
    """The first 16 hex digits of the SHA-256 of the DULA weights the study used."""
    tensors = Path(WEIGHTS_DIR) / "dula.safetensors"
    return hashlib.sha256(tensors.read_bytes()).hexdigest()[:16]


def summarize(rows: list[dict]) -> dict:
    """Per group: mean over trials of each condition's per-trial mean and max RULA."""
    out = {}
    for group in dict.fromkeys(r["group"] for r in rows):
        rs = [r for r in rows if r["group"] == group]
        block = {"n_trials": len(rs)}
        for cond in CONDITIONS:
            block[cond] = {"mean": float(np.mean([r[cond]["mean"] for r in rs])),
                           "max": float(np.mean([r[cond]["max"] for r in rs]))}
        for cond in ("start_gradient", "start_cem", "reconfigured"):
            block[cond]["feasible_share"] = float(np.mean([r[cond]["feasible"] for r in rs]))
        block["reconfigured"]["pauses"] = float(np.mean([r["reconfigured"]["n_pauses"]
                                                         for r in rs]))
        out[group] = block
    return out
