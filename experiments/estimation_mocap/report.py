"""Outputs of the real-data study: results.json, results.md and two figures."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from kinematics import JOINT_NAMES

from ..common.calibration import coverage_table, reliability_png
from ..common.plotting import joint_boxplots, png, pyplot
from ..common.report import describe_per_joint, deviation_rows, to_json, write_files
from .run import ESTIMATORS, STAT_KEYS
from .settings import DEVELOPMENT

LABEL = {"particle_filter": "Particle filter", "online_ik": "Online-IK",
         "offline_traj_ik": "Offline-TrajIK"}
COLOR = {"reference": "black", "particle_filter": "tab:blue", "online_ik": "tab:orange",
         "offline_traj_ik": "tab:green"}
TASK = {"A": "reach across", "C": "comb hair", "D": "drink", "F": "reach forward"}


def _arm(code: str) -> str:
    return "right" if code[1] == "R" else "left"


def _table(stats: dict) -> list[str]:
    head = "| joint | " + " | ".join(f"{LABEL[e]} median / Q3" for e in ESTIMATORS) + " |"
    return [head, "|" + "---|" * (len(ESTIMATORS) + 1)] + deviation_rows(
        [stats[e] for e in ESTIMATORS], JOINT_NAMES, STAT_KEYS, overall="**overall**")


NOTES = """## How the reference and the observations were made

- **MoCap reference**: the 10-DOF model fitted per frame (bounded least squares, warm-started)
  to every tracked point: sternum, the resting contralateral acromion cluster and the arm's
  acromion-carried GH on the trunk; GH, elbow centre and both epicondyles on the upper arm
  (humerus cluster); the wrist centre on the forearm (forearm cluster); wrist centre, grip point
  and a radial point on the hand (hand cluster). Joint centres come from the static trial's
  landmarks. The residuals above say how far the model is from the markers.
- **What the reference cannot resolve**: there is one sternum marker and no pelvis marker, so
  the trunk's rotations rest on three trunk-fixed points (sternum, contralateral acromion
  cluster, GH) pivoting about a hip placed from stature; shoulder-girdle motion (the GH rides
  up with the scapula when the arm rises) has no DOF in the model and shows as residual or as
  a little trunk lateral bend. Forearm roll comes from the hand cluster (the forearm cluster
  does not follow pronation), so pronation and wrist angles share the hand cluster's errors.
- **Stylus stand-in**: the estimators see only the grip point (the finger-base marker
  projected onto the hand axis) and the hand frame, both carried by the hand cluster, with
  velocities from a Savitzky-Golay filter at 100 Hz, subsampled to 25 Hz.
- **Left-arm trials** are reflected across the sagittal plane and treated as right arms.
- **RULA**: ``dula_jax.score_joints`` with default task parameters (neck neutral, no load,
  no supports), for the reference and the estimates alike; the maximum over each trial.
- The dataset authors' processed angle files (undocumented conventions) serve only as the
  elbow sanity check above, never as the reference.
- The particle filter's estimate is its posterior mean. "PF skipped" steps are steps where
  every predicted particle was invalid (outside the shoulder validity; the joint stops keep
  particles inside the fixed limits); the filter then keeps its postures and stops the cloud.
