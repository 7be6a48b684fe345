"""Postural optimisation, every method on the same problems: exact RULA before/after, speed.

Problems: valid postures drawn uniformly inside 60% of the joint ranges, kept when their exact
RULA is 4 or more; the grip pose each reaches is its target (1 cm / 0.1 rad scales, epsilon 1).
Every method starts from that posture. Per method: mean exact RULA before and after, the share
of problems it lowered / raised, the share whose result is feasible (pose within epsilon, to
the solver's 1e-6 relative rounding, and valid), the share that reaches the near-exhaustive
reference's score (a much larger CEM with restarts, on the first ``--n-ref`` problems; computed
once and cached in ``--reference-dir`` as ``reference_KEY.json``, KEY a hash of the problem set
and the reference's settings, so later runs read it; ``--reference-only`` computes it alone, as
a background job), and
milliseconds per problem: single (one problem per call, the median and the best of ``--n-single``
calls)
and amortised (all problems in one ``vmap``, the best of up to 3 calls). Times are after
compile, float32.

Methods run on a subset are marked with their problem count (CEM and the old AL-LBFGS solver on
``--n-subset``, SciPy SLSQP, a Python loop, on ``--n-slsqp``): their means are over that
subset, and the ``# on the first ...`` lines give every method's mean on the same subset.
Progress, with compile and run timed apart per method, goes to stderr.
``--baseline CHECKOUT`` adds the SQP of another source checkout's ``optimize`` (e.g. the main
branch before a change) as a row measured in the same run.
Run: ``.venv/bin/python benchmarks/bench_optimize.py [--n 1000] [--out FILE]``; ``--n 64`` is
a quick run.
"""

from __future__ import annotations

import argparse
import hashlib
import io
import json
import os
import platform
import sys
import time

import jax
import jax.numpy as jnp
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))

import dula_jax as D  # noqa: E402
import kinematics as K  # noqa: E402
import optimize as O  # noqa: E402
from experiments.common.cache import use_compilation_cache  # noqa: E402


def problems(n: int, params, seed: int = 0):
    """``n`` valid postures with exact RULA >= 4 (float32, (n, 10)) and their grip targets."""
    lo, hi = (np.asarray(x) for x in K.joint_limits(params))
    rng = np.random.default_rng(seed)
    valid = jax.jit(jax.vmap(lambda q: K.is_valid(q, params)))
    rula = jax.jit(lambda q: D.score_joints(q, params).grand)
    out = []
    while sum(len(x) for x in out) < n:
        q = rng.uniform(0.6 * lo, 0.6 * hi, size=(4 * n, 10)).astype(np.float32)
        keep = np.asarray(valid(q)) & (np.asarray(rula(q)) >= 4)
        out.append(q[keep])
    qs = jnp.asarray(np.concatenate(out)[:n])
    return qs, jax.vmap(lambda q: O.PoseTarget.from_posture(q, params))(qs)


def _row(tree, i):
    return jax.tree.map(lambda x: x[i], tree)


_T0 = time.perf_counter()


def _log(msg: str) -> None:
    """Progress on stderr with the seconds since start and the load average."""
    print(f"  [{time.perf_counter() - _T0:7.1f} s, load {os.getloadavg()[0]:.1f}] {msg}",
          file=sys.stderr, flush=True)


def _compile(fn, *args):
    """``jax.jit(fn)`` lowered and compiled for ``args``: (compiled, seconds)."""
    t0 = time.perf_counter()
    compiled = jax.jit(fn).lower(*args).compile()
    return compiled, time.perf_counter() - t0


def _time_batch(fn, *args):
    """One compile, then the best of up to 3 timed calls (one when a call takes over 10 s):
    (output, compile s, run s)."""
    compiled, c_sec = _compile(fn, *args)
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        out = jax.block_until_ready(compiled(*args))
        best = min(best, time.perf_counter() - t0)
        if best > 10.0:
            break
    return out, c_sec, best


