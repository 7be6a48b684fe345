"""``teleop.simulate`` (and its compiled forms) refuse a concrete start posture that is not
finite and an acceptance outside [0, 1], naming the argument, before anything is traced; a
traced value (under ``vmap``) is not checked there."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import estimation as E
import kinematics as K
import teleop as T

Q0 = np.asarray(E.WORKING_POSTURE, float)
TASK = T.reach_place_task()
FOLLOWER = T.ideal_follower(T.FOLLOWER_HOME_POSITION, T.FOLLOWER_HOME_ROTATION)
CONFIG = T.LoopConfig(n_plans=1, posture="true")
PARAMS = K.default_params()


def _with(index, value):
    q = Q0.copy()
    q[index] = value
    return q


@pytest.mark.parametrize("fn", [T.simulate, T.simulate_jit])
@pytest.mark.parametrize("q0", [_with(3, np.nan), _with(0, np.inf), jnp.asarray(_with(9, -np.inf))])
def test_a_non_finite_start_posture_is_named(fn, q0):
    with pytest.raises(ValueError, match="q0 must be finite"):
        fn(jax.random.key(0), q0, PARAMS, TASK, 0.0, FOLLOWER, CONFIG)


@pytest.mark.parametrize("fn", [T.simulate, T.simulate_jit])
@pytest.mark.parametrize("alpha", [np.nan, -0.1, 1.5, np.inf, jnp.asarray(2.0)])
def test_an_acceptance_outside_0_1_is_named(fn, alpha):
    with pytest.raises(ValueError, match="alpha must be a finite number in"):
        fn(jax.random.key(0), Q0, PARAMS, TASK, alpha, FOLLOWER, CONFIG)


def test_the_batch_names_the_bad_row():
    keys = jax.random.split(jax.random.key(0), 2)
    q0 = np.stack([Q0, _with(6, np.nan)])
    params, batch = jax.tree.map(lambda x: jnp.stack([jnp.asarray(x)] * 2), (PARAMS, TASK))
    with pytest.raises(ValueError, match=r"q0 must be finite, got nan at index \[1, 6\]"):
        T.simulate_batch(keys, q0, params, batch, jnp.zeros(2), FOLLOWER, CONFIG)
    with pytest.raises(ValueError, match="alpha"):
        T.simulate_batch(keys, np.stack([Q0, Q0]), params, batch, np.array([0.5, 1.01]),
                         FOLLOWER, CONFIG)


def test_traced_values_are_not_checked_at_trace_time():
    # Under vmap the start and the acceptance are tracers: the check leaves them alone, so the
    # program traces (lowering only: nothing is compiled or run).
    fn = jax.vmap(lambda q, a: T.simulate(jax.random.key(0), q, PARAMS, TASK, a, FOLLOWER,
                                          CONFIG).q)
    lowered = jax.jit(fn).lower(jnp.stack([jnp.asarray(Q0)] * 2), jnp.array([0.0, 0.5]))
    assert lowered is not None
