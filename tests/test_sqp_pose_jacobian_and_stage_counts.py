"""The SQP's closed-form pose linearisation equals forward-mode autodiff of the pose residual;
per-stage iteration counts must be counts, one per risk function."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import kinematics as K
import optimize as O
from optimize._gradient import pose_linearization

P = K.default_params()


def _posture(rng):
    lo, hi = (np.asarray(x) for x in K.joint_limits(P))
    return jnp.asarray(rng.uniform(0.8 * lo, 0.8 * hi))


def test_pose_linearization_matches_jacfwd_of_the_residual(rng):
    lin = jax.jit(lambda q, t: pose_linearization(q, P, t))
    oracle = jax.jit(lambda q, t: (O.pose_residual(q, P, t),
                                   jax.jacfwd(lambda x: O.pose_residual(x, P, t))(q)))
    for _ in range(5):
        # A target away from the posture, so every residual row and its derivative is nonzero.
        target = O.PoseTarget.from_posture(_posture(rng), P, position_scale=0.02,
                                           rotation_scale=0.3)
        q = _posture(rng)
        r, jac = lin(q, target)
        r_ref, jac_ref = oracle(q, target)
        assert r.shape == (12,) and jac.shape == (12, 10)
        np.testing.assert_allclose(r, r_ref, atol=1e-12, rtol=0)
        np.testing.assert_allclose(jac, jac_ref, atol=1e-10, rtol=0)


def test_stage_counts_must_match_the_risk_functions():
    q0 = jnp.zeros(10).at[0].set(0.4).at[3].set(0.6).at[6].set(0.5)
    target = O.PoseTarget.from_posture(q0, P)
    risks = (O.rahal_rula_quadratic, O.busch_reba_quadratic)
    with pytest.raises(ValueError, match="GradientConfig.n_iters has 3 counts for 2 risk"):
        O.optimize_posture_gradient(q0, P, target, risks, O.GradientConfig(n_iters=(4, 4, 4)))
    for bad in [(), (4, 0)]:
        with pytest.raises(ValueError, match="GradientConfig.n_iters"):
            O.GradientConfig(n_iters=bad)
