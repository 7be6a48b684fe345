"""The SQP's pattern search on the pose manifold (``GradientConfig.search_rounds``): its answer
meets every constraint (checked by ``pose_error`` and ``is_valid`` on the returned postures),
scores exactly the exact RULA of the returned posture, is never worse than the same solve
without the search and lower on average, is deterministic, compiles once for new traced
numbers, and its settings are checked."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import kinematics as K
import optimize as O
from optimize._gradient import _search_directions
from tests.test_sqp_on_dula_is_feasible_without_recompiling import (  # noqa: F401
    P,
    _exact,
    _problems,
    solve,  # the jitted vmapped solver on the default DULA, a module fixture
)


def test_search_is_feasible_never_worse_and_lower_on_average(rng, solve):  # noqa: F811
    qs, targets = _problems(rng, 8)
    plain = solve(qs, targets, O.GradientConfig(n_iters=8))
    searched = solve(qs, targets, O.GradientConfig(n_iters=8, search_rounds=3))
    assert np.all(np.asarray(searched.feasible))
    err = np.asarray(jax.vmap(lambda q, t: O.pose_error(q, P, t))(searched.q, targets))
    assert np.all(err <= 1.0 + 1e-5)
    assert np.all(np.asarray(jax.vmap(lambda q: K.is_valid(q, P))(searched.q)))
    lo, hi = (np.asarray(x) for x in K.joint_limits(P))
    assert np.all((np.asarray(searched.q) >= lo) & (np.asarray(searched.q) <= hi))
    after = np.asarray(jax.vmap(_exact)(searched.q))
    np.testing.assert_array_equal(np.asarray(searched.score), after)
    without = np.asarray(jax.vmap(_exact)(plain.q))
    assert np.all(after <= without)
    # On benchmarks/bench_optimize.py's 1,000 problems the search lowered the mean from 3.93 to
    # 3.28; on these 8 it must lower it too.
    assert after.mean() < without.mean()
    # Deterministic (a fixed design of directions, no key), and new traced numbers reuse the
    # compiled program.
    again = solve(qs, targets, O.GradientConfig(n_iters=8, search_rounds=3))
    np.testing.assert_array_equal(np.asarray(again.q), np.asarray(searched.q))
    solve(qs, targets, O.GradientConfig(n_iters=8, search_rounds=3, search_radius=0.5))
    assert solve._cache_size() == 2  # search_rounds 0 and 3: one program each


def test_directions_are_fixed_unit_vectors_of_the_null_space_coordinates():
    d = _search_directions(32)
    assert d.shape == (32, 4)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, rtol=1e-12)
    np.testing.assert_array_equal(d, _search_directions(32))
    np.testing.assert_array_equal(_search_directions(8), d[:8])


@pytest.mark.parametrize("field,bad", [("search_rounds", -1), ("search_rounds", 1.5),
                                       ("search_rounds", True), ("search_directions", 0),
                                       ("search_radius", 0.0), ("search_radius", float("nan"))])
def test_bad_search_settings_are_refused(field, bad):
    with pytest.raises((ValueError, TypeError), match=field):
        O.GradientConfig(**{field: bad})


def test_the_search_works_without_a_score_function_and_with_a_twist(rng):
    # No score_fn: the search certifies on the last risk function; with a target twist the
    # velocity constraint holds on the answer.
    [q0], _ = _problems(rng, 1)
    qdot = jnp.full(10, 0.05, jnp.float32)
    target = O.PoseTarget.from_posture(q0, P, qdot=qdot, qdot_max=jnp.full(10, 2.0, jnp.float32))
    cfg = O.GradientConfig(n_iters=8, search_rounds=2)
    res = jax.jit(lambda q: O.optimize_posture_gradient(q, P, target, O.rahal_rula_quadratic,
                                                        cfg))(q0)
    assert bool(res.feasible) and float(res.velocity_ratio) <= 1.0
    assert float(res.score) <= float(O.rahal_rula_quadratic(q0)) + 1e-6
