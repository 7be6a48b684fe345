"""The particle filter's log-weight arithmetic: normalising, effective sample size, resampling.

Model-agnostic, on (n_particles,) log-weights; ``_pf._cloud_step`` is made of them, and
``tests/test_pf_weights_properties.py`` checks their invariants.
"""

# ruff: noqa: F821  (jaxtyping dimension names such as "n_particles" are not Python names)

from __future__ import annotations

import jax
import jax.numpy as jnp
from jaxtyping import Array, Float, Int


def normalize_log_weights(
    log_weights: Float[Array, "n_particles"],
) -> tuple[Float[Array, "n_particles"], Float[Array, ""]]:
    """``(log_weights - logsumexp, logsumexp)``; uniform weights if every weight is zero.

    Example:
        >>> import jax.numpy as jnp
        >>> lw, total = normalize_log_weights(jnp.log(jnp.asarray([1.0, 3.0])))
        >>> [round(float(x), 3) for x in jnp.exp(lw)]
        [0.25, 0.75]
    """
    total = jax.nn.logsumexp(log_weights)
    ok = jnp.isfinite(total)
    n = log_weights.shape[0]
    uniform = jnp.full_like(log_weights, -jnp.log(jnp.asarray(n, log_weights.dtype)))
    safe_total = jnp.where(ok, total, jnp.zeros_like(total))
    return jnp.where(ok, log_weights - safe_total, uniform), total


def effective_sample_size(log_weights: Float[Array, "n_particles"]) -> Float[Array, ""]:
    """Kish's effective sample size ``1 / sum(w^2)`` of (possibly unnormalised) log-weights.

    Always in ``[1, n_particles]`` (uniform weights if all are zero).

    Example:
        >>> import jax.numpy as jnp
        >>> round(float(effective_sample_size(jnp.zeros(8))), 9)
        8.0
    """
    return ess_of_normalized(normalize_log_weights(log_weights)[0])


def ess_of_normalized(lw: Float[Array, "n_particles"]) -> Float[Array, ""]:
    """``effective_sample_size`` of log-weights already through ``normalize_log_weights``."""
    return jnp.clip(jnp.exp(-jax.nn.logsumexp(2.0 * lw)), 1.0, lw.shape[0])


_BLOCK = 16


