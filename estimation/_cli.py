"""``python -m estimation TRAJ.csv -o POSTURES.csv``: postures from an interaction-point trajectory.

Reads a trajectory (CSV or NPZ, see ``estimation._trajectory_io``: times, grip positions and
scalar-first quaternions in the chair frame, optional velocities, empty or ``nan`` cells for
dropouts) and writes one row per sample: ``t``, the ten joint angles as ``<joint>_deg``
(``kinematics.JOINT_NAMES``), and for the particle filter each joint's posterior standard
deviation ``<joint>_sd_deg``, the effective sample size ``ess``, ``skipped`` (1 where no particle
explained the sample and the step was predicted only) and the RULA grand-score distribution over
the particles ``p_rula_1`` ... ``p_rula_7``. With ``--angles-only`` it writes the ten angle
columns alone, the input ``dula score`` reads.

The filter pulls toward ``WORKING_POSTURE`` with ``restoring_spring()`` (the synthetic study's
tuned model); ``--method online-ik`` and ``--method traj-ik`` run the least-squares baselines.
The person is scaled from ``--height`` (``kinematics.params_from_height``). The filter starts
from a wide prior around the working posture and needs about half a second of samples to lock on
(on a test reach the grip of its estimate is 1 to 3 cm off in the first 0.5 s, 2 to 4 mm after).

Every error (missing file, wrong columns, non-monotonic time, bad option) is one line on stderr
and exit status 2; the output is written whole, through a temporary file and a rename, or not
at all.
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import os
import sys

from dula_jax.cli import CliError, write_atomic

METHODS = ("pf", "online-ik", "traj-ik")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m estimation",
        description="Estimate the person's posture from the interaction point's trajectory.")
    p.add_argument("trajectory", metavar="TRAJ", help="trajectory file (.csv or .npz)")
    p.add_argument("-o", "--output", help="output CSV (default: standard output)")
    p.add_argument("--height", type=float, default=1.71,
                   help="the person's standing height in metres (default 1.71)")
    p.add_argument("--method", choices=METHODS, default="pf",
                   help="particle filter (default) or a least-squares baseline")
    p.add_argument("--particles", type=int, default=2000, help="particle filter: cloud size")
    p.add_argument("--seed", type=int, default=0, help="particle filter: random seed")
    p.add_argument("--angles-only", action="store_true",
                   help="write only the ten joint-angle columns (the input of dula score)")
    p.add_argument("--position-noise-mm", type=float, default=None,
                   help="observation noise of the grip position (default: ObservationNoise's)")
    p.add_argument("--orientation-noise-deg", type=float, default=None,
                   help="observation noise of the grip orientation (default: ObservationNoise's)")
    return p


def _noise(args):
    from ._observation import ObservationNoise

    changes = {}
    for field, option, value, scale in (
            ("position", "--position-noise-mm", args.position_noise_mm, 1e-3),
            ("orientation", "--orientation-noise-deg", args.orientation_noise_deg,
             math.pi / 180.0)):
        if value is None:
            continue
        if not (math.isfinite(value) and value > 0):
            raise CliError(f"{option} must be a positive number, got {value}")
        changes[field] = value * scale
    return dataclasses.replace(ObservationNoise(), **changes)


def estimate(args) -> tuple[list[str], list[list[float]]]:
    """The output header and rows (angles in degrees) for parsed command-line ``args``."""
    import jax
    import numpy as np

    import dula_jax
    from kinematics import JOINT_NAMES, params_from_height

    from ._ik import OnlineIKConfig, TrajIKConfig, offline_traj_ik, online_ik
    from ._pf import (
        N_RISK_BINS,
        WORKING_POSTURE,
        ParticleFilterConfig,
        restoring_spring,
        run_particle_filter,
    )
    from ._trajectory_io import load_trajectory, trajectory_to_observations

    if not os.path.isfile(args.trajectory):
        raise CliError(f"trajectory file not found: {args.trajectory}")
    if args.particles < 1:
        raise CliError(f"--particles must be at least 1, got {args.particles}")
    try:
        traj = load_trajectory(args.trajectory)
        params = params_from_height(args.height)
    except ValueError as err:
        raise CliError(str(err)) from None
    except OSError as err:
        raise CliError(f"cannot read {args.trajectory}: {err}") from None
    obs = trajectory_to_observations(traj)
    noise = _noise(args)
    header = ["t"] + [f"{j}_deg" for j in JOINT_NAMES]
    extra = []
    print(f"estimating {traj.n_steps} samples with {args.method} ...", file=sys.stderr)
    if args.method == "pf":
        cfg = ParticleFilterConfig(
            n_particles=args.particles, noise=noise, prior_mean=WORKING_POSTURE,
            accel_std=2.0, risk_fn=lambda q: dula_jax.score_joints(q, params).grand,
            **restoring_spring())
        _, out = run_particle_filter(jax.random.key(args.seed), obs, params, cfg)
        q = np.asarray(out.mean)
        header += ([f"{j}_sd_deg" for j in JOINT_NAMES] + ["ess", "skipped"]
                   + [f"p_rula_{s}" for s in range(1, N_RISK_BINS + 1)])
        extra = [np.degrees(np.asarray(out.std)), np.asarray(out.ess)[:, None],
                 np.asarray(out.degenerate, float)[:, None], np.asarray(out.risk_histogram)]
    else:
        oik = online_ik(jax.random.key(args.seed), obs, params,
                        OnlineIKConfig(noise=noise, initial_q=WORKING_POSTURE))
        q = np.asarray(oik.q)
        if args.method == "traj-ik":
            q = np.asarray(offline_traj_ik(obs, params, oik, TrajIKConfig(noise=noise)).q)
    if args.angles_only:
        header, table = [f"{j}_deg" for j in JOINT_NAMES], np.degrees(q)
    else:
        table = np.concatenate([traj.times[:, None], np.degrees(q), *extra], axis=1)
    if not np.all(np.isfinite(table)):
        raise CliError("the estimate is not finite; check the trajectory's units (metres) and "
                     "frame (the chair's)")
    return header, table.tolist()


def _write(path: str | None, header, rows) -> None:
    text = "".join(",".join(r) + "\n" for r in
                   [header] + [[f"{v:.6g}" for v in row] for row in rows])
    if path in (None, "-"):
        sys.stdout.write(text)
    else:
        write_atomic(path, text)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``python -m estimation``; returns the exit status."""
    args = build_parser().parse_args(argv)
    try:
        header, rows = estimate(args)
        _write(args.output, header, rows)
    except CliError as err:
        print(f"estimation: error: {err}", file=sys.stderr)
        return 2
    if args.output not in (None, "-"):
        print(f"wrote {len(rows)} rows to {args.output}", file=sys.stderr)
    return 0
