"""Eq. 6, ``optimize_initial_posture`` (gradient) and ``optimize_initial_posture_cem``.

Oracles: central finite differences for the gradient through the replay; a problem whose
minimiser is known (no motion, a quadratic risk); SciPy's SLSQP on the same smooth cost of a
moving task (at full rate and at the default's 3 dt); the per-step NumPy replay
(``replay_oracle``) and exact RULA recomputed from the returned start for the constraints.
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import assert_close
from replay_oracle import np_replay
from scipy.optimize import minimize

import kinematics as K
import optimize as O
from dula_jax import score_joints
from optimize._initial import smooth_cost

N, DT = 40, 0.05
Q_REC0 = np.radians([25.0, 5.0, 10.0, 70.0, 30.0, 20.0, 40.0, 30.0, 20.0, 5.0])
Q_STAR = np.radians([5.0, 0.0, 0.0, 20.0, 10.0, 0.0, 80.0, 0.0, 0.0, 0.0])
CEM = O.InitialPostureConfig(cem=O.CEMConfig(n_samples=48, n_elite=8, n_iters=5))
GRAD = O.InitialPostureConfig(n_steps_gradient=20)


def _quadratic(q):
    return jnp.sum(jnp.square(q - jnp.asarray(Q_STAR, q.dtype)))


def _task():
    """A recorded 2 s task: chain twists of a smooth trajectory from a risky start."""
    t = np.arange(N) * DT
    q = Q_REC0 + np.radians([3, 2, 3, 10, 6, 6, 15, 10, 5, 3]) * np.sin(np.pi * t)[:, None]
    return jnp.asarray(O.chain_twists(jnp.asarray(q), DT))


@pytest.fixture(scope="module")
def grad_solve():
    return jax.jit(lambda q0, tw, dt, cfg: O.optimize_initial_posture(q0, tw, dt, None,
                                                                      _quadratic, cfg))


@pytest.fixture(scope="module")
def cem_solve():
    return jax.jit(lambda k, q0, tw, dt, cfg: O.optimize_initial_posture_cem(k, q0, tw, dt,
                                                                             None, cfg))


def test_gradient_through_the_replay_matches_finite_differences():
    tw = _task()
    mask = jnp.ones(N, bool)
    # One compiled program for the values and the gradient.
    vg = jax.jit(jax.value_and_grad(
        lambda x: smooth_cost(x, tw, DT, mask, None, _quadratic, GRAD)))
    f = lambda x: float(vg(x)[0])  # noqa: E731
    x = jnp.asarray(Q_REC0)
    h = 1e-6
    fd = np.array([(f(x.at[i].add(h)) - f(x.at[i].add(-h))) / (2 * h) for i in range(10)])
    assert_close(vg(x)[1], fd, atol=1e-5, rtol=1e-5)


def test_gradient_solver_finds_the_known_minimiser(grad_solve):
    res = grad_solve(jnp.asarray(Q_REC0), jnp.zeros((N, 6)), DT, GRAD)
    # No motion: every step is the start, so the quadratic risk's minimiser is the answer.
    assert float(jnp.max(jnp.abs(res.q0 - Q_STAR))) < 0.01
    assert bool(res.feasible)


@pytest.mark.parametrize("k, rtol", [
    (1, 1e-6),
    # The default searches on the coarse replay at 3 dt: an approximation of the full-rate cost,
    # so its answer is near the full-rate optimum, not at it (0.5% above it here). With GRAD's
    # settings: the program compiled for the known-minimiser test serves.
    (3, 0.01)])
def test_gradient_solver_reaches_scipys_optimum_on_a_smooth_risk(grad_solve, k, rtol):
    # A moving task and a quadratic risk: the minimiser is not known in closed form, so SciPy's
    # SLSQP on the same full-rate cost (its JAX gradient, the joint limits as bounds) is the
    # reference.
    tw = _task()
    cfg = dataclasses.replace(GRAD, coarse_steps_gradient=k)
    vg = jax.jit(jax.value_and_grad(
        lambda x: smooth_cost(x, tw, DT, jnp.ones(N, bool), None, _quadratic, cfg)))
    lo, hi = (np.asarray(b) for b in K.joint_limits(None))
    ref = minimize(lambda x: tuple(np.asarray(v, float) for v in vg(jnp.asarray(x))),
                   Q_REC0, jac=True, method="SLSQP", bounds=list(zip(lo, hi, strict=True)),
                   options=dict(ftol=1e-12, maxiter=500))
    assert ref.success, ref.message
    res = grad_solve(jnp.asarray(Q_REC0), tw, DT, cfg)
    assert float(res.cost) <= ref.fun * (1.0 + rtol)
    assert float(res.cost) < 0.2 * float(res.cost_before)


@pytest.mark.parametrize("solver", ["gradient", "cem"])
def test_solution_satisfies_its_constraints(solver, grad_solve, cem_solve):
    tw = _task()
    q0 = jnp.asarray(Q_REC0)
    res = (grad_solve(q0, tw, DT, GRAD) if solver == "gradient"
           else cem_solve(jax.random.key(3), q0, tw, DT, CEM))
    cfg = GRAD if solver == "gradient" else CEM
    lo, hi = K.joint_limits(None)
    assert bool(jnp.all((res.q0 >= lo) & (res.q0 <= hi)))
    # The returned trajectory is the replay of the returned start (per-step NumPy oracle).
    q, qd, e = np_replay(np.asarray(res.q0), np.asarray(tw), DT, cfg.replay)
    assert_close(res.replay.q, q, atol=1e-9)
    assert_close(res.replay.twist_error, e, atol=1e-7, rtol=1e-7)
    assert bool(res.feasible) == bool(np.all(e <= cfg.replay.epsilon) and np.all(
        np.asarray(res.replay.valid)))
    assert_close(res.max_twist_error, e.max() / cfg.replay.epsilon, atol=1e-9)
    # Exact RULA before (replay from the given start) and after.
    q_before, _, _ = np_replay(np.asarray(q0), np.asarray(tw), DT, cfg.replay)
    assert_close(res.rula_before, score_joints(jnp.asarray(q_before)).grand, atol=0)
    assert_close(res.rula_after, score_joints(res.replay.q).grand, atol=0)
    assert float(res.cost) <= float(res.cost_before) + 1e-12
    assert bool(jnp.all(jnp.diff(res.cost_trace) <= 1e-12))
    if solver == "cem":  # exact RULA: the solution's summed risk is no higher
        assert int(res.rula_after.sum()) <= int(res.rula_before.sum())
        assert float(res.cost) < float(res.cost_before), "the risky start must be improvable"


def test_a_workspace_the_task_cannot_reach_is_infeasible(cem_solve):
    far = CEM.__class__(**{**CEM.__dict__, "workspace_lower": jnp.array([3.0, 3.0, 3.0]),
                           "workspace_upper": jnp.array([4.0, 4.0, 4.0])})
    res = cem_solve(jax.random.key(0), jnp.asarray(Q_REC0), _task(), DT, far)
    assert not bool(res.feasible)
    near = CEM.__class__(**{**CEM.__dict__, "workspace_lower": jnp.full(3, -3.0),
                            "workspace_upper": jnp.full(3, 3.0)})
    res = cem_solve(jax.random.key(0), jnp.asarray(Q_REC0), _task(), DT, near)
    assert bool(res.feasible) == bool((res.max_twist_error <= 1) & jnp.all(res.replay.valid))


def test_new_values_do_not_recompile_and_vmap_matches_a_loop(cem_solve):
    tw = _task()
    cem_solve(jax.random.key(0), jnp.asarray(Q_REC0), tw, DT, CEM)
    size = cem_solve._cache_size()
    other = CEM.__class__(**{**CEM.__dict__, "twist_weight": 3.0, "init_std": 0.1,
                             "replay": O.ReplayConfig(epsilon=2.0)})
    cem_solve(jax.random.key(1), jnp.asarray(Q_REC0) + 0.02, tw * 0.5, 0.04, other)
    assert cem_solve._cache_size() == size
    keys = jax.random.split(jax.random.key(5), 2)
    tws = jnp.stack([tw, tw[::-1]])
    batched = jax.jit(jax.vmap(lambda k, t: O.optimize_initial_posture_cem(
        k, jnp.asarray(Q_REC0), t, DT, None, CEM)))(keys, tws)
    for i in range(2):
        single = cem_solve(keys[i], jnp.asarray(Q_REC0), tws[i], DT, CEM)
        assert_close(batched.q0[i], single.q0, atol=1e-9)


@pytest.mark.parametrize("kwargs, match", [
    (dict(twists=np.zeros((10, 3))), "twists must have shape"),
    (dict(twists=np.zeros((0, 6))), "twists must have shape"),
    (dict(twists=np.full((5, 6), np.nan)), "twists must be finite"),
    (dict(dt=0.0), "dt"),
    (dict(dt=np.inf), "dt"),
    (dict(q0=np.zeros((2, 10))), "q0 must have shape"),
    (dict(q0=np.full(10, np.nan)), "q0 must be finite"),
])
@pytest.mark.parametrize("solver", ["gradient", "cem"])
def test_bad_input_is_named(kwargs, match, solver):
    args = dict(q0=jnp.asarray(Q_REC0), twists=np.zeros((5, 6)), dt=DT)
    args.update(kwargs)
    with pytest.raises(ValueError, match=match):
        if solver == "gradient":
            O.optimize_initial_posture(args["q0"], args["twists"], args["dt"], None, _quadratic)
        else:
            O.optimize_initial_posture_cem(jax.random.key(0), args["q0"], args["twists"],
                                           args["dt"])


@pytest.mark.parametrize("field, value", [
    ("twist_weight", -1.0), ("validity_weight", np.nan), ("tie_break", -1.0),
    ("init_std", -0.1), ("n_steps_gradient", 0), ("workspace_lower", np.zeros(2)),
    ("line_search", "newton"), ("max_linesearch_steps", 0),
])
def test_config_names_bad_fields(field, value):
    with pytest.raises(ValueError, match=f"InitialPostureConfig.{field}"):
        O.InitialPostureConfig(**{field: value})


def test_epsilon_must_be_positive():
    with pytest.raises(ValueError, match="ReplayConfig.epsilon"):
        O.InitialPostureConfig(replay=O.ReplayConfig(epsilon=0.0))
