"""Number of XLA operations per vector-field evaluation (issue 10's op count) and per RK4 step.

Usage: python studies/benchmarks/count_ops.py [CASE ...]   (default: phase1-baseline phase1-rigid)

Counts the instructions of the ENTRY computation of ``jax.jit(derivative).lower(...).compile().as_text()`` (the
vector field with the orbit frame given, as the RK4 stages call it), and the instructions of the compiled RK4
step (``rk4_step`` under jit): both are what XLA's CPU runtime dispatches one by one, each with a fixed cost of
roughly 0.1-0.15 us on the benchmark machine. Deterministic (no timing), so it is the figure to compare across
machines and loads. Prints one JSON line per case.
"""

from __future__ import annotations

import json
import re
import sys

import jax

import stariss_jax  # noqa: F401  (float64)
from stariss_jax.integrate.rk4 import rk4_step
from stariss_jax.sim import dynamics
from stariss_jax.sim.case import load_case
from stariss_jax.sim.initial import initial_state


def entry_instructions(hlo_text: str) -> int:
    """Instructions of the ENTRY computation of an optimised HLO module's text (parameters and the ROOT
    included, as XLA lists them)."""
    m = re.search(r"^ENTRY [^\n]*\{\n(.*?)^\}", hlo_text, flags=re.S | re.M)
    if m is None:
        raise ValueError("no ENTRY computation in the HLO text")
    return sum(1 for line in m.group(1).splitlines() if "=" in line)


def count(case_name: str) -> dict:
    case = load_case(case_name)
    p, cfg = case.params, case.config
    static, traced = (cfg.split() if hasattr(cfg, "split") else (cfg, {}))
    y0 = initial_state(p, cfg)
    frame = dynamics.orbit_frame(0.0, p, cfg)

    def merged(traced):
        # the code before issue 10 (run with PYTHONPATH for the "before" column) has no Config.split: its whole
        # config is static and ``traced`` is empty
        return static.merge(traced) if traced else static

    # the modal integrals are computed once per simulation, not per evaluation: count the field with them given
    prep = dynamics.prepare(p, cfg)

    def field_prepped(t, y, frame, p, prep, traced):
        return dynamics.derivative(t, y, p, merged(traced), frame, prep)

    hlo = jax.jit(field_prepped).lower(0.0, y0, frame, p, prep, traced).compile().as_text()
    env = jax.tree_util.tree_map(lambda a: jax.numpy.stack([a, a, a]), frame)

    def step(y, p, prep, traced, env):
        c = merged(traced)
        return rk4_step(lambda t, yy, e: dynamics.derivative(t, yy, p, c, e, prep), 0.0, y, c.dt, env)

    hlo_step = jax.jit(step).lower(y0, p, prep, traced, env).compile().as_text()
    return {"case": case_name, "ops_per_evaluation": entry_instructions(hlo),
            "ops_rk4_step_entry": entry_instructions(hlo_step),
            "computations_rk4_step": hlo_step.count("\n%") + hlo_step.count("\nENTRY")}


if __name__ == "__main__":
    for name in sys.argv[1:] or ["phase1-baseline", "phase1-rigid"]:
        print(json.dumps(count(name)), flush=True)
