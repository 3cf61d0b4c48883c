"""Timing helpers shared by the benchmark scripts (best of repeated calls of compiled JAX functions)."""

from __future__ import annotations

import time

import jax


def best_of(fn, repeats=3):
    """Smallest wall time [s] of ``repeats`` calls of ``fn`` (results blocked until ready)."""
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        jax.block_until_ready(fn())
        out.append(time.perf_counter() - t)
    return min(out)


def timed_first(fn):
    """Wall time [s] of one call of ``fn`` (the first call of a jitted function: compile + run)."""
    t = time.perf_counter()
    jax.block_until_ready(fn())
    return time.perf_counter() - t
