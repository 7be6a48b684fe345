"""Invariants of the log-weight arithmetic: normalised weights, 1 <= ESS <= N, valid ancestors."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from estimation._smc import (
    effective_sample_size,
    normalize_log_weights,
    prefix_sum,
    systematic_resample,
)

_entries = st.one_of(st.floats(-1e4, 1e4), st.just(-np.inf))
# A few sizes only, so the jitted helpers compile a handful of times.
log_weight_lists = st.sampled_from([1, 2, 7, 64]).flatmap(
    lambda n: st.lists(_entries, min_size=n, max_size=n))

_normalize = jax.jit(normalize_log_weights)
_ess = jax.jit(effective_sample_size)
_resample = jax.jit(systematic_resample)


@settings(max_examples=60, deadline=None)
@given(log_weight_lists, st.integers(0, 2**31 - 1))
def test_weights_normalised_ess_bounded_ancestors_valid(values, seed):
    lw = jnp.asarray(values, jnp.float64)
    n = lw.size
    norm, total = _normalize(lw)
    w = np.exp(np.asarray(norm))
    assert np.all(np.isfinite(np.asarray(norm)) | (w == 0))
    np.testing.assert_allclose(w.sum(), 1.0, rtol=0, atol=1e-9)
    ess = float(_ess(lw))
    assert 1.0 - 1e-9 <= ess <= n + 1e-9
    idx = np.asarray(_resample(jax.random.key(seed), lw))
    assert idx.shape == (n,) and idx.min() >= 0 and idx.max() < n
    if np.isfinite(total):
        # Only particles with positive weight are drawn, each floor(n w) or ceil(n w) times.
        assert np.all(w[idx] > 0)
        counts = np.bincount(idx, minlength=n)
        assert np.all(counts >= np.floor(n * w - 1e-6)) and np.all(counts <= np.ceil(n * w + 1e-6))
    else:
        # All weights zero: the uniform fallback, never NaN.
        np.testing.assert_allclose(w, np.full(n, 1.0 / n), rtol=0, atol=1e-12)


def test_ess_extremes():
    assert float(effective_sample_size(jnp.zeros(10))) == 10.0
    one = jnp.full(10, -jnp.inf).at[3].set(0.0)
    assert float(effective_sample_size(one)) == 1.0


@pytest.mark.parametrize("n", [1, 2, 15, 16, 17, 255, 257, 5000])
@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_prefix_sum_is_the_cumulative_sum(n, dtype):
    # Oracle: NumPy's cumulative sum in float64 (and exactly, on integers). Each blocked output
    # sums at most 16 log_16(n) + 1 terms of a non-negative input, so its error is within that
    # many roundings of the running total.
    rng = np.random.default_rng(n)
    x = rng.gamma(0.3, size=n).astype(dtype)
    got = np.asarray(jax.jit(prefix_sum)(jnp.asarray(x)))
    want = np.cumsum(x.astype(np.float64))
    assert got.shape == (n,) and got.dtype == dtype
    terms = 16 * (np.log(max(n, 2)) / np.log(16) + 1) + 1
    np.testing.assert_allclose(got, want, rtol=terms * np.finfo(dtype).eps, atol=0)
    ints = jnp.asarray(rng.integers(0, 1000, size=n).astype(dtype))
    np.testing.assert_array_equal(np.asarray(jax.jit(prefix_sum)(ints)),
                                  np.cumsum(np.asarray(ints, np.float64)))
