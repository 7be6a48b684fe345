"""The MJX follower equals the same controller on MuJoCo's C library, tracks a moving Cartesian
command, and holds still under gravity (float64); the scenario batch sharded over 2 forced host
devices equals the unsharded one.

The tests share one unsharded rollout (the module fixture): tracing MJX's step is most of a
rollout's cost, and the sharded batch is a second trace (its inputs carry the mesh).
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import teleop as T

# Same float64 controller on both sides; they differ only in the order of floating-point
# operations (MJX's Jacobian from cdof vs mj_jacSite, the 6x6 solve, MuJoCo's sums), about 1e-15
# per step. The loop is stable (errors are damped, not amplified), and over 150 control steps
# (1500 physics steps) the joints agreed to ~1e-15 rad and ~2e-14 rad/s. The tolerances leave
# five orders of magnitude above that; any difference in the controller itself (a gain, the
# bias lag, the target's timing) shows at 1e-4 or more.
TOL_Q = 1e-10  # rad
TOL_QDOT = 1e-8  # rad/s

N_STEPS = 150
DT = 0.01
Q0 = np.array([0.0, 0.5, 0.0, -1.2, 0.0, 0.8, 0.0])


def _rot_z(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def commands():
    """Two scenarios of N_STEPS: (0) a 10 cm line along y at 0.1 m/s with a 0.2 rad turn about
    z at 0.2 rad/s, then holding; (1) a constant pose 3 cm below the start, zero twist."""
    p0, r0 = (np.asarray(x) for x in T.lwr4_dh_pose(jnp.asarray(Q0)))
    t = np.arange(1, N_STEPS + 1) * DT
    moving = t <= 1.0 + 1e-9
    vel = np.where(moving[:, None], [0.0, 0.1, 0.0], 0.0)
    omega = np.where(moving, 0.2, 0.0)
    pos = p0 + np.cumsum(vel * DT, axis=0)
    rot = np.stack([_rot_z(a) @ r0 for a in np.cumsum(omega * DT)])
    twist = np.concatenate([vel, np.zeros((N_STEPS, 2)), omega[:, None]], axis=1)
    hold_pos = np.broadcast_to(p0 + [0.0, 0.0, -0.03], (N_STEPS, 3))
    hold_rot = np.broadcast_to(r0, (N_STEPS, 3, 3))
    return (np.stack([pos, hold_pos]), np.stack([rot, hold_rot]),
            np.stack([twist, np.zeros((N_STEPS, 6))]))


@pytest.fixture(scope="module")
def rollout():
    model = T.make_follower_model()
    pos, rot, twist = commands()
    q0 = np.stack([Q0, Q0])
    _, traj = T.follower_rollout_batch(model, q0, pos, rot, twist, T.FollowerConfig())
    return model, (pos, rot, twist), traj


def test_mjx_equals_mujoco_c(rollout):
    model, (pos, rot, twist), traj = rollout
    assert traj.qpos.dtype == jnp.float64 and traj.qpos.shape == (2, N_STEPS, 7)
    for i in range(2):
        c = T.follower_rollout_c(model, Q0, pos[i], rot[i], twist[i], T.FollowerConfig())
        np.testing.assert_allclose(traj.qpos[i], c.qpos, rtol=0, atol=TOL_Q)
        np.testing.assert_allclose(traj.qvel[i], c.qvel, rtol=0, atol=TOL_QDOT)
        np.testing.assert_allclose(traj.tool_position[i], c.tool_position, rtol=0, atol=TOL_Q)


def _angle_error(traj_rot, cmd_rot):
    e = np.stack([np.asarray(T.orientation_error(jnp.asarray(a), jnp.asarray(b)))
                  for a, b in zip(traj_rot, cmd_rot, strict=True)])
    return np.arcsin(np.clip(np.linalg.norm(e, axis=1), 0, 1))


def test_tracks_a_line_and_a_turn_within_1cm_and_5deg(rollout):
    _, (pos, rot, _), traj = rollout
    settled = slice(20, None)  # after 0.2 s
    err = np.linalg.norm(np.asarray(traj.tool_position[0]) - pos[0], axis=1)
    assert err[settled].max() < 0.01, err.max()
    ang = _angle_error(np.asarray(traj.tool_rotation[0]), rot[0])
    assert ang[settled].max() < np.deg2rad(5.0), np.rad2deg(ang.max())
    # The line was travelled: 10 cm along y.
    assert abs(float(traj.tool_position[0, -1, 1] - traj.tool_position[0, 0, 1]) - 0.1) < 0.01


def test_holds_still_under_gravity_at_a_constant_command(rollout):
    _, (pos, _, _), traj = rollout
    err = np.linalg.norm(np.asarray(traj.tool_position[1, -1]) - pos[1, -1])
    assert err < 1e-3, err
    last = np.asarray(traj.tool_position[1, -40:])  # the last 0.4 s
    assert np.ptp(last, axis=0).max() < 1e-4
    assert np.abs(np.asarray(traj.qvel[1, -1])).max() < 1e-3


def test_new_gains_do_not_recompile(rollout):
    model, (pos, rot, twist), _ = rollout
    before = T.follower_rollout_batch._cache_size()
    cfg = T.FollowerConfig(kp=np.full(7, 300.0), kd=np.full(7, 20.0), linear_gain=5.0)
    _, traj = T.follower_rollout_batch(model, np.stack([Q0, Q0]), pos, rot, twist, cfg)
    assert T.follower_rollout_batch._cache_size() == before
    assert np.all(np.isfinite(np.asarray(traj.qpos)))


# Each device runs the same float64 program on its own scenarios (nothing is reduced across
# devices), so the results agree to rounding of identical operations.
TOL_SHARDED = 1e-12


def test_two_devices_match_the_unsharded_batch(rollout):
    assert len(jax.devices()) >= 2, "conftest forces 2 host devices"
    model, (pos, rot, twist), plain = rollout
    _, sharded = T.follower_rollout_sharded(model, np.stack([Q0, Q0]), pos, rot, twist,
                                            T.FollowerConfig(), devices=jax.devices()[:2])
    assert len(sharded.qpos.sharding.device_set) == 2
    for a, b in zip(jax.tree.leaves(plain), jax.tree.leaves(sharded), strict=True):
        np.testing.assert_allclose(np.asarray(a), np.asarray(b), rtol=0, atol=TOL_SHARDED)


def test_a_batch_that_does_not_divide_is_refused():
    model = T.make_follower_model()
    pos, rot, twist = commands()
    with pytest.raises(ValueError, match="n_scenarios"):
        T.follower_rollout_sharded(model, Q0[None], pos[:1], rot[:1], twist[:1],
                                   T.FollowerConfig(), devices=jax.devices()[:2])
