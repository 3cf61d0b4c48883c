"""Run-time price of computing the output channels at every evaluation of the vector field (issue 10, session 11).

Usage:
  python studies/benchmarks/channel_cost.py CASE        (e.g. phase1-baseline, phase1-rigid)

A simulation program holds the vector field twice: in the RK4 stage loop, and again in the output channels
evaluated at the saved points (``vmap`` of :func:`stariss_jax.sim.dynamics.diagnostics`), which are 40 % of the
program's HLO and a third of its compile (docs/testing.md, "Session 11"). Taking the channels from the stage
evaluations instead would compute them at every stage. This script measures that price: a compiled loop of 4000
evaluations of the vector field alone against the vector field with every channel (both fused as in
:func:`stariss_jax.sim.dynamics.derivative`, the channels summed into the carry so that they are computed), two
alternating programs of each, best of 5 calls; prints the wall time per evaluation [us].
"""

from __future__ import annotations

import sys
import time

import jax
import jax.numpy as jnp

import stariss_jax  # noqa: F401  (float64)
from stariss_jax.fusion import small_dots_fused
from stariss_jax.sim import dynamics
from stariss_jax.sim.case import load_case
from stariss_jax.sim.initial import initial_state

N_EVALUATIONS = 4000


def loop(kind: str, p, cfg, frame, prep):
    """A jitted ``y0 -> (y, channel sum)`` scan of :data:`N_EVALUATIONS` evaluations of the vector field
    (``kind = "field"``) or of the field and every channel (``"field+channels"``)."""
    field_only = small_dots_fused(lambda t, y, fr, p, prep: dynamics.evaluate(t, y, p, cfg, fr, prep)[0])
    field_and_channels = small_dots_fused(lambda t, y, fr, p, prep: dynamics.evaluate(t, y, p, cfg, fr, prep))

    def body(carry, k):
        y, acc = carry
        if kind == "field":
            dy, ch = field_only(k * 1e-3, y, frame, p, prep), 0.0
        else:
            dy, channels = field_and_channels(k * 1e-3, y, frame, p, prep)
            ch = sum(jnp.sum(v) for v in jax.tree_util.tree_leaves(channels))
        y = jax.tree_util.tree_map(lambda a, b: a + 1e-9 * b, y, dy)
        return (y, acc + ch), None

    return jax.jit(lambda y: jax.lax.scan(body, (y, 0.0), jnp.arange(N_EVALUATIONS, dtype=jnp.float64))[0])


def main(case: str) -> None:
    jax.config.update("jax_enable_compilation_cache", False)
    c = load_case(case)
    p, cfg = c.params, c.config
    y0 = initial_state(p, cfg)
    prep = dynamics.prepare(p, cfg)
    frame = dynamics.orbit_frame(0.0, p, cfg)
    res = {}
    for kind in ("field", "field+channels", "field", "field+channels"):
        f = loop(kind, p, cfg, frame, prep)
        jax.block_until_ready(f(y0))
        best = float("inf")
        for _ in range(5):
            t = time.perf_counter()
            jax.block_until_ready(f(y0))
            best = min(best, time.perf_counter() - t)
        res.setdefault(kind, []).append(round(best / N_EVALUATIONS * 1e6, 2))
    print(case, "us per evaluation", res)


if __name__ == "__main__":
    main(sys.argv[1])
