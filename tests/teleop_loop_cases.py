"""Small closed-loop cases shared by the tests of the loop's corrections (ideal follower, the
true posture, no suggestion solver), so that the test files compile the same programs."""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

import estimation as E
import kinematics as K
import optimize as O
import teleop as T

PARAMS = K.params_from_height(1.71)
Q0 = jnp.asarray(E.WORKING_POSTURE)
TASK = T.reach_place_task()
FOLLOWER = T.ideal_follower(T.FOLLOWER_HOME_POSITION, T.FOLLOWER_HOME_ROTATION)
# A suggestion that differs from the start only along the hand's free directions would need a
# solver; a fixed posture is enough to see acceptance at work: the trunk leaned 15 degrees.
Q_STAR = np.asarray(E.WORKING_POSTURE) + np.radians([15.0, 0, 0, 0, 0, 0, 0, 0, 0, 0])

# The case the loop's output is frozen on (tests/golden/teleop_loop_reach_place.npz).
GOLDEN_PLANS = 15
GOLDEN_ALPHA = 0.5
GOLDEN_KEY = 3
GOLDEN_FIELDS = ("t", "q", "q_belief", "q_star", "grip", "tool", "command", "goal",
                 "goal_position_error", "goal_rotation_error")


def fixed_suggestion(key, q, params, target):
    del key, q, params, target
    return T.Suggestion(jnp.asarray(Q_STAR), jnp.asarray(True))


def golden_config() -> T.LoopConfig:
    return T.LoopConfig(n_plans=GOLDEN_PLANS, posture="true", suggest=fixed_suggestion)


def golden_teleop_run():
    """The frozen case as the loop runs it now (a ``TeleopRun`` of NumPy arrays)."""
    run = jax.jit(lambda k: T.simulate(k, Q0, PARAMS, TASK, GOLDEN_ALPHA, FOLLOWER,
                                       golden_config()))(jax.random.key(GOLDEN_KEY))
    return jax.tree.map(np.asarray, run)


def golden_run():
    """The frozen fields of :func:`golden_teleop_run`, by name."""
    run = golden_teleop_run()
    return {f: getattr(run, f) for f in GOLDEN_FIELDS}


# -- the corrections' case ----------------------------------------------------------------------

N_PLANS = 60


def corrections_config(max_pauses=0, max_corrections=0, **pause) -> T.LoopConfig:
    """Both corrections in the program, each turned on by its count (traced), with small
    solvers: the tests check the rules and the bookkeeping, not the solvers' reach."""
    path = T.RestPathConfig(n_steps=24)
    cem = O.CEMConfig(n_samples=32, n_elite=6, n_iters=4)
    return T.LoopConfig(
        n_plans=N_PLANS, posture="true", suggest=T.no_suggestion,
        reconfigure=T.PauseConfig(max_pauses=max_pauses, path=path,
                                  solver=O.InitialPostureConfig(coarse_steps_cem=2, cem=cem),
                                  **pause),
        correction=T.CorrectionConfig(max_corrections=max_corrections, path=path, cem=cem))


SIMULATE = jax.jit(lambda k, q0, alpha, cfg: T.simulate(k, q0, PARAMS, TASK, alpha, FOLLOWER,
                                                        cfg))


if __name__ == "__main__":
    # Write the frozen run in float64, as the tests run it (the module's arrays are made at
    # import, so x64 must be on before it):
    #   JAX_ENABLE_X64=1 python tests/teleop_loop_cases.py PATH
    import sys

    if not jax.config.jax_enable_x64:
        sys.exit("set JAX_ENABLE_X64=1: the tests run in float64")
    jax.config.update("jax_numpy_rank_promotion", "raise")
    np.savez_compressed(sys.argv[1], **golden_run())
