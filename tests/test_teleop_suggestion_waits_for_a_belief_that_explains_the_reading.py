"""With the estimate in the loop, a suggestion is shown only while the filter's belief explains
the leader's reading (``LoopConfig.belief_tolerance``): a suggestion built on a posture the
person is not in pulled them toward it, against the goal (the two-blocks task's stalls in
``results/teleop_study``).

The filter here cannot move: its cloud starts (no lock-on, a vanishing prior spread) and stays
(no noise, the restoring force at rest) on the working posture, so the belief is known exactly
and the loop's rule can be checked against an oracle written out from the grip's pose. The
leader reads without noise, so the reading is the grip's pose.
"""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from teleop_loop_cases import FOLLOWER, PARAMS, Q_STAR, TASK, fixed_suggestion

import estimation as E
import kinematics as K
import teleop as T

N_PLANS = 12
PINNED = dataclasses.replace(
    T.default_filter(8), lock_on=None, prior_mean=E.WORKING_POSTURE,
    prior_std=np.full(K.N_JOINTS, 1e-9), accel_std=0.0, q_std=0.0)
LEADER = T.LeaderConfig(position_noise_std=0.0, rotation_noise_std=0.0,
                        linear_velocity_noise_std=0.0, angular_velocity_noise_std=0.0)
CONFIG = T.LoopConfig(n_plans=N_PLANS, posture="estimate", suggest=fixed_suggestion,
                      filter=PINNED, leader=LEADER)
# Starts: on the belief (it explains the first readings, then the hand leaves it), and with
# the elbow 25 degrees further bent (the belief never explains a reading).
ON = np.asarray(E.WORKING_POSTURE)
AWAY = ON + np.radians([0, 0, 0, 0, 0, 0, 25.0, 0, 0, 0])
Q0 = jnp.asarray(np.stack([ON, AWAY, AWAY]))
ALPHA = jnp.array([1.0, 1.0, 0.0])


@pytest.fixture(scope="module")
def runs():
    def batch(config):
        n = len(ALPHA)
        params = jax.tree.map(lambda x: jnp.stack([jnp.asarray(x)] * n), PARAMS)
        task = jax.tree.map(lambda x: jnp.stack([jnp.asarray(x)] * n), TASK)
        keys = jnp.stack([jax.random.key(5)] * n)
        run = T.simulate_batch(keys, Q0, params, task, ALPHA, FOLLOWER, config)
        return jax.tree.map(np.asarray, run)

    # belief_tolerance is traced: both settings run the one compiled program
    return batch(CONFIG), batch(dataclasses.replace(CONFIG, belief_tolerance=np.inf))


def _oracle_shown(run, i, tolerance):
    """Per plan period: the belief's grip pose within ``tolerance * epsilon`` of the reading
    the plan starts from, ``|dp|^2 / s_p^2 + ||R - R_r||_F^2 / (2 s_r^2)``."""
    spp = CONFIG.steps_per_plan
    q = run.q[i]
    # the reading a plan period starts from: the start's, then each period's last
    q_read = np.concatenate([np.clip(Q0[i][None], *K.joint_limits())[None][0], q[spp - 1::spp]])[
        :N_PLANS]
    grip = np.concatenate([np.asarray(K.hand_pose(q_read[0], PARAMS)[0])[None],
                           run.grip[i][spp - 1::spp]])[:N_PLANS]
    p_b, r_b = (np.asarray(x) for x in K.hand_pose(jnp.asarray(E.WORKING_POSTURE), PARAMS))
    err = []
    for k in range(N_PLANS):
        r_read = np.asarray(K.hand_pose(jnp.asarray(q_read[k]), PARAMS)[1])
        err.append(np.sum((p_b - grip[k]) ** 2) / float(CONFIG.position_scale) ** 2
                   + 0.5 * np.sum((r_b - r_read) ** 2) / float(CONFIG.rotation_scale) ** 2)
    return np.asarray(err) <= tolerance * float(CONFIG.epsilon), np.asarray(err)


def test_the_belief_is_the_pinned_posture(runs):
    gated, _ = runs
    np.testing.assert_allclose(gated.q_belief, np.broadcast_to(
        E.WORKING_POSTURE, gated.q_belief.shape), atol=1e-8, rtol=0)


def test_shown_exactly_while_the_belief_explains_the_reading(runs):
    gated, _ = runs
    spp = CONFIG.steps_per_plan
    want, err = _oracle_shown(gated, 0, float(CONFIG.belief_tolerance))
    shown = gated.suggestion_shown[0].reshape(N_PLANS, spp)
    assert np.all(shown == shown[:, :1]), "shown is constant over a plan period"
    # the case covers both sides of the rule, none of them near the threshold
    assert want[0] and not want[-1], err
    assert np.all(np.abs(err / float(CONFIG.belief_tolerance) - 1.0) > 1e-6), err
    np.testing.assert_array_equal(shown[:, 0], want)


def test_a_suggestion_on_a_belief_that_misses_the_reading_does_not_move_the_person(runs):
    gated, ungated = runs
    assert not np.any(gated.suggestion_shown[1:])
    # alpha 1 on a belief that never explains the reading: the run of alpha 0, bit for bit
    np.testing.assert_array_equal(gated.q[1], gated.q[2])
    np.testing.assert_array_equal(gated.goal[1], gated.goal[2])
    # without the gate the same suggestion pulls the person toward it
    assert np.all(ungated.suggestion_shown)
    far = lambda q: np.linalg.norm(q[-spp_tail:] - Q_STAR, axis=1).mean()  # noqa: E731
    spp_tail = 30
    assert far(ungated.q[1]) < far(gated.q[1]) - np.radians(3.0), (far(ungated.q[1]),
                                                                     far(gated.q[1]))


def test_a_bad_tolerance_is_named():
    with pytest.raises(ValueError, match="belief_tolerance"):
        dataclasses.replace(CONFIG, belief_tolerance=-1.0)