def _time_single(fn, args_of, n_single: int):
    """One compile, then the median of ``n_single`` calls of the same compiled function on
    different problems (same shapes: no recompile): (compile s, median s, best s). On a loaded
    machine the median mostly measures the scheduler (a preempted call waits a time slice);
    the best is the least disturbed call (``benchmarks/_timing.best_of``)."""
    compiled, c_sec = _compile(fn, *args_of(0))
    jax.block_until_ready(compiled(*args_of(0)))
    times = []
    for i in range(n_single):
        args = args_of(i)
        t0 = time.perf_counter()
        jax.block_until_ready(compiled(*args))
        times.append(time.perf_counter() - t0)
    return c_sec, float(np.median(times)), float(np.min(times))


def _batched(one, chunk: int | None):
    """``one`` over a batch: a ``vmap``, or with ``chunk`` a ``lax.map`` over ``vmap``s of
    ``chunk`` problems (bounded memory)."""
    if chunk is None:
        return jax.vmap(one)
    return lambda *xs: jax.lax.map(lambda x: one(*x), xs, batch_size=chunk)


def slsqp_solve(q0, params, target, risk, maxiter: int = 100):
    """The paper's method: SciPy's SLSQP on ``risk`` with JAX gradients (jitted callbacks)."""
    from scipy.optimize import minimize

    lo, hi = (np.asarray(x, np.float64) for x in K.joint_limits(params))
    eps = float(target.epsilon)
    f32 = lambda q: jnp.asarray(q, jnp.float32)  # noqa: E731
    con = {"type": "ineq", "fun": lambda q: eps - float(_ERR(f32(q), target)),
           "jac": lambda q: -np.asarray(_DERR(f32(q), target), np.float64)}
    res = minimize(lambda q: float(risk[0](f32(q))), np.asarray(q0, np.float64),
                   jac=lambda q: np.asarray(risk[1](f32(q)), np.float64),
                   bounds=list(zip(lo, hi, strict=True)), constraints=[con], method="SLSQP",
                   options=dict(maxiter=maxiter, ftol=1e-6))
    return np.asarray(res.x, np.float32)


# Near-exhaustive reference: 4 restarts of a 2x larger CEM, 40 iterations, two of them from a
# wider initial spread; the best feasible result of the restarts per problem.
REF_CONFIG = dict(n_samples=20_000, n_elite=1000, n_iters=40, init_stds=(0.25, 0.25, 0.5, 0.5),
                  seeds=(100, 101, 102, 103))


def reference_key(qs) -> str:
    """The cache key of a problem set: SHA-256 of the start postures' float32 bytes (the
    targets are their grip poses) and of the reference's settings, 16 hex digits."""
    h = hashlib.sha256(np.ascontiguousarray(np.asarray(qs, np.float32)).tobytes())
    h.update(json.dumps(REF_CONFIG, sort_keys=True).encode())
    return h.hexdigest()[:16]


def reference(qs, targets, params, cache_dir: str):
    """The reference's exact RULA per problem, (n,): read from ``cache_dir/reference_KEY.json``
    when there, else computed restart by restart (each restart written to the file as it
    finishes, so an interrupted run resumes) and cached."""
    from dula_jax.files import write_atomic

    n = int(qs.shape[0])
    if n == 0:
        return np.zeros(0)
    path = os.path.join(cache_dir, f"reference_{reference_key(qs)}.json")
    done = {}
    if os.path.exists(path):
        with open(path) as f:
            cached = json.load(f)
        done = {int(r): np.asarray(v) for r, v in cached["restarts"].items()}
    cfg = O.CEMConfig(n_samples=REF_CONFIG["n_samples"], n_elite=REF_CONFIG["n_elite"],
                      n_iters=REF_CONFIG["n_iters"])
    one = lambda k, q, t, s: O.optimize_posture_cem(  # noqa: E731
        k, q, params, t, cem_config=cfg, init_std=s).rula
    run = jax.jit(lambda ks, q, t, s: jax.lax.map(lambda x: one(*x, s), (ks, q, t),
                                                  batch_size=2))
    for r, (std, seed) in enumerate(zip(REF_CONFIG["init_stds"], REF_CONFIG["seeds"],
                                        strict=True)):
        if r in done:
            continue
        ks = jax.random.split(jax.random.key(seed), n)
        done[r] = np.asarray(run(ks, qs, targets, std))
        os.makedirs(cache_dir, exist_ok=True)
        write_atomic(path, json.dumps(dict(
            config=REF_CONFIG, n_problems=n, key=reference_key(qs),
            restarts={str(k): v.tolist() for k, v in sorted(done.items())},
            reference=(np.min(np.stack(list(done.values())), axis=0).tolist()
                       if len(done) == len(REF_CONFIG["seeds"]) else None)), indent=1))
        _log(f"  reference restart {r} done ({path})")
    return np.min(np.stack([done[r] for r in sorted(done)]), axis=0)


