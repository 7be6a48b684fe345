"""Running the real-data study: reference fits, the three estimators, their statistics.

Per trial: the recording is loaded and calibrated (``trial``), the MoCap reference fitted at the
estimators' rate (``fit``), the stylus observations built (``observations``), and the particle
filter, Online-IK and Offline-TrajIK run on them (``common.estimators``). Per participant: the
deviation statistics and the RULA agreement of the estimates against the reference
(``common.statistics``), the reference's residuals and the authors' elbow check (``sanity``).
"""

from __future__ import annotations

from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)  # the reference fits and the estimators: float64

import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
from tqdm import tqdm  # noqa: E402

import dula_jax  # noqa: E402
from estimation import GripObservation  # noqa: E402
from kinematics import JOINT_NAMES, hand_pose, is_valid  # noqa: E402

from ..common import estimators  # noqa: E402
from ..common.calibration import calibration_record, rula_default_person  # noqa: E402
from ..common.statistics import deviation_stats, rula_agreement  # noqa: E402
from .fit import fit_trial, params_for  # noqa: E402
from .observations import stylus_observations  # noqa: E402
from .recording import MocapError, read_participants, read_vicon_csv  # noqa: E402
from .sanity import elbow_check  # noqa: E402
from .settings import (  # noqa: E402
    DEVELOPMENT,
    PARTICIPANTS,
    Settings,
    configs,
    learned_rests,
    settings_record,
)
from .trial import POINT_NAMES, load_trial, static_elbow_flexion, stylus_pose  # noqa: E402

ESTIMATORS = ("particle_filter", "online_ik", "offline_traj_ik")
STEP = 4  # every fourth frame of the 100 Hz recordings: the estimators run at 25 Hz
PAD = 224  # steps every trial is padded to (none has more): each estimator compiles once
STAT_KEYS = ("median", "q75")  # the deviation statistics' names in results.json


def pad_steps(obs: GripObservation, n: int) -> GripObservation:
    """``obs`` padded with unobserved (NaN) steps to ``n`` steps, so the estimators compile once."""
    k = obs.position.shape[0]
    if k > n:
        raise MocapError(f"trial has {k} steps, more than the padded length {n}")

    def pad(a, fill):
        a = np.asarray(a)
        widths = [(0, n - k)] + [(0, 0)] * (a.ndim - 1)
        return jnp.asarray(np.pad(a, widths, constant_values=fill))

    return GripObservation(position=pad(obs.position, np.nan), rotation=pad(obs.rotation, np.nan),
                           linear_velocity=pad(obs.linear_velocity, np.nan),
                           angular_velocity=pad(obs.angular_velocity, np.nan),
                           dt=pad(obs.dt, float(obs.dt[0])))


def run_estimators(key, obs: GripObservation, params, settings: Settings,
                   learned_rest=None) -> dict[str, np.ndarray]:
    """The three estimators on one (padded) trajectory: estimated q (n_steps, 10) each.

    The particle filter's estimate is its posterior mean; Offline-TrajIK starts from Online-IK.
    ``learned_rest`` (10,) is the filter's rest posture where the settings ask for "learned".
    Also returns the filter's skipped steps, ``"pf_degenerate"`` (n_steps,), and its whole
    output, ``"pf_output"`` (``ParticleFilterOutput``, on the host).
    """
    pf_cfg, oik_cfg, tik_cfg = configs(settings, learned_rest)
    est = estimators.run_estimators(key, obs, params, {"particle_filter": pf_cfg},
                                    {"online_ik": oik_cfg}, tik_cfg)
    pf = jax.device_get(est.filters["particle_filter"])
    return {**{e: est.q[e] for e in ESTIMATORS},
            "pf_degenerate": np.asarray(pf.degenerate), "pf_output": pf}


# The reference's grand score per frame, scored as the filter's risk histogram scores its
# particles (``rula_default_person``), so the credible sets meet the same scorer.
_rula_frames = jax.jit(jax.vmap(rula_default_person))


def _calibration_part(fit_q: np.ndarray, pf) -> tuple:
    """What ``calibration_record`` pools of one trial (the filter's unpadded steps)."""
    n = fit_q.shape[0]
    padded = np.concatenate([fit_q, np.repeat(fit_q[-1:], PAD - n, axis=0)])
    rula = np.asarray(_rula_frames(jnp.asarray(padded)))[:n]
    cut = lambda a: np.asarray(a)[:n]
    return (fit_q, cut(pf.mean), cut(pf.std), cut(pf.quantiles), cut(pf.risk_histogram), rula)


