"""Particle filter for the human posture from the interaction point's trajectory (paper, Sec. IV-B).

State per particle: ``[q, qdot]`` (10 + 10). Motion model: the paper's constant velocity with white
acceleration noise, optionally with a restoring force toward a rest posture (``RestoringForce``),
and joint stops at the limits. Observation: by default the grip pose and twist (the values of
``kinematics.hand_pose`` / ``hand_velocity``) with a Gaussian likelihood (``GripModel``), or any
model with the interface of ``ObservationModel``. Particles the model calls invalid
(outside the shoulder validity) get weight zero (the joint stops keep them inside the fixed
limits). Prior: a normal around ``prior_mean`` truncated to the joint limits, with zero velocity
(the person starts static). Systematic resampling when the ESS falls below a fraction of
``n_particles``.

Usage is a pair of pure functions, ``pf_init`` and ``pf_update``, and a ``lax.scan`` driver
``run_particle_filter`` over a whole trajectory; all three take the same step (``_cloud_step``),
which ``tests/test_pf_matches_kalman.py`` checks against a Kalman filter on a linear-Gaussian
model.

Speed (``benchmarks/bench_pf.py``): the public state is (n_particles, 10) per field, but a step
works on the cloud as one (20, n_particles) structure-of-arrays ``[q; qdot]`` (``_cloud_step``;
``run_particle_filter`` carries that layout through the scan). The grip likelihood is
``_cloud_model``'s one-pass model, the noise ``_random``'s fused Threefry sampler; both are
checked against their references in ``tests/test_pf_cloud_model_matches_kinematics.py``.
The model's dtype (that of ``params``) sets the filter's dtype; in float32 the chain's cos/sin
and the noise's erfinv are polynomials (``kinematics.grip_state``, ``_random``), XLA's CPU
versions being the slow part.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike
from jaxtyping import Array

from kinematics import N_JOINTS, HumanParams
from kinematics._checks import check_number

from . import _random
from ._lock_on import LockOn, check_lock_on, lock_on_moments
from ._mirror import check_side, mirror_observations, mirror_params, mirror_posture
from ._obs_model import GripModel, ObservationModel
from ._observation import (
    GripObservation,
    ObservationNoise,
    check_joint_fields,
    check_observation,
    resolve_params,
)
from ._restoring import RestoringForce
from ._smc import (
    ess_of_normalized,
    normalize_log_weights,
    resample_normalized,
    weighted_quantiles,
)
from ._spread import NullSpaceSpread, check_spread, floor_variance, spread_jitter
from ._xla import no_fusion_emitters

N_RISK_BINS = 7  # RULA grand scores 1..7
Observation = GripObservation | Any  # or the observation pytree of another model (with ``dt``)

# A generic seated working posture, from the RULA worksheet's lowest-scoring bands (McAtamney &
# Corlett 1993): trunk upright, upper arm 20 degrees forward, elbow 80 degrees (inside the
# 60-100 band), forearm and wrist neutral. A sensible ``prior_mean`` and rest posture for a
# person working at a table; the defaults stay the neutral posture 0 of the paper. Read-only:
# ``WORKING_POSTURE_FILTER`` holds this array.
WORKING_POSTURE = np.radians([0.0, 0.0, 0.0, 20.0, 0.0, 0.0, 80.0, 0.0, 0.0, 0.0])
WORKING_POSTURE.setflags(write=False)

_static = dict(static=True)


def _default_prior_std() -> np.ndarray:
    # Wide enough to reach a hand on a table from the neutral (arm hanging) posture: the arm
    # joints get 40-70 degrees, the trunk 10 degrees (people sit roughly upright).
    deg = [10, 10, 10, 45, 30, 40, 70, 40, 25, 15]
    return np.radians(np.asarray(deg, float))


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class ParticleFilterConfig:
    """Configuration of the posture particle filter.

    Static (changing them recompiles): ``n_particles``, ``risk_fn``, ``quantile_levels``, and
    whether ``spread`` and ``lock_on`` are set. Everything else is traced.

    Attributes:
        n_particles: number of particles (static).
        risk_fn: ``q (10,) -> int`` RULA grand score in 1..7, vmapped over the cloud for the
            risk histogram (static); None leaves the histogram at zero.
        accel_std: joint acceleration noise (rad/s^2), () or (10,).
        q_std: direct noise on ``q`` per step (rad), () or (10,). 0 is the paper's exact model;
            the default 0.005 rad (roughening) keeps a cloud that collapsed on a sharp first
            likelihood exploring: with ``q_std = 0`` a 512-particle cloud stayed 7 cm off a
            static target after 1 s, with 0.005 it was within 4 mm.
        noise: observation noise per component (the grip likelihood's weights; unused with
            another ``model``).
        resample_threshold: resample when ESS < resample_threshold * n_particles, ().
        prior_mean: mean of the prior posture (rad), (10,); default the neutral posture 0.
        prior_std: standard deviation of the prior posture before truncation (rad), (10,).
        restoring: the restoring force of the motion model, a damped spring toward its own
            ``rest_posture`` (independent of ``prior_mean``), ``qddot = -k (q - rest) - c qdot
            + a``. The default (zero stiffness) is the paper's constant-velocity model.
        lock_on: None (default) samples the prior around ``prior_mean``; a ``LockOn`` centres
            it instead on a bounded IK solve of the first observation's grip pose
            (``estimation._lock_on``; its pull weighted as ``restoring``'s stiffness, its
            spread along the directions the pose leaves free), with its own start posture,
            separate from ``restoring.rest_posture``. Needs the grip model and a first observation
            (``run_particle_filter`` and ``filter_init`` have one; ``pf_init`` does not).
        spread: None (default: the cloud's own spread is reported) or a ``NullSpaceSpread``:
            the reported posterior (``std``, ``quantiles``, ``risk_histogram``) has its spread
            along the directions the grip pose leaves free (the null space of the grip
            Jacobian; with ``n_free=10``, as shipped, along every direction) raised to at least
            the floor's ``std`` (``estimation._spread``): ``std`` gets the variance that adds,
            exactly; the quantiles and RULA distribution are those of the cloud jittered there
            toward the floor, drawn only when asked for (``risk_fn`` or ``quantile_levels``).
            The bootstrap cloud collapses along those directions; the floor makes the reported
            spread honest there. The mean, the MAP and the cloud the filter carries are
            unchanged. Needs the grip model.
        quantile_levels: levels in (0, 1) (static tuple) at which every step reports the
            weighted quantiles of each joint over the cloud (``ParticleFilterOutput.quantiles``,
            e.g. ``(0.05, 0.25, 0.75, 0.95)`` for the central 50% and 90% intervals); the
            default ``()`` reports none and costs nothing (the quantiles sort the cloud).

    Example:
        >>> import dataclasses
        >>> cfg = dataclasses.replace(WORKING_POSTURE_FILTER, n_particles=500)
        >>> cfg.accel_std, [round(float(k), 2) for k in cfg.restoring.stiffness[[0, 3, 9]]]
        (2.0, [100.0, 4.0, 1.76])
    """

    n_particles: int = dataclasses.field(default=2000, metadata=_static)
    risk_fn: Callable | None = dataclasses.field(default=None, metadata=_static)
    accel_std: ArrayLike = 3.0
    q_std: ArrayLike = 0.005
    noise: ObservationNoise = dataclasses.field(default_factory=ObservationNoise)
    resample_threshold: ArrayLike = 0.5
    prior_mean: ArrayLike = dataclasses.field(default_factory=lambda: np.zeros(N_JOINTS))
    prior_std: ArrayLike = dataclasses.field(default_factory=_default_prior_std)
    restoring: RestoringForce = dataclasses.field(default_factory=RestoringForce)
    lock_on: LockOn | None = None
    spread: NullSpaceSpread | None = None
    quantile_levels: tuple[float, ...] = dataclasses.field(default=(), metadata=_static)

    def __post_init__(self):
        # Numbers a user writes are checked here; JAX arrays (traced leaves, and the pytrees JAX
        # rebuilds) are left alone (``kinematics._checks``).
        owner = "ParticleFilterConfig"
        check_number(owner, "accel_std", self.accel_std, strict=False)
        check_number(owner, "q_std", self.q_std, strict=False)
        check_number(owner, "prior_std", self.prior_std, strict=False)
        check_number(owner, "resample_threshold", self.resample_threshold, strict=False, high=1.0)
        if isinstance(self.noise, ObservationNoise):
            for f in dataclasses.fields(ObservationNoise):
                check_number(f"{owner}.noise", f.name, getattr(self.noise, f.name),
                             allow_inf=True)
        levels = self.quantile_levels
        if not isinstance(levels, tuple) or not all(
                isinstance(v, float | int) and not isinstance(v, bool) and 0.0 < v < 1.0
                for v in levels):
            raise ValueError(f"{owner}.quantile_levels must be a tuple of numbers in (0, 1), "
                             f"got {levels!r}")


# The filter that ``python -m estimation`` runs: prior around ``WORKING_POSTURE``, acceleration
# noise 2 rad/s^2 and a critically damped spring toward the same posture, 4 /s^2 on shoulder and
# elbow, 25 times that on the trunk (seated people move it least) and 0.44 times on forearm and
# wrist. Chosen by ``python -m experiments.estimation_study --tune`` on the participants of seed 1
# (lowest median + upper quartile of the deviation; ``results/estimation_study/tuning.md``); the
# reported study uses other people. Change it with ``dataclasses.replace``.
#
# Its spread floor (``NullSpaceSpread``, the reported posterior only: the estimate is the same
# without it) was fitted by ``python -m experiments.estimation_study --calibration-fit``
# (``results/estimation_study/calibration_fit.md``) on four synthetic cohorts of 8 people (the
# tuning participants and three cohorts made for the fit alone; no reported cohort): one run of
# this filter and of the same toward the learned rest posture per cohort, recording the cloud's
# covariance, then the per-joint std whose 2-sd coverage, averaged over the eight cohort-filter
# sets, is 93.5% on every joint, searched for offline (``experiments.common.floor_fit``),
# rounded to 0.1 degree. Over every direction (``n_free=10``): along the grip pose's 4 free
# directions alone the arm's floor leaked onto the trunk (96-98% at any trunk std). The single
# cohorts still range over about 15 points per joint (81-98% on shoulder flexion): a fixed
# floor is a population's, and 8 people are a small sample of it.
WORKING_POSTURE_FILTER = ParticleFilterConfig(
    accel_std=2.0, prior_mean=WORKING_POSTURE,
    restoring=RestoringForce.from_groups(trunk=4.0 * 25.0, arm=4.0, pronation=4.0 * 0.44,
                                         wrist=4.0 * 0.44, rest_posture=WORKING_POSTURE),
    spread=NullSpaceSpread(std=np.radians([4.8, 5.0, 6.1, 5.8, 7.4, 10.8, 9.5, 9.4, 8.9, 7.8]),
                           n_free=10))
for _leaf in jax.tree.leaves(WORKING_POSTURE_FILTER):
    if isinstance(_leaf, np.ndarray):
        _leaf.setflags(write=False)  # a shared constant: no one may change it in place
del _leaf


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class ParticleState:
    """The particle cloud.

    Attributes:
        q: joint angles (rad), (n_particles, 10).
        qdot: joint velocities (rad/s), (n_particles, 10).
        log_weights: normalised log-weights, (n_particles,).
    """

    q: ArrayLike
    qdot: ArrayLike
    log_weights: ArrayLike


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class ParticleFilterOutput:
    """Posterior summary of one step; under ``run_particle_filter`` every field gets (n_steps, ...).

    Attributes:
        mean: weighted mean posture (rad), (10,).
        mean_qdot: weighted mean joint velocity (rad/s), (10,).
        map: the highest-weighted particle's posture (the cloud's MAP estimate) (rad), (10,).
        std: standard deviation per joint of the reported posterior (rad), (10,): the
            weighted cloud's, with ``config.spread`` with the variance the spread floor adds
            (exactly, ``estimation._spread``). Without the floor it is not a calibrated bound:
            the cloud collapses along the directions the hand pose leaves open, and in the
            synthetic study the truth was within 2 std of the mean for 7% (12-16% with the
            restoring force) of frame-joint pairs.
        ess: effective sample size before resampling, in [1, n_particles], ().
        risk_histogram: posterior probability of RULA grand score 1..7 (of the reported
            posterior), (7,); zeros without ``risk_fn``.
        quantiles: quantiles of each joint over the reported posterior (the weighted cloud,
            or with the spread floor the cloud carried on, jittered toward the floor) at
            ``config.quantile_levels`` (rad), (n_levels, 10); (0, 10) without levels.
        resampled: whether the cloud was resampled after this step, () bool.
        degenerate: every predicted particle had weight zero, the step was skipped, () bool.
        log_evidence: log p(z_t | z_1:t-1) up to the likelihood's constant, ().
    """

    mean: ArrayLike
    mean_qdot: ArrayLike
    map: ArrayLike
    std: ArrayLike
    ess: ArrayLike
    risk_histogram: ArrayLike
    quantiles: ArrayLike
    resampled: ArrayLike
    degenerate: ArrayLike
    log_evidence: ArrayLike


def _check_config(config: ParticleFilterConfig) -> None:
    if not isinstance(config, ParticleFilterConfig):
        raise TypeError(f"config must be a ParticleFilterConfig, got {type(config).__name__}")
    if not isinstance(config.n_particles, int) or config.n_particles < 1:
        raise ValueError(f"config.n_particles must be a positive int, got {config.n_particles!r}")
    if config.risk_fn is not None and not callable(config.risk_fn):
        raise ValueError("config.risk_fn must be a callable q -> int or None")
    check_joint_fields(config, postures=("prior_mean", "prior_std"),
                       per_joint=("accel_std", "q_std"))
    if not isinstance(config.restoring, RestoringForce):
        raise TypeError(f"config.restoring must be a RestoringForce, "
                        f"got {type(config.restoring).__name__}")
    check_joint_fields(config.restoring, postures=("rest_posture",),
                       per_joint=("stiffness", "damping"), prefix="config.restoring")
    if config.lock_on is not None:
        check_lock_on(config.lock_on)
    if config.spread is not None:
        check_spread(config.spread)


def _setup(params, config, model):
    """The checked config and the observation model (``GripModel`` of ``params`` by default)."""
    config = ParticleFilterConfig() if config is None else config
    _check_config(config)
    if model is None:
        return config, GripModel(params, config.noise)
    if params is not None:
        raise ValueError("pass params (for the default grip model) or model, not both")
    if not isinstance(model, ObservationModel):
        raise TypeError(f"model must have joint_limits(), is_valid(q) and "
                        f"log_likelihood(q, qdot, obs), got {type(model).__name__}")
    _check_spread_use(config, model)
    return config, model


def _check_obs(obs, *, batched: bool) -> None:
    """Shape checks (trace time): every field of a ``GripObservation``, else ``obs.dt``."""
    if isinstance(obs, GripObservation):
        check_observation(obs, batched=batched)
        return
    if not hasattr(obs, "dt"):
        raise ValueError(f"obs must have a dt field (s), got {type(obs).__name__}")
    shape = np.shape(obs.dt)
    if len(shape) != int(batched):
        want = "(n_steps,)" if batched else "()"
        raise ValueError(f"obs.dt must have shape {want}, got {shape}")


def pf_init(
    key: Array,
    params: HumanParams | None = None,
    config: ParticleFilterConfig | None = None,
    *,
    model: ObservationModel | None = None,
) -> ParticleState:
    """Sample the prior cloud: truncated normal posture around ``prior_mean``, zero velocity.

    Each joint is drawn from its normal truncated to the fixed joint limits; draws the model
    calls invalid (the posture-dependent shoulder validity) get weight zero. If every draw is
    (a prior far inside the invalid set), the weights are uniform and the first updates are
    flagged ``degenerate`` until the cloud reaches the valid set.

    Args:
        key: PRNG key.
        params: the human model; None is the default person. Its dtype sets the filter's.
        config: filter configuration; None is ``ParticleFilterConfig()``.
        model: an observation model instead of the grip model of ``params``
            (``ObservationModel``: joint limits, validity, log-likelihood).

    Returns:
        A ``ParticleState`` with (n_particles, 10) postures and normalised log-weights.

    Example:
        >>> import jax
        >>> s = pf_init(jax.random.key(0), None, ParticleFilterConfig(n_particles=64))
        >>> s.q.shape
        (64, 10)
    """
    config, model = _setup(params, config, model)
    _check_lock_on_use(config, model, None)
    return _init(key, model, config)


def _check_spread_use(config, model) -> None:
    """The spread floor needs the grip model (its free directions are the grip Jacobian's)."""
    if config.spread is not None and not isinstance(model, GripModel):
        raise ValueError(f"config.spread needs the grip model (params), not a "
                         f"{type(model).__name__}")


def _init(key, model, config, moments=None) -> ParticleState:
    """The prior cloud; ``moments`` (mean (10,), scale (10, 10)) replace the config's normal
    (lock-on): a correlated normal ``mean + scale @ z``, clipped to the joint limits."""
    lo, hi = model.joint_limits()
    dtype = lo.dtype
    n = config.n_particles
    shape = (n, N_JOINTS)
    if moments is None:
        mean = jnp.asarray(config.prior_mean, dtype)
        std = jnp.asarray(config.prior_std, dtype)
        # Standardised bounds; a bound more than 8 sigma away is effectively untruncated.
        a = jnp.clip((lo - mean) / std, -8.0, 8.0)
        b = jnp.clip((hi - mean) / std, -8.0, 8.0)
        z = jax.random.truncated_normal(key, jnp.broadcast_to(a, shape),
                                        jnp.broadcast_to(b, shape), shape, dtype)
        q = mean[None] + std[None] * z
    else:
        # Correlated (``_lock_on``): no per-joint truncation; a draw past a limit is clipped.
        mean, scale = (jnp.asarray(m).astype(dtype) for m in moments)
        q = mean[None] + jax.random.normal(key, shape, dtype) @ scale.T
    q = jnp.clip(q, lo[None], hi[None])
    ok = model.is_valid(q.T)
    lw, _ = normalize_log_weights(jnp.where(ok, jnp.zeros((n,), dtype), -jnp.inf))
    return ParticleState(q=q, qdot=jnp.zeros_like(q), log_weights=lw)


def _check_lock_on_use(config, model, first_obs) -> None:
    """The lock-on needs the grip model (its IK is of the human chain) and a first sample."""
    if config.lock_on is None:
        return
    if not isinstance(model, GripModel):
        raise ValueError(f"config.lock_on needs the grip model (params), not a "
                         f"{type(model).__name__}")
    if first_obs is None:
        raise ValueError("config.lock_on needs the first observation: use filter_init(key, "
                         "first_observation, ...) or run_particle_filter, or set lock_on=None")
    _check_obs(first_obs, batched=False)


def _moments(x, w):
    """The weighted mean of each row of the cloud ``x = [q; qdot]`` and the variance of the
    postures' rows (the velocities' is not reported)."""
    mean = x @ w
    return mean, (x[:N_JOINTS] - mean[:N_JOINTS, None]) ** 2 @ w


def _sqrt0(var):
    """``sqrt`` of a variance, 0 where it is not positive (and a finite gradient there)."""
    pos = var > 0
    return jnp.where(pos, jnp.sqrt(jnp.where(pos, var, jnp.ones_like(var))), jnp.zeros_like(var))


def _summary(x, log_weights, ess, resampled, degenerate, log_evidence, risk_fn, levels=(),
             report=None, added=None, moments=None):
    """The posterior summary of the weighted cloud ``x`` (20, n_particles). With the spread
    floor, ``added`` (10,) is what it adds to each joint's variance (``floor_variance``) and
    ``report`` (postures (10, n_particles), log-weights), where the quantiles or the RULA
    distribution need one, its jittered cloud: those are that cloud's. ``moments``: ``x``'s
    ``_moments`` (mean, variance) if the caller has them."""
    w = jnp.exp(log_weights)
    mean, var = _moments(x, w) if moments is None else moments
    std = _sqrt0(var if added is None else var + added)
    q = x[:N_JOINTS]
    q_rep, lw_rep = (q, log_weights) if report is None else report
    w_rep = jnp.exp(lw_rep)
    if risk_fn is None:
        hist = jnp.zeros((N_RISK_BINS,), x.dtype)
    else:
        scores = jax.vmap(risk_fn, in_axes=1)(q_rep)
        onehot = jax.nn.one_hot(jnp.asarray(scores) - 1, N_RISK_BINS, dtype=x.dtype)
        hist = w_rep @ onehot
    if levels:
        quantiles = weighted_quantiles(q_rep, lw_rep, levels)
    else:
        quantiles = jnp.zeros((0, N_JOINTS), x.dtype)
    return ParticleFilterOutput(
        mean=mean[:N_JOINTS], mean_qdot=mean[N_JOINTS:], map=q[:, jnp.argmax(log_weights)],
        std=std, ess=ess, risk_histogram=hist, quantiles=quantiles,
        resampled=resampled,
        degenerate=degenerate, log_evidence=log_evidence,
    )


def _cloud_step(key, x, log_weights, obs, model, config):
    """One SIR step on the structure-of-arrays cloud ``x = [q; qdot]``, (20, n_particles).

    Predict (the paper's constant velocity, ``q' = q + dt qdot + q_std eps_q``, ``qdot' = qdot
    + dt accel_std eps_a``, plus the restoring force, then the joint stops), weight by the
    model's log-likelihood (invalid particles or a NaN likelihood -> weight zero), skip the step
    if every weight is zero, resample systematically when the ESS is low. With infinite limits,
    every particle valid and a linear-Gaussian likelihood this is a bootstrap filter of a linear
    Gaussian model: its mean and spread converge to the Kalman filter's.
    """
    dtype = x.dtype
    n = log_weights.shape[0]
    k_pred, k_res = jax.random.split(key)
    # Both noises from one draw: row 0 the accelerations, row 1 the direct posture noise.
    eps = _random.normal(k_pred, (2, N_JOINTS, n), dtype)
    per_joint = lambda v: jnp.broadcast_to(jnp.asarray(v, dtype), (N_JOINTS,))[:, None]
    dt = jnp.asarray(obs.dt, dtype)
    q, qdot = x[:N_JOINTS], x[N_JOINTS:]
    # Materialise the noisy constant-velocity prediction: otherwise XLA fuses the noise (hash,
    # erfinv) into each of its many consumers and evaluates it again in each (the step was 2.5x
    # slower; adding the terms below inside this expression made it 2x slower again).
    pred = jax.lax.optimization_barrier(jnp.concatenate(
        [q + dt * qdot + per_joint(config.q_std) * eps[1],
         qdot + dt * per_joint(config.accel_std) * eps[0]]))
    # The restoring force, then the joint stops: a particle driven past a joint limit stops there
    # (its velocity on that joint is lost) instead of leaving the feasible set. Without the stops
    # a collapsed cloud moving with one velocity crossed a limit as a whole, every particle got
    # weight zero and the filter skipped every later step.
    spring = config.restoring
    rest = jnp.asarray(spring.rest_posture, dtype)[:, None]
    q_free = pred[:N_JOINTS]
    qdot_free = pred[N_JOINTS:] - dt * (per_joint(spring.stiffness) * (q - rest)
                                        + per_joint(spring.damping) * qdot)
    lo, hi = model.joint_limits()
    lo, hi = lo.astype(dtype)[:, None], hi.astype(dtype)[:, None]
    stopped = (q_free < lo) | (q_free > hi)
    pred = jax.lax.optimization_barrier(jnp.concatenate(
        [jnp.clip(q_free, lo, hi), jnp.where(stopped, jnp.zeros_like(qdot_free), qdot_free)]))
    q_pred, qdot_pred = pred[:N_JOINTS], pred[N_JOINTS:]
    loglik = model.log_likelihood(q_pred, qdot_pred, obs)
    loglik = jnp.where(model.is_valid(q_pred) & ~jnp.isnan(loglik), loglik, -jnp.inf)
    # Materialise the (n,) log-likelihood before the reductions below. Fused into a reduction
    # (or a concatenation) XLA's CPU backend re-evaluates the long elementwise chain in a slow
    # loop: the likelihood alone took 3.7 ms instead of 0.18 ms at 5,000 particles.
    loglik = jax.lax.optimization_barrier(loglik)
    new_lw, log_evidence = normalize_log_weights(log_weights + loglik)
    degenerate = ~jnp.isfinite(log_evidence)
    # A skipped step keeps the postures and stops the cloud: carrying on with the velocities that
    # led every particle out of the feasible set would only repeat the failure.
    still = jnp.concatenate([x[:N_JOINTS], jnp.zeros_like(x[N_JOINTS:])])
    pred = jnp.where(degenerate, still, pred)
    new_lw = jnp.where(degenerate, log_weights, new_lw)
    log_evidence = jnp.where(degenerate, jnp.zeros_like(log_evidence), log_evidence)
    # The ESS and the resampling both renormalise the weights: once, shared (the same numbers
    # as ``effective_sample_size`` and ``systematic_resample`` of ``new_lw``).
    renormed = normalize_log_weights(new_lw)[0]
    ess = ess_of_normalized(renormed)
    do_resample = ess < jnp.asarray(config.resample_threshold, ess.dtype) * n

    def resample(args):
        cloud, lw = args
        # Ancestors are in [0, n) and non-decreasing: "clip" never clips, and the gather ran at
        # 0.6x the time of ``cloud[:, idx]``'s (which fills out-of-bounds columns).
        idx = resample_normalized(k_res, renormed)
        return (jnp.take(cloud, idx, axis=1, mode="clip", indices_are_sorted=True),
                jnp.full_like(lw, -jnp.log(jnp.asarray(n, lw.dtype))))

    out_x, out_lw = jax.lax.cond(do_resample, resample, lambda a: a, (pred, new_lw))
    report = added = moments = None
    if config.spread is not None:
        # The reported posterior (``_spread``): the spread floor along the free directions adds
        # to the variance exactly; the quantiles and the RULA distribution, where asked for,
        # are those of the carried cloud jittered toward the floor, with its own key (so the
        # filter draws what it drew without it). The estimate and the carried cloud are untouched.
        moments = mean, var = _moments(pred, jnp.exp(new_lw))  # the summary's (one pass)
        added, basis, target = floor_variance(pred[:N_JOINTS], new_lw, mean[:N_JOINTS],
                                              model._params, model.noise, config.spread,
                                              var=var)
        if config.risk_fn is not None or config.quantile_levels:
            jittered = spread_jitter(jax.random.fold_in(k_pred, 1), out_x[:N_JOINTS], out_lw,
                                     basis, target)
            report = (jittered, out_lw)
    out = _summary(pred, new_lw, ess, do_resample, degenerate, log_evidence, config.risk_fn,
                   config.quantile_levels, report, added, moments)
    return out_x, out_lw, out


def pf_update(
    key: Array,
    state: ParticleState,
    obs: Observation,
    params: HumanParams | None = None,
    config: ParticleFilterConfig | None = None,
    *,
    model: ObservationModel | None = None,
) -> tuple[ParticleState, ParticleFilterOutput]:
    """Advance the cloud by one observation: predict by ``obs.dt``, weight, maybe resample.

    A component of ``obs`` that is NaN is not used; if all are NaN the step only predicts.

    Args:
        key: PRNG key.
        state: the cloud at the previous step.
        obs: one ``GripObservation`` (unbatched: position (3,), rotation (3, 3), ...), or one
            observation of ``model``.
        params: the human model; None is the default person.
        config: filter configuration; None is ``ParticleFilterConfig()``.
        model: an observation model instead of the grip model of ``params`` (see ``pf_init``).

    Returns:
        ``(state, output)``: the new cloud and the posterior summary of this step.

    Example:
        >>> import jax, jax.numpy as jnp
        >>> from estimation import simulate_observations
        >>> cfg = ParticleFilterConfig(n_particles=64)
        >>> obs = simulate_observations(jnp.zeros((1, 10)), jnp.zeros((1, 10)), 0.01)
        >>> s = pf_init(jax.random.key(0), None, cfg)
        >>> s, out = pf_update(jax.random.key(1), s, jax.tree.map(lambda x: x[0], obs), None, cfg)
        >>> out.mean.shape, bool(1 <= out.ess <= 64)
        ((10,), True)
    """
    config, model = _setup(params, config, model)
    _check_obs(obs, batched=False)
    x = jnp.concatenate([jnp.asarray(state.q), jnp.asarray(state.qdot)], axis=1).T
    x, lw, out = _cloud_step(key, x, jnp.asarray(state.log_weights), obs, model, config)
    return ParticleState(q=x[:N_JOINTS].T, qdot=x[N_JOINTS:].T, log_weights=lw), out


@jax.tree_util.register_dataclass
@dataclasses.dataclass(frozen=True)
class FilterState:
    """The filter between two observations: what ``filter_step`` carries (and the scan of
    ``run_particle_filter``).

    Attributes:
        cloud: the particles as one structure-of-arrays block ``[q; qdot]`` (rad, rad/s),
            (20, n_particles).
        log_weights: normalised log-weights, (n_particles,).
        key: the key schedule's base: step ``t`` (counted from 0) uses
            ``jax.random.fold_in(key, t)``, a typed key ().
        step: the number of observations filtered so far, () int32.
    """

    cloud: ArrayLike
    log_weights: ArrayLike
    key: ArrayLike
    step: ArrayLike

    @property
    def particles(self) -> ParticleState:
        """The cloud as a ``ParticleState`` ((n_particles, 10) per field)."""
        x = jnp.asarray(self.cloud)
        return ParticleState(q=x[:N_JOINTS].T, qdot=x[N_JOINTS:].T,
                             log_weights=self.log_weights)


# The lock-on's IK compiles 3.7 times faster without XLA's CPU fusion emitters (docs/design.md
# section 9), an option of a whole program: so it is a program of its own, not part of the
# filter's.
_lock_on_moments = jax.jit(lock_on_moments, compiler_options=no_fusion_emitters())


def _filter_keys(key, config):
    """``(prior key, lock-on IK key or None, schedule base)`` from the filter's key."""
    k0, k1 = jax.random.split(key)
    if config.lock_on is None:
        return k0, None, k1
    k0, k_ik = jax.random.split(k0)
    return k0, k_ik, k1


def _prior_moments(k_ik, model, config, first_obs):
    """The lock-on prior's (mean, std), or None without a lock-on."""
    if config.lock_on is None:
        return None
    args = (k_ik, first_obs, model._params, model.noise, config.lock_on, config.restoring)
    # Compiler options belong to a top-level program only: inside a caller's jit (a closed
    # loop that filters as it goes) the IK is traced into that program instead.
    traced = any(isinstance(x, jax.core.Tracer) for x in jax.tree.leaves(args))
    return (lock_on_moments if traced else _lock_on_moments)(*args)


def _initial_state(k0, k1, moments, model, config) -> FilterState:
    """The prior cloud of key ``k0`` (and lock-on ``moments``), schedule base ``k1``."""
    state = _init(k0, model, config, moments)
    x0 = jnp.concatenate([state.q, state.qdot], axis=1).T
    return FilterState(cloud=x0, log_weights=state.log_weights, key=k1,
                       step=jnp.zeros((), jnp.int32))


def _filter_init(key, model, config, first_obs) -> FilterState:
    k0, k_ik, k1 = _filter_keys(key, config)
    return _initial_state(k0, k1, _prior_moments(k_ik, model, config, first_obs), model, config)


def _filter_step(state: FilterState, obs, model, config):
    k = jax.random.fold_in(state.key, state.step)
    x, lw, out = _cloud_step(k, state.cloud, state.log_weights, obs, model, config)
    return FilterState(cloud=x, log_weights=lw, key=state.key, step=state.step + 1), out


def filter_init(
    key: Array,
    first_observation: Observation | None = None,
    params: HumanParams | None = None,
    config: ParticleFilterConfig | None = None,
    *,
    model: ObservationModel | None = None,
) -> FilterState:
    """The filter before its first observation: the prior cloud and the key schedule.

    With ``filter_step`` this is the pure ``init``/``step`` pair that ``run_particle_filter``
    scans and ``StreamingEstimator`` calls one sample at a time; both give the same results for
    the same key and observations. ``key`` is split once: the first half samples the prior
    (``pf_init``'s draw), the second is the schedule's base (``FilterState.key``).

    Args:
        key: PRNG key.
        first_observation: the first observation (unbatched); needed only with
            ``config.lock_on`` (the cloud starts at its IK solution), ignored otherwise.
        params: the human model; None is the default person.
        config: filter configuration; None is ``ParticleFilterConfig()``.
        model: an observation model instead of the grip model of ``params``.

    Returns:
        A ``FilterState`` with ``step`` 0.

    Example:
        >>> import jax
        >>> s = filter_init(jax.random.key(0), config=ParticleFilterConfig(n_particles=64))
        >>> s.cloud.shape, int(s.step)
        ((20, 64), 0)
    """
    config, model = _setup(params, config, model)
    _check_lock_on_use(config, model, first_observation)
    return _filter_init(key, model, config, first_observation)


def filter_step(
    state: FilterState,
    obs: Observation,
    params: HumanParams | None = None,
    config: ParticleFilterConfig | None = None,
    *,
    model: ObservationModel | None = None,
) -> tuple[FilterState, ParticleFilterOutput]:
    """Filter one observation: predict by ``obs.dt``, weight, maybe resample (``pf_update``
    with the key of the schedule, ``fold_in(state.key, state.step)``).

    A component of ``obs`` that is NaN is not used; if all are NaN the step only predicts.

    Args:
        state: the filter after the previous observation (``filter_init`` for the first).
        obs: one unbatched observation (``dt`` the time since the previous one, s).
        params, config, model: as for ``filter_init`` (the same values).

    Returns:
        ``(state, output)``: the filter after ``obs`` and the posterior summary of this step.

    Example:
        >>> import jax, jax.numpy as jnp
        >>> from estimation import simulate_observations
        >>> cfg = ParticleFilterConfig(n_particles=64)
        >>> obs = simulate_observations(jnp.zeros((1, 10)), jnp.zeros((1, 10)), 0.01)
        >>> s = filter_init(jax.random.key(0), config=cfg)
        >>> s, out = filter_step(s, jax.tree.map(lambda x: x[0], obs), None, cfg)
        >>> int(s.step), out.mean.shape
        (1, (10,))
    """
    config, model = _setup(params, config, model)
    _check_obs(obs, batched=False)
    return _filter_step(state, obs, model, config)


def run_particle_filter(
    key: Array,
    observations: Observation,
    params: HumanParams | None = None,
    config: ParticleFilterConfig | None = None,
    *,
    model: ObservationModel | None = None,
    side: str = "right",
) -> tuple[ParticleState, ParticleFilterOutput]:
    """Filter a whole trajectory with ``lax.scan`` (jit-compiled; one compile per static config).

    ``filter_init`` then ``filter_step`` per observation, in one jit-compiled program (and,
    with ``config.lock_on``, the IK of the first observation in a program before it) (the prior of
    ``pf_init`` and the update of ``pf_update``, with the key schedule of ``FilterState``).

    Args:
        key: PRNG key.
        observations: a batched ``GripObservation`` with leading axis n_steps (or ``model``'s
            observations, stacked on axis 0, with ``dt`` (n_steps,)).
        params: the human model; None is the default person.
        config: filter configuration (``n_particles``, ``risk_fn`` static; the rest traced);
            None is ``ParticleFilterConfig()``.
        model: an observation model instead of the grip model of ``params``: a pytree with
            ``joint_limits()``, ``is_valid(q)`` and ``log_likelihood(q, qdot, obs)`` on
            (10, n_particles) clouds (``ObservationModel``); its class is static,
            its numbers traced.
        side: ``"right"`` (default) or ``"left"`` (static): the arm that holds the interaction
            point. A left arm is filtered as the mirror image (``estimation._mirror``: the
            observations and the person's base pose reflected across ``y = 0``), and the
            postures are mapped back (trunk lateral bend and axial rotation change sign). The
            config's postures (``prior_mean``, rest and lock-on postures) are those of the
            mirror image. Only with the grip model.

    Returns:
        ``(final_state, outputs)``; every field of ``outputs`` has leading axis n_steps.

    Example:
        >>> import jax, jax.numpy as jnp
        >>> from estimation import simulate_observations
        >>> obs = simulate_observations(jnp.zeros((5, 10)), jnp.zeros((5, 10)), 0.01)
        >>> _, out = run_particle_filter(jax.random.key(0), obs,
        ...                              config=ParticleFilterConfig(n_particles=64))
        >>> out.mean.shape
        (5, 10)
    """
    check_side(side)
    if side == "left":
        _check_mirror_levels(config)
        if model is not None:
            raise ValueError("side='left' mirrors the grip model; pass params, not model")
        _check_obs(observations, batched=True)
        params = mirror_params(resolve_params(params))
        observations = mirror_observations(observations)
    config, model = _setup(params, config, model)
    _check_obs(observations, batched=True)
    first = jax.tree.map(lambda a: a[0], observations) if config.lock_on is not None else None
    _check_lock_on_use(config, model, first)
    k0, k_ik, k1 = _filter_keys(key, config)
    moments = _prior_moments(k_ik, model, config, first)
    final, outputs = _run(k0, k1, moments, observations, model, config)
    if side == "left":
        final = dataclasses.replace(final, q=mirror_posture(final.q),
                                    qdot=mirror_posture(final.qdot))
        outputs = dataclasses.replace(outputs, mean=mirror_posture(outputs.mean),
                                      mean_qdot=mirror_posture(outputs.mean_qdot),
                                      map=mirror_posture(outputs.map),
                                      quantiles=_mirror_quantiles(outputs.quantiles))
    return final, outputs


def _check_mirror_levels(config) -> None:
    """A mirrored joint's quantile at level p is minus the mirror image's at 1 - p: the levels
    must be symmetric about 1/2 for ``side="left"``."""
    levels = () if config is None else config.quantile_levels
    if not np.allclose(levels, [1.0 - v for v in reversed(levels)], rtol=0.0, atol=1e-12):
        raise ValueError(f"side='left' needs config.quantile_levels symmetric about 0.5 "
                         f"(p and 1 - p), got {levels!r}")


def _mirror_quantiles(quantiles):
    """Quantiles (n_steps, n_levels, 10) of the mirror image, levels symmetric: the joints that
    change sign take minus the opposite level's quantile, the others keep theirs."""
    flipped = mirror_posture(quantiles[:, ::-1, :])
    keep = mirror_posture(jnp.ones((N_JOINTS,))) > 0
    return jnp.where(keep, quantiles, flipped)


@jax.jit
def _run(k0, k1, moments, observations, model, config):
    """The filter's program: the prior cloud, then ``_filter_step`` scanned over the steps."""
    state = _initial_state(k0, k1, moments, model, config)

    def step(carry, obs):
        return _filter_step(carry, obs, model, config)

    state, outputs = jax.lax.scan(step, state, observations)
    return state.particles, outputs


# The no-recompilation checks ask the compiled program: the public function is its Python front
# (side, lock-on), the scan is ``_run``.
run_particle_filter._cache_size = _run._cache_size
