"""Particle-filter throughput: filter steps per second and real-time factor at 100 Hz.

``python benchmarks/bench_pf.py [--steps 200] [--particles 1000 5000 20000] [--risk]``

Three programs per cloud size, each in a fresh process (XLA flags must be set before jax is
imported), all float32 and the same model:

- ``reference``: the filter written the straightforward way, as it was first written: a
  row-major bootstrap step (``_reference_step`` below), the per-posture likelihood
  ``-0.5 |r|^2`` of the IK's residual and ``kinematics.is_valid`` vmapped over (n_particles, 10)
  rows, ``jax.random.normal`` noise, resampling by a binary search (``_searchsorted_resample``);
- ``run_particle_filter`` with XLA's CPU fusion emitters on (jaxlib's default);
- ``run_particle_filter`` with them off (``--xla_cpu_use_fusion_emitters=false``, docs/design.md
  section 9).

Both wall-clock and process CPU time are reported: the machine is shared, and on a loaded machine
the CPU-time rate (steps per CPU-second) is the steadier figure. The RULA histogram is left out
unless ``--risk``. Goal: 20x real time (2,000 steps/s) with 5,000 particles.

``--floor``: the cost of the calibration's spread floor: ``WORKING_POSTURE_FILTER`` without
its spread floor (``spread=None``, the shipped filter before it) beside the shipped filter
(with ``NullSpaceSpread``), fusion on, in alternating fresh processes (``--rounds``, default 4,
each; the best and the median of each are printed: on this project's shared 2-core machines the
same program in the same process runs at full speed or 1.6-1.8x slower for stretches of several
seconds to a minute, whatever the load average says (``--series``), so the best is the
program's speed and the median says how often a process met a slow stretch), with the
machine's load (``uptime``) before and after.

``--series SECONDS``: the shipped filter (``WORKING_POSTURE_FILTER``, 5,000 particles unless
``--particles``) run again and again in one process for SECONDS after compilation; prints the
steps/s in time order (the median of each 2 s), the median of the runs at or above 80% of the
fastest (the full-speed figure, if the series met full speed at all), that of the rest, and the
share of the time spent in them. It tells the machine's slow stretches from the program's
speed: a compiled program does not change speed within a process, the machine does.

``--stream``: per-sample latency of ``estimation.StreamingEstimator.push`` (one sample in, the
posterior mean, spread and RULA distribution back on the host) after compilation, p50 and p99
over ``--stream-samples`` (default 10,000) samples at ``--stream-particles`` (default 2,000),
with the RULA histogram, beside the offline filter's per-step time (``run_particle_filter`` of
the same config over the same samples) in the same process. Goal: p99 <= 2 ms.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time

RATE_HZ = 100.0
GOAL = {5000: 20.0}
FUSION_OFF = "--xla_cpu_use_fusion_emitters=false"


def _searchsorted_resample(key, log_weights):
    """Systematic resampling by a binary search of the points in the cdf, as first written
    (``estimation._smc.systematic_resample`` gives the same indices without the search)."""
    import jax
    import jax.numpy as jnp

    from estimation._smc import normalize_log_weights

    n = log_weights.shape[0]
    lw, _ = normalize_log_weights(log_weights)
    cdf = jnp.cumsum(jnp.exp(lw))
    u = (jax.random.uniform(key, (), cdf.dtype) + jnp.arange(n, dtype=cdf.dtype)) / n
    return jnp.clip(jnp.searchsorted(cdf, u, side="right", method="scan_unrolled"), 0, n - 1)


def _reference_step(key, q, qdot, log_weights, dt, config, loglik, valid):
    """One predict-weight-resample step on row-major (n_particles, 10) particles."""
    import jax
    import jax.numpy as jnp

    from estimation._smc import effective_sample_size, normalize_log_weights

    k_pred, k_res = jax.random.split(key)
    ka, kq = jax.random.split(k_pred)
    dt = jnp.asarray(dt, q.dtype)
    accel = jnp.asarray(config.accel_std, q.dtype) * jax.random.normal(ka, q.shape, q.dtype)
    jitter = jnp.asarray(config.q_std, q.dtype) * jax.random.normal(kq, q.shape, q.dtype)
    pq, pv = q + dt * qdot + jitter, qdot + dt * accel
    ll = jnp.where(valid(pq), loglik(pq, pv), -jnp.inf)
    ll = jnp.where(jnp.isnan(ll), -jnp.inf, ll)
    new_lw, log_evidence = normalize_log_weights(log_weights + ll)
    degenerate = ~jnp.isfinite(log_evidence)
    pq, pv = jnp.where(degenerate, q, pq), jnp.where(degenerate, qdot, pv)
    new_lw = jnp.where(degenerate, log_weights, new_lw)
    n = log_weights.shape[0]
    ess = effective_sample_size(new_lw)

    def resample(args):
        a, b, lw = args
        idx = _searchsorted_resample(k_res, lw)
        return a[idx], b[idx], jnp.full_like(lw, -jnp.log(jnp.asarray(n, lw.dtype)))

    out = jax.lax.cond(ess < jnp.asarray(config.resample_threshold, ess.dtype) * n, resample,
                       lambda a: a, (pq, pv, new_lw))
    return out, (pq, pv, new_lw, ess)


def _reference_filter():
    """The row-major filter: vmapped per-particle model, ``_reference_step``, jax.random noise."""
    import jax
    import jax.numpy as jnp

    from estimation import ParticleFilterConfig, pf_init
    from estimation._observation import whitened_residual
    from kinematics import is_valid

    def moments(x, lw):
        w = jnp.exp(lw)[:, None]
        mean = jnp.sum(w * x, axis=0)
        var = jnp.sum(w * (x - mean[None, :]) ** 2, axis=0)
        pos = var > 0
        return mean, jnp.where(pos, jnp.sqrt(jnp.where(pos, var, jnp.ones_like(var))), 0.0)

    @jax.jit
    def run(key, observations, params, config: ParticleFilterConfig):
        k0, k1 = jax.random.split(key)
        state = pf_init(k0, params, config)

        def step(carry, xs):
            q, qdot, lw = carry
            k, obs = xs

            def loglik(a, b):
                return jax.vmap(lambda x, y: -0.5 * jnp.sum(
                    whitened_residual(x, y, obs, params, config.noise)[0] ** 2))(a, b)

            def valid(a):
                return jax.vmap(lambda x: is_valid(x, params))(a)

            carry, (wq, wqd, wlw, ess) = _reference_step(k, q, qdot, lw, obs.dt, config,
                                                         loglik, valid)
            mean, std = moments(wq, wlw)
            mean_qd, _ = moments(wqd, wlw)
            return carry, (mean, mean_qd, std, wq[jnp.argmax(wlw)], ess)

        keys = jax.random.split(k1, observations.n_steps)
        return jax.lax.scan(step, (state.q, state.qdot, state.log_weights), (keys, observations))

    return run


def _observations(n_steps: int):
    """The benchmarks' trajectory: every joint swinging 0.2 rad around a reach, observed at
    100 Hz without noise, float32; returns ``(params, observations)``."""
    import jax.numpy as jnp

    from estimation import simulate_observations
    from kinematics import default_params

    params = default_params(jnp.float32)
    t = jnp.arange(n_steps, dtype=jnp.float32) / RATE_HZ
    q0 = jnp.radians(jnp.asarray([5, 0, 0, 30, 10, 10, 80, 10, 5, 0], jnp.float32))
    qs = q0[None] + 0.2 * jnp.sin(t)[:, None]
    qdots = 0.2 * jnp.cos(t)[:, None] * jnp.ones((1, 10), jnp.float32)
    return params, simulate_observations(qs, qdots, 1.0 / RATE_HZ, params)


def _worker(n_particles: int, n_steps: int, risk: bool, impl: str) -> dict:
    import jax

    from estimation import ParticleFilterConfig, run_particle_filter

    params, obs = _observations(n_steps)
    risk_fn = None
    if risk:
        import dula_jax

        risk_fn = lambda q: dula_jax.score_joints(q, params).grand  # noqa: E731
    cfg = ParticleFilterConfig(n_particles=n_particles, risk_fn=risk_fn)
    if impl in ("working", "working_floor"):
        import dataclasses

        from estimation import WORKING_POSTURE_FILTER, NullSpaceSpread

        shipped = WORKING_POSTURE_FILTER.spread or NullSpaceSpread()
        cfg = dataclasses.replace(WORKING_POSTURE_FILTER, n_particles=n_particles,
                                  risk_fn=risk_fn,
                                  spread=shipped if impl == "working_floor" else None)
    run = _reference_filter() if impl == "reference" else run_particle_filter
    t0 = time.perf_counter()
    jax.block_until_ready(run(jax.random.key(0), obs, params, cfg))
    compile_s = time.perf_counter() - t0
    wall = cpu = float("inf")
    for i in range(3):
        t0, c0 = time.perf_counter(), time.process_time()
        jax.block_until_ready(run(jax.random.key(i + 1), obs, params, cfg))
        wall = min(wall, time.perf_counter() - t0)
        cpu = min(cpu, time.process_time() - c0)
    return {"steps_per_s": n_steps / wall, "steps_per_cpu_s": n_steps / cpu,
            "first_call_s": compile_s}


def _stream(n_particles: int, n_samples: int) -> int:
    """Streaming latency against the offline per-step time (module docstring)."""
    import dataclasses

    import jax
    import jax.numpy as jnp
    import numpy as np

    import dula_jax
    from estimation import (
        WORKING_POSTURE_FILTER,
        StreamingEstimator,
        observations_to_trajectory,
        run_particle_filter,
        trajectory_to_observations,
    )

    params, obs = _observations(n_samples)
    traj = observations_to_trajectory(obs)
    cfg = dataclasses.replace(WORKING_POSTURE_FILTER, n_particles=n_particles,
                              risk_fn=lambda q: dula_jax.score_joints(q, params).grand)
    obs = trajectory_to_observations(traj, jnp.float32)
    jax.block_until_ready(run_particle_filter(jax.random.key(0), obs, params, cfg))
    t0 = time.perf_counter()
    jax.block_until_ready(run_particle_filter(jax.random.key(1), obs, params, cfg))
    offline_ms = (time.perf_counter() - t0) / n_samples * 1e3

    est = StreamingEstimator(jax.random.key(1), params, cfg)
    rows = [(float(traj.times[i]), traj.positions[i], traj.quaternions[i],
             traj.linear_velocities[i], traj.angular_velocities[i]) for i in range(n_samples)]
    for r in rows[:20]:  # compile and warm up
        est.push(*r)
    est.reset(jax.random.key(1))
    lat = np.empty(n_samples)
    load = os.getloadavg()[0]
    for i, r in enumerate(rows):
        t0 = time.perf_counter()
        est.push(*r)
        lat[i] = time.perf_counter() - t0
    p50, p99 = np.percentile(lat * 1e3, [50, 99])
    print(f"streaming, {n_particles} particles, float32, RULA histogram on, {n_samples} samples, "
          f"{os.cpu_count()} CPUs, load average {load:.1f} -> {os.getloadavg()[0]:.1f}")
    print(f"  push latency p50 {p50:.3f} ms, p99 {p99:.3f} ms, max {lat.max() * 1e3:.2f} ms "
          f"(goal p99 <= 2 ms: {p99 / 2.0:.2f} of it)")
    print(f"  offline run_particle_filter {offline_ms:.3f} ms per step; streaming p50 / offline "
          f"= {p50 / offline_ms:.2f}x")
    return 0


def _floor(args) -> int:
    """``--floor``: the shipped filter with and without its spread floor (module docstring)."""
    uptime = lambda: subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    print(f"uptime before: {uptime()}")
    labels = {"working": "without the floor", "working_floor": "with the floor (shipped)"}
    for n in args.particles:
        runs = {impl: [] for impl in labels}
        for _ in range(args.rounds):
            for impl in labels:
                cmd = [sys.executable, __file__, "--worker", str(n), "--steps", str(args.steps),
                       "--impl", impl] + (["--risk"] if args.risk else [])
                out = subprocess.run(cmd, env=dict(os.environ, XLA_FLAGS=""),
                                     capture_output=True, text=True, check=True)
                runs[impl].append(json.loads(out.stdout.strip().splitlines()[-1]))
        best = {impl: max(r, key=lambda x: x["steps_per_s"]) for impl, r in runs.items()}
        base = best["working"]["steps_per_s"]
        print(f"{n} particles, {args.steps} steps, float32, risk histogram: {args.risk}; "
              f"steps/s wall (steps per CPU-second), RTF at 100 Hz, best of {args.rounds} "
              f"processes (median)")
        for impl, label in labels.items():
            r = best[impl]
            med = statistics.median(x["steps_per_s"] for x in runs[impl])
            print(f"  {label:>26}: {r['steps_per_s']:.0f} ({r['steps_per_cpu_s']:.0f}) "
                  f"RTF {r['steps_per_s'] / RATE_HZ:.1f}x ({med / RATE_HZ:.1f}x), "
                  f"{r['steps_per_s'] / base:.2f} of the filter without the floor")
    print(f"uptime after: {uptime()}")
    return 0


PROGRAMS = (("reference", "reference", ""), ("fused, fusion on", "fused", ""),
            ("fused, fusion off", "fused", FUSION_OFF))


def _series(n_particles: int, n_steps: int, seconds: float) -> int:
    """``--series``: the shipped filter again and again in one process (module docstring)."""
    import dataclasses

    import jax
    import numpy as np

    from estimation import WORKING_POSTURE_FILTER, run_particle_filter

    params, obs = _observations(n_steps)
    cfg = dataclasses.replace(WORKING_POSTURE_FILTER, n_particles=n_particles)
    jax.block_until_ready(run_particle_filter(jax.random.key(0), obs, params, cfg))
    load = os.getloadavg()[0]
    rates, walls = [], []
    end = time.perf_counter() + seconds
    i = 1
    while time.perf_counter() < end:
        t0 = time.perf_counter()
        jax.block_until_ready(run_particle_filter(jax.random.key(i), obs, params, cfg))
        walls.append(time.perf_counter() - t0)
        rates.append(n_steps / walls[-1])
        i += 1
    rates, walls = np.asarray(rates), np.asarray(walls)
    fast = rates >= 0.8 * rates.max()
    print(f"shipped filter, {n_particles} particles, {n_steps} steps per run, float32, "
          f"{len(rates)} runs in one process over {walls.sum():.0f} s, load average "
          f"{load:.1f} -> {os.getloadavg()[0]:.1f}")
    window = np.floor(np.cumsum(walls) / 2.0).astype(int)  # 2-second windows of the run
    medians = [np.median(rates[window == w]) for w in np.unique(window)]
    print("steps/s, median of the runs in each 2 s, in time order:")
    for k in range(0, len(medians), 15):
        print("  " + " ".join(f"{r:.0f}" for r in medians[k:k + 15]))
    slow = f"{np.median(rates[~fast]):.0f} steps/s" if (~fast).any() else "none"
    print(f"fast runs (>= 80% of this series' fastest; full speed only if the series met "
          f"it): median {np.median(rates[fast]):.0f} "
          f"steps/s, RTF {np.median(rates[fast]) / RATE_HZ:.1f}x; the rest: {slow}, "
          f"{walls[~fast].sum() / walls.sum():.0%} of the time")
    return 0


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--particles", type=int, nargs="+", default=[1000, 5000, 20000])
    ap.add_argument("--risk", action="store_true", help="include the RULA histogram per step")
    ap.add_argument("--stream", action="store_true",
                    help="measure the streaming latency instead (module docstring)")
    ap.add_argument("--stream-particles", type=int, default=2000)
    ap.add_argument("--stream-samples", type=int, default=10000)
    ap.add_argument("--floor", action="store_true",
                    help="the spread floor's cost beside the filter without it (docstring)")
    ap.add_argument("--rounds", type=int, default=4,
                    help="--floor: fresh processes per program (default 4)")
    ap.add_argument("--series", type=float, metavar="SECONDS",
                    help="the shipped filter again and again in one process (docstring)")
    ap.add_argument("--worker", type=int, help=argparse.SUPPRESS)
    ap.add_argument("--impl", default="fused", help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.stream:
        return _stream(args.stream_particles, args.stream_samples)
    if args.series is not None:
        if not 0 < args.series < float("inf"):  # NaN fails too
            ap.error(f"--series needs a positive, finite number of seconds, got {args.series}")
        n = args.particles[0] if args.particles != ap.get_default("particles") else 5000
        return _series(n, args.steps, args.series)
    if args.worker:
        print(json.dumps(_worker(args.worker, args.steps, args.risk, args.impl)))
        return 0
    if args.floor:
        if args.rounds < 1:
            ap.error(f"--rounds must be at least 1, got {args.rounds}")
        return _floor(args)
    load_before = os.getloadavg()[0]
    rows = []
    for n in args.particles:
        row = {}
        for label, impl, flags in PROGRAMS:
            env = dict(os.environ, XLA_FLAGS=flags)
            cmd = [sys.executable, __file__, "--worker", str(n), "--steps", str(args.steps),
                   "--impl", impl] + (["--risk"] if args.risk else [])
            out = subprocess.run(cmd, env=env, capture_output=True, text=True, check=True)
            row[label] = json.loads(out.stdout.strip().splitlines()[-1])
        rows.append((n, row))
    print(f"particle filter, {args.steps} steps, float32, risk histogram: {args.risk}, "
          f"{os.cpu_count()} CPUs, load average {load_before:.1f} -> {os.getloadavg()[0]:.1f}")
    print("steps/s wall (steps per CPU-second); RTF = wall steps/s / 100 Hz")
    head = ("particles",) + tuple(p[0] for p in PROGRAMS) + ("best RTF", "speed-up", "vs goal")
    print(" | ".join(f"{h:>22}" for h in head))
    for n, row in rows:
        cells = [str(n)]
        for label, _, _ in PROGRAMS:
            r = row[label]
            cells.append(f"{r['steps_per_s']:.0f} ({r['steps_per_cpu_s']:.0f})")
        best = max(row[p[0]]["steps_per_s"] for p in PROGRAMS[1:])
        ref = row["reference"]["steps_per_s"]
        goal = GOAL.get(n)
        cells += [f"{best / RATE_HZ:.1f}x", f"{best / ref:.1f}x",
                  "-" if goal is None else f"{best / RATE_HZ / goal:.2f} of {goal:.0f}x"]
        print(" | ".join(f"{c:>22}" for c in cells))
    return 0


if __name__ == "__main__":
    sys.exit(main())
