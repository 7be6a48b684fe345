"""On a model whose posterior is known, the filter's intervals hold the truth as often as they say.

The shipped filter with the linear-Gaussian model of ``tests/test_pf_matches_kalman.py`` (joints
0 and 1 random and measured) is a bootstrap filter of a model where the exact posterior is the
Kalman filter's Gaussian. Over many independent runs (a true trajectory drawn from the model,
filtered once each), the truth must fall inside the central 50% and 90% intervals of the cloud's
weighted quantiles (``quantile_levels``) and inside mean +- 2 sd at the nominal rates, within
sampling error. The measures are those the studies report (``experiments.common.calibration``).
"""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from estimation import ParticleFilterConfig, RestoringForce, run_particle_filter
from experiments.common import calibration as cal
from tests.test_pf_matches_kalman import (
    ACCEL_STD,
    DT,
    OBS_STD,
    PRIOR_STD,
    RANDOM,
    JointObservation,
    LinearGaussianModel,
    _per_joint,
    _transition,
)

N_RUNS, N_STEPS, N_PARTICLES = 400, 24, 1000
CHECK_STEPS = (3, 11, 23)  # steps pooled over the runs (8 steps apart: nearly independent)


def _simulate(rng, cfg):
    """``N_RUNS`` true trajectories of the model and their measurements: q (R, T, 10), z."""
    rest = cfg.restoring
    f, b = _transition(*(_per_joint(v) for v in (rest.stiffness, rest.damping,
                                                  rest.rest_posture)))
    prior_mean, prior_std = _per_joint(cfg.prior_mean), _per_joint(cfg.prior_std)
    qs = np.zeros((N_RUNS, N_STEPS, 10))
    zs = np.full((N_RUNS, N_STEPS, 10), np.nan)
    for r in range(N_RUNS):
        x = np.stack([prior_mean + prior_std * rng.normal(size=10), np.zeros(10)], 1)
        for t in range(N_STEPS):
            x = np.einsum("jab,jb->ja", f, x) + b
            x[:, 0] += _per_joint(cfg.q_std) * rng.normal(size=10)
            x[:, 1] += DT * _per_joint(cfg.accel_std) * rng.normal(size=10)
            qs[r, t] = x[:, 0]
            zs[r, t, RANDOM] = x[RANDOM, 0] + OBS_STD * rng.normal(size=int(RANDOM.sum()))
    return qs, zs


def test_intervals_cover_the_truth_at_their_nominal_rates(rng):
    spring = RestoringForce(rest_posture=np.full(10, 0.2), stiffness=3.0, damping=2.0)
    cfg = ParticleFilterConfig(
        n_particles=N_PARTICLES, accel_std=np.where(RANDOM, ACCEL_STD, 0.0),
        q_std=np.where(RANDOM, 0.02, 0.0), prior_std=np.where(RANDOM, PRIOR_STD, 0.0),
        restoring=spring, quantile_levels=cal.INTERVAL_LEVELS)
    qs, zs = _simulate(rng, cfg)
    model = LinearGaussianModel(obs_std=OBS_STD)
    dt = jnp.full((N_STEPS,), DT)

    @jax.jit
    def run(keys, z):
        def one(k, z1):
            return run_particle_filter(k, JointObservation(q=z1, dt=dt), config=cfg,
                                       model=model)[1]
        return jax.vmap(one)(keys, z)

    out = run(jax.random.split(jax.random.key(11), N_RUNS), jnp.asarray(zs))
    assert out.quantiles.shape == (N_RUNS, N_STEPS, 4, 10)
    steps = list(CHECK_STEPS)
    pick = lambda a: np.asarray(a)[:, steps][..., RANDOM].reshape(-1, int(RANDOM.sum()))
    truth, mean, std = pick(qs), pick(out.mean), pick(out.std)
    quant = np.asarray(out.quantiles)[:, steps][..., RANDOM].reshape(-1, 4, int(RANDOM.sum()))
    n = truth.size
    cov = cal.quantile_coverage(truth, quant)
    nominal = {"50%": 0.5, "90%": 0.9, "2sd": 0.9545, "1sd": 0.6827}
    got = {**{k: float(np.mean(v)) for k, v in cov.items()},
           "2sd": float(np.mean(cal.sd_coverage(truth, mean, std, 2.0))),
           "1sd": float(np.mean(cal.sd_coverage(truth, mean, std, 1.0)))}
    for name, p in nominal.items():
        # Binomial sampling error over n pairs (4 sd), plus 0.015 for the filter's own
        # Monte Carlo error (1,000 particles) and the correlation of a run's steps.
        tol = 4.0 * np.sqrt(p * (1.0 - p) / n) + 0.015
        assert abs(got[name] - p) < tol, (name, got[name], p, tol)
    # The same intervals shrunk to half their width cover clearly less: the check can fail.
    half = cal.sd_coverage(truth, mean, 0.5 * std, 2.0)
    assert float(np.mean(half)) < nominal["1sd"] + 0.03


def test_quantiles_are_none_by_default_and_the_levels_are_checked():
    cfg = ParticleFilterConfig(n_particles=16)
    assert cfg.quantile_levels == ()
    for bad in ((0.0, 0.5), (1.0,), (0.5, -0.1), (0.5, float("nan"))):
        try:
            dataclasses.replace(cfg, quantile_levels=bad)
        except ValueError as e:
            assert "quantile_levels" in str(e)
        else:
            raise AssertionError(f"quantile_levels={bad!r} was accepted")
    for bad in ([0.5], (True,), (0.5, "x")):  # not a tuple of numbers: ours, or beartype's
        try:
            dataclasses.replace(cfg, quantile_levels=bad)
        except (ValueError, TypeError) as e:
            assert "quantile_levels" in str(e)
        else:
            raise AssertionError(f"quantile_levels={bad!r} was accepted")
