"""Benchmark of the flexible-array baseline (issue 3 targets), one measurement per process.

Usage:
  python studies/benchmarks/bench_flexible.py single [--steps 4000] [--orbit brouwer|circular] [--case phase1-baseline]
  python studies/benchmarks/bench_flexible.py batch  [--batch 1024] [--steps 1000]
  python studies/benchmarks/bench_flexible.py grad   [--steps 100000] [--checkpoint stage|step|block|step+block|none]
Prints one JSON line. Timings are the best of repeated calls of an already compiled function; ``grad`` reports the
forward time, the reverse-mode gradient time (value and gradient of ``rms_root_moment_Nm`` with respect to
``arrays.stiffness_scale``) and the process's peak resident memory (``ru_maxrss``), which includes compilation.
``--checkpoint`` picks the reverse-mode checkpoint schedule of the RK4 path
(``stariss_jax.sim.simulate.RK4_CHECKPOINT``, a static argument of simulate's program; default: the package's); run
one process per schedule to compare compilation and peak memory, and ``grad_parts.py`` to compare their times
interleaved in one process.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path
import json
import platform
import resource
import time

import jax
import jax.numpy as jnp

import stariss_jax  # noqa: F401
from stariss_jax.sim.case import load_case
from stariss_jax.sim.model import set_path
from stariss_jax.integrate.rk4 import CHECKPOINT_SCHEDULES
from stariss_jax.sim import simulate as simulate_module
from stariss_jax.sim.simulate import simulate

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import best_of as _best  # noqa: E402
from _timing import timed_first as _timed_first  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("mode", choices=["single", "batch", "grad"])
    ap.add_argument("--case", default="phase1-baseline")
    ap.add_argument("--steps", type=int, default=None)
    ap.add_argument("--batch", type=int, default=1024)
    ap.add_argument("--orbit", default="brouwer")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--checkpoint", choices=CHECKPOINT_SCHEDULES, default=None)
    a = ap.parse_args()
    if a.checkpoint is not None:
        simulate_module.RK4_CHECKPOINT = a.checkpoint  # read at every call of simulate (a static argument)
    c = load_case(a.case)
    steps = a.steps or {"single": 4000, "batch": 1000, "grad": 100000}[a.mode]
    save_every = 100 if a.mode != "grad" else 1000
    cfg = c.config.replace(t_end=steps * c.config.dt, save_every=save_every, orbit_model=a.orbit)
    p = c.params
    res = {"mode": a.mode, "case": a.case, "orbit_model": a.orbit, "steps": steps, "dt_s": cfg.dt,
           "checkpoint": simulate_module.RK4_CHECKPOINT,
           "array_model": cfg.array_model, "n_modes": int(p.arrays.frequency.shape[1]) if cfg.array_model != "rigid" else 0}
    if a.mode == "single":
        run = jax.jit(lambda q: simulate(q, cfg).summary["rms_root_moment_Nm"])
        res["compile_s"] = _timed_first(lambda: run(p))
        res["us_per_step"] = _best(lambda: run(p), a.repeats) / steps * 1e6
    elif a.mode == "batch":
        k = jnp.linspace(0.5, 2.0, a.batch)
        run = jax.jit(jax.vmap(lambda s: simulate(set_path(p, "arrays.stiffness_scale", s), cfg).summary["rms_root_moment_Nm"]))
        res["batch"] = a.batch
        res["compile_s"] = _timed_first(lambda: run(k))
        tb = _best(lambda: run(k), a.repeats)
        res["us_per_config_step"] = tb / steps / a.batch * 1e6
        res["config_steps_per_s"] = steps * a.batch / tb
    else:
        fwd = jax.jit(lambda s: simulate(set_path(p, "arrays.stiffness_scale", s), cfg).summary["rms_root_moment_Nm"])
        grad = jax.jit(jax.value_and_grad(lambda s: simulate(set_path(p, "arrays.stiffness_scale", s), cfg).summary["rms_root_moment_Nm"]))
        x = jnp.asarray(1.0)
        res["compile_forward_s"] = _timed_first(lambda: fwd(x))
        res["forward_s"] = _best(lambda: fwd(x), a.repeats)
        res["compile_grad_s"] = _timed_first(lambda: grad(x))
        res["grad_s"] = _best(lambda: grad(x), a.repeats)
        res["grad_over_forward"] = res["grad_s"] / res["forward_s"]
        res["peak_rss_GB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6
    res.update(jax=jax.__version__, machine=platform.machine(), date=time.strftime("%Y-%m-%d"))
    print(json.dumps(res))


if __name__ == "__main__":
    main()
