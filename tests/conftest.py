"""Test configuration: float64 everywhere, CPU, strict dtype promotion where it matters."""

import os

os.environ.setdefault("JAX_PLATFORMS", "cpu")

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)

import stariss_jax  # noqa: E402,F401