@jax.jit
def _per_step(q, params):
    """RULA grand score, grip position and validity of postures (PAD, 10): one compile."""
    grand = dula_jax.score_joints(q, params).grand
    grip, rot = jax.vmap(lambda x: hand_pose(x, params))(q)
    valid = jax.vmap(lambda x: is_valid(x, params))(q)
    return grand, grip, rot, valid


def _evaluate(q: np.ndarray, params):
    n = q.shape[0]
    padded = np.concatenate([q, np.repeat(q[-1:], PAD - n, axis=0)])
    return tuple(np.asarray(a)[:n] for a in _per_step(jnp.asarray(padded), params))


def _max_rula(q: np.ndarray, params) -> int:
    return int(np.max(_evaluate(q, params)[0]))


def prepare(data: Path, pid: str, code: str, height: float, progress=None) -> dict:
    """Load one trial, fit the reference at the estimators' rate, build its observations."""
    static = read_vicon_csv(data / pid / f"{pid}_static.csv")
    rec = read_vicon_csv(data / pid / f"{pid}{code}.csv")
    trial = load_trial(static, rec, code[1], height)
    params = params_for(trial.geometry, trial.shoulder_offset)
    fit = fit_trial(trial.points[::STEP], params, trial.trunk_local, trial.geometry, progress)
    pos, rot = stylus_pose(trial)
    obs = stylus_observations(pos, rot, trial.rate, STEP)
    if fit.q.shape[0] > PAD:
        raise MocapError(f"{trial.name}: {fit.q.shape[0]} steps, more than {PAD}")
    _, grip, rot_model, valid = _evaluate(fit.q, params)
    rel = np.einsum("nji,njk->nik", rot_model, np.asarray(obs.rotation))
    angle = np.degrees(np.arccos(np.clip((np.trace(rel, axis1=1, axis2=2) - 1) / 2, -1, 1)))
    return {"trial": trial, "params": params, "fit": fit, "obs": obs,
            "ref_grip_error": np.linalg.norm(grip - np.asarray(obs.position), axis=1),
            "ref_grip_angle": angle,
            "static_elbow_flexion_deg": static_elbow_flexion(static, code[1]),
            "elbow_check": elbow_check(data / pid / f"{pid}{code}angles.csv",
                                       rec.get(f"{code[1]}FTP"), rec.rate,
                                       np.degrees(fit.q[:, 6]), STEP),
            "ref_valid": valid}


def _rula_record(ref_max: list[int], est_max: list[int]) -> dict:
    """The agreement of per-trial maxima as shares of the trials, as results.json has them."""
    a = rula_agreement(ref_max, est_max)
    return {"exact": a.exact / a.n_trials, "within_one": a.within_one / a.n_trials,
            "same_action_level": a.same_action_level / a.n_trials, "n_trials": a.n_trials}


def participants_table(data: Path) -> dict[str, dict]:
    """The UE_ADL participants table (heights, tape-measured lengths), by participant id."""
    return read_participants(data / "ADLinfo_participants_1-16.csv")


