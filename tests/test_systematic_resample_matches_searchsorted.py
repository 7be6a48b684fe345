"""Systematic resampling without a search equals the search it replaces, index for index.

``estimation._smc.systematic_resample`` counts, for every point ``u_j = (r + j) / n``, the
particles whose cumulative weight is at or below it. The oracle is that definition written as
the binary search, ``searchsorted(cdf, u, side="right")`` clipped to ``n - 1``, with the same
offset ``r`` from the same key.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from estimation._smc import normalize_log_weights, systematic_resample


def _searchsorted_resample(key, log_weights):
    n = log_weights.shape[0]
    lw, _ = normalize_log_weights(log_weights)
    cdf = jnp.cumsum(jnp.exp(lw))
    u = (jax.random.uniform(key, (), cdf.dtype) + jnp.arange(n, dtype=cdf.dtype)) / n
    return jnp.clip(jnp.searchsorted(cdf, u, side="right"), 0, n - 1)


_ours = jax.jit(systematic_resample)
_oracle = jax.jit(_searchsorted_resample)


def _weight_sets(n, dtype, rng):
    """Log-weights that exercise the edges: spread, peaked, zeros, ties, one survivor."""
    yield rng.normal(0.0, 1.0, n)
    yield rng.normal(0.0, 30.0, n)
    peaked = rng.normal(0.0, 3.0, n)
    peaked[rng.integers(n)] = 60.0
    yield peaked
    zeros = rng.normal(0.0, 2.0, n)
    zeros[rng.random(n) < 0.5] = -np.inf
    yield zeros
    yield np.zeros(n)  # equal weights: cdf_i = (i + 1) / n, the points fall on its steps
    one = np.full(n, -np.inf)
    one[n // 2] = 0.0
    yield one
    yield np.full(n, -np.inf)  # no weight anywhere: the uniform fallback
    tiny = rng.normal(0.0, 1.0, n)
    tiny[: n // 3] = -80.0  # weights far below the others' rounding
    yield tiny


@pytest.mark.parametrize("dtype", [jnp.float32, jnp.float64])
@pytest.mark.parametrize("n", [1, 2, 7, 64, 1000, 5000, 20000])
def test_ancestors_equal_the_search(n, dtype, rng):
    for k, lw in enumerate(_weight_sets(n, dtype, rng)):
        lw = jnp.asarray(lw, dtype)
        for seed in range(6):
            key = jax.random.key(1000 * k + seed)
            ours, want = np.asarray(_ours(key, lw)), np.asarray(_oracle(key, lw))
            assert ours.dtype.kind == "i" and ours.shape == (n,)
            assert np.array_equal(ours, want), (n, dtype, k, seed, np.flatnonzero(ours != want))


def test_offset_on_the_points_edges(monkeypatch):
    """Offsets 0 and just below 1 (the uniform draw's extremes), the same for both: the points
    then sit exactly on, or just below, the steps of an equal-weight cdf."""
    n = 64
    for dtype in (jnp.float32, jnp.float64):
        for r in (0.0, float(np.nextafter(np.dtype(dtype).type(1.0), 0))):
            monkeypatch.setattr(jax.random, "uniform",
                                lambda _key, shape, dt, r=r: jnp.full(shape, r, dt))
            lw = jnp.zeros(n, dtype)
            ours = np.asarray(systematic_resample(jax.random.key(0), lw))
            want = np.asarray(_searchsorted_resample(jax.random.key(0), lw))
            assert np.array_equal(ours, want), (dtype, r)
