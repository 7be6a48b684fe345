"""The spread floor (``estimation.NullSpaceSpread``, ``estimation._spread``) does what it says.

``spread_jitter`` against NumPy: the weighted mean and every coordinate outside the basis are
kept, and the weighted covariance along the basis becomes ``C + f (T - C)_+``.
``free_directions`` spans the grip Jacobian's null space. ``floor_variance`` adds to each
joint's variance what NumPy's eigendecomposition says the floor adds, and what the jitter adds
to a cloud's covariance along the basis. In the filter, the floor widens the reported spread by
what it claims while the estimate and the cloud stay the filter's own, the reported ``std`` is
the same whether or not quantiles and RULA are asked for, and those come from the jittered
cloud; bad settings raise naming the field; a new ``std`` does not recompile.
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from estimation import (
    WORKING_POSTURE,
    WORKING_POSTURE_FILTER,
    NullSpaceSpread,
    ParticleFilterConfig,
    run_particle_filter,
    simulate_observations,
)
from estimation._observation import ObservationNoise
from estimation._spread import floor_variance, free_directions, spread_jitter
from kinematics import default_params, hand_jacobian, hand_pose
from tests.conftest import assert_close
from tests.test_pf_matches_kalman import LinearGaussianModel


def _weighted_moments(x, w, basis):
    m = x @ w
    y = basis.T @ (x - m[:, None])
    return m, (y * w) @ y.T


def _weighted_cloud(rng, case, n=2000):
    """A weighted cloud around ``WORKING_POSTURE``: postures (10, n), weights, weighted mean;
    ``case`` its spread ("collapsed" 1e-3, "mixed" 0.1, "wide" 2 rad)."""
    scale = {"collapsed": 1e-3, "mixed": 0.1, "wide": 2.0}[case]
    x = np.asarray(WORKING_POSTURE)[:, None] + scale * rng.normal(size=(10, n))
    w = rng.gamma(2.0, size=n)
    w /= w.sum()
    return x, w, x @ w


def _positive_part(d):
    lam, v = np.linalg.eigh(0.5 * (d + d.T))
    return (v * np.maximum(lam, 0.0)) @ v.T


@pytest.mark.parametrize("case", ["narrow", "mixed", "wide", "partial"])
def test_jitter_keeps_the_mean_and_sets_the_covariance(rng, case):
    d, k, n = 10, 4, 3000
    basis, _ = np.linalg.qr(rng.normal(size=(d, k)))
    scale = {"narrow": 0.01, "mixed": 1.0, "wide": 10.0, "partial": 1.0}[case]
    fraction = 0.3 if case == "partial" else 1.0
    x = rng.normal(size=(d, n)) * scale + rng.normal(size=(d, 1))
    w = rng.gamma(2.0, size=n)
    w /= w.sum()
    a = rng.normal(size=(k, k))
    target = a @ a.T / k + 0.5 * np.eye(k)
    m0, c0 = _weighted_moments(x, w, basis)
    out = np.asarray(spread_jitter(jax.random.key(3), jnp.asarray(x), jnp.log(jnp.asarray(w)),
                                   jnp.asarray(basis), jnp.asarray(target), fraction))
    m1, c1 = _weighted_moments(out, w, basis)
    assert_close(m1, m0, atol=1e-10)
    outside = np.eye(d) - basis @ basis.T
    assert_close(outside @ (out - x), np.zeros_like(x), atol=1e-10)
    want = c0 + fraction * _positive_part(target - c0)
    assert_close(c1, want, atol=1e-8 * max(1.0, np.abs(want).max()))
    if case == "narrow":  # every direction below the target: the covariance is the target
        assert_close(c1, target, atol=1e-8)
    if case == "wide":  # already wider everywhere: nothing is added
        assert_close(out, x, atol=0.0)
    else:
        assert np.abs(out - x).max() > 0.0


@pytest.mark.parametrize("case", ["collapsed", "mixed", "wide"])
def test_floor_variance_is_the_positive_part_along_the_free_directions(rng, case):
    # NumPy oracle: N from NumPy's SVD of the whitened Jacobian at the mean, C the weighted
    # covariance along N, the added variance diag(N (T - C)_+ N^T).
    params, noise = default_params(), ObservationNoise()
    x, w, m = _weighted_cloud(rng, case)
    std = np.radians(np.arange(4.0, 24.0, 2.0))
    added, basis, target = (np.asarray(a) for a in floor_variance(
        jnp.asarray(x), jnp.log(jnp.asarray(w)), jnp.asarray(m), params, noise,
        NullSpaceSpread(std=std)))
    whiten = np.concatenate([np.full(3, 1 / noise.position), np.full(3, 1 / noise.orientation)])
    vt = np.linalg.svd(whiten[:, None] * np.asarray(hand_jacobian(jnp.asarray(m), params)))[2]
    n_np = vt[6:].T
    # Same subspace (the basis within it may differ by a rotation, which the result does not).
    assert_close(basis @ basis.T, n_np @ n_np.T, atol=1e-10)
    t_np = n_np.T @ np.diag(std**2) @ n_np
    c_np = _weighted_moments(x, w, n_np)[1]
    want = np.diag(n_np @ _positive_part(t_np - c_np) @ n_np.T)
    assert_close(added, want, atol=1e-12)
    assert_close(target, basis.T @ np.diag(std**2) @ basis, atol=1e-14)
    assert np.all(added >= 0)
    if case == "collapsed":  # far below the target: T - C is added whole, nothing clipped
        assert_close(added, np.diag(n_np @ (t_np - c_np) @ n_np.T), atol=1e-12)
        assert float(np.max(np.abs(np.diag(n_np @ c_np @ n_np.T)))) < 1e-2 * added.min()
    if case == "wide":  # wider than the target in every free direction: nothing is added
        assert_close(added, np.zeros(10), atol=0.0)
    # The jitter adds that much along N: the jittered cloud's covariance along N is C + (T-C)_+,
    # and its variance outside N is the cloud's.
    out = np.asarray(spread_jitter(jax.random.key(1), jnp.asarray(x), jnp.log(jnp.asarray(w)),
                                   jnp.asarray(basis), jnp.asarray(target)))
    c_out = _weighted_moments(out, w, basis)[1]
    c_in = _weighted_moments(x, w, basis)[1]
    assert_close(np.diag(basis @ (c_out - c_in) @ basis.T), added, atol=1e-10)


def test_jitter_leaves_a_single_surviving_particle_alone():
    x = jnp.asarray(np.random.default_rng(0).normal(size=(10, 64)))
    lw = jnp.full((64,), -jnp.inf).at[5].set(0.0)
    out = spread_jitter(jax.random.key(0), x, lw, jnp.eye(10)[:, :4], jnp.eye(4))
    assert_close(out, x, atol=0.0)


def test_free_directions_span_the_grip_jacobians_null_space():
    q = jnp.asarray(WORKING_POSTURE) + 0.1
    params = default_params()
    basis = np.asarray(free_directions(q, params, ObservationNoise(), 4))
    jac = np.asarray(hand_jacobian(q, params))
    assert_close(basis.T @ basis, np.eye(4), atol=1e-12)
    assert_close(jac @ basis, np.zeros((6, 4)), atol=1e-12)


@pytest.mark.parametrize("kwargs, field", [
    (dict(std=0.0), "std"), (dict(std=-0.1), "std"), (dict(std=np.nan), "std"),
    (dict(std=np.inf), "std"), (dict(std=True), "std"), (dict(n_free=0), "n_free"),
    (dict(n_free=11), "n_free"),
])
def test_bad_settings_raise_naming_the_field(kwargs, field):
    with pytest.raises(ValueError, match=f"NullSpaceSpread.{field}"):
        NullSpaceSpread(**kwargs)


def test_the_filter_checks_its_spread_setting():
    obs = simulate_observations(jnp.zeros((3, 10)), jnp.zeros((3, 10)), 0.01)
    bad = ParticleFilterConfig(n_particles=16, spread=NullSpaceSpread(std=np.ones(3)))
    with pytest.raises(ValueError, match="config.spread.std"):
        run_particle_filter(jax.random.key(0), obs, config=bad)
    with pytest.raises(TypeError):  # ours names config.spread; the test suite's beartype too
        run_particle_filter(jax.random.key(0), obs,
                            config=ParticleFilterConfig(n_particles=16, spread=0.1))

    @jax.tree_util.register_dataclass
    @dataclasses.dataclass(frozen=True)
    class Obs:
        q: jax.Array
        dt: jax.Array

    cfg = ParticleFilterConfig(n_particles=16, spread=NullSpaceSpread())
    with pytest.raises(ValueError, match="config.spread needs the grip model"):
        run_particle_filter(jax.random.key(0), Obs(q=jnp.zeros((3, 10)), dt=jnp.full(3, 0.1)),
                            config=cfg, model=LinearGaussianModel(obs_std=0.1))


def test_the_floor_widens_the_reported_spread_and_leaves_the_estimate_alone():
    # A person holding still in the working posture; the filter with and without the floor.
    n_steps, n = 60, 1000
    q_true = jnp.tile(jnp.asarray(WORKING_POSTURE), (n_steps, 1))
    obs = simulate_observations(q_true, jnp.zeros_like(q_true), 0.01)
    base = dataclasses.replace(WORKING_POSTURE_FILTER, n_particles=n, spread=None)
    std = np.radians(8.0)
    floor = dataclasses.replace(base, spread=NullSpaceSpread(std=std))
    final_off, off = run_particle_filter(jax.random.key(5), obs, config=base)
    final_on, on = run_particle_filter(jax.random.key(5), obs, config=floor)
    # The estimate and the cloud carried on are the filter's own: the floor only reports.
    assert_close(on.mean, off.mean, atol=0.0)
    assert_close(on.map, off.map, atol=0.0)
    assert_close(final_on.q, final_off.q, atol=0.0)
    # Without the floor the cloud has collapsed well below the target along the free
    # directions; with it, the reported variance grows by what the floor adds there: the
    # target's trace (10 directions x std^2, projected on the 4 free ones: 4 std^2) less the
    # little the cloud had.
    basis = np.asarray(free_directions(jnp.asarray(WORKING_POSTURE), default_params(),
                                       ObservationNoise(), 4))
    q, w = np.asarray(final_off.q).T, np.exp(np.asarray(final_off.log_weights))
    c_off = _weighted_moments(q, w, basis)[1]
    target = 4 * std**2
    assert np.trace(c_off) < 0.3 * target
    added = np.sum(np.asarray(on.std)[-20:] ** 2 - np.asarray(off.std)[-20:] ** 2, axis=1)
    assert np.all(added > 0.6 * target) and np.all(added < 1.2 * target), added / target
    # Both follow the hand: the mean posture's grip stays on the observed one.
    grip = jax.vmap(lambda x: hand_pose(x, default_params())[0])
    err = np.linalg.norm(np.asarray(grip(on.mean))[-20:] - np.asarray(obs.position)[-20:],
                         axis=1)
    assert float(np.median(err)) < 0.01


def test_the_reported_std_is_the_same_with_quantiles_and_risk_and_those_widen():
    # Asking for quantiles and a risk distribution draws the jittered cloud; the reported
    # std is the exact one either way, and the jittered quantiles widen with the floor.
    n_steps, n = 40, 800
    q_true = jnp.tile(jnp.asarray(WORKING_POSTURE), (n_steps, 1))
    obs = simulate_observations(q_true, jnp.zeros_like(q_true), 0.01)
    floor = dataclasses.replace(WORKING_POSTURE_FILTER, n_particles=n)
    levels = (0.05, 0.95)
    elbow_bands = lambda q: 1 + (q[6] > np.radians(80.0)).astype(jnp.int32)  # noqa: E731
    asks = dataclasses.replace(floor, quantile_levels=levels, risk_fn=elbow_bands)
    plain = dataclasses.replace(asks, spread=None)
    _, only_std = run_particle_filter(jax.random.key(2), obs, config=floor)
    _, full = run_particle_filter(jax.random.key(2), obs, config=asks)
    _, none = run_particle_filter(jax.random.key(2), obs, config=plain)
    assert_close(full.mean, only_std.mean, atol=0.0)
    assert_close(full.std, only_std.std, atol=1e-12)
    assert_close(full.mean, none.mean, atol=0.0)
    assert np.all(np.asarray(only_std.risk_histogram) == 0)
    assert_close(np.asarray(full.risk_histogram).sum(axis=1), np.ones(n_steps), atol=1e-9)
    width = lambda out: np.asarray(out.quantiles[:, 1] - out.quantiles[:, 0])[-20:]  # noqa: E731
    # A normal's central 90% is 3.29 sd wide: the jittered cloud's interval matches the exact
    # std (the floor dominates the collapsed cloud along the free directions) ...
    ratio = width(full) / (3.29 * np.asarray(full.std)[-20:])
    assert 0.8 < float(np.median(ratio)) < 1.2, np.median(ratio, axis=0)
    # ... and is wider than the cloud's own interval on the joints the floor reaches.
    assert float(np.median(width(full) / width(none))) > 2.0


def test_a_new_std_does_not_recompile():
    obs = simulate_observations(jnp.zeros((4, 10)), jnp.zeros((4, 10)), 0.01)
    cfg = ParticleFilterConfig(n_particles=32, spread=NullSpaceSpread(std=0.1))
    run_particle_filter(jax.random.key(0), obs, config=cfg)
    size = run_particle_filter._cache_size()
    cfg2 = dataclasses.replace(cfg, spread=NullSpaceSpread(std=0.2))
    run_particle_filter(jax.random.key(0), obs, config=cfg2)
    assert run_particle_filter._cache_size() == size


@pytest.mark.parametrize("case", ["collapsed", "mixed", "wide"])
def test_every_direction_floor_is_the_positive_part_of_the_diagonal_target(rng, case):
    # n_free = 10: NumPy oracle diag((diag(std^2) - S)_+), S the cloud's weighted covariance;
    # the same as the general path with the identity as the basis; and the jitter without a
    # basis (the identity) is the jitter with np.eye as the basis.
    params, noise = default_params(), ObservationNoise()
    x, w, m = _weighted_cloud(rng, case)
    std = np.radians(np.arange(4.0, 24.0, 2.0))
    added, basis, target = floor_variance(jnp.asarray(x), jnp.log(jnp.asarray(w)),
                                          jnp.asarray(m), params, noise,
                                          NullSpaceSpread(std=std, n_free=10))
    assert basis is None
    s = _weighted_moments(x, w, np.eye(10))[1]
    assert_close(added, np.diag(_positive_part(np.diag(std**2) - s)), atol=1e-12)
    assert_close(target, np.diag(std**2), atol=0.0)
    assert_close(np.asarray(free_directions(jnp.asarray(m), params, noise, 10)), np.eye(10),
                 atol=0.0)
    key, lw = jax.random.key(2), jnp.log(jnp.asarray(w))
    none = spread_jitter(key, jnp.asarray(x), lw, None, target)
    eye = spread_jitter(key, jnp.asarray(x), lw, jnp.eye(10), target)
    assert_close(none, eye, atol=1e-12)
    c_out = _weighted_moments(np.asarray(none), w, np.eye(10))[1]
    assert_close(c_out, s + _positive_part(np.diag(std**2) - s), atol=1e-10)


@pytest.mark.parametrize("ratio", [0.99, 1.05])
def test_every_direction_floor_forms_the_covariance_only_where_it_can_bind(rng, ratio):
    # n_free = 10 skips the covariance when sum_j S_jj / std_j^2 <= 1 (then diag(std^2) - S is
    # PSD). A cloud spread along one direction puts the largest eigenvalue of
    # diag(std)^-1 S diag(std)^-1 at that trace: just below 1 nothing is clipped and the added
    # variance is std^2 - S_jj; just above, the positive part clips it, and the result must be
    # the NumPy oracle's, not std^2 - S_jj.
    params, noise = default_params(), ObservationNoise()
    std = np.radians(np.arange(4.0, 24.0, 2.0))
    n = 4000
    u = rng.normal(size=10)
    u /= np.linalg.norm(u)
    x = np.asarray(WORKING_POSTURE)[:, None] + np.outer(std * u, rng.normal(size=n))
    w = rng.gamma(2.0, size=n)
    w /= w.sum()
    s = _weighted_moments(x, w, np.eye(10))[1]
    x = x[:, :1] + (x - x[:, :1]) * np.sqrt(ratio / np.sum(np.diag(s) / std**2))
    m = x @ w
    s = _weighted_moments(x, w, np.eye(10))[1]
    assert_close(np.sum(np.diag(s) / std**2), ratio, atol=1e-12)
    spread = NullSpaceSpread(std=std, n_free=10)
    added, _, _ = floor_variance(jnp.asarray(x), jnp.log(jnp.asarray(w)), jnp.asarray(m),
                                 params, noise, spread)
    want = np.diag(_positive_part(np.diag(std**2) - s))
    assert_close(added, want, atol=1e-12)
    given, _, _ = floor_variance(jnp.asarray(x), jnp.log(jnp.asarray(w)), jnp.asarray(m),
                                 params, noise, spread, var=jnp.asarray(np.diag(s)))
    assert_close(given, want, atol=1e-12)
    unclipped = std**2 - np.diag(s)
    if ratio < 1:
        assert_close(added, unclipped, atol=1e-12)
    else:
        assert np.abs(np.asarray(added) - unclipped).max() > 1e-3 * unclipped.max()
