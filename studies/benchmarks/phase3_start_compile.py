"""Trace, lowering and compile cost of the Phase III programs that hold the steady-spin start (issue 10, session 14).

Usage:
  python studies/benchmarks/phase3_start_compile.py {start,start-jvp,run,run-jvp} [CASE]   (default phase3-free)

Builds the program of the ``phase3-gradients`` verify case (``phase3-free`` with the wobble damper, 200 steps,
outputs every 20; :func:`stariss_jax.verify.cases_phase3.case_phase3_gradients`) or its parts, as a function of
``x = (initial.spin_rate, fixed_flex.stiffness_scale, wobble.k_lag)``:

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

import equinox as eqx
import jax
import jax.numpy as jnp

import stariss_jax  # noqa: F401  (float64)
from stariss_jax.gc_thresholds import raise_for_tracing
from stariss_jax.sim import phase3 as p3

OBJECTIVES = ("peak_root_moment_Nm", "final_coning_angle_deg")


def program(mode: str, case: str):
    """``(fn, x0)``: the function of ``mode`` (module docstring) and its argument."""
    _, P, C, _ = p3.load_phase3_case(case)
    C = C.replace(wobble=True, n_steps=200, save_every=20)
    P = eqx.tree_at(lambda p: p.wobble.eps_rate, P, jnp.asarray(1.0))
    get = (lambda p: p.initial.spin_rate, lambda p: p.fixed_flex.stiffness_scale, lambda p: p.wobble.k_lag)
    x0 = jnp.stack([jnp.asarray(g(P), dtype=jnp.float64) for g in get])

    def with_x(x):
        return eqx.tree_at(lambda q: tuple(g(q) for g in get), P, tuple(x[i] for i in range(3)))

    def start(x):
        return p3.initial_state(with_x(x), C)

    def run(x):
        ts, _, ch = p3.simulate(with_x(x), C)
        s = p3.summary(ts, ch)
        return jnp.stack([s[k] for k in OBJECTIVES])

    base = {"start": start, "run": run}[mode.removesuffix("-jvp")]
    if mode.endswith("-jvp"):
        t = jnp.eye(3)[0]
        return (lambda x: jax.jvp(base, (x,), (t,))), x0
    return base, x0


def main(argv):
    mode = argv[1] if len(argv) > 1 else "run"
    case = argv[2] if len(argv) > 2 else "phase3-free"
    raise_for_tracing()  # as the command line and the suite's workers
    fn, x0 = program(mode, case)
    c0 = time.process_time()
    traced = jax.jit(fn).trace(x0)
    c1 = time.process_time()
    lowered = traced.lower()
    c2 = time.process_time()
    compiled = lowered.compile()
    c3 = time.process_time()
    print(f"{case} {mode}: trace {c1 - c0:.2f} s, lower {c2 - c1:.2f} s, compile {c3 - c2:.2f} s (CPU); "
          f"optimised HLO {len(compiled.as_text()) // 1000} kB")


if __name__ == "__main__":
    main(sys.argv)
