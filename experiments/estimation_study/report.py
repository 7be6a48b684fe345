"""The synthetic study's results.md, from the record ``run.run_study`` returns."""

from __future__ import annotations

from kinematics import JOINT_NAMES

from ..common.calibration import coverage_table
from ..common.report import describe_per_joint, deviation_rows
from .estimators import METHODS

LABELS = {"particle_filter": "PF", "particle_filter_rest": "PF + rest posture",
          "particle_filter_learned": "PF + learned rest posture",
          "online_ik": "Online-IK", "online_ik_rest": "Online-IK + rest posture",
          "offline_traj_ik": "Offline-TrajIK"}
# The names of the two statistics in results.json and tuning.json (``statistics.pooled``).
STAT_KEYS = ("median_deg", "upper_quartile_deg")
# The null-space reference's rest postures (``run.run_study``), in the table's column order.
REFERENCES = ("rest", "learned", "population", "own")

_METHODS_TEXT = [
    "- **Online-IK**, **Offline-TrajIK**: the paper's least-squares baselines.",
    "- **Online-IK + rest posture**: Online-IK with a pull toward the same working "
    "posture, the joints weighed as the filter's restoring force weighs them (20 deg on "
    "the arm; set, not tuned): the prior without the filter.",
    "- **Null-space reference** (not an estimator): per frame, the posture nearest a "
    "rest posture (with the filter's joint weights) that reproduces the true, "
    "noise-free grip pose exactly. With the "
    "generic working posture (or the learned one) it is what a hand-only estimator "
    "with that assumption reaches with perfect data; with each participant's own "
    "preferred posture, what even knowing the person's habits leaves open; with the "
    "simulated population's mean preferred posture, what a generic assumption that "
    "knows the population would give.",
]


def markdown(res: dict) -> str:
    """results.md: the settings, the deviation table, max-RULA agreement and every trial."""
    s = res["summary"]
    st = res["settings"]
    rm = st["rest_model"]
    ns = res["null_space_reference"]
    lines = ["# Synthetic posture-estimation study", "",
             f"{st['participants']} participants x {len(st['tasks'])} tasks (seed {st['seed']}"
             + (f", preferred-posture spread x {st['spread_scale']}"
                if st.get("spread_scale", 1.0) != 1.0 else "")
             + f"), {st.get('n_steps', 1000) / 100:g} s per trial at 100 Hz, "
             f"{st['n_particles']} particles, {st['seconds']:.0f} s.", "",
             f"- **PF**: the paper's filter, constant velocity, acceleration noise "
             f"{st['accel_std']} rad/s^2, prior around the {st['prior']} posture.",
             f"- **PF + rest posture**: the same filter with a restoring force toward a generic "
             f"working posture ({', '.join(f'{v:.0f}' for v in st['rest_posture_deg'])} deg): "
             f"stiffness {describe_per_joint(rm['stiffness'])} /s^2, critically damped, "
             f"acceleration noise {rm['accel_std']} rad/s^2 (chosen on the participants of "
             f"seed 1).",
             f"- **PF + learned rest posture**: the same filter and restoring force toward a "
             f"rest posture learned from other people: the per-joint median of the true "
             f"postures of the tuning participants (seed 1), "
             f"{', '.join(f'{v:.0f}' for v in st['learned_rest_posture_deg'])} deg.",
             *_METHODS_TEXT, "",
             "## Absolute deviation from the true joint angles (degrees): median / upper quartile",
             "", "| joint | " + " | ".join(LABELS[m] for m in METHODS)
             + " | reference, working posture | reference, learned rest posture | reference, "
             "population mean | reference, own posture |", "|---|" + "---|" * (len(METHODS) + 4)]
    lines += deviation_rows([s[m] for m in METHODS] + [ns[k] for k in REFERENCES], JOINT_NAMES,
                            STAT_KEYS)
    lines += ["", "## Max RULA per trial vs the truth", "",
              "| method | true > 2 identified | same band | same score |", "|---|---|---|---|"]
    for m in METHODS:
        a = s[m]["max_rula"]
        lines.append(f"| {LABELS[m]} | {a['identified_above_2']}/{a['true_above_2']} | "
                     f"{a['same_band']}/{a['trials']} | {a['same_score']}/{a['trials']} |")
    lines += ["", "Share of (frame, joint) pairs whose true angle lies within 2 posterior standard "
              "deviations of the filter's mean (0.95 for a calibrated Gaussian posterior): "
              + ", ".join(f"{LABELS[m]} {s[m]['coverage_2sd']:.2f}" for m in METHODS
                          if "coverage_2sd" in s[m]) + "."]
    calibrated = [m for m in METHODS if "calibration" in s[m]]
    if calibrated:
        spread = rm.get("spread_std_deg")
        lines += ["", "## Calibration of the posterior", "",
                  "Per joint, the share (%) of frames whose true angle lies inside the filter's "
                  "central 50% and 90% intervals (weighted quantiles of the particle cloud) and "
                  "inside mean +- 2 sd (nominal 50 / 90 / 95); last row, the share of frames "
                  "whose true RULA grand score is in the 90% credible set of the filter's RULA "
                  "distribution (the smallest set of scores holding 90% of it; the truth "
                  "scored as the particles are, with the default person's segment lengths). "
                  "Reliability diagram: `reliability.png`. "
                  + ("The rest-posture filters' spread floor (`NullSpaceSpread`) "
                     + ("over every direction" if rm.get("spread_n_free") == 10 else
                        "along the directions the hand leaves free")
                     + f": std {describe_per_joint(spread)} deg." if spread else
                     "No spread floor."), ""]
        lines += coverage_table({LABELS[m]: s[m]["calibration"] for m in calibrated},
                                JOINT_NAMES)
    lines += ["", "## Trials", "", "| participant | task | true | "
              + " | ".join(LABELS[m] for m in METHODS)
              + " | PF + rest median dev (deg) | PF + learned median dev (deg) |",
              "|---|---|---|" + "---|" * (len(METHODS) + 2)]
    for r in res["trials"]:
        lines.append(f"| {r['participant']} | {r['task']} | {r['max_rula_true']} | "
                     + " | ".join(str(r[f"max_rula_{m}"]) for m in METHODS)
                     + f" | {r['median_deg_particle_filter_rest']:.1f} | "
                     f"{r['median_deg_particle_filter_learned']:.1f} |")
    return "\n".join(lines) + "\n"
