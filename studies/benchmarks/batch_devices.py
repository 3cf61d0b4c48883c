"""A vmap batch on one CPU device against the same batch sharded over the host's CPU devices (issue 10).

Usage:
  python studies/benchmarks/batch_devices.py [--batch 1024] [--steps 200] [--repeats 3]
  XLA_FLAGS=--xla_force_host_platform_device_count=2 python studies/benchmarks/batch_devices.py ...

The program is ``bench_flexible.py batch``'s: ``jit(vmap(simulate))`` of ``phase1-baseline`` over
``arrays.stiffness_scale``. With more than one device the batch axis of the input is placed with a
``NamedSharding`` over all of them, and ``jit`` partitions the run (each device integrates its share). Prints one
JSON line: devices, the best wall time, the process CPU / wall ratio of that call (how many cores it kept busy),
the cost per configuration-step and the throughput, and a checksum of the outputs (the same for both layouts to
round-off). Session 10 (BENCHMARKS.md): one device already keeps both cores busy, two devices gain nothing beyond
the noise.
"""

from __future__ import annotations

import argparse
import json
import time

import jax
import jax.numpy as jnp
import numpy as np
from jax.sharding import Mesh, NamedSharding, PartitionSpec

import stariss_jax  # noqa: F401  (float64)
from stariss_jax.sim.case import load_case
from stariss_jax.sim.model import set_path
from stariss_jax.sim.simulate import simulate


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--batch", type=int, default=1024)
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    c = load_case("phase1-baseline")
    cfg = c.config.replace(t_end=a.steps * c.config.dt, save_every=100)
    p = c.params
    run = jax.jit(jax.vmap(lambda s: simulate(set_path(p, "arrays.stiffness_scale", s), cfg).summary[
        "rms_root_moment_Nm"]))
    k = jnp.linspace(0.5, 2.0, a.batch)
    devices = jax.devices()
    if len(devices) > 1:
        k = jax.device_put(k, NamedSharding(Mesh(np.array(devices), ("batch",)), PartitionSpec("batch")))
    t = time.perf_counter()
    out = jax.block_until_ready(run(k))
    first = time.perf_counter() - t
    best, cpu = float("inf"), float("nan")
    for _ in range(a.repeats):
        t, c0 = time.perf_counter(), time.process_time()
        jax.block_until_ready(run(k))
        wall = time.perf_counter() - t
        if wall < best:
            best, cpu = wall, time.process_time() - c0
    print(json.dumps(dict(devices=len(devices), batch=a.batch, steps=a.steps, first_call_s=first, best_s=best,
                          cpu_over_wall=cpu / best, us_per_config_step=best / a.steps / a.batch * 1e6,
                          config_steps_per_s=a.steps * a.batch / best, checksum=float(jnp.sum(out)),
                          date=time.strftime("%Y-%m-%dT%H:%M:%S"))))


if __name__ == "__main__":
    main()
