"""stariss-jax: a differentiable JAX simulator of space stations with controllable flexible solar arrays.

A revival of STRISS (NASA CR-112145, Fairchild / Wolf R&D, 1972). Importing the package turns on float64
(``jax_enable_x64``, on whichever backend runs) and keeps JAX on the CPU unless the user has chosen a platform
through ``JAX_PLATFORMS`` (``JAX_PLATFORMS=cuda`` with the ``cuda`` extra installed).
"""

import os as _os

_os.environ.setdefault("JAX_PLATFORMS", "cpu")

from stariss_jax import xla_flags as _xla_flags  # noqa: E402

_xla_flags.apply()  # before the first computation: XLA reads XLA_FLAGS once (docs/numerics.md, "Step cost (session 9)")

from stariss_jax import compilation_cache as _compilation_cache  # noqa: E402  (starts no JAX backend)

# XLA:CPU's elemental emitters for every program of the process, the library's too (docs/numerics.md, session 8:
# less compile time and the 1e5-step gradient's peak memory 1.9 -> 0.8 GB); was set by the command line and the
# test suite only. STARISS_XLA_LEGACY_EMITTERS=0 turns it off; only for the jaxlib versions known to accept it.
_compilation_cache.use_legacy_emitters_process_wide()

import jax as _jax  # noqa: E402

_jax.config.update("jax_enable_x64", True)

from stariss_jax._version import __version__  # noqa: E402,F401

from stariss_jax import paths  # noqa: E402,F401
