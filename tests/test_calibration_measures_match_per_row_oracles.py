"""The calibration measures (``experiments.common.calibration``) and the filter's weighted
quantiles (``estimation._smc.weighted_quantiles``) against plain per-row implementations."""

import itertools

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from estimation._smc import weighted_quantiles
from experiments.common import calibration as cal
from tests.conftest import assert_close


def _quantile_oracle(x, w, p):
    """Per row: sort, accumulate the weights, the first value whose cumulative weight >= p."""
    out = np.zeros((len(p), x.shape[0]))
    for j in range(x.shape[0]):
        order = np.argsort(x[j], kind="stable")
        cum = 0.0
        for lev_i, lev in enumerate(p):
            cum, pick = 0.0, x[j, order[-1]]
            for i in order:
                cum += w[i]
                if cum >= lev:
                    pick = x[j, i]
                    break
            out[lev_i, j] = pick
    return out


@pytest.mark.parametrize("uniform", [True, False])
def test_weighted_quantiles_match_a_per_row_loop(rng, uniform):
    n = 301
    x = rng.normal(size=(4, n))
    w = np.full(n, 1.0 / n) if uniform else rng.gamma(0.5, size=n)
    w = w / w.sum()
    levels = (0.05, 0.25, 0.5, 0.75, 0.95)
    got = np.asarray(weighted_quantiles(jnp.asarray(x), jnp.log(jnp.asarray(w)), levels))
    assert_close(got, _quantile_oracle(x, w, levels), atol=0.0)
    if uniform:  # NumPy's own definition of the inverse CDF
        assert_close(got, np.quantile(x, levels, axis=1, method="inverted_cdf"), atol=0.0)


def test_weighted_quantiles_under_jit_and_with_zero_weights(rng):
    x = rng.normal(size=(2, 50))
    w = np.zeros(50)
    w[[3, 7]] = 0.5  # only two particles count
    got = jax.jit(weighted_quantiles, static_argnums=2)(
        jnp.asarray(x), jnp.log(jnp.asarray(w)), (0.25, 0.75))
    lo = np.minimum(x[:, 3], x[:, 7])
    hi = np.maximum(x[:, 3], x[:, 7])
    assert_close(np.asarray(got), np.stack([lo, hi]), atol=0.0)


def test_interval_and_sd_coverage_match_loops(rng):
    truth = rng.normal(size=(200, 3))
    mean = rng.normal(scale=0.3, size=(200, 3))
    std = rng.uniform(0.2, 1.5, size=(200, 3))
    want = [np.mean([abs(truth[f, j] - mean[f, j]) <= 2 * std[f, j] for f in range(200)])
            for j in range(3)]
    assert_close(cal.sd_coverage(truth, mean, std), want, atol=1e-15)
    q = np.stack([mean - std, mean - 0.5 * std, mean + 0.5 * std, mean + std], axis=1)
    cov = cal.quantile_coverage(truth, q)
    for name, (a, b) in (("90%", (0, 3)), ("50%", (1, 2))):
        want = [np.mean([q[f, a, j] <= truth[f, j] <= q[f, b, j] for f in range(200)])
                for j in range(3)]
        assert_close(cov[name], want, atol=1e-15)
    with pytest.raises(ValueError, match="levels"):
        cal.quantile_coverage(truth, q[:, :2], levels=(0.05, 0.95))


def test_credible_set_is_the_smallest_set_holding_the_level(rng):
    probs = rng.dirichlet(np.full(7, 0.4), size=300)
    probs[0] = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0]
    probs[1] = [0.5, 0.4, 0.1, 0.0, 0.0, 0.0, 0.0]  # 0.5 + 0.4 reaches 0.9 exactly
    sets = cal.credible_set(probs, 0.9)
    for f, p in enumerate(probs):
        # Brute force: the least number of scores that can hold 0.9.
        size = min(k for k in range(1, 8) for c in itertools.combinations(range(7), k)
                   if p[list(c)].sum() >= 0.9 - 1e-9)
        assert sets[f].sum() == size, f
        assert p[sets[f]].sum() >= 0.9 - 1e-9
    assert sets[0].tolist() == [False, False, True] + [False] * 4
    assert sets[1].tolist() == [True, True] + [False] * 5
    true = rng.integers(1, 8, size=300)
    hits = cal.credible_set_hits(probs, true, 0.9)
    assert_close(hits, [sets[f, true[f] - 1] for f in range(300)], atol=0)


def test_reliability_matches_a_loop_over_pairs(rng):
    probs = rng.dirichlet(np.ones(7), size=400)
    true = np.array([rng.choice(7, p=p) + 1 for p in probs])
    rel = cal.reliability(probs, true, n_bins=5)
    sums, hits, counts = np.zeros(5), np.zeros(5), np.zeros(5)
    for f in range(400):
        for s in range(7):
            b = min(int(probs[f, s] * 5), 4)
            sums[b] += probs[f, s]
            hits[b] += true[f] == s + 1
            counts[b] += 1
    assert_close(rel.count, counts, atol=0)
    ok = counts > 0
    assert_close(rel.predicted[ok], sums[ok] / counts[ok], atol=1e-12)
    assert_close(rel.observed[ok], hits[ok] / counts[ok], atol=1e-12)
    # Outcomes drawn from the forecasts themselves: observed within sampling error of predicted.
    big = rel.count > 100
    se = np.sqrt(rel.predicted * (1 - rel.predicted) / np.maximum(rel.count, 1))
    assert np.all(np.abs(rel.observed - rel.predicted)[big] < 4 * se[big] + 0.02)


def test_calibration_record_and_diagram():
    truth = np.zeros((10, 2))
    rec = cal.calibration_record(truth, truth + 0.1, np.full((10, 2), 0.1), None, ["a", "b"],
                                 np.tile([[0.0, 1.0] + [0.0] * 5], (10, 1)), np.full(10, 2))
    assert rec["per_joint"]["a"]["2sd"] == 1.0
    assert rec["rula_90_set_hit"] == 1.0
    assert cal.reliability_png({"x": rec["reliability"]}, "t")[:4] == b"\x89PNG"
