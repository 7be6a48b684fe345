"""End-to-end demo on built-in defaults: ``make demo`` runs ``python -m experiments.demo``.

In about a minute on a laptop CPU it goes through the whole toolkit once:

1. the human model posed in a few named postures, scored with exact RULA and with the shipped
   DULA, drawn seated at the teleoperation table with each body part coloured by its RULA step
   score (``results/demo/postures.png``);
2. segment lengths from simulated calibration routines (circle point analysis);
3. posture estimation from the interaction point alone: one simulated participant draws a
   circle, the particle filter follows it from the grip pose and twist only
   (``results/demo/estimation.png``);
4. postural optimisation of a bent, twisted reach that keeps the hand where it is: CEM on exact
   RULA and the gradient-based solver on DULA (``results/demo/optimisation.png``);
5. one short teleoperation run: the simulated person drives the follower through the leader to
   the reach/place goals, without and with accepting CEM's suggestions (alpha 0 and 0.75;
   ``results/demo/teleoperation.png``). The follower is the ideal one (the tool where the
   coupling commands it; the pictures pose the KUKA LWR-4 there), which compiles in a fraction
   of the MuJoCo MJX robot's time; ``--follower mjx`` runs the MJX robot, as the study does.

A text summary goes to ``results/demo/summary.txt``.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import sys
import time
from pathlib import Path

POSTURES_DEG = {
    "neutral": {},
    "reach forward": {"trunk_flexion": 15, "shoulder_flexion": 80, "elbow_flexion": 20},
    "reach across": {"trunk_axial_rotation": 20, "shoulder_flexion": 70,
                     "shoulder_abduction": -30, "elbow_flexion": 40},
    "overhead": {"shoulder_flexion": 150, "shoulder_rotation": -20, "elbow_flexion": 30,
                 "wrist_flexion": -30},
    "desk work": {"shoulder_flexion": 25, "elbow_flexion": 95, "forearm_pronation": 70,
                  "wrist_flexion": -15, "wrist_deviation": 10},
}
# The person in the scene, coloured by RULA step score (teleop.posture_figure; the stick figure
# where no OpenGL context can be made).
_PICTURE = dict(camera="three_quarter", width=440, height=360)
BAD_REACH_DEG = {"trunk_flexion": 35, "trunk_axial_rotation": 20, "shoulder_flexion": 30,
                 "elbow_flexion": 70, "wrist_flexion": 25, "wrist_deviation": 15}


def _posture(angles_deg, names):
    import jax.numpy as jnp

    idx = {n: i for i, n in enumerate(names)}
    q = jnp.zeros(10)
    for joint, deg in angles_deg.items():
        q = q.at[idx[joint]].set(math.radians(deg))
    return q


def _postures(out, params, dula, lines):
    import matplotlib.pyplot as plt

    import dula_jax
    import kinematics as K
    import teleop as T

    fig = plt.figure(figsize=(4 * len(POSTURES_DEG), 3.6))
    lines.append(f"{'posture':14s} {'grip x':>7s} {'grip y':>7s} {'grip z':>7s} {'valid':>6s} "
                 f"{'RULA':>5s} {'DULA':>6s}")
    for k, (name, angles) in enumerate(POSTURES_DEG.items()):
        q = _posture(angles, K.JOINT_NAMES)
        scores = dula_jax.score_joints(q, params)
        rula = int(scores.grand)
        ax = fig.add_subplot(1, len(POSTURES_DEG), k + 1)
        T.posture_figure(q, params, ax=ax, scores=scores, title=f"{name}: RULA {rula}",
                         **_PICTURE)
        p, _ = K.hand_pose(q, params)
        lines.append(f"{name:14s} {float(p[0]):7.3f} {float(p[1]):7.3f} {float(p[2]):7.3f} "
                     f"{str(bool(K.is_valid(q, params))):>6s} {rula:5d} {float(dula(q)):6.2f}")
    fig.tight_layout()
    fig.savefig(out / "postures.png", dpi=110)
    plt.close(fig)


def _segments(lines):
    import jax

    import kinematics as K

    truth = K.params_from_height(1.78)
    est = K.estimate_segment_lengths(K.simulate_routines(jax.random.key(0), truth, noise_m=1e-3))
    lines.append("")
    lines.append("segment lengths from simulated calibration routines (1 mm stylus noise):")
    for name, t, e in zip(("trunk_height", "shoulder_offset", "upper_arm", "forearm", "hand"),
                          truth.lengths(), est.params.lengths(), strict=True):
        lines.append(f"  {name:16s} true {float(t):.4f} m  estimated {float(e):.4f} m  "
                     f"error {1000 * abs(float(e - t)):.2f} mm")


def _estimation(out, lines, n_particles):
    import jax
    import matplotlib.pyplot as plt
    import numpy as np

    import dula_jax
    import estimation as E
    import kinematics as K

    from .estimation_study.synthetic_motion import (
        DT,
        add_sensor_noise,
        make_participants,
        simulate_trial,
    )

    person = make_participants(seed=0)[0]
    params = person.params
    q_true, _, obs = simulate_trial(person, "circle", seed=1)
    obs = add_sensor_noise(obs, np.random.default_rng(2))
    # The filter with a restoring force toward a generic working posture (the synthetic study's
    # "PF + rest posture"): the hand pose leaves the trunk and elbow swivel to the prior.
    config = dataclasses.replace(E.WORKING_POSTURE_FILTER, n_particles=n_particles,
                                 risk_fn=lambda q: dula_jax.score_joints(q, params).grand)
    t0 = time.perf_counter()
    _, post = E.run_particle_filter(jax.random.key(3), obs, params, config)
    post.mean.block_until_ready()
    seconds = time.perf_counter() - t0
    dev = np.degrees(np.abs(np.asarray(post.mean) - q_true))
    t = np.arange(len(q_true)) * DT
    fig, axes = plt.subplots(1, 3, figsize=(15, 3.8))
    for ax, name in zip(axes[:2], ("shoulder_flexion", "elbow_flexion"), strict=True):
        j = K.JOINT_NAMES.index(name)
        m, s = np.degrees(np.asarray(post.mean[:, j])), np.degrees(np.asarray(post.std[:, j]))
        ax.plot(t, np.degrees(q_true[:, j]), "k", label="truth")
        ax.plot(t, m, "tab:red", label="particle filter mean")
        ax.fill_between(t, m - s, m + s, color="tab:red", alpha=0.2, label="+-1 std")
        ax.set_title(name)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("deg")
    axes[0].legend(loc="best", fontsize=8)
    hist = np.asarray(post.risk_histogram)
    axes[2].imshow(hist.T, aspect="auto", origin="lower", extent=(0, t[-1], 0.5, 7.5),
                   cmap="magma_r", vmin=0, vmax=1)
    true_rula = np.asarray(dula_jax.score_joints(q_true, params).grand)
    axes[2].plot(t, true_rula, "c", lw=1.5, label="true RULA")
    axes[2].set_title("posterior RULA grand-score distribution")
    axes[2].set_xlabel("time (s)")
    axes[2].set_ylabel("RULA grand score")
    axes[2].legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "estimation.png", dpi=110)
    plt.close(fig)
    lines.append("")
    lines.append(f"particle filter ({n_particles} particles, restoring force toward a working "
                 f"posture) on a simulated circle task, "
                 f"{len(q_true) * DT:.0f} s at 100 Hz, observing the grip pose and twist only:")
    lines.append(f"  absolute deviation from the true angles: median {np.median(dev):.1f} deg, "
                 f"upper quartile {np.percentile(dev, 75):.1f} deg; "
                 f"{seconds:.1f} s including compilation")


def _optimisation(out, params, lines):
    import jax
    import matplotlib.pyplot as plt

    import dula_jax
    import kinematics as K
    import optimize as O
    import teleop as T

    q0 = _posture(BAD_REACH_DEG, K.JOINT_NAMES)
    target = O.PoseTarget.from_posture(q0, params)
    start = int(dula_jax.score_joints(q0, params).grand)
    cem = jax.jit(O.optimize_posture_cem, static_argnames=("cem_config",))(
        jax.random.key(0), q0, params, target,
        cem_config=O.CEMConfig(n_samples=4000, n_elite=200, n_iters=40))
    # A smoothed DULA (band indicators widened 40x, 95.6% accurate) gives the optimiser
    # gradients away from the band edges; the shipped sharp one is the accurate scorer.
    dula_smooth = dula_jax.load_dula(tau_scale=40.0)
    grad = jax.jit(lambda q, t: O.optimize_posture_gradient(q, params, t, dula_smooth))(
        q0, target)
    grad_rula = int(dula_jax.score_joints(grad.q, params).grand)
    fig = plt.figure(figsize=(12, 3.6))
    for k, (title, q) in enumerate((("start", q0), ("CEM on exact RULA", cem.q),
                                    ("gradient on DULA", grad.q))):
        scores = dula_jax.score_joints(q, params)
        ax = fig.add_subplot(1, 3, k + 1)
        # From the side: the bent, twisted trunk is what changes.
        T.posture_figure(q, params, ax=ax, scores=scores,
                         title=f"{title}: RULA {int(scores.grand)}",
                         **_PICTURE | {"camera": "side"})
    fig.tight_layout()
    fig.savefig(out / "optimisation.png", dpi=110)
    plt.close(fig)
    lines.append("")
    lines.append("postural optimisation of a bent, twisted reach, hand kept within 1 cm / 6 deg:")
    lines.append(f"  RULA at the start {start}; CEM on exact RULA {int(cem.rula)} "
                 f"(feasible {bool(cem.feasible)}); gradient-based on DULA {grad_rula} "
                 f"(feasible {bool(grad.feasible)})")


def _teleoperation(out, params, lines, follower_kind="ideal"):
    import jax
    import jax.numpy as jnp
    import numpy as np

    import estimation as E
    import teleop as T

    task = T.reach_place_task()
    # The ideal follower (the tool exactly where the coupling commands it) compiles in a
    # fraction of the MJX robot's time; the study (experiments.teleop_study) runs the KUKA
    # LWR-4 in MuJoCo MJX, and `--follower mjx` runs it here. The true posture in the loop and
    # a small CEM keep this to one short compile; the study also runs the estimate in the loop
    # and both solvers.
    if follower_kind == "mjx":
        follower = T.mjx_follower()
    else:
        follower = T.ideal_follower(T.FOLLOWER_HOME_POSITION, T.FOLLOWER_HOME_ROTATION)
    cfg = T.LoopConfig(n_plans=60, posture="true", suggest=T.cem_suggestion(256, 4))
    alphas = jnp.array([0.0, 0.75])
    n = len(alphas)
    batch = jax.tree.map(lambda x: jnp.stack([jnp.asarray(x)] * n), (params, task))
    q0 = jnp.asarray(E.WORKING_POSTURE)
    run = T.simulate_batch(jax.random.split(jax.random.key(4), n), jnp.tile(q0, (n, 1)), *batch,
                           alphas, follower, cfg)
    run = jax.tree.map(np.asarray, run)
    plt = _pyplot()
    fig = plt.figure(figsize=(12, 7.0))
    rula = [T.rula_series(run.q[i], params) for i in range(n)]
    done = [T.completion_time(jax.tree.map(lambda x, i=i: x[i], run), task.n_goals)
            for i in range(n)]
    picks = [0, 250, 599]
    robot = _robot_joints(run, 1, picks, q0, params, follower_kind)
    for k, step in enumerate(picks):
        ax = fig.add_subplot(2, len(picks), k + 1)
        T.posture_figure(run.q[1][step], params, ax=ax, follower_q=robot[k],
                         follower_mjcf=T.lwr4_mjcf(T.FOLLOWER_BASE_POSITION,
                                                   T.FOLLOWER_BASE_YAW),
                         camera="overview", width=560, height=420)
        ax.set_title(f"alpha 0.75, t = {run.t[1][step]:.1f} s, RULA {rula[1][step]}",
                     fontsize=9)
    ax = fig.add_subplot(2, 1, 2)
    for i, colour in ((0, "tab:orange"), (1, "tab:blue")):
        ax.step(run.t[i], rula[i], where="post", color=colour,
                label=f"alpha {float(alphas[i]):g}: completed in {done[i]:.1f} s")
    ax.step(run.t[1], T.rula_series(run.q_star[1], params), where="post", color="tab:green",
            lw=0.8, label="CEM's suggestion")
    ax.set(xlabel="time (s)", ylabel="RULA grand score", ylim=(0.5, 7.5))
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out / "teleoperation.png", dpi=100)
    plt.close(fig)
    lines.append("")
    what = ("the KUKA LWR-4 in MuJoCo MJX" if follower_kind == "mjx" else
            "an ideal follower (the tool where commanded; the pictures pose the KUKA LWR-4 "
            "there by IK; experiments.teleop_study and `--follower mjx` simulate it in MuJoCo "
            "MJX)")
    lines.append(f"teleoperation (reach/place, true posture, CEM 256 x 4 at 10 Hz), follower: "
                 f"{what}:")
    for i in range(n):
        track = 1e3 * np.linalg.norm(run.tool[i] - run.command[i], axis=1).mean()
        lines.append(f"  alpha {float(alphas[i]):g}: {min(run.goal[i].max(), task.n_goals)} of "
                     f"{task.n_goals} goals, completed in {done[i]:.1f} s, mean RULA "
                     f"{rula[i].mean():.2f}, follower tracking {track:.1f} mm")


def _robot_joints(run, i, steps, q0, params, follower_kind):
    """The follower's joints at ``steps`` of run ``i``: simulated (MJX), or for the ideal
    follower the LWR-4's inverse kinematics (MuJoCo's C library) of the tool's pose, whose
    rotation is the coupling's 1:1 command from the person's grip."""
    import numpy as np

    import kinematics as K
    import teleop as T

    if follower_kind == "mjx":
        return [run.robot_q[i][s] for s in steps]
    model = T.make_follower_model()
    r0 = np.asarray(K.hand_pose(q0, params)[1])
    out = []
    for s in steps:
        r_grip = np.asarray(K.hand_pose(run.q[i][s], params)[1])
        rotation = r_grip @ r0.T @ np.asarray(T.FOLLOWER_HOME_ROTATION)
        out.append(T.home_configuration(model, run.tool[i][s], rotation))
    return out


def _pyplot():
    import matplotlib.pyplot as plt

    return plt


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("results/demo"), help="output folder")
    ap.add_argument("--particles", type=int, default=1000, help="particle filter size")
    ap.add_argument("--follower", choices=("ideal", "mjx"), default="ideal",
                    help="the teleoperation run's follower: ideal (default, compiles fast) or "
                         "the KUKA LWR-4 in MuJoCo MJX (as the study; a few minutes to compile)")
    args = ap.parse_args(argv)

    import matplotlib

    matplotlib.use("Agg")

    import dula_jax
    import kinematics as K
    from experiments.common.cache import use_compilation_cache

    use_compilation_cache()
    args.out.mkdir(parents=True, exist_ok=True)
    params = K.default_params()
    dula = dula_jax.load_dula()
    lines: list[str] = []
    steps = (("postures", lambda: _postures(args.out, params, dula, lines)),
             ("segment lengths", lambda: _segments(lines)),
             ("estimation", lambda: _estimation(args.out, lines, args.particles)),
             ("optimisation", lambda: _optimisation(args.out, params, lines)),
             ("teleoperation", lambda: _teleoperation(args.out, params, lines, args.follower)))
    for name, step in steps:
        t0 = time.perf_counter()
        print(f"[demo] {name} ...", flush=True)
        step()
        print(f"[demo] {name} done in {time.perf_counter() - t0:.1f} s", flush=True)
    text = "\n".join(lines)
    (args.out / "summary.txt").write_text(text + "\n")
    print()
    print(text)
    print(f"\nwrote {', '.join(str(p) for p in sorted(args.out.glob('*.png')))} and "
          f"{args.out / 'summary.txt'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
