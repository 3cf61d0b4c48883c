"""Benchmark: microseconds per RK4 step of phase1-baseline, single run and per configuration in a vmap batch.

Usage: python studies/benchmarks/bench_phase1.py [--batch 256] [--steps 4000] [--orbit brouwer|circular]
Prints JSON. Compile time is measured separately and excluded from the per-step numbers (each timing is the
best of three repeats of an already compiled call).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
import json
import platform
import time

import jax
import jax.numpy as jnp
import numpy as np

import stariss_jax  # noqa: F401
from stariss_jax.sim.case import load_case
from stariss_jax.sim.model import set_path
from stariss_jax.sim.simulate import simulate

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import best_of as _best  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--orbit", default="brouwer")
    ap.add_argument("--case", default="phase1-baseline")
    a = ap.parse_args()
    c = load_case(a.case)
    cfg = c.config.replace(t_end=a.steps * c.config.dt, save_every=100, orbit_model=a.orbit)
    p = c.params
    t = time.perf_counter()
    jax.block_until_ready(simulate(p, cfg).ts)
    compile_single = time.perf_counter() - t
    single = _best(lambda: simulate(p, cfg).ts)
    k = jnp.linspace(1.0, 4.0, a.batch)
    batched = jax.jit(jax.vmap(lambda kr: simulate(set_path(p, "acs.k_rate", kr), cfg).summary["rms_pointing_error_deg"]))
    t = time.perf_counter()
    jax.block_until_ready(batched(k))
    compile_batch = time.perf_counter() - t
    tb = _best(lambda: batched(k), repeats=2)
    res = {
        "case": a.case,
        "orbit_model": a.orbit,
        "steps": a.steps,
        "dt_s": cfg.dt,
        "single_us_per_step": single / a.steps * 1e6,
        "batch": a.batch,
        "batch_us_per_config_step": tb / a.steps / a.batch * 1e6,
        "batch_config_steps_per_s": a.steps * a.batch / tb,
        "compile_single_s": compile_single,
        "compile_batch_s": compile_batch,
        "jax": jax.__version__,
        "machine": platform.processor() or platform.machine(),
        "cpus": len(jax.devices("cpu")),
    }
    print(json.dumps(res, indent=2))


if __name__ == "__main__":
    np.set_printoptions(precision=4)
    main()