"""


def _tuning_lines(tuning: dict | None) -> list[str]:
    if not tuning:
        return []
    out = ["## Settings chosen on ADL001 (development only)", "",
           "Overall median absolute deviation (deg) on ADL001's eight trials, pooled over "
           "repeats with the same keys for every setting; the particle filter's median of each "
           "repeat shows its Monte Carlo spread. Even with common keys any change of a setting "
           "changes which particles survive resampling, so read differences under about 0.2 deg "
           "as noise:", "",
           "| settings | " + " | ".join(LABEL[e] for e in ESTIMATORS) +
           " | PF per repeat | PF degenerate steps |", "|" + "---|" * (len(ESTIMATORS) + 3)]
    for row in tuning["grid"]:
        reps = ", ".join(f"{v:.1f}" for v in row.get("pf_median_deg_per_repeat", []))
        out.append(f"| {row['label']} | " + " | ".join(
            f"{row['overall_median_deg'][e]:.1f}" for e in ESTIMATORS) +
            f" | {reps} | {row['pf_degenerate_steps']} |")
    return out + [""]


def _floor_directions(pf: dict) -> str:
    """Where the floor acts, from the settings record (``n_free``; 4 before it was recorded)."""
    n_free = pf.get("spread_n_free") or 4
    return ("over every direction (`n_free=10`)" if n_free == 10 else
            f"along the {n_free} directions the hand pose observes least (`n_free={n_free}`)")


def _seed_spread(tuning: dict | None) -> str:
    """How far other seeds move the chosen filter's ADL001 median (from the tuning's repeats)."""
    chosen = [r for r in (tuning or {}).get("grid", []) if r["label"] == "chosen"]
    reps = chosen[0].get("pf_median_deg_per_repeat", []) if chosen else []
    if len(reps) < 2:
        return ""
    return (f"; over {len(reps)} seeds the particle filter's median on ADL001 ranged from "
            f"{min(reps):.2f} to {max(reps):.2f} deg")


def markdown(results: dict, tuning: dict | None = None) -> str:
    s = results["settings"]
    n = s["noise"]
    out = ["# Posture estimation on real motion capture (UE_ADL)", "",
           "Absolute deviation (degrees) of each estimator from the MoCap reference (the model "
           "fitted to all marker clusters per frame), pooled over every frame of the "
           f"participant's trials at {results['rate_hz']:.0f} Hz. Every setting was chosen on "
           "ADL001 (development) alone; ADL002 and ADL003 (held out) never entered a choice. "
           "Reruns with the same seed and code give the same numbers" + _seed_spread(tuning)
           + ".", "",
           f"Settings: observation noise {1e3 * n['position']:.0f} mm, "
           f"{math.degrees(n['orientation']):.0f} deg, {100 * n['linear_velocity']:.0f} cm/s, "
           f"{n['angular_velocity']:.2f} rad/s; particle filter {s['pf']['n_particles']} "
           f"particles, acceleration noise {describe_per_joint(s['pf']['accel_std'])} "
           f"rad/s^2, direct q noise {describe_per_joint(s['pf']['q_std'])} rad, trunk prior "
           f"{s['pf']['prior_std_deg'][0]:.0f} deg, restoring force toward the "
           f"{s['pf']['rest_posture']} posture (stiffness "
           f"{describe_per_joint(s['pf']['stiffness'])} /s^2, damping "
           f"{describe_per_joint(s['pf']['damping'])} /s); "
           f"Online-IK {s['online_ik']['n_restarts']}"
           f" starts, pull to the previous step "
           f"{describe_per_joint(s['online_ik']['regularization_std'])} rad; Offline-TrajIK "
           f"acceleration scale "
           f"{s['traj_ik']['accel_std']} rad/s^2. "
           f"Run time {results.get('runtime_s', float('nan')):.0f} s.", ""]
    if "learned_rest_posture_deg" in results:
        out += ["The learned rest posture is the per-joint median of ADL001's reference "
                "postures: " + ", ".join(f"{v:.0f}" for v in results["learned_rest_posture_deg"])
                + " deg for ADL002 and ADL003; each ADL001 trial uses the median of the other "
                "seven trials instead, never its own.", ""]
    for pid, r in results["participants"].items():
        fit = r["reference_fit"]
        out += [f"## {pid} ({r['role']}, {len(r['trials'])} trials)", "",
                f"Reference fit: per-frame RMS point distance median {fit['rms_mm']['median']:.1f}"
                f" mm, 95th percentile {fit['rms_mm']['p95']:.1f} mm, max "
                f"{fit['rms_mm']['max']:.1f} mm; the model's grip point is "
                f"{fit['grip_error_mm_median']:.1f} mm (median) from the observed stylus point, "
                f"its grip frame {fit['grip_angle_deg_median']:.1f} deg from the observed hand "
                f"frame; {100 * fit['fraction_valid']:.0f}% of reference frames satisfy the "
                "model's joint limits and shoulder validity. The reference trunk stays within "
                + ", ".join(f"{v:.1f}" for v in fit["trunk_abs_p95_deg"].values()) +
                " deg (flexion, lateral bend, axial rotation; 95th percentile of |angle|), so "
                "the trunk rows mostly measure how well the estimators hold the trunk near its "
                "rest posture, which the chosen settings favour. Median distance per point "
                "(mm): " +
                ", ".join(f"{k} {v:.0f}" for k, v in fit["point_median_mm"].items()) + ".", ""]
        ae = fit["authors_elbow"]
        out += ["Sanity check against the dataset authors' processed elbow angle (aligned by "
                "cross-correlating their finger velocity with the fingertip speed; medians over "
                f"trials): alignment r {ae['alignment_r']:.3f}, elbow r {ae['r']:.3f}, "
                f"constant offset (ours minus theirs) {ae['mean_diff_deg']:.1f} deg: the shapes "
                "agree and the zero differs (their convention is undocumented; the offset "
                "grows with the elbow flexion of the static trial, arms held forward, "
                "listed below).", ""]
        lens = r["segment_lengths_m"]
        out += ["Segment lengths (m; tape-measured in the participants table in brackets): " +
                "; ".join(f"{side}: upper arm {g['upper_arm']:.3f} ({g['tape_upper_arm']:.3f}), "
                          f"forearm {g['forearm']:.3f} ({g['tape_forearm']:.3f}), hand "
                          f"{g['hand']:.3f}, shoulder offset {g['shoulder_offset']:.3f}, trunk "
                          f"{g['trunk_height']:.3f}, static-trial elbow flexion "
                          f"{g['static_elbow_flexion_deg']:.0f} deg" for side, g in lens.items())
                + ".", ""]
        out += _table(r["stats"]) + [""]
        out += ["Max RULA grand score per trial (reference / " +
                " / ".join(LABEL[e] for e in ESTIMATORS) + "):", ""]
        out += [f"- {t['trial']} ({TASK[t['trial'][0]]}, {_arm(t['trial'])} arm, "
                f"{t['n_steps']} steps): " + " / ".join(
                    str(t["max_rula"][k]) for k in ("reference", *ESTIMATORS)) +
                (f" (PF skipped {t['pf_degenerate_steps']} steps: every particle invalid)"
                 if t["pf_degenerate_steps"] else "") for t in r["trials"]]
        out += ["", "Agreement of the per-trial maximum: " + "; ".join(
            f"{LABEL[e]} {100 * r['rula'][e]['exact']:.0f}% exact, "
            f"{100 * r['rula'][e]['within_one']:.0f}% within one, "
            f"{100 * r['rula'][e]['same_action_level']:.0f}% same action level"
            for e in ESTIMATORS) + f" (of {r['rula'][ESTIMATORS[0]]['n_trials']} trials).", ""]
    calibrated = {f"{pid} ({r['role']})": r["calibration"]
                  for pid, r in results["participants"].items() if "calibration" in r}
    if calibrated:
        spread = s["pf"].get("spread_std_deg")
        out += ["## Calibration of the particle filter's posterior", "",
                "Per joint, the share (%) of frames whose reference angle lies inside the "
                "filter's central 50% and 90% intervals (weighted quantiles of the particle "
                "cloud) and inside mean +- 2 sd (nominal 50 / 90 / 95); last row, the share of "
                "frames whose reference RULA grand score is in the 90% credible set of the "
                "filter's RULA distribution (both scored with the default person's segment "
                "lengths). Reliability diagram: `reliability.png`. "
                + (f"Spread floor (`NullSpaceSpread`) {_floor_directions(s['pf'])}: std "
                   f"{describe_per_joint(spread)} deg." if spread else "No spread floor."), ""]
        out += coverage_table(calibrated, JOINT_NAMES) + [""]
    out += _tuning_lines(tuning)
    return "\n".join(out) + "\n" + NOTES


FRAMES = (0.10, 0.35, 0.60, 0.85)  # the frames drawn, as fractions of the trial


def _caption(keys) -> str:
    pids = sorted({pid for pid, _ in keys})
    if pids == [DEVELOPMENT]:
        return (f"; from the development participant {DEVELOPMENT} (the held-out trials are "
                f"drawn by the study's full run)")
    return ""


def skeleton_figure(results: dict, keys) -> bytes:
    """The MoCap reference and the three estimates on four frames (10, 35, 60, 85% of the
    trial) of each trial in ``keys`` (PNG).

    Rendered from the MuJoCo teleoperation scene (``teleop.render_posture``: the person in the
    chair at the table, each body part coloured by its RULA step score): one row per posture
    source, one column per frame, a block of rows per trial. Where MuJoCo cannot render (no
    OpenGL context), the 3-D stick-figure overlay instead (``_stick_figure``).
    """
    import teleop as T

    caption = _caption(keys)
    plt = pyplot()
    sources = ("reference", *ESTIMATORS)
    size = dict(width=300, height=250, camera="three_quarter")
    try:
        images = {}
        for key in keys:
            ser = results["_series"][key]
            n = ser["reference"].shape[0]
            for i, frac in enumerate(FRAMES):
                k = int(round(frac * (n - 1)))
                for name in sources:
                    q = np.asarray(ser[name][k], np.float64)
                    images[key, i, name] = (k, T.render_posture(q, ser["params"], **size))
    except T.RenderUnavailable as err:
        import sys

        print(f"skeleton_figure: {err}; drawing stick figures instead", file=sys.stderr)
        return _stick_figure(results, keys, caption)
    import dula_jax

    rows = len(keys) * len(sources)
    fig, axes = plt.subplots(rows, len(FRAMES), figsize=(3.2 * len(FRAMES), 2.75 * rows),
                             squeeze=False)
    for b, key in enumerate(keys):
        ser = results["_series"][key]
        pid, code = key
        for r, name in enumerate(sources):
            ax_row = axes[b * len(sources) + r]
            rula = np.asarray(dula_jax.score_joints(np.asarray(ser[name], np.float64),
                                                    ser["params"]).grand)
            for i in range(len(FRAMES)):
                k, image = images[key, i, name]
                ax = ax_row[i]
                ax.imshow(image)
                ax.set_xticks([])
                ax.set_yticks([])
                for spine in ax.spines.values():
                    spine.set_edgecolor(COLOR[name])
                    spine.set_linewidth(2.5)
                label = "MoCap reference" if name == "reference" else LABEL[name]
                ax.set_title(f"{label}, t = {k * 0.04:.2f} s, RULA {int(rula[k])}", fontsize=8)
                if i == 0:
                    ax.set_ylabel(f"{pid} {code}\n{TASK[code[0]]}, {_arm(code)} arm"
                                  f"{' (mirrored)' if code[1] == 'L' else ''}", fontsize=8)
    fig.suptitle("MoCap reference and estimates in the teleoperation scene, body parts coloured "
                 "by RULA step score (green best, red worst)" + caption.replace("; ", "\n"),
                 fontsize=10)
    fig.tight_layout(rect=(0.0, 0.0, 1.0, 1.0 - 0.5 / rows))
    return png(fig, dpi=70)


def _stick_figure(results: dict, keys, caption: str) -> bytes:
    """The stick-figure overlay: estimated and MoCap skeletons drawn as 3-D lines on four frames
    per trial (the fallback of ``skeleton_figure`` where MuJoCo cannot render)."""
    from kinematics import plot_posture

    plt = pyplot()
    fig = plt.figure(figsize=(16, 4.4 * len(keys)))
    for row, key in enumerate(keys):
        ser = results["_series"][key]
        n = ser["reference"].shape[0]
        pid, code = key
        for i, frac in enumerate((0.10, 0.35, 0.60, 0.85)):
            k = int(round(frac * (n - 1)))
            ax = fig.add_subplot(len(keys), 4, 4 * row + i + 1, projection="3d")
            for name in ("reference", *ESTIMATORS):
                before = len(ax.lines)
                plot_posture(ser[name][k], ser["params"], ax=ax, color=COLOR[name],
                             label="MoCap reference" if name == "reference" else LABEL[name])
                if name == "reference":  # a wide grey underlay, so the estimates stay visible
                    for line in ax.lines[before:]:
                        line.set_linewidth(6.0)
                        line.set_alpha(0.35)
            ax.set_xlim(-0.25, 0.65)
            ax.set_ylim(-0.6, 0.3)
            ax.set_zlim(-0.1, 1.0)
            ax.view_init(elev=18, azim=-55)
            ax.set_title(f"{pid} {code} ({TASK[code[0]]}, {_arm(code)} arm"
                         f"{', mirrored' if code[1] == 'L' else ''}), t = {k * 0.04:.2f} s",
                         fontsize=9)
            if row == 0 and i == 0:
                ax.legend(loc="upper left", fontsize=7)
    fig.suptitle(f"Estimated vs MoCap skeleton (grey: MoCap reference){caption}")
    fig.tight_layout()
    return png(fig, dpi=65)


def boxplot_figure(results: dict) -> bytes:
    """|estimate - reference| per joint, one panel per participant, one box per estimator (PNG)."""
    plt = pyplot()
    pids = list(results["participants"])
    fig, axes = plt.subplots(len(pids), 1, figsize=(13, 3.2 * len(pids)), squeeze=False)
    for ax, pid in zip(axes[:, 0], pids, strict=True):
        keys = [k for k in results["_series"] if k[0] == pid]
        series = []
        for e in ESTIMATORS:
            dev = np.concatenate([np.degrees(np.abs(results["_series"][k][e] -
                                                    results["_series"][k]["reference"]))
                                  for k in keys])
            series.append((LABEL[e], COLOR[e], list(dev.T)))
        joint_boxplots(ax, series, spacing=4.0, group_width=3.0, box_fraction=0.8, alpha=0.6)
        ax.set_xticks(np.arange(len(JOINT_NAMES)) * 4.0)
        ax.set_xticklabels([n.replace("_", "\n") for n in JOINT_NAMES], fontsize=8)
        ax.set_ylabel("|estimate - MoCap| (deg)")
        ax.set_title(f"{pid} ({results['participants'][pid]['role']})")
        ax.legend(fontsize=8, ncol=3)
    fig.tight_layout()
    return png(fig, dpi=80)


def write_outputs(results: dict, out: Path, quick: bool = False) -> list[Path]:
    """results.json, results.md and the two figures under ``out`` (``quick``: prefixed quick_).

    Everything is rendered first, then written, so a failure leaves no partial output; a
    ``tuning.json`` in ``out`` (from ``--tune``) is summarised in results.md.
    """
    stem = "quick_" if quick else ""
    public = {k: v for k, v in results.items() if not k.startswith("_")}
    tuning_path = out / "tuning.json"
    tuning = json.loads(tuning_path.read_text()) if tuning_path.is_file() else None
    keys = list(results["_series"])
    overlay = [k for k in (("ADL002", "DR1"), ("ADL003", "CR1")) if k in keys] or keys[:1]
    files = {f"{stem}results.json": to_json(public),
             f"{stem}results.md": markdown(results, tuning),
             f"{stem}skeleton_overlay.png": skeleton_figure(results, overlay),
             f"{stem}deviation_boxplot.png": boxplot_figure(results)}
    curves = {f"{pid} ({r['role']})": r["calibration"]["reliability"]
              for pid, r in results["participants"].items()
              if "reliability" in r.get("calibration", {})}
    if curves:
        files[f"{stem}reliability.png"] = reliability_png(curves, "UE_ADL, particle filter")
    return write_files(out, files)
