"""The persistent cache's storing threshold (stariss_jax/compilation_cache.py, tests/conftest.py).

No timing is asserted (the gain is measured in docs/testing.md, "Session 12"): these tests check the threshold's
default, its environment variable and its errors, that the suite's workers use it (0: every program is stored),
and that a one-operation program compiled in one process is loaded, not compiled, by the next."""

import os
import subprocess
import sys

import jax
import pytest

from stariss_jax import compilation_cache


def test_default_and_environment_override(monkeypatch):
    monkeypatch.delenv(compilation_cache.MIN_COMPILE_ENV_VAR, raising=False)
    assert compilation_cache.default_min_compile_time_s() == compilation_cache.MIN_COMPILE_TIME_S == 0.1
    monkeypatch.setenv(compilation_cache.MIN_COMPILE_ENV_VAR, "0")
    assert compilation_cache.default_min_compile_time_s() == 0.0
    monkeypatch.setenv(compilation_cache.MIN_COMPILE_ENV_VAR, " 2.5 ")
    assert compilation_cache.default_min_compile_time_s() == 2.5
    for bad in ("fast", "-1", "nan"):
        monkeypatch.setenv(compilation_cache.MIN_COMPILE_ENV_VAR, bad)
        with pytest.raises(ValueError, match=compilation_cache.MIN_COMPILE_ENV_VAR):
            compilation_cache.default_min_compile_time_s()


def test_the_suite_workers_use_the_packages_threshold():
    # conftest sets the package's variable (to 0, unless it was set by hand for a measurement) before enabling the
    # cache, so that a command line run inside a test (cli.main enables the cache again) keeps the same threshold
    assert compilation_cache.MIN_COMPILE_ENV_VAR in os.environ
    if jax.config.jax_compilation_cache_dir:
        assert jax.config.jax_persistent_cache_min_compile_time_secs == compilation_cache.default_min_compile_time_s()


def test_a_one_operation_program_is_stored_and_loaded_by_the_next_process(tmp_path):
    # a shape no other test uses, so that the first process compiles it and the second finds it on disk
    code = ("import jax, jax.numpy as jnp, stariss_jax; from stariss_jax import compilation_cache as cc; "
            "cc.enable(); hits = []; "
            "jax.monitoring.register_event_listener(lambda e, **k: hits.append(e)); "
            "(jnp.ones((7, 13, 3)) * 3.0).block_until_ready(); "
            "print('hits', sum(e == '/jax/compilation_cache/cache_hits' for e in hits))")
    env = dict(os.environ, STARISS_JAX_CACHE=str(tmp_path / "cache"), STARISS_JAX_CACHE_MIN_COMPILE_S="0")
    runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=300, env=env)
            for _ in range(2)]
    for res in runs:
        assert res.returncode == 0, res.stderr[-2000:]
    first, second = (int(r.stdout.split()[-1]) for r in runs)
    assert first == 0 and second >= 2, (first, second)  # jnp.ones and the product: both loaded the second time
    assert len(list((tmp_path / "cache").glob("*-cache"))) >= 2
