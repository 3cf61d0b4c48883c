"""Where the cost per configuration of a vmap batch stops falling (issue 10): B = 1, 16, 128, 1024.

Usage: python studies/benchmarks/batch_profile.py [--case phase1-baseline] [--batches 1,16,128,1024] [--steps 200]
       [--what stiffness|modal]

For each batch size B it measures, for one RK4 step of the vmapped system:

* the wall time per configuration-step of a compiled ``simulate`` batch (``--steps`` RK4 steps, best of 2);
* XLA's own cost model of the compiled vmapped vector field (``compiled.cost_analysis()``: floating-point
  operations and bytes accessed), per configuration and per evaluation (the field is evaluated four times per
  step), and the number of ENTRY instructions (kernels dispatched per evaluation, independent of B);
* from those, the achieved arithmetic rate (Gflop/s) and memory traffic (GB/s) of the batch.

``--what stiffness`` sweeps ``arrays.stiffness_scale`` (the modal integrals are shared by every configuration:
the big contractions are matrix products against a common operand); ``--what modal`` perturbs the arrays' modal
frequencies and shapes per configuration (the Monte Carlo case: every operand is batched). Prints one JSON line per
B and a markdown table.
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import equinox as eqx
import jax
import jax.numpy as jnp

import stariss_jax  # noqa: F401  (float64)
from stariss_jax.sim import dynamics
from stariss_jax.sim.case import load_case
from stariss_jax.sim.initial import initial_state
from stariss_jax.sim.model import set_path
from stariss_jax.sim.simulate import simulate

from count_ops import entry_instructions  # noqa: E402  (same folder)


def _params_batch(p, what: str, B: int):
    s = jnp.linspace(0.5, 2.0, B)
    if what == "stiffness":
        return jax.vmap(lambda si: set_path(p, "arrays.stiffness_scale", si))(s)
    def one(si):
        arr = p.arrays
        arr = eqx.tree_at(lambda a: a.frequency, arr, arr.frequency * jnp.sqrt(si))
        arr = eqx.tree_at(lambda a: a.shapes, arr, arr.shapes * (1.0 + 0.01 * (si - 1.0)))
        return eqx.tree_at(lambda q: q.arrays, p, arr)

    return jax.vmap(one)(s)


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--case", default="phase1-baseline")
    ap.add_argument("--batches", default="1,16,128,1024")
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--what", choices=["stiffness", "modal"], default="stiffness")
    ap.add_argument("--cost-only", action="store_true",
                    help="only XLA's cost model of the vmapped field (deterministic; no timing, for a loaded machine)")
    a = ap.parse_args()
    case = load_case(a.case)
    p0 = case.params
    cfg = case.config.replace(t_end=a.steps * case.config.dt, save_every=a.steps // 4)
    rows = []
    for B in [int(b) for b in a.batches.split(",")]:
        pb = _params_batch(p0, a.what, B)
        wall = first = float("nan")
        if not a.cost_only:
            run = jax.jit(jax.vmap(lambda q: simulate(q, cfg).summary["rms_root_moment_Nm"]))
            t = time.perf_counter()
            jax.block_until_ready(run(pb))
            first = time.perf_counter() - t
            wall = float("inf")
            for _ in range(2):
                t = time.perf_counter()
                jax.block_until_ready(run(pb))
                wall = min(wall, time.perf_counter() - t)
        # the vector field alone, vmapped, with the per-simulation preparation given (as the RK4 stages see it)
        y0 = jax.vmap(lambda q: initial_state(q, cfg))(pb)
        frame = dynamics.orbit_frame(0.0, p0, cfg)
        prep = jax.vmap(lambda q: dynamics.prepare(q, cfg))(pb)
        field = jax.jit(jax.vmap(lambda y, q, pr: dynamics.derivative(0.0, y, q, cfg, frame, pr)))
        comp = field.lower(y0, pb, prep).compile()
        ca = comp.cost_analysis()
        ca = ca[0] if isinstance(ca, (list, tuple)) else ca
        flops = float(ca.get("flops", float("nan")))
        nbytes = float(ca.get("bytes accessed", float("nan")))
        us = wall / a.steps / B * 1e6
        row = {"B": B, "us_per_config_step": us, "config_steps_per_s": 1e6 / us, "first_call_s": first,
               "entry_instructions": entry_instructions(comp.as_text()),
               "flops_per_config_eval": flops / B, "bytes_per_config_eval": nbytes / B,
               "achieved_gflops": 4 * flops / B / us * 1e-3, "achieved_GBps": 4 * nbytes / B / us * 1e-3}
        rows.append(row)
        print(json.dumps(row), flush=True)
    print(f"\n{a.case}, sweep of {a.what}, {a.steps} RK4 steps, jax {jax.__version__}, {platform.processor() or platform.machine()}, "
          f"{time.strftime('%Y-%m-%d %H:%M')}\n")
    print("| B | us / config-step | config-steps / s | kernels / eval | kflop / config-eval | kB / config-eval | "
          "Gflop/s | GB/s |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        print(f"| {r['B']} | {r['us_per_config_step']:.1f} | {r['config_steps_per_s']:.2e} | {r['entry_instructions']} | "
              f"{r['flops_per_config_eval'] / 1e3:.1f} | {r['bytes_per_config_eval'] / 1e3:.1f} | "
              f"{r['achieved_gflops']:.2f} | {r['achieved_GBps']:.2f} |")


if __name__ == "__main__":
    main()
