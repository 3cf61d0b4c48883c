"""Benchmark: Brouwer-Lyddane propagations per second for a vmapped batch of 10^5 orbits on this CPU.

Usage: ``python studies/benchmarks/bench_orbit.py [--n 100000] [--repeat 5] [--out studies/benchmarks/results/orbit.md]``

Each orbit of the batch gets its own mean elements and its own time (one propagation = one ECI position and
velocity).  Times are the best of ``--repeat`` runs after a warm-up (compilation excluded, reported apart).
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import subprocess
import time

import numpy as np

import stariss_jax  # noqa: F401  (float64, CPU)
import jax
import jax.numpy as jnp

from stariss_jax.orbit import mean_to_osculating, propagate


def _cpu_model() -> str:
    try:
        out = subprocess.run(["lscpu"], capture_output=True, text=True, check=True).stdout
        for line in out.splitlines():
            if line.startswith("Model name"):
                return line.split(":", 1)[1].strip()
    except Exception:  # pragma: no cover
        pass
    return platform.processor() or "unknown"


def _batch(n: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    els = np.stack([rng.uniform(6.7e6, 8.0e6, n), rng.uniform(0.0, 0.05, n), rng.uniform(0.0, 3.0, n),
                    rng.uniform(0, 2 * np.pi, n), rng.uniform(0, 2 * np.pi, n), rng.uniform(0, 2 * np.pi, n)], axis=-1)
    return jnp.asarray(els), jnp.asarray(rng.uniform(0.0, 86400.0, n))


def _time(fn, *args, repeat: int):
    t0 = time.perf_counter()
    jax.block_until_ready(fn(*args))
    first = time.perf_counter() - t0
    best = np.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        jax.block_until_ready(fn(*args))
        best = min(best, time.perf_counter() - t0)
    return first - best, best


def main(argv=None):
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--n", type=int, default=100_000)
    p.add_argument("--repeat", type=int, default=5)
    p.add_argument("--out", default=None)
    args = p.parse_args(argv)
    els, t = _batch(args.n)
    cases = {
        "propagate (energy-consistent, default)": jax.jit(jax.vmap(propagate)),
        "propagate (default + J3..J5 short period)": jax.jit(jax.vmap(
            lambda x, tt: propagate(x, tt, zonal_short_period=True))),
        "propagate (plain Brouwer-Lyddane)": jax.jit(jax.vmap(lambda x, tt: propagate(x, tt, energy_correction=False))),
        "mean_to_osculating only": jax.jit(jax.vmap(lambda x, tt: mean_to_osculating(x))),
    }
    rows = []
    for name, fn in cases.items():
        comp, best = _time(fn, els, t, repeat=args.repeat)
        rows.append((name, best, args.n / best, comp))
        print(f"{name:42s} {best * 1e3:9.1f} ms  {args.n / best:12.3e} /s  (compile ~{comp:.1f} s)", flush=True)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    text = [
        "# Orbit generator benchmark (Brouwer-Lyddane, J2..J5)",
        "",
        f"- date (UTC): {datetime.datetime.now(datetime.timezone.utc).strftime('%Y-%m-%d %H:%M')}",
        f"- CPU (lscpu model name): {_cpu_model()}; cores visible: {os.cpu_count()}; "
        f"1-min load average at the end: {load:.1f} (machine shared with other jobs)",
        f"- jax {jax.__version__}, float64, backend {jax.default_backend()}",
        f"- batch: {args.n} orbits, one (elements, t) pair each, `jax.jit(jax.vmap(...))`, best of {args.repeat}",
        "- command: `PYTHONPATH=. python studies/benchmarks/bench_orbit.py`",
        "",
        "| function | time per batch [ms] | propagations per second | compile [s] |",
        "|---|---|---|---|",
    ]
    for name, best, rate, comp in rows:
        text.append(f"| {name} | {best * 1e3:.1f} | {rate:.3g} | {comp:.1f} |")
    text.append("")
    if args.out:
        with open(args.out, "w") as f:
            f.write("\n".join(text))
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