def _load_baseline(checkout: str):
    """The ``optimize`` package of another source checkout, imported as ``optimize_baseline``
    (its own modules; ``kinematics`` and ``dula_jax`` from this one)."""
    import importlib.util

    folder = os.path.join(os.path.abspath(checkout), "optimize")
    spec = importlib.util.spec_from_file_location(
        "optimize_baseline", os.path.join(folder, "__init__.py"),
        submodule_search_locations=[folder])
    module = importlib.util.module_from_spec(spec)
    sys.modules["optimize_baseline"] = module
    spec.loader.exec_module(module)
    return module


_ERR = _DERR = None
_REF_DIR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "results",
                        "optimize")


def main(argv=None) -> None:
    global _ERR, _DERR
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000, help="problems (default 1000)")
    ap.add_argument("--n-ref", type=int, default=200, help="problems given the reference")
    ap.add_argument("--n-subset", type=int, default=100,
                    help="problems for CEM, SLSQP and AL")
    ap.add_argument("--n-single", type=int, default=20, help="calls timed one at a time")
    ap.add_argument("--out", default=None, help="also write the table to this file")
    ap.add_argument("--methods", default="", help="comma-separated name fragments to run")
    ap.add_argument("--n-slsqp", type=int, default=20, help="problems for SciPy SLSQP (0: skip)")
    ap.add_argument("--baseline", default=None,
                    help="a source checkout whose optimize package runs as one more row "
                         "(its SQP 40>10>1 x 20), e.g. the main branch's")
    ap.add_argument("--reference-dir", default=_REF_DIR,
                    help="where the reference is cached, keyed by the problem set")
    ap.add_argument("--reference-only", action="store_true",
                    help="compute (or read) the reference on the first --n-ref problems, exit")
    args = ap.parse_args(argv)
    use_compilation_cache()
    n, n_ref, n_sub = args.n, min(args.n_ref, args.n), min(args.n_subset, args.n)
    load0 = os.getloadavg()
    t_start = time.perf_counter()
    params = K.default_params().astype(jnp.float32)
    task, rcfg = D.TaskParams(), D.RulaConfig()
    qs, targets = problems(n, params)
    _log(f"{n} problems drawn")
    if args.reference_only:
        ref = reference(qs[:n_ref], _row(targets, slice(0, n_ref)), params, args.reference_dir)
        _log(f"reference of {n_ref} problems: mean RULA {ref.mean():.3f}")
        return
    rula = jax.jit(jax.vmap(lambda q: D.score_joints(q, params).grand))
    feas = jax.jit(jax.vmap(lambda q, t: O.is_feasible(q, params, t, 1e-6)))
    before = np.asarray(rula(qs))
    keys = jax.random.split(jax.random.key(0), n)
    dula = {s: D.load_dula(tau_scale=s) for s in (1.0, 10.0, 40.0)}
    exact = lambda q: D.score_joints(q, params, task, rcfg).grand.astype(jnp.float32)  # noqa: E731

    methods = {}  # name -> (batched fn(keys, qs, targets), single fn(key, q, target), n used)

    def cem(n_samples, n_iters=30, init_std=0.25):
        cfg = O.CEMConfig(n_samples=n_samples, n_elite=n_samples // 20, n_iters=n_iters)
        one = lambda k, q, t: O.optimize_posture_cem(k, q, params, t, cem_config=cfg,  # noqa: E731
                                                     init_std=init_std).q
        return one

    def sqp(risk, score_fn=exact, n_iters=20, module=O, **search):
        cfg = module.GradientConfig(n_iters=n_iters, **search)
        return lambda k, q, t: module.optimize_posture_gradient(  # noqa: E731
            q, params, t, risk, cfg, score_fn=score_fn).q

    def al(risk):
        return lambda k, q, t: O.optimize_posture_al(q, params, t, risk).q  # noqa: E731

    continuation = (dula[40.0], dula[10.0], dula[1.0])
    # Each SQP variant is one XLA compile of 1-2 minutes on a loaded 2-core machine (twice:
    # the batch and the single problem), so the table keeps the variants that answer a
    # question: the default, DULA without continuation / certification, the two quadratics.
    methods["CEM on RULA, N=10000 x 30 (paper)"] = (cem(10_000), n_sub)
    methods["CEM on RULA, N=2000 x 30"] = (cem(2000), n_sub)
    methods["SQP on DULA 40>10>1, certified, searched (recommended)"] = (
        sqp(continuation, n_iters=O.DULA_CONTINUATION_ITERS,
            search_rounds=O.DULA_SEARCH_ROUNDS), n)
    methods["SQP on DULA 40>10>1, certified, no search"] = (
        sqp(continuation, n_iters=O.DULA_CONTINUATION_ITERS), n)
    methods["SQP on DULA 40>10>1 x 20, certified"] = (sqp(continuation), n)
    if args.baseline:
        base = _load_baseline(args.baseline)
        methods["baseline checkout: SQP 40>10>1 x 20"] = (
            sqp(continuation, n_iters=20, module=base), n)
    methods["SQP on DULA tau 1, not certified"] = (sqp(dula[1.0], None, 60), n)
    methods["SQP on Rahal 2020 quadratic RULA"] = (sqp(O.rahal_rula_quadratic, None, 60), n)
    methods["SQP on Busch 2018 quadratic REBA"] = (sqp(O.busch_reba_quadratic, None, 60), n)
    methods["AL-LBFGS on DULA tau 1 (previous default)"] = (al(dula[1.0]), n_sub)

    # CEM's samples of a whole vmap of problems do not fit in memory (1000 problems x 10,000
    # samples x the kinematics' intermediates): CEM runs as a lax.map over chunks of problems.
    chunks = {k: 8 for k in methods if k.startswith("CEM")}
    if args.methods:
        methods = {k: v for k, v in methods.items()
                   if any(w.lower() in k.lower() for w in args.methods.split(","))}
    results, timing = {}, {}
    for name, (one, m) in methods.items():
        _log(f"start {name} ({m} problems)")
        q, c_batch, sec = _time_batch(_batched(one, chunks.get(name)), keys[:m], qs[:m],
                                      _row(targets, slice(0, m)))
        _log(f"  batch: compile {c_batch:.1f} s, run {sec:.2f} s")
        c_single, single, best = _time_single(
            one, lambda i: (keys[i], qs[i], _row(targets, i)), min(args.n_single, m))
        _log(f"  single: compile {c_single:.1f} s, median {single * 1e3:.1f} ms, "
             f"best {best * 1e3:.1f} ms")
        results[name] = (np.asarray(q), m, sec / m, single, best)
        timing[name] = (c_batch, c_single)

    # The paper's method, SciPy SLSQP on DULA (tau 1) with JAX gradients, one problem at a time.
    n_sl = min(args.n_slsqp, n)
    if n_sl:
        _log("start SciPy SLSQP")
        _ERR = jax.jit(lambda q, t: O.pose_error(q, params, t))
        _DERR = jax.jit(jax.grad(lambda q, t: O.pose_error(q, params, t)))
        risk = (jax.jit(dula[1.0]), jax.jit(jax.grad(dula[1.0])))
        slsqp_solve(qs[0], params, _row(targets, 0), risk)  # compile the callbacks
        t0 = time.perf_counter()
        q_sl = np.stack([slsqp_solve(qs[i], params, _row(targets, i), risk)
                         for i in range(n_sl)])
        sec = (time.perf_counter() - t0) / n_sl
        results["SciPy SLSQP on DULA tau 1 (paper's method)"] = (q_sl, n_sl, sec, sec, sec)
        _log(f"  done SLSQP: {sec * n_sl:.1f} s")

    _log(f"reference ({n_ref} problems)")
    t0 = time.perf_counter()
    ref = reference(qs[:n_ref], _row(targets, slice(0, n_ref)), params, args.reference_dir)
    ref_sec = time.perf_counter() - t0
    _log(f"done reference: {ref_sec:.0f} s")
    buf = io.StringIO()
    load1 = os.getloadavg()
    print(f"# posture optimisation, {n} problems with exact RULA >= 4, float32, after compile; "
          f"{time.strftime('%Y-%m-%d')}, {platform.machine()}, {os.cpu_count()} cores, "
          f"jax {jax.__version__}; load average {load0[0]:.1f} at start, {load1[0]:.1f} at end",
          file=buf)
    print(f"# reference: best of 4 CEM runs (N=20000 x 40, init std 0.25, 0.25, 0.5, 0.5) on the "
          f"first {n_ref} problems ({ref_sec:.0f} s here; cached in "
          f"reference_{reference_key(qs[:n_ref])}.json when it was computed before); its mean "
          f"RULA {ref.mean():.3f}", file=buf)
    head = (f"| {'method':44s} | {'problems':>8s} | {'RULA before -> after':>20s} | "
            f"{'lowered':>7s} | {'raised':>6s} | {'feasible':>8s} | {'reaches ref':>11s} | "
            f"{'ms single':>9s} | {'best':>6s} | {'ms amortised':>12s} |")
    print(head, file=buf)
    print("|" + "|".join("-" * (len(c) - 1) + (":" if i else "-")
                         for i, c in enumerate(head.strip("|").split("|"))) + "|", file=buf)
    for name, (q, m, amort, single, best) in results.items():
        after = np.asarray(rula(jnp.asarray(q)))
        ok = np.asarray(feas(jnp.asarray(q), _row(targets, slice(0, m))))
        k = min(m, n_ref)
        reach = np.mean(after[:k] <= ref[:k]) * 100
        print(f"| {name:44s} | {m:8d} | {before[:m].mean():8.2f} -> {after.mean():8.2f} | "
              f"{np.mean(after < before[:m]) * 100:6.1f}% | "
              f"{np.mean(after > before[:m]) * 100:5.1f}% | {ok.mean() * 100:7.1f}% | "
              f"{reach:10.1f}% | {single * 1e3:9.2f} | {best * 1e3:6.2f} | "
              f"{amort * 1e3:12.3f} |", file=buf)
    for name, (q, m, *_) in results.items():
        if m < n_sub:
            continue
        after = np.asarray(rula(jnp.asarray(q[:n_sub])))
        print(f"# on the first {n_sub} problems: {name}: mean RULA after {after.mean():.2f}",
              file=buf)
    for name, (c_batch, c_single) in timing.items():
        print(f"# compile s (batch, single): {name}: {c_batch:.0f}, {c_single:.0f}", file=buf)
    print(f"# whole run {time.perf_counter() - t_start:.0f} s", file=buf)
    text = buf.getvalue()
    print(text, end="")
    if args.out:
        from dula_jax.files import write_atomic

        os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
        write_atomic(args.out, text)


if __name__ == "__main__":
    main()