def prefix_sum(x: Float[Array, "n"]) -> Float[Array, "n"]:
    """The inclusive cumulative sum of a 1-D array, blocked: within blocks of 16 a left fold,
    then the blocks' running totals (the same scheme, recursively) added to each block.

    That is the order of XLA's CPU rewrite of ``jnp.cumsum`` (a reduce-window, which its
    ``ReduceWindowRewriter`` turns into the same two-level scan): with jaxlib 0.10 the two were
    equal bit for bit on every input tried (float32 and float64, lengths 1 to 100,000), so the
    resampling indices are too. Written as elementwise slices and adds it compiles to a few loop
    fusions instead of a pad, two reduce-windows and their copies: 3x faster alone at 5,000
    particles (18 against 54 us; in the filter's profile the reduce-windows were about 4% of a
    step's thread time). Rounding: each output is a sum of at most ``16 log_16(n) + 1``
    terms in a fixed order, ``tests/test_pf_weights_properties.py`` checks it against NumPy.

    Example:
        >>> import jax.numpy as jnp
        >>> prefix_sum(jnp.arange(1.0, 6.0)).tolist()
        [1.0, 3.0, 6.0, 10.0, 15.0]
    """
    n = x.shape[0]
    if n <= _BLOCK:
        out = [x[0]]
        for k in range(1, n):
            out.append(out[-1] + x[k])
        return jnp.stack(out)
    m = -(-n // _BLOCK)
    blocks = jnp.pad(x, (0, m * _BLOCK - n)).reshape(m, _BLOCK)
    cols = [blocks[:, 0]]
    for k in range(1, _BLOCK):
        cols.append(cols[-1] + blocks[:, k])
    within = jnp.stack(cols, axis=1)  # (m, 16): each block's own running sum
    totals = prefix_sum(within[:, -1])  # the running sum of the blocks' totals
    before = jnp.concatenate([jnp.zeros((1,), x.dtype), totals[:-1]])
    return (before[:, None] + within).reshape(-1)[:n]


def systematic_resample(
    key: Array, log_weights: Float[Array, "n_particles"]
) -> Int[Array, "n_particles"]:
    """Ancestor indices by systematic resampling: one uniform offset, ``n`` evenly spaced points.

    Index ``i`` is drawn ``floor(n w_i)`` or ``ceil(n w_i)`` times (low variance). The result
    is, index for index, ``searchsorted(cdf, u, side="right")`` (clipped to ``n - 1``) of the
    points ``u_j = (r + j) / n``, ``r ~ U[0, 1)``, in the weights' cumulative sum ``cdf``, but
    it is computed without a search: ancestor ``j`` is the number of particles ``i`` with
    ``cdf_i <= u_j``, i.e. with ``first_i <= j``, where ``first_i`` is the first point at or
    above ``cdf_i``. ``first_i`` is ``ceil(n cdf_i - r)`` up to rounding, made exact by
    comparing with the points themselves (computed as above, and non-decreasing in ``j``); the
    counts of the ``first_i`` and their cumulative sum give every ancestor. A binary search
    compiles on XLA's CPU backend to one gather per halving (13 at 5,000 particles), which was
    most of a filter step; this is a few elementwise passes, one scatter and two prefix sums.

    The rounding of ``ceil(n cdf_i - r)`` and of the points is below ``n 2^-22`` index units in
    float32 (``n 2^-51`` in float64), so the estimate is within one of ``first_i`` for fewer than
    2^21 particles; two correction passes each way are made.
    ``tests/test_systematic_resample_matches_searchsorted.py`` checks it against the search.

    Example:
        >>> import jax, jax.numpy as jnp
        >>> idx = systematic_resample(jax.random.key(0), jnp.log(jnp.asarray([0.0, 1.0, 0.0])))
        >>> idx.tolist()
        [1, 1, 1]
    """
    return resample_normalized(key, normalize_log_weights(log_weights)[0])


def resample_normalized(key: Array, lw: Float[Array, "n_particles"]) -> Int[Array, "n_particles"]:
    """``systematic_resample`` of log-weights already through ``normalize_log_weights``."""
    n = lw.shape[0]
    cdf = prefix_sum(jnp.exp(lw))
    r = jax.random.uniform(key, (), cdf.dtype)

    def point(j):  # u_j, as the search's points are computed
        return (r + j.astype(cdf.dtype)) / n

    first = jnp.clip(jnp.ceil(cdf * n - r), 0, n).astype(jnp.int32)
    for _ in range(2):
        first = jnp.where((first > 0) & (point(first - 1) >= cdf), first - 1, first)
    for _ in range(2):
        first = jnp.where((first < n) & (point(first) < cdf), first + 1, first)
    # first == n (cdf_i above every point) lands in the extra last bin, which no ancestor counts.
    counts = jnp.zeros(n + 1, jnp.int32).at[first].add(1, mode="drop")
    # Integer sums, so any order is exact: the associative scan is elementwise passes, 3x faster
    # here than jnp.cumsum's reduce-window. Rounding can leave cdf[-1] slightly below the last
    # points: clip to a real index.
    ancestors = jax.lax.associative_scan(jnp.add, counts[:n])
    return jnp.clip(ancestors, 0, n - 1)


def weighted_quantiles(
    x: Float[Array, "d n_particles"],
    log_weights: Float[Array, "n_particles"],
    levels: tuple[float, ...],
) -> Float[Array, "n_levels d"]:
    """Weighted quantiles of each row of ``x``: the inverse of the cloud's weighted CDF.

    For row ``j`` sorted ascending, ``x_(1) <= ... <= x_(n)`` with weights ``w_(i)``, the
    quantile at level ``p`` is ``x_(i)`` for the first ``i`` whose cumulative weight
    ``w_(1) + ... + w_(i)`` reaches ``p`` (the last particle if rounding leaves the total below
    ``p``). Uniform weights give NumPy's ``np.quantile(..., method="inverted_cdf")``.

    Args:
        x: one row per quantity, one column per particle, (d, n_particles).
        log_weights: normalised log-weights, (n_particles,).
        levels: the levels, each in (0, 1) (static).

    Returns:
        (n_levels, d).

    Example:
        >>> import jax.numpy as jnp
        >>> x = jnp.asarray([[3.0, 1.0, 2.0]])
        >>> lw = jnp.log(jnp.asarray([0.5, 0.25, 0.25]))
        >>> weighted_quantiles(x, lw, (0.2, 0.4, 0.9)).ravel().tolist()
        [1.0, 2.0, 3.0]
    """
    n = log_weights.shape[0]
    p = jnp.asarray(levels, x.dtype)
    w = jnp.exp(log_weights).astype(x.dtype)
    order = jnp.argsort(x, axis=1)
    xs = jnp.take_along_axis(x, order, axis=1)
    cdf = jnp.cumsum(w[order], axis=1)
    idx = jax.vmap(lambda c: jnp.searchsorted(c, p, side="left"))(cdf)  # (d, n_levels)
    return jnp.take_along_axis(xs, jnp.clip(idx, 0, n - 1), axis=1).T
