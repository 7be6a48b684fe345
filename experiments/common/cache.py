"""Compiled programs kept between runs, where the test suite keeps them (tests/conftest.py):
the user's cache, ``DULA_JAX_CACHE_DIR`` moves it, an empty value turns it off."""

from __future__ import annotations

import os


def use_compilation_cache() -> None:
    """Turn on JAX's persistent compilation cache for this process (before the first compile).

    A cache configured already (``JAX_COMPILATION_CACHE_DIR``, or a caller such as the test
    suite, which keeps every program however short its compile) is left as it is.
    """
    import jax

    if jax.config.jax_compilation_cache_dir:
        return
    path = os.environ.get("DULA_JAX_CACHE_DIR", os.path.join(
        os.environ.get("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "dula-jax", "xla"))
    if path:
        jax.config.update("jax_compilation_cache_dir", path)
        jax.config.update("jax_persistent_cache_min_compile_time_secs", 0.2)
