"""Trace, lowering and compile cost of the Phase III programs that hold the steady-spin start (issue 10, session 14).

Usage:
  python studies/benchmarks/phase3_start_compile.py {start,start-jvp,run,run-jvp}

Builds the program of the ``phase3-gradients`` verify case at its reduced size (``phase3-free`` with the wobble
damper, 200 steps, outputs every 20; the case's own model, :func:`stariss_jax.verify.cases_phase3.gradient_model`)
or its parts, as a function of ``x = (initial.spin_rate, fixed_flex.stiffness_scale, wobble.k_lag)``:

* ``start``: :func:`stariss_jax.sim.phase3.initial_state` (the Newton solve of the steady deflection);
* ``run``: the whole objective (start, RK4, channels, summary);
* ``-jvp``: the same under ``jax.jvp`` along the first parameter (what the verify case compiles, batched there).

Prints the process CPU seconds of tracing, lowering and the XLA compile, and the size of the optimised HLO text
(deterministic: the figure to compare across machines). Run it in a fresh process per measurement, with the
suite's compile settings to compare with the test suite (``XLA_FLAGS=--xla_backend_optimization_level=0
JAX_EXEC_TIME_OPTIMIZATION_EFFORT=-1``) or without them for the library's defaults.
"""

from __future__ import annotations

import sys
import time

import jax
import jax.numpy as jnp

import stariss_jax  # noqa: F401  (float64)
from stariss_jax.gc_thresholds import raise_for_tracing
from stariss_jax.sim import phase3 as p3
from stariss_jax.verify.cases_phase3 import gradient_model, gradient_objective


def program(mode: str):
    """``(fn, x0)``: the function of ``mode`` (module docstring) and its argument."""
    with_x, config, x0 = gradient_model(reduced=True)  # 200 steps
    if mode.removesuffix("-jvp") == "start":
        def base(x):
            return p3.initial_state(with_x(x), config)
    else:
        base = gradient_objective(with_x, config)
    if mode.endswith("-jvp"):
        t = jnp.eye(3)[0]
        return (lambda x: jax.jvp(base, (x,), (t,))), x0
    return base, x0


def main(argv):
    mode = argv[1] if len(argv) > 1 else "run"
    raise_for_tracing()  # as the command line and the suite's workers
    fn, x0 = program(mode)
    c0 = time.process_time()
    traced = jax.jit(fn).trace(x0)
    c1 = time.process_time()
    lowered = traced.lower()
    c2 = time.process_time()
    compiled = lowered.compile()
    c3 = time.process_time()
    print(f"phase3-gradients {mode}: trace {c1 - c0:.2f} s, lower {c2 - c1:.2f} s, compile {c3 - c2:.2f} s (CPU); "
          f"optimised HLO {len(compiled.as_text()) // 1000} kB")


if __name__ == "__main__":
    main(sys.argv)
