"""Compile and run cost of taking the output channels from the RK4 stages instead of a second copy of the model
(issue 10, session 13; the trade session 11 left open, docs/testing.md "Session 13", item 6).

Usage (one variant per process; the XLA backend level is the process's: ``XLA_FLAGS`` as set when it starts):
  python studies/benchmarks/channels_from_stages.py simulate   (the library's simulate)
  python studies/benchmarks/channels_from_stages.py stages     (the prototype below)

:func:`stariss_jax.sim.simulate.simulate` evaluates the channels after the integration, ``vmap``-ped over the
saved points: the compiled program holds the vector field twice. The prototype holds it once: every RK4 stage
evaluates the model with its channels (:func:`stariss_jax.sim.dynamics.evaluate`, fused and rematerialised as the
library's ``"stage"`` schedule does), and the channels of stage 1 of the first step of each save block, whose
state is the saved one, are kept. It skips the last saved point (no step starts there) and supports no discrete
updates: it measures the price, it is not a replacement. Case: ``phase1-baseline`` with the test suite's gradient
settings (10 s, 2000 RK4 steps, saved every 50, smooth limiter).

Prints one JSON line: CPU time of the first call, XLA's backend compile, tracing and lowering durations of that
call (``jax.monitoring``), the best of 3 later calls per RK4 step, and for ``stages`` the largest difference of its
channels from ``simulate``'s at the same save points, relative to each channel's largest value.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax import monitoring
from jax.flatten_util import ravel_pytree

import stariss_jax  # noqa: F401  (float64)
from stariss_jax.fusion import small_dots_fused
from stariss_jax.integrate import rk4
from stariss_jax.integrate.rk4 import grid_start
from stariss_jax.sim import dynamics
from stariss_jax.sim.case import apply_overrides, load_case
from stariss_jax.sim.discrete import has_updates
from stariss_jax.sim.initial import initial_state
from stariss_jax.sim.orbit_grid import frames_on_grid, n_grid_steps
from stariss_jax.sim.simulate import simulate
from stariss_jax.sim.summary import summarize

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _timing import best_of  # noqa: E402

CASE = "phase1-baseline"
SETS = ["config.t_end=10 s", "config.save_every=50", "config.limiter_sharpness=4.0"]  # tests/phase1_helpers.py
EVENTS = {"backend_compile_s": "/jax/core/compile/backend_compile_duration",
          "trace_s": "/jax/core/compile/jaxpr_trace_duration",
          "lower_s": "/jax/core/compile/jaxpr_to_mlir_module_duration"}


@eqx.filter_jit
def simulate_channels_from_stages(params, static, traced):
    """``(ts (n_save,), states (n_save, ...), channels (n_save, ...), summary)``: the prototype (module docstring)."""
    config = static.merge(traced)
    if has_updates(config):
        raise ValueError("the prototype supports no discrete updates")
    prep = dynamics.prepare(params, config)
    n_save, se, dt = max(1, config.n_steps // config.save_every), config.save_every, config.dt
    grid = frames_on_grid(params.orbit, config.orbit_model, config.orbit_sample_steps, dt, 0.0,
                          n_grid_steps(config.n_steps, se))
    y0 = initial_state(params, config, grid_start(grid))
    envs = jax.tree_util.tree_map(
        lambda a: jnp.stack([a[0:-1:2], a[1::2], a[2::2]], axis=1).reshape((n_save, se, 3) + a.shape[1:]), grid)
    c, b, idx = jnp.asarray(rk4._C), jnp.asarray(rk4._B), jnp.asarray(rk4._ENV)
    model = jax.checkpoint(small_dots_fused(lambda t, y, fr, p, pr: dynamics.evaluate(t, y, p, config, fr, pr)),
                           prevent_cse=False)

    def step(carry, env):
        t, y = carry
        x, unravel = ravel_pytree(y)

        def stage(sc, i):
            k_prev, acc = sc
            e = jax.tree_util.tree_map(lambda a: a[idx[i]], env)
            rate, channels = model(t + c[i] * dt, unravel(x + (c[i] * dt) * k_prev), e, params, prep)
            k = ravel_pytree(rate)[0]
            return (k, acc + b[i] * k), channels

        zero = jnp.zeros_like(x)
        (_, acc), channels = jax.lax.scan(stage, (zero, zero), jnp.arange(4))
        return (t + dt, unravel(x + dt * acc)), jax.tree_util.tree_map(lambda a: a[0], channels)

    def block(carry, env):
        saved = carry[1]
        carry, channels = jax.lax.scan(step, carry, env, length=se)
        return carry, (saved, jax.tree_util.tree_map(lambda a: a[0], channels))

    _, (ys, channels) = jax.lax.scan(block, (jnp.asarray(0.0), y0), envs, length=n_save)
    ts = jnp.arange(n_save, dtype=float) * (se * dt)
    return ts, ys, channels, summarize(ts, channels, config.t_acquire)


def main(variant: str) -> None:
    if variant not in ("simulate", "stages"):
        raise SystemExit(f"variant {variant!r}: expected 'simulate' or 'stages'")
    jax.config.update("jax_enable_compilation_cache", False)
    durations: dict[str, float] = {}
    monitoring.register_event_duration_secs_listener(
        lambda event, d, **kw: durations.__setitem__(event, durations.get(event, 0.0) + d))
    c = load_case(CASE)
    p, config = apply_overrides(c.params, c.config, SETS)
    static, traced = config.split()
    if variant == "simulate":
        run = lambda: simulate(p, config).summary["rms_root_moment_Nm"]  # noqa: E731
    else:
        run = lambda: simulate_channels_from_stages(p, static, traced)[3]["rms_root_moment_Nm"]  # noqa: E731
    t = time.process_time()
    jax.block_until_ready(run())
    res = {"variant": variant, "first_call_cpu_s": time.process_time() - t}
    res.update({k: durations.get(e, 0.0) for k, e in EVENTS.items()})
    res["us_per_step"] = best_of(run, 3) / config.n_steps * 1e6
    if variant == "stages":
        channels = simulate_channels_from_stages(p, static, traced)[2]
        ref = simulate(p, config).channels
        res["channels_max_rel_diff"] = max(
            float(np.max(np.abs(np.asarray(channels[k]) - np.asarray(ref[k])[:-1])) / (np.max(np.abs(ref[k])) or 1.0))
            for k in channels)
    res.update(jax=jax.__version__, date=time.strftime("%Y-%m-%d"))
    print(json.dumps(res))


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else "stages")
