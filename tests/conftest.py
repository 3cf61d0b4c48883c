"""Test configuration: float64 everywhere, CPU, strict dtype promotion and no implicit rank promotion.

``jax_numpy_dtype_promotion = "strict"`` makes any implicit mixing of dtypes (an int32 index array added to a
float64, a float32 constant in a float64 expression) an error instead of a silent promotion, and
``jax_numpy_rank_promotion = "raise"`` makes an implicit broadcast between arrays of different rank an error, so
that a shape slip cannot pass as a broadcast. Both hold for every test of the suite (house style, STYLE.md).
"""

import os

os.environ.setdefault("JAX_PLATFORMS", "cpu")

import jax  # noqa: E402

jax.config.update("jax_enable_x64", True)
jax.config.update("jax_numpy_dtype_promotion", "strict")
jax.config.update("jax_numpy_rank_promotion", "raise")

import stariss_jax  # noqa: E402,F401
from stariss_jax import compilation_cache  # noqa: E402

# The persistent compilation cache (issue 10): modules and the two xdist workers share compiled programs, and
# jax.clear_caches() below then costs a disk read instead of a compilation. A folder inside the checkout, so a
# fresh clone (CI) starts cold; STARISS_JAX_CACHE moves or disables it as for the command line.
if compilation_cache.ENV_VAR in os.environ:
    compilation_cache.enable()
else:
    compilation_cache.enable(os.path.join(os.path.dirname(os.path.dirname(__file__)), ".jax-cache"))


import pytest  # noqa: E402


@pytest.fixture(autouse=True, scope="module")
def _release_compiled_code():
    """Drop JAX's compilation caches after each test module, so that a long test session does not keep every
    compiled executable alive (modules do not share compiled code worth keeping)."""
    yield
    jax.clear_caches()