def run_study(data: Path, plan: dict[str, tuple[str, ...]], settings: Settings, seed: int,
              development_codes: tuple[str, ...] = ()) -> dict:
    """Every trial of ``plan`` (participant -> trial codes); results and the series to plot.

    With a "learned" rest posture the reference fits of ``DEVELOPMENT``'s
    ``development_codes`` are made first and the posture learned from them (``learned_rests``).
    """
    people = participants_table(data)
    results = {"settings": settings_record(settings), "step": STEP, "rate_hz": 100.0 / STEP,
               "participants": {}}
    series = {}
    key = jax.random.key(seed)
    dev_preps, every, loo = {}, None, {}
    if settings.rest_posture == "learned":
        height = float(people[DEVELOPMENT]["Height"])
        dev_preps = {c: prepare(data, DEVELOPMENT, c, height)
                     for c in tqdm(development_codes, desc=f"{DEVELOPMENT} rest posture")}
        every, loo = learned_rests({c: p["fit"].q for c, p in dev_preps.items()})
        results["learned_rest_posture_deg"] = np.degrees(every).tolist()
    for pid, codes in plan.items():
        if pid not in people:
            raise MocapError(f"participant {pid} not in the participants table")
        info = people[pid]
        height = float(info["Height"])
        trials, devs, ref_max, est_max = [], {e: [] for e in ESTIMATORS}, [], {e: [] for e in
                                                                             ESTIMATORS}
        rms_all, point_err, grip_err, grip_ang, valid, lengths = [], [], [], [], [], {}
        calib = []
        bar = tqdm(codes, desc=f"{pid}", unit="trial")
        for code in bar:
            own = pid == DEVELOPMENT and code in dev_preps
            prep = dev_preps[code] if own else prepare(data, pid, code, height)
            fit, params, obs = prep["fit"], prep["params"], prep["obs"]
            n = fit.q.shape[0]
            key, sub = jax.random.split(key)
            rest = loo[code] if own else every
            est = run_estimators(sub, pad_steps(obs, PAD), params, settings, rest)
            pf_output = est.pop("pf_output")
            est = {k: v[:n] for k, v in est.items()}
            degenerate = est.pop("pf_degenerate")
            if np.asarray(pf_output.quantiles).shape[1] > 0:
                calib.append(_calibration_part(fit.q, pf_output))
            row = {"trial": code, "n_frames": prep["trial"].n_frames, "n_steps": n,
                   "fit_rms_mm_median": 1e3 * float(np.median(fit.rms)),
                   "pf_degenerate_steps": int(degenerate.sum()),
                   "authors_elbow_check": prep["elbow_check"],
                   "max_rula": {"reference": _max_rula(fit.q, params)}, "overall_median_deg": {}}
            ref_max.append(row["max_rula"]["reference"])
            for e, q in est.items():
                d = np.degrees(np.abs(q - fit.q))
                devs[e].append(d)
                row["max_rula"][e] = _max_rula(q, params)
                est_max[e].append(row["max_rula"][e])
                row["overall_median_deg"][e] = float(np.median(d))
            trials.append(row)
            rms_all.append(fit.rms)
            point_err.append(fit.point_error)
            grip_err.append(prep["ref_grip_error"])
            grip_ang.append(prep["ref_grip_angle"])
            valid.append(prep["ref_valid"])
            series[(pid, code)] = {"reference": fit.q, **est, "params": params}
            tr = prep["trial"]
            lengths.setdefault(tr.side, {
                "upper_arm": tr.geometry.upper_arm, "forearm": tr.geometry.forearm,
                "hand": tr.geometry.hand, "shoulder_offset": tr.shoulder_offset,
                "trunk_height": tr.geometry.trunk_height,
                "tape_upper_arm": float(info[f"{tr.side}UA"]) / 1e3,
                "tape_forearm": float(info[f"{tr.side}LA"]) / 1e3,
                "static_elbow_flexion_deg": prep["static_elbow_flexion_deg"]})
        rms = np.concatenate(rms_all)
        results["participants"][pid] = {
            "role": PARTICIPANTS.get(pid, "held out"),
            "height_m": height,
            "trials": trials,
            "reference_fit": {
                "rms_mm": {"median": 1e3 * float(np.median(rms)),
                           "p95": 1e3 * float(np.percentile(rms, 95)),
                           "max": 1e3 * float(np.max(rms))},
                "point_median_mm": dict(zip(POINT_NAMES, (1e3 * np.median(
                    np.concatenate(point_err), axis=0)).round(1).tolist(), strict=True)),
                "grip_error_mm_median": 1e3 * float(np.median(np.concatenate(grip_err))),
                "grip_angle_deg_median": float(np.median(np.concatenate(grip_ang))),
                "fraction_valid": float(np.mean(np.concatenate(valid))),
                "trunk_abs_p95_deg": dict(zip(JOINT_NAMES[:3], np.percentile(np.degrees(np.abs(
                    np.concatenate([series[(pid, c)]["reference"][:, :3] for c in codes]))),
                    95, axis=0).round(1).tolist(), strict=True)),
                "authors_elbow": {
                    k: float(np.median([t["authors_elbow_check"][k] for t in trials]))
                    for k in ("alignment_r", "r", "mean_diff_deg", "median_abs_diff_deg")},
            },
            "segment_lengths_m": lengths,
            "stats": {e: deviation_stats(np.concatenate(devs[e]), JOINT_NAMES, STAT_KEYS)
                      for e in ESTIMATORS},
            "rula": {e: _rula_record(ref_max, est_max[e]) for e in ESTIMATORS},
        }
        if calib:  # the filter reported its quantiles: how honest its posterior is
            cat = lambda i, parts=calib: np.concatenate([p[i] for p in parts])
            results["participants"][pid]["calibration"] = calibration_record(
                cat(0), cat(1), cat(2), cat(3), JOINT_NAMES,
                cat(4) if settings.pf.risk_fn is not None else None, cat(5))
    results["_series"] = series
    return results
