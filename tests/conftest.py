"""Test configuration: float64 everywhere, CPU, strict dtype promotion where it matters."""

import os

os.environ.setdefault("JAX_PLATFORMS", "cpu")

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)

import stariss_jax  # noqa: E402,F401


import pytest  # noqa: E402


@pytest.fixture(autouse=True, scope="module")
def _release_compiled_code():
    """Drop JAX's compilation caches after each test module, so that a long test session does not keep every
    compiled executable alive (modules do not share compiled code worth keeping)."""
    yield
    jax.clear_caches()
