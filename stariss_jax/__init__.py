"""stariss-jax: a differentiable JAX simulator of space stations with controllable flexible solar arrays.

A revival of STRISS (NASA CR-112145, Fairchild / Wolf R&D, 1972). Importing the package turns on float64
(``jax_enable_x64``, on whichever backend runs) and keeps JAX on the CPU unless the user has chosen a platform
through ``JAX_PLATFORMS`` (``JAX_PLATFORMS=cuda`` with the ``cuda`` extra installed).
"""

import os as _os

_os.environ.setdefault("JAX_PLATFORMS", "cpu")

from stariss_jax import xla_flags as _xla_flags  # noqa: E402

# before the first computation (XLA reads XLA_FLAGS once): loop hoisting and the elemental emitters for every
# program of the process (stariss_jax/xla_flags.py; docs/numerics.md, "Step cost (session 9)")
_xla_flags.apply()

import jax as _jax  # noqa: E402

_jax.config.update("jax_enable_x64", True)

from stariss_jax._version import __version__  # noqa: E402,F401

from stariss_jax import paths  # noqa: E402,F401
