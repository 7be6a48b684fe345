"""The generalisation study's motion sources: replayed reference postures and joint-space reaches.

Replay: the 100 Hz trajectory passes through every 25 Hz reference posture, and the robot's
observation at it is the hand pose forward kinematics gives on the new body (checked against
``kinematics.hand_pose`` per posture, and the twist against finite differences of the pose).
Reaches: inside the joint limits and the shoulder validity, the via postures' grips in the
workspace box, the velocities the derivative of the postures, and the same key the same trial
(the observations of a trial are the chain's, ``simulate_observations``, as in the replay).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from conftest import assert_close

from experiments.estimation_generalisation import reaches
from experiments.estimation_generalisation.replay import (
    UPSAMPLE,
    pad_observations,
    replay_observations,
    upsample,
)
from experiments.estimation_study.synthetic_motion import DT, N_STEPS
from kinematics import grip_position, hand_pose, is_valid, joint_limits, params_from_height


def _reference(rng, n=12):
    """A smooth 25 Hz posture trajectory inside the limits (a stand-in for a MoCap fit)."""
    t = np.arange(n)[:, None] * 0.04
    base = np.radians([5, -3, 4, 35, 15, 10, 80, 20, 5, 2])
    return base + np.radians(10.0) * np.sin(2.0 * t + rng.uniform(0, 6, 10))


def test_replay_passes_through_the_reference_and_shows_its_hand_pose(rng):
    q_ref = _reference(rng)
    q, qdot = upsample(q_ref)
    assert q.shape == qdot.shape == ((len(q_ref) - 1) * UPSAMPLE + 1, 10)
    assert_close(q[::UPSAMPLE], q_ref, atol=0.0)
    params = params_from_height(1.85)  # another body than the one the reference was fitted on
    obs = pad_observations(replay_observations(q, qdot, params))
    assert obs.position.shape == (N_STEPS, 3)
    for i, qi in enumerate(q_ref):
        p, r = hand_pose(jnp.asarray(qi), params)
        assert_close(obs.position[UPSAMPLE * i], p, atol=1e-12)
        assert_close(obs.rotation[UPSAMPLE * i], r, atol=1e-12)
    # The twist is the derivative of the replayed grip: central differences at 100 Hz.
    fd = (np.asarray(obs.position[2:len(q)]) - np.asarray(obs.position[:len(q) - 2])) / (2 * DT)
    assert_close(obs.linear_velocity[1:len(q) - 1], fd, atol=2e-3)
    assert np.all(np.isnan(np.asarray(obs.position[len(q):])))
    with pytest.raises(ValueError, match="q_ref"):
        upsample(q_ref[:1])


def test_reach_trials_stay_valid_and_are_reproducible_from_their_key():
    people = reaches.make_reachers(jax.random.key(3), n=3)
    again = reaches.make_reachers(jax.random.key(3), n=3)
    assert_close(np.stack([p.habit for p in people]), np.stack([p.habit for p in again]),
                 atol=0.0)
    person = people[0]
    params = person.params
    key = jax.random.key(7)
    q, qdot = reaches.joint_path(key, person)
    q2, qdot2 = reaches.joint_path(key, person)
    assert_close(q2, q, atol=0.0)
    assert_close(qdot2, qdot, atol=0.0)
    other, _ = reaches.joint_path(jax.random.key(8), person)
    assert np.max(np.abs(other - q)) > 0.1
    assert q.shape == qdot.shape == (N_STEPS, 10)
    lo, hi = (np.asarray(b) for b in joint_limits(params))
    assert np.all((q >= lo) & (q <= hi))
    valid = jax.jit(jax.vmap(is_valid, in_axes=(0, None)))(jnp.asarray(q), params)
    assert np.all(np.asarray(valid))
    # Static at the start, then moving: the velocities are the postures' derivative.
    hold = int(reaches.HOLD / DT)
    assert np.all(qdot[:hold] == 0.0) and np.ptp(q[:hold], axis=0).max() == 0.0
    assert_close(qdot[1:-1], (q[2:] - q[:-2]) / (2 * DT), atol=0.02)
    via = reaches.via_postures(jax.random.key(1), person, 5)
    grips = np.asarray(jax.jit(jax.vmap(grip_position, in_axes=(0, None)))(jnp.asarray(via),
                                                                           params))
    assert np.all((grips >= reaches.WORKSPACE[0]) & (grips <= reaches.WORKSPACE[1]))
    with pytest.raises(ValueError, match="n must be"):
        reaches.make_reachers(key, n=0)
