"""Does the follower reach every goal? The study's tasks over several keys, with a diagnosis of
every run that stalls.

``python -m experiments.teleop_study.goals [--tasks blocks] [--keys 4] [--alphas 0,0.75]
[--postures true,estimate] [--method cem] [--follower mjx] [--seconds 20] [--out FILE]``

Every (task, person, alpha, key) of one (method, posture) is one batch of
``teleop.simulate_batch`` with the study's settings (``run.StudyConfig``: 500 particles, CEM
2,000 x 10, the MJX follower). For each run it prints whether the last goal was reached and,
for a run that did not finish, where it stalled: the goal it was on, the tool's position and
rotation error to it over the last second, the person's joints at (within 0.1 degree of) a
fixed limit, the shoulder ceiling's margin, how far the true grip is outside the leader's
workspace (the handle is clamped there), the follower's tracking error, how far the belief is
from the true posture, the suggestion from the posture, and how often the suggestion was
shown (``LoopConfig.belief_tolerance``). ``--out`` writes
the rows as JSON.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time

import numpy as np


def _diagnose(run, n_goals, params, leader, dt=0.01, window_s=1.0):
    """Where a run that did not finish stood over its last ``window_s`` seconds."""
    import jax
    import jax.numpy as jnp

    import kinematics as K
    import teleop as T

    goal = np.asarray(run.goal)
    tail = slice(-int(round(window_s / dt)), None)
    q = np.asarray(run.q)[tail]
    lo, hi = (np.asarray(b) for b in K.joint_limits(params))
    tol = math.radians(0.1)
    at_lo = np.mean(q <= lo + tol, axis=0) > 0.5
    at_hi = np.mean(q >= hi - tol, axis=0) > 0.5
    limits = [f"{K.JOINT_NAMES[j]}@{'lower' if at_lo[j] else 'upper'}"
              for j in range(K.N_JOINTS) if at_lo[j] or at_hi[j]]
    margin = np.asarray(jax.vmap(K.shoulder_validity_margin)(jnp.asarray(q)))
    grip = np.asarray(jax.vmap(lambda x: K.hand_pose(x, params)[0])(jnp.asarray(q)))
    outside = -np.minimum(np.asarray(jax.vmap(lambda p: T.workspace_distance(p, leader))(
        jnp.asarray(grip))), 0.0)
    return dict(
        stalled_on_goal=int(goal[-1]), n_goals=int(n_goals),
        position_error_mm=float(1e3 * np.median(np.asarray(run.goal_position_error)[tail])),
        rotation_error_deg=float(np.degrees(np.median(np.asarray(run.goal_rotation_error)[tail]))),
        joints_at_limit=limits,
        shoulder_margin_deg=float(np.degrees(np.min(margin))),
        grip_outside_workspace_mm=float(1e3 * np.max(outside)),
        tracking_mm=float(1e3 * np.median(np.linalg.norm(
            np.asarray(run.tool)[tail] - np.asarray(run.command)[tail], axis=1))),
        joint_speed_deg_s=float(np.degrees(np.max(np.abs(np.diff(q, axis=0)) / dt))),
        belief_error_deg=float(np.degrees(np.max(np.median(
            np.abs(np.asarray(run.q_belief)[tail] - q), axis=0)))),
        suggestion_distance_deg=float(np.degrees(np.median(np.linalg.norm(
            np.asarray(run.q_star)[tail] - q, axis=1)))),
        suggestion_shown=float(np.mean(np.asarray(run.suggestion_shown)[tail])),
    )


def check_goals(tasks, alphas, postures, method, n_keys, follower_kind, n_plans, n_people=2,
                seed=0, suggest=None):
    """Every (task, alpha, person, key) for each posture source: rows of results."""
    import jax
    import jax.numpy as jnp

    import teleop as T

    from ..estimation_study.synthetic_motion import make_participants
    from .run import (
        StudyConfig,
        batch_inputs,
        make_follower,
        make_tasks,
        suggestion_for,
    )

    cfg = StudyConfig(tasks=tuple(tasks), alphas=tuple(alphas), n_people=n_people,
                      n_plans=n_plans, follower=follower_kind, seed=seed)
    follower = make_follower(cfg)
    people = make_participants(seed=seed, n=max(n_people, 1))[:n_people]
    stacked, counts, starts = make_tasks(cfg.tasks)
    grid = [(i, j, k, r) for i in range(len(tasks)) for j in range(len(alphas))
            for k in range(n_people) for r in range(n_keys)]
    it, ja, kp, _ = (np.array(c) for c in zip(*grid, strict=True))
    params_b, task_b, q0, f_start = batch_inputs(people, stacked, counts, starts, follower,
                                                 it, kp)
    alpha = jnp.asarray(np.asarray(alphas, float)[ja])
    # Keys unlike the study's (which splits key(seed) over its own grid): fold the repeat in.
    keys = jnp.stack([jax.random.fold_in(jax.random.key(seed + 1000 * r), n)
                      for n, (_, _, _, r) in enumerate(grid)])
    rows = []
    for posture in postures:
        loop = T.LoopConfig(n_plans=n_plans, posture=posture,
                            suggest=suggest or suggestion_for(method, cfg),
                            filter=T.default_filter(cfg.n_particles))
        t0 = time.perf_counter()
        runs = jax.block_until_ready(T.simulate_batch(keys, q0, params_b, task_b, alpha,
                                                      follower, loop, f_start))
        wall = time.perf_counter() - t0
        runs = jax.tree.map(np.asarray, runs)
        for n, (i, j, k, r) in enumerate(grid):
            run = jax.tree.map(lambda x, n=n: x[n], runs)
            done = T.completion_time(run, counts[i])
            row = dict(task=tasks[i], alpha=float(alphas[j]), person=people[k].name,
                       key=r, posture=posture, method=method, completed=bool(np.isfinite(done)),
                       completion_time=done,
                       goals_reached=int(min(np.max(run.goal), counts[i])), n_goals=counts[i])
            if not row["completed"]:
                row.update(_diagnose(run, counts[i], people[k].params, loop.leader))
            rows.append(row)
        print(f"[goals] {method}/{posture}: {len(grid)} runs in {wall:.0f} s (compile included)",
              flush=True)
    return rows


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m experiments.teleop_study.goals")
    ap.add_argument("--tasks", default="blocks")
    ap.add_argument("--alphas", default="0,0.75")
    ap.add_argument("--postures", default="true,estimate")
    ap.add_argument("--method", default="cem", help="cem, gradient or none")
    ap.add_argument("--keys", type=int, default=4)
    ap.add_argument("--people", type=int, default=2)
    ap.add_argument("--follower", default="mjx")
    ap.add_argument("--seconds", type=float, default=20.0)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", default=None)
    args = ap.parse_args(argv)

    from ..common.cache import use_compilation_cache

    use_compilation_cache()
    import teleop as T

    suggest = T.no_suggestion if args.method == "none" else None
    t0 = time.perf_counter()
    rows = check_goals(args.tasks.split(","), [float(a) for a in args.alphas.split(",")],
                       args.postures.split(","), args.method, args.keys, args.follower,
                       int(round(args.seconds * 10)), args.people, args.seed, suggest)
    for row in rows:
        text = (f"{row['task']:11s} {row['posture']:8s} alpha {row['alpha']:4g} "
                f"{row['person']} key {row['key']}: {row['goals_reached']}/{row['n_goals']} goals"
                + (f", done in {row['completion_time']:.1f} s" if row["completed"] else ""))
        if not row["completed"]:
            text += (f"; stalled on goal {row['stalled_on_goal']}: position "
                     f"{row['position_error_mm']:.1f} mm, rotation {row['rotation_error_deg']:.1f}"
                     f" deg, at limits {row['joints_at_limit'] or 'none'}, shoulder margin "
                     f"{row['shoulder_margin_deg']:.1f} deg, grip outside workspace "
                     f"{row['grip_outside_workspace_mm']:.1f} mm, tracking "
                     f"{row['tracking_mm']:.1f} mm, joint speed {row['joint_speed_deg_s']:.1f} "
                     f"deg/s, belief off by up to {row['belief_error_deg']:.1f} deg (worst "
                     f"joint's median), suggestion {row['suggestion_distance_deg']:.1f} deg away, "
                     f"shown {100 * row['suggestion_shown']:.0f}% of the time")
        print(text)
    n_done = sum(r["completed"] for r in rows)
    print(f"[goals] {n_done} of {len(rows)} runs reached every goal; "
          f"{time.perf_counter() - t0:.0f} s, load average {os.getloadavg()[0]:.1f}")
    if args.out:
        from dula_jax.files import write_atomic

        write_atomic(args.out, json.dumps(dict(rows=rows, args=vars(args),
                                               load_average_1min=os.getloadavg()[0]),
                                          indent=1, default=float))
    return 0 if n_done == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())

