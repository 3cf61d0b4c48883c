"""XLA:CPU options that the package sets in ``XLA_FLAGS`` before JAX starts its CPU backend (sessions 8-10).

The one place where process-wide XLA options are declared (:data:`FLAGS`), each with the environment variable
that switches it off, and set (:func:`apply`, called when ``stariss_jax`` is imported).

Elemental emitters (session 8): ``--xla_cpu_use_fusion_emitters=false`` has XLA:CPU emit its fused loops with
the elemental IR emitters instead of the MLIR fusion pipeline (same HLO and arithmetic, other code generation):
less compile time, and the 1e5-step reverse-mode gradient of ``phase1-baseline`` peaks at 0.79 GB of resident
memory with it, 1.90 GB without (BENCHMARKS.md, session 8). ``STARISS_XLA_LEGACY_EMITTERS=0`` drops it (and the
command line's per-compilation option, :func:`stariss_jax.compilation_cache.compiler_options`).

Loop hoisting (session 9):

The simulation loops (save points > steps > RK4 stages) run a few hundred small kernels per step. XLA:CPU's
thunk runtime dispatches them through a dataflow executor that switches to a concurrent mode (atomics, a ready
queue, hand-offs to a second thread) as soon as any buffer in a loop body is over 512 bytes, a limit compiled into
jaxlib; on the benchmark machine that costs two to three times the arithmetic (docs/numerics.md, "Step cost
(session 9)"). XLA can instead compile a "small" while loop, body and all, into one function (its
``small_while_loop_hoisting`` pass): no per-kernel dispatch at all. Two options make the simulation loops small:

- ``xla_cpu_small_while_loop_byte_threshold`` (a backend extra option): the bytes a loop may access to be
  hoisted; the default keeps only tiny loops. :data:`SMALL_WHILE_LOOP_BYTES` (1 MB) covers one run's loops
  (their cost analysis counts one iteration), while a ``vmap`` over many runs multiplies the bytes and keeps
  the thunk runtime, which can spread a batch's larger kernels over threads.
- ``xla_cpu_experimental_ynn_fusion_type=`` (empty): no YNNPACK fusions. The pass does not hoist loops that
  contain a custom fusion (one 2 x 2 x 117 product of the flexible arrays is one) or a scatter (kernel solves
  write their free accelerations with a gather instead, :func:`stariss_jax.multibody.kane.place`).

The options only take effect if they are in ``XLA_FLAGS`` before the first computation of the process (XLA
reads the variable once); :func:`apply` runs when ``stariss_jax`` is imported. Flags the user has already set in
``XLA_FLAGS`` win; ``STARISS_XLA_FLAGS=0`` leaves these two out. An XLA that does not know a
flag given in ``XLA_FLAGS`` aborts the process, so the flags are set only for the jaxlib versions in
:data:`TESTED_JAXLIB`. Results are the same to round-off (the hoisted loop is compiled by another emitter).
"""

from __future__ import annotations

import os

#: byte threshold of the small-while-loop hoisting (see the module docstring)
SMALL_WHILE_LOOP_BYTES = 1_000_000

#: jaxlib versions whose XLA is known to accept every flag of :data:`FLAGS`
TESTED_JAXLIB = ("0.10.2",)

#: ``STARISS_XLA_FLAGS=0``: the loop-hoisting flags are not set (the name predates the other switch)
HOISTING_ENV = "STARISS_XLA_FLAGS"
#: ``STARISS_XLA_LEGACY_EMITTERS=0``: the elemental-emitter flag is not set (the others are)
LEGACY_EMITTERS_ENV = "STARISS_XLA_LEGACY_EMITTERS"

#: ``(flag, environment variable that switches it off with 0)``, in the order they are appended
FLAGS = (
    (f"--xla_backend_extra_options=xla_cpu_small_while_loop_byte_threshold={SMALL_WHILE_LOOP_BYTES}", HOISTING_ENV),
    ("--xla_cpu_experimental_ynn_fusion_type=", HOISTING_ENV),
    ("--xla_cpu_use_fusion_emitters=false", LEGACY_EMITTERS_ENV),
)


def switched_off(var: str, environ=os.environ) -> bool:
    """Whether the switch ``var`` (:data:`HOISTING_ENV`, :data:`LEGACY_EMITTERS_ENV`) is set to ``0`` (or empty)."""
    return environ.get(var, "1") in ("", "0")


def _jaxlib_version() -> str | None:
    from importlib import metadata

    try:
        return metadata.version("jaxlib")
    except metadata.PackageNotFoundError:
        return None


def apply(environ=os.environ, jaxlib_version: str | None = None) -> str:
    """Append each flag of :data:`FLAGS` to ``environ["XLA_FLAGS"]`` unless its name is already there or its
    switch is ``0``; returns the resulting value. Does nothing when the jaxlib (``jaxlib_version``, default the
    installed one) is not in :data:`TESTED_JAXLIB`. Effective only before JAX's CPU backend starts
    (``stariss_jax`` calls it when imported)."""
    current = environ.get("XLA_FLAGS", "")
    if (jaxlib_version or _jaxlib_version()) not in TESTED_JAXLIB:
        return current
    extra = [f for f, var in FLAGS if not switched_off(var, environ) and f.split("=", 1)[0] not in current]
    if extra:
        environ["XLA_FLAGS"] = " ".join([current, *extra]).strip()
    return environ.get("XLA_FLAGS", "")
