"""Strict test configuration shared by the whole suite.

- float64 is enabled so numerical checks can be tight; float32 smoke tests ask for it explicitly.
- Rank promotion raises, so a shape mistake is an error rather than a silent broadcast.
- Tolerances are written down per dtype here, not scattered as bare ``allclose`` defaults.
"""

import os

# Two host devices so the sharded code paths are exercised on a CPU-only machine. This must be
# set before jax is imported anywhere.
os.environ.setdefault("XLA_FLAGS", "--xla_force_host_platform_device_count=2")

import jax  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from hypothesis import settings  # noqa: E402

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_rank_promotion", "raise")

# The libraries the packages use, imported before any of the packages: while a module that the
# jaxtyping import hook instruments runs, the hook points the bytecode cache elsewhere, so a
# library first imported from inside one is compiled from source (about 1,200 modules and 7
# CPU-s in each pytest process). Imported here, they load from their installed bytecode. Not
# MuJoCo: ``teleop`` chooses its OpenGL back end before MuJoCo is first imported.
import flax.nnx  # noqa: E402, F401
import matplotlib.pyplot  # noqa: E402, F401
import optax  # noqa: E402, F401
import scipy.optimize  # noqa: E402, F401
import scipy.signal  # noqa: E402, F401

# Compiled programs persist between runs in the user's cache, outside the checkout (a fresh
# clone reuses them): most of the suite's time is XLA compiling the same filters, solvers and
# scorers again. Every program is kept, however short its compile: the suite's many small
# programs add up (three of its files took 96 CPU-s warm keeping only those over 0.2 s, 53 CPU-s
# keeping all, at about 1.5 MB per 200 programs). DULA_JAX_CACHE_DIR moves it; an empty value
# turns it off.
_CACHE = os.environ.get(
    "DULA_JAX_CACHE_DIR",
    os.path.join(os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "dula-jax",
                 "xla"))
if _CACHE:
    # Through the environment as well, so the command-line runs the tests start as
    # subprocesses (``python -m estimation``, ``dula ...``) reuse the same programs.
    for _name, _value in (("jax_compilation_cache_dir", _CACHE),
                          ("jax_persistent_cache_min_compile_time_secs", 0.0),
                          ("jax_persistent_cache_min_entry_size_bytes", 0)):
        os.environ.setdefault(_name.upper(), str(_value))
        jax.config.update(_name, _value)

# The property tests draw the same examples on every run (``derandomize``): their drawn batch
# shapes and dtypes are compiled programs, which the cache above then holds, instead of new ones
# compiled each run (the three scoring properties took 126 s of the suite's 13 minutes drawing
# afresh). To search further, ``pytest --hypothesis-profile=explore`` draws new examples on
# every run and keeps the failing ones in ``.hypothesis/``.
settings.register_profile("derandomized", derandomize=True, database=None)
settings.register_profile("explore", derandomize=False)
settings.load_profile("derandomized")

# Absolute tolerances per dtype for quantities of order one (metres, radians).
ATOL = {np.dtype("float64"): 1e-12, np.dtype("float32"): 2e-5}


def assert_close(actual, desired, *, atol, rtol=0.0, err_msg=""):
    """``np.testing.assert_allclose`` with the tolerance always spelled out by the caller."""
    np.testing.assert_allclose(
        np.asarray(actual), np.asarray(desired), atol=atol, rtol=rtol, err_msg=err_msg
    )


@pytest.fixture
def rng():
    """A NumPy generator for test data only (library code takes explicit jax keys)."""
    return np.random.default_rng(20211216)


def _ue_adl():
    """The UE_ADL folder from ``$DULA_DATA_DIR`` or the user cache, or None (no download)."""
    from experiments.common.data import DataUnavailable, ue_adl_dir

    try:
        return ue_adl_dir(download=False)
    except DataUnavailable:
        return None


UE_ADL = _ue_adl()
# The real-data tests run wherever a local copy is named (CI and the developers point
# DULA_DATA_DIR at theirs) or a study has downloaded it; elsewhere they skip and say why.
needs_ue_adl = pytest.mark.skipif(
    UE_ADL is None, reason="UE_ADL recordings not found: set DULA_DATA_DIR to a local copy")


def pytest_collection_modifyitems(config, items):
    """Run the ``slow`` tests first (the order is otherwise kept).

    Under ``make test`` (pytest-xdist) the two workers then start on the minute-long study runs
    and share out the many short tests after them, instead of one worker being handed a study
    run near the end while the other waits.
    """
    items.sort(key=lambda item: item.get_closest_marker("slow") is None)
