"""The offline floor fit (``experiments.common.floor_fit``) reports what the filter would.

``reported_std`` from a cloud's covariance equals the cloud's std with ``floor_variance``
added (the filter's own floor), for the grip pose's 4 free directions, 7 and all 10;
``run_capturing`` gives ``run_particle_filter``'s outputs bit for bit and the covariance of the
cloud it carries; ``fit_floor`` finds, on errors of known distribution, the std whose coverage
is the target (against a direct count), and ``floor_data`` / ``check`` agree
with a filter's own reported std.
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from estimation import (
    WORKING_POSTURE,
    WORKING_POSTURE_FILTER,
    LockOn,
    NullSpaceSpread,
    ObservationNoise,
    run_particle_filter,
    simulate_observations,
)
from estimation._spread import floor_variance
from experiments.common import floor_fit
from kinematics import default_params
from tests.conftest import assert_close
from tests.test_spread_floor_sets_the_covariance_it_claims import (
    _weighted_cloud,
    _weighted_moments,
)


@pytest.mark.parametrize("n_free", [4, 7, 10])
@pytest.mark.parametrize("case", ["collapsed", "mixed", "wide"])
def test_reported_std_is_the_filters_floor(rng, n_free, case):
    params, noise = default_params(), ObservationNoise()
    std = np.radians(np.arange(4.0, 24.0, 2.0))
    spread = NullSpaceSpread(std=std, n_free=n_free)
    means, covs, want = [], [], []
    for _ in range(3):
        x, w, m = _weighted_cloud(rng, case, n=1500)
        c = _weighted_moments(x, w, np.eye(10))[1]
        added = np.asarray(floor_variance(jnp.asarray(x), jnp.log(jnp.asarray(w)),
                                          jnp.asarray(m), params, noise, spread)[0])
        means.append(m)
        covs.append(c)
        want.append(np.sqrt(np.diag(c) + added))
    means = np.stack(means)
    data = floor_fit.FloorData(
        err=np.zeros_like(means), cov=np.stack(covs),
        basis=np.asarray(floor_fit._basis(jnp.asarray(means), params, noise, n_free)),
        reported=np.stack(want), floor=std)
    assert_close(floor_fit.reported_std(data, std), np.stack(want), rtol=1e-12, atol=0.0)
    assert data.check()["p95"] < 1e-12


@pytest.mark.parametrize("lock_on", [False, True])
def test_capture_is_the_filter_and_its_carried_cloud(lock_on):
    params = default_params()
    q = jnp.asarray(np.asarray(WORKING_POSTURE)[None] + np.radians(
        np.linspace(0.0, 10.0, 30))[:, None] * np.ones(10))
    obs = simulate_observations(q, jnp.zeros_like(q), 0.01)
    cfg = dataclasses.replace(WORKING_POSTURE_FILTER, n_particles=128,
                              lock_on=LockOn(start=WORKING_POSTURE) if lock_on else None)
    key = jax.random.key(3)
    particles, want = run_particle_filter(key, obs, params, cfg)
    got, cov = floor_fit.run_capturing(key, obs, params, cfg)
    for field in ("mean", "std", "ess", "log_evidence"):
        np.testing.assert_array_equal(np.asarray(getattr(got, field)),
                                      np.asarray(getattr(want, field)))
    # The last step's covariance is that of the cloud the filter ends with.
    w = np.exp(np.asarray(particles.log_weights))
    x = np.asarray(particles.q).T
    d = x - (x @ w)[:, None]
    assert_close(cov[-1], (d * w) @ d.T, rtol=1e-10, atol=1e-16)
    assert cov.shape == (30, 10, 10)
    # floor_data with the run's own floor reproduces the filter's reported std (up to the
    # resampling between the weighted cloud the floor uses and the carried one).
    bad = np.asarray(q).copy()
    bad[3, 2] = np.nan
    with pytest.raises(ValueError, match="truth has non-finite"):
        floor_fit.floor_data(bad, got, cov, params, cfg.noise, 10, cfg.spread.std)
    data = floor_fit.floor_data(np.asarray(q), got, cov, params, cfg.noise,
                                cfg.spread.n_free, cfg.spread.std)
    assert data.check()["median"] < 0.05


@pytest.mark.parametrize("n_free", [4, 10])
def test_fit_finds_the_std_of_the_target_coverage(rng, n_free):
    # A collapsed cloud (covariance 0) and errors of known scale: with all 10 directions free
    # the reported std is the floor's std itself, so the fitted std is half the target
    # quantile of |error| per joint; with 4 free directions each joint's floor variance is the
    # projection's, and the fit still meets the target on the joints it can reach.
    params, noise = default_params(), ObservationNoise()
    n = 4000
    sigma = np.radians(np.linspace(2.0, 20.0, 10))
    means = np.asarray(WORKING_POSTURE)[None] + 0.05 * rng.normal(size=(n, 10))
    data = floor_fit.FloorData(
        err=rng.standard_t(5, size=(n, 10)) * sigma, cov=np.zeros((n, 10, 10)),
        basis=np.asarray(floor_fit._basis(jnp.asarray(means), params, noise, n_free)),
        reported=np.ones((n, 10)), floor=None)
    fit = floor_fit.fit_floor(data, target=0.9)
    cov = np.asarray(fit["coverage"])
    if n_free == 10:
        # NumPy oracle: the share of |error| within twice the fitted std is the target.
        std = np.radians(fit["std_deg"])
        assert np.all(np.abs(np.mean(np.abs(data.err) <= 2 * std, axis=0) - 0.9) <= 2.0 / n)
        assert np.all(np.abs(cov - 0.9) <= 2.0 / n)
        assert fit["miss"] <= 2.0 / n
    else:
        # Through the 4 free directions the joints share the floor: a joint not brought to the
        # target is covered anyway by the others' floor (still above it with its own std at
        # the lower bound), or sits at the upper bound (the directions barely reach it).
        std = np.radians(fit["std_deg"])
        assert any(fit["reached"])
        for j in np.flatnonzero(~np.asarray(fit["reached"])):
            if cov[j] > 0.9:
                assert floor_fit.coverage(data, np.where(np.arange(10) == j, np.radians(0.05),
                                                         std))[j] > 0.9
            else:
                assert_close(std[j], np.radians(90.0), rtol=1e-9, atol=0.0)
    # Two sets: each joint's mean coverage over the sets is the target.
    half = dataclasses.replace(data, err=0.5 * data.err)
    both = floor_fit.fit_floor([data, half], target=0.9)
    assert np.asarray(both["per_set"]).shape == (2, 10)
    if n_free == 10:
        assert np.all(np.abs(np.asarray(both["coverage"]) - 0.9) <= 2.0 / n)
    for bad in (0.0, 1.0, 93.5):
        with pytest.raises(ValueError, match="target"):
            floor_fit.fit_floor(data, target=bad)


def test_coverage_figure_is_a_png_of_every_panel():
    per = np.full((2, 10), 0.9)
    png = floor_fit.coverage_png([("a", per), ("b", per * 1.05)], ["s working", "s learned"],
                                 [f"j{i}" for i in range(10)], 0.935)
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    with pytest.raises(ValueError):  # a set label per row of every panel
        floor_fit.coverage_png([("a", per)], ["only one"], [f"j{i}" for i in range(10)], 0.9)


def test_the_studys_fit_writes_its_report_and_meets_the_target_on_its_data(tmp_path,
                                                                           monkeypatch):
    # The synthetic study's --calibration-fit end to end on a small case: one cohort cut to
    # 2 trials of 1.5 s, 128 particles, every direction. The fitted floor meets the target on
    # the data it was fitted to, checked with the filter itself: a run with the fitted floor
    # reports the std whose coverage the fit claimed.
    from experiments.estimation_study import calibration_grid as cg

    full = cg._fit_trials
    monkeypatch.setattr(cg, "_fit_trials", lambda seed: [
        (p, q[:150], jax.tree.map(lambda a: a[:150], o)) for p, q, o in full(seed)[:2]])
    monkeypatch.setattr(cg, "FIT_N_FREE", (10,))
    report = cg.calibration_fit(tmp_path, n_particles=128, target=0.9, seeds=(1,))
    assert {"calibration_fit.json", "calibration_fit.md", "calibration_fit.png"} <= {
        p.name for p in tmp_path.iterdir()}
    fit = report["fits"][0]
    assert report["sets"] == ["seed 1 working", "seed 1 learned"]
    assert np.asarray(fit["per_set"]).shape == (2, 10)
    assert fit["miss"] <= 2.0 / 300 + 1e-12
    assert report["check"]["p95"] < 0.05
    # The filter with the fitted floor on the same trials: its own std gives that coverage.
    from experiments.estimation_study.rest_model import learned_rest_posture
    from experiments.estimation_study.run import estimator_configs

    configs = estimator_configs(n_particles=128, learned_rest=learned_rest_posture(1))
    floor = NullSpaceSpread(std=np.radians(fit["std_deg"]), n_free=10)
    key = jax.random.key(1)
    for j, name in enumerate(("particle_filter_rest", "particle_filter_learned")):
        cfg = dataclasses.replace(configs[name], risk_fn=None, quantile_levels=(),
                                  spread=floor)
        hits = []
        for i, (person, q, obs) in enumerate(cg._fit_trials(1)):
            k_pf, _ = jax.random.split(jax.random.fold_in(key, i))
            _, out = run_particle_filter(k_pf, obs, person.params, cfg)
            hits.append(np.abs(np.asarray(out.mean) - q) <= 2 * np.asarray(out.std))
        assert_close(np.mean(np.concatenate(hits), axis=0), fit["per_set"][j], atol=0.02)
