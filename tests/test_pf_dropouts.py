"""Missing observations (NaN rows, NaN components, bursts) and degenerate clouds never give NaN."""

import jax
import jax.numpy as jnp
import numpy as np

from estimation import (
    GripObservation,
    ParticleFilterConfig,
    run_particle_filter,
    simulate_observations,
)
from kinematics import default_params

N_PARTICLES, N_STEPS = 512, 60
Q = np.radians([4.0, -2.0, 3.0, 35.0, 10.0, 15.0, 75.0, 10.0, 5.0, 3.0])


def _observations(params):
    qs = jnp.tile(jnp.asarray(Q), (N_STEPS, 1))
    return simulate_observations(qs, jnp.zeros_like(qs), 0.01, params)


def _all_finite(out):
    return all(bool(jnp.all(jnp.isfinite(jnp.asarray(leaf, float))))
               for leaf in jax.tree.leaves(out))


def test_nan_rows_components_and_bursts_stay_finite():
    params = default_params()
    obs = _observations(params)
    pos = np.array(obs.position)
    vel = np.array(obs.linear_velocity)
    rot = np.array(obs.rotation)
    pos[5] = np.nan  # one missing position
    vel[10:14] = np.nan  # missing velocities only
    pos[20:40] = rot[20:40] = np.nan  # a burst of 0.2 s without pose
    vel[20:40] = np.nan
    omega = np.array(obs.angular_velocity)
    omega[20:40] = np.nan
    dropped = GripObservation(pos, rot, vel, omega, obs.dt)
    state, out = run_particle_filter(jax.random.key(1), dropped, params,
                                     ParticleFilterConfig(n_particles=N_PARTICLES))
    assert _all_finite(out) and _all_finite(state.q)
    # Without any observation the weights do not change: the ESS stays where it was.
    ess = np.asarray(out.ess)
    assert np.all(np.abs(np.diff(ess[21:40])) <= 1e-6 * N_PARTICLES)
    assert not bool(np.any(np.asarray(out.degenerate)))


def test_every_particle_invalid_is_flagged_not_nan():
    params = default_params()
    obs = _observations(params)
    # A tight prior at 170 degrees of abduction with 60 degrees of internal rotation keeps every
    # particle outside the shoulder validity (the joint stops keep them inside the box limits).
    bad = Q.copy()
    bad[4], bad[5] = np.radians(170.0), np.radians(60.0)
    cfg = ParticleFilterConfig(n_particles=N_PARTICLES, prior_mean=bad,
                               prior_std=np.full(10, 1e-3), accel_std=0.1, q_std=1e-4)
    state, out = run_particle_filter(jax.random.key(2), obs, params, cfg)
    assert _all_finite(out) and _all_finite(state.q)
    assert bool(np.all(np.asarray(out.degenerate)))


def test_observation_far_out_of_reach_stays_finite():
    params = default_params()
    obs = _observations(params)
    far = GripObservation(obs.position + 5.0, obs.rotation, obs.linear_velocity,
                          obs.angular_velocity, obs.dt)
    state, out = run_particle_filter(jax.random.key(3), far, params,
                                     ParticleFilterConfig(n_particles=N_PARTICLES))
    assert _all_finite(out) and _all_finite(state.q)
