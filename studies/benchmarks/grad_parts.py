"""What the reverse-mode gradient of ``rms_root_moment_Nm`` is made of (issue 10), one process, interleaved.

Usage:
  python studies/benchmarks/grad_parts.py [--steps 20000] [--repeats 3] [--schedules step,stage]
                                          [--only forward,sweep,reverse,grad] [--case phase1-baseline]

For each checkpoint schedule (``stariss_jax.sim.simulate.RK4_CHECKPOINT``, a static argument of the compiled
program) it compiles, in one process:

- ``forward``: the plain forward run of the objective;
- ``sweep``: the forward sweep of the gradient program, ``jax.vjp(F, s)`` returning its residuals (for ``"step"``
  the carry of every step);
- ``reverse``: the reverse sweep alone, the ``vjp`` function of ``sweep`` applied to 1.0 (recompute + transpose);
- ``grad``: ``jax.value_and_grad(F)`` as one program (what ``bench_flexible.py grad`` times).

and then times them round-robin ``--repeats`` times (every program once per round, so that a change of the
machine's load hits all of them alike) and prints the best wall and process CPU time of each, per step and as a
ratio to the forward run (the forward program is the same under every schedule, so it is compiled for the first
one only), as one JSON line. ``F(s)`` is ``simulate`` of ``--case`` with ``arrays.stiffness_scale = s``, outputs
every 1000 steps, the objective ``summary["rms_root_moment_Nm"]``.
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import jax
import jax.numpy as jnp

import stariss_jax  # noqa: F401  (float64)
from stariss_jax.sim import simulate as simulate_module
from stariss_jax.sim.case import load_case
from stariss_jax.sim.model import set_path
from stariss_jax.sim.simulate import simulate


def _loadavg() -> str:
    with open("/proc/loadavg") as fh:
        return " ".join(fh.read().split()[:3])


def programs(case: str, steps: int):
    """``{name: callable}`` of the four programs (see the module docstring), not yet compiled."""
    c = load_case(case)
    cfg = c.config.replace(t_end=steps * c.config.dt, save_every=1000)
    p = c.params

    def F(s):
        return simulate(set_path(p, "arrays.stiffness_scale", s), cfg).summary["rms_root_moment_Nm"]

    x = jnp.asarray(1.0)
    fwd = jax.jit(F)
    sweep = jax.jit(lambda s: jax.vjp(F, s))
    bwd = jax.jit(lambda vjp_fn: vjp_fn(jnp.asarray(1.0)))
    grad = jax.jit(jax.value_and_grad(F))
    held = {}

    def run_sweep():
        held["vjp"] = sweep(x)
        return held["vjp"]

    def run_bwd():
        if "vjp" not in held:
            run_sweep()
        return bwd(held["vjp"][1])

    return {"forward": lambda: fwd(x), "sweep": run_sweep, "reverse": run_bwd, "grad": lambda: grad(x)}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--case", default="phase1-baseline")
    ap.add_argument("--steps", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--schedules", default="step")
    ap.add_argument("--only", default="forward,sweep,reverse,grad", help="which programs to compile and time")
    a = ap.parse_args()
    only = a.only.split(",")
    res = {"case": a.case, "steps": a.steps, "load_start": _loadavg()}
    progs, compile_s = {}, {}
    for j, sch in enumerate(a.schedules.split(",")):
        simulate_module.RK4_CHECKPOINT = sch  # a static argument of simulate's program: takes effect here
        for name, fn in programs(a.case, a.steps).items():
            if name not in only or (name == "forward" and j > 0):  # the forward program is the same for all
                continue
            key = f"{sch}:{name}"
            t = time.perf_counter()
            jax.block_until_ready(fn())
            compile_s[key] = time.perf_counter() - t
            progs[key] = fn
    res["compile_plus_first_run_s"] = compile_s
    best = {k: float("inf") for k in progs}
    cpu = {k: float("inf") for k in progs}
    for _ in range(a.repeats):
        for k, fn in progs.items():
            t, c = time.perf_counter(), time.process_time()
            out = jax.block_until_ready(fn())
            best[k] = min(best[k], time.perf_counter() - t)
            cpu[k] = min(cpu[k], time.process_time() - c)
            if k.endswith(":grad"):
                res[f"{k}_value"] = [float(v) for v in jax.tree_util.tree_leaves(out)]
    res["best_s"] = best
    res["best_cpu_s"] = cpu  # process CPU time of the call (all threads): less sensitive to the machine's load
    res["us_per_step"] = {k: v / a.steps * 1e6 for k, v in best.items()}
    fwd = min((v for k, v in best.items() if k.endswith(":forward")), default=None)
    if fwd:
        res["over_forward"] = {k: v / fwd for k, v in best.items()}
        fwd_cpu = min(v for k, v in cpu.items() if k.endswith(":forward"))
        res["cpu_over_forward"] = {k: v / fwd_cpu for k, v in cpu.items()}
    import resource

    res["peak_rss_GB"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e6
    res["load_end"] = _loadavg()
    res.update(jax=jax.__version__, machine=platform.machine(), date=time.strftime("%Y-%m-%dT%H:%M:%S"))
    print(json.dumps(res))


if __name__ == "__main__":
    main()
