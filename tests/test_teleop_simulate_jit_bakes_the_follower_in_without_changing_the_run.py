"""``teleop.simulate_jit`` compiles the follower's model into the program as constants (a static
argument compared by value, ``teleop._loop._Constant``): with the ideal follower its run is
bit-identical to the same program with the follower an input (how ``simulate_jit`` compiled it
before), a second follower with the same values reuses the compiled program, and one with other
values is another program. (With the MJX follower the runs agree to rounding, not to the bit:
``benchmarks/teleop_loop_runs.py`` compares them, ``results/teleop/
bench_teleop_loop_same_runs.txt``; its programs take minutes to compile, too long for here.)"""

from __future__ import annotations

import dataclasses

import jax
import numpy as np
import teleop_loop_cases as C

import teleop as T
from estimation._xla import no_fusion_emitters
from teleop._loop import _Constant, _simulate_jit


def _args(follower):
    return (jax.random.key(C.GOLDEN_KEY), C.Q0, C.PARAMS, C.TASK, C.GOLDEN_ALPHA, follower,
            C.golden_config())


def _run(follower):
    return T.simulate_jit(*_args(follower))


def test_simulate_jit_equals_the_follower_as_an_input_and_an_equal_follower_reuses_it():
    as_input = jax.jit(T.simulate, compiler_options=no_fusion_emitters())(*_args(C.FOLLOWER))
    run = _run(C.FOLLOWER)
    for field in dataclasses.fields(T.TeleopRun):
        np.testing.assert_array_equal(np.asarray(getattr(run, field.name)),
                                      np.asarray(getattr(as_input, field.name)),
                                      err_msg=field.name)
    n = _simulate_jit._cache_size()
    again = _run(T.ideal_follower(T.FOLLOWER_HOME_POSITION, T.FOLLOWER_HOME_ROTATION))
    assert _simulate_jit._cache_size() == n
    np.testing.assert_array_equal(np.asarray(again.q), np.asarray(run.q))


def test_followers_are_one_static_argument_exactly_when_their_values_are_equal():
    home = (T.FOLLOWER_HOME_POSITION, T.FOLLOWER_HOME_ROTATION)
    a, b = _Constant(T.ideal_follower(*home)), _Constant(T.ideal_follower(*home))
    assert a == b and hash(a) == hash(b)
    moved = _Constant(T.ideal_follower(np.asarray(home[0]) + [0.0, 0.0, 1e-9], home[1]))
    assert moved != a
    assert _Constant(T.mjx_follower()) == _Constant(T.mjx_follower())
    assert _Constant(T.mjx_follower()) != a
