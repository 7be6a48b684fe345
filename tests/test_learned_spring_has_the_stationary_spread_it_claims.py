"""The spring learned from motion: its stationary spread, against a simulation and a formula.

``stationary_std`` solves the Lyapunov equation of the filter's prediction step; the oracles
are (a) the same recursion simulated with NumPy over many independent chains and (b) the
continuous-time spread of a damped oscillator driven by white noise, ``a^2 dt / (2 c k)``,
which the discrete one approaches as ``dt`` shrinks. ``spring_for_spread`` inverts it.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import assert_close

from experiments.estimation_generalisation.rest_model import (
    _K_RANGE,
    learn_motion,
    spring_for_spread,
    stationary_std,
)

K = np.array([100.0, 100.0, 25.0, 4.0, 4.0, 4.0, 4.0, 2.0, 1.0, 1.0])
C = 2.0 * np.sqrt(K)


def test_stationary_spread_matches_the_prediction_steps_covariance_and_a_simulation(rng):
    dt, a, s = 0.01, 2.0, 0.005
    want = stationary_std(K, C, a, s, dt)
    # The covariance of x = [q - rest, qdot] carried through the step until it stops changing.
    p = np.zeros((10, 2, 2))
    a_mat = np.stack([np.array([[1.0, dt], [-dt * k, 1.0 - dt * c]])
                      for k, c in zip(K, C, strict=True)])
    noise = np.stack([np.diag([s**2, (dt * a) ** 2])] * 10)
    for _ in range(4000):
        p = a_mat @ p @ np.swapaxes(a_mat, 1, 2) + noise
    assert_close(np.sqrt(p[:, 0, 0]), want, atol=0.0, rtol=1e-8)
    # The step itself, simulated: 500 chains over 10 s (10 time constants of the softest
    # joint); the sd's sampling error is about 3.2%.
    q, v = np.zeros((500, 10)), np.zeros((500, 10))
    for _ in range(1000):
        q, v = (q + dt * v + s * rng.normal(size=q.shape),
                v - dt * (K * q + C * v) + dt * a * rng.normal(size=q.shape))
    assert_close(np.std(q, axis=0), want, atol=0.0, rtol=0.15)


def test_stationary_spread_tends_to_the_continuous_oscillators():
    dt, a = 1e-4, 2.0
    want = np.sqrt(a**2 * dt / (2 * C * K))  # qdot noise density a^2 dt per second
    assert_close(stationary_std(K, C, a, 0.0, dt), want, atol=0.0, rtol=0.01)


def test_spring_for_spread_inverts_it_and_caps_the_stiffness():
    dt, a, s = 0.01, 2.0, 0.005
    target = stationary_std(K, C, a, s, dt)
    assert_close(spring_for_spread(target, a, s, dt), K, atol=0.0, rtol=1e-6)
    tight = spring_for_spread(np.full(10, 1e-4), a, s, dt)  # below what q_std alone allows
    assert_close(tight, np.full(10, _K_RANGE[1]), atol=0.0)
    with pytest.raises(ValueError, match="looser"):
        spring_for_spread(np.full(10, 1e3), a, s, dt)
    with pytest.raises(ValueError, match="stiffness > 0"):
        stationary_std(0.0, 1.0, a, s, dt)


def test_learned_motion_leaves_each_trial_out(rng):
    fits = {f"T{k}": rng.normal(size=(20 + k, 10)) * (k + 1) for k in range(3)}
    every, loo = learn_motion(fits)
    assert_close(every.spread, np.std(np.concatenate(list(fits.values())), axis=0), atol=0.0)
    others = np.concatenate([fits["T1"], fits["T2"]])
    assert_close(loo["T0"].spread, np.std(others, axis=0), atol=0.0)
    assert_close(loo["T0"].rest_posture, np.median(others, axis=0), atol=0.0)
