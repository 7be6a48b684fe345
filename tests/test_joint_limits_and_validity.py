"""Joint limits, the posture-dependent shoulder validity, and its smooth penalty."""

import math

import jax
import jax.numpy as jnp
import numpy as np

import kinematics as K

P = K.default_params()
d = math.radians


def test_limits_bracket_the_neutral_posture_and_are_ordered():
    lo, hi = K.joint_limits(P)
    assert lo.shape == hi.shape == (10,)
    assert np.all(np.asarray(lo) <= 0) and np.all(np.asarray(hi) >= 0)
    assert np.all(np.asarray(hi) > np.asarray(lo))
    assert bool(K.is_valid(jnp.zeros(10), P))


def test_cited_values():
    lo, hi = (np.degrees(np.asarray(x)) for x in K.joint_limits(P))
    i = {n: k for k, n in enumerate(K.JOINT_NAMES)}
    for name, expected in (("elbow_flexion", (0, 150)), ("shoulder_flexion", (-60, 180)),
                           ("wrist_deviation", (-20, 30)), ("trunk_flexion", (-25, 80))):
        np.testing.assert_allclose((lo[i[name]], hi[i[name]]), expected, atol=1e-12, rtol=0)


def test_high_abduction_needs_external_rotation():
    q = jnp.zeros(10).at[4].set(d(150))
    assert not bool(K.is_valid(q.at[5].set(d(40)), P))  # internally rotated: invalid
    assert bool(K.is_valid(q.at[5].set(d(-40)), P))  # externally rotated: valid
    ceiling = np.degrees(np.asarray(K.shoulder_abduction_ceiling(jnp.asarray([d(-90), 0.0,
                                                                               d(70)]))))
    np.testing.assert_allclose(ceiling, [180, 120, 60], atol=1e-9, rtol=0)


def test_outside_a_fixed_limit_is_invalid():
    lo, hi = K.joint_limits(P)
    for j in range(10):
        assert not bool(K.is_valid(jnp.zeros(10).at[j].set(hi[j] + 1e-3), P))
        assert not bool(K.is_valid(jnp.zeros(10).at[j].set(lo[j] - 1e-3), P))


def test_penalty_is_tiny_inside_and_its_gradient_points_back_inside():
    # At q = 0 the closest wall is the straight elbow (margin 0): one term of (s ln 2)^2.
    s = math.radians(2.0)
    inside = K.validity_penalty(jnp.zeros(10).at[6].set(d(45)), P)
    assert float(inside) < 1e-10
    assert abs(float(K.validity_penalty(jnp.zeros(10), P)) - (s * math.log(2)) ** 2) < 1e-9
    lo, hi = K.joint_limits(P)
    q = jnp.zeros(10).at[6].set(hi[6] + d(10))
    assert float(K.validity_penalty(q, P)) > 1e-3
    g = jax.grad(lambda x: K.validity_penalty(x, P))(q)
    assert float(g[6]) > 0  # descending the penalty lowers the elbow angle


def test_abduction_ceiling_is_jnp_interp_value_for_value():
    # The ceiling is written out for its two segments; jnp.interp of the same knots is the
    # oracle, bit for bit, in both precisions, at and around every knot and beyond the ends.
    from kinematics._limits import _ABD_CEILING_KNOTS_DEG

    for dtype in (jnp.float32, jnp.float64):
        xs = jnp.asarray([d(k[0]) for k in _ABD_CEILING_KNOTS_DEG], dtype)
        ys = jnp.asarray([d(k[1]) for k in _ABD_CEILING_KNOTS_DEG], dtype)
        grid = np.linspace(-3.5, 3.5, 20001)
        knots = np.asarray(xs, np.float64)
        near = np.concatenate([np.nextafter(np.asarray(knots, dtype), s)
                               for s in (-np.inf, np.inf)])
        x = jnp.asarray(np.concatenate([grid, knots, near]), dtype)
        got = np.asarray(K.shoulder_abduction_ceiling(x))
        want = np.asarray(jnp.interp(x, xs, ys))
        assert got.dtype == want.dtype == np.dtype(dtype)
        np.testing.assert_array_equal(got, want)
    edge = np.asarray(K.shoulder_abduction_ceiling(jnp.asarray([-np.inf, np.inf, np.nan])))
    assert np.all(np.isnan(edge))
