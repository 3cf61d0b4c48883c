"""Interleaved A/B timing of RK4-step variants in one process (for a shared, noisy machine).

Usage: python studies/benchmarks/ab_step.py CASE VARIANT [VARIANT ...] [--rounds R] [--steps N]

Each variant is a function that patches the integrator before tracing (see ``VARIANTS``); each is compiled once
through its own ``jax.jit`` of :func:`stariss_jax.sim.simulate._simulate` (lower + compile time is reported), then
the compiled programs are called in turn, round after round (A B C A B C ...), so that every variant sees the
same machine load. Prints one JSON line per variant: min and median wall and process CPU time per step over the
rounds, the compile time, and ``max_diff``: the largest difference of its saved states from the first variant's,
relative to the largest magnitude of the first variant's (``--save FILE.npy`` writes those, flattened, to compare
across processes, e.g. with and without ``STARISS_XLA_FLAGS=0``).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import statistics
import time

import jax
import jax.numpy as jnp
import numpy as np

import stariss_jax  # noqa: F401  (float64)
from stariss_jax import fusion, linalg
from stariss_jax.integrate import rk4
from stariss_jax.sim import simulate as S
from stariss_jax.sim.case import load_case


@contextlib.contextmanager
def _patched(obj, name, value):
    old = getattr(obj, name)
    setattr(obj, name, value)
    try:
        yield
    finally:
        setattr(obj, name, old)


def _scan_stages(unroll):
    """The stage scan of ``rk4_step`` (as of session 8) with ``unroll`` passed to ``lax.scan``."""
    from jax.flatten_util import ravel_pytree

    def step(f, t, y, dt, env=None):
        c, b, idx = jnp.asarray(rk4._C), jnp.asarray(rk4._B), jnp.asarray(rk4._ENV)
        x, unravel = ravel_pytree(y)

        def stage(carry, i):
            k_prev, acc = carry
            x_i = x + (c[i] * dt) * k_prev
            e = None if env is None else jax.tree_util.tree_map(lambda a: a[idx[i]], env)
            k = f(t + c[i] * dt, unravel(x_i)) if e is None else f(t + c[i] * dt, unravel(x_i), e)
            k = ravel_pytree(k)[0]
            return (k, acc + b[i] * k), None

        zero = jnp.zeros_like(x)
        (_, acc), _ = jax.lax.scan(stage, (zero, zero), jnp.arange(4), unroll=unroll)
        return unravel(x + dt * acc)

    return step


def _unrolled_stages(f, t, y, dt, env=None):
    """The four stages written out (``f`` traced four times)."""
    from jax.flatten_util import ravel_pytree

    x, unravel = ravel_pytree(y)
    k = acc = None
    for i in range(4):
        x_i = x if i == 0 else x + (rk4._C[i] * dt) * k
        e = None if env is None else jax.tree_util.tree_map(lambda a: a[rk4._ENV[i]], env)
        k = f(t + rk4._C[i] * dt, unravel(x_i)) if e is None else f(t + rk4._C[i] * dt, unravel(x_i), e)
        k = ravel_pytree(k)[0]
        acc = rk4._B[i] * k if acc is None else acc + rk4._B[i] * k
    return unravel(x + dt * acc)


def _gauss_jordan_block2(M, rhs):
    """Elimination of 2 x 2 diagonal blocks with their closed-form inverse (half the pivot steps), each step one
    elementwise expression."""
    n = M.shape[0]
    d = 1.0 / jnp.sqrt(jnp.diagonal(M))
    A = jnp.concatenate([M * d[:, None] * d[None, :], d[:, None] * rhs], axis=1)
    rows = jnp.arange(n)[:, None]
    pivots = [jnp.diagonal(M)]
    k = 0
    while k < n:
        if k + 1 < n:
            a, b, c, e = A[k, k], A[k, k + 1], A[k + 1, k], A[k + 1, k + 1]
            det = a * e - b * c
            pivots += [a[None], (det / a)[None]]
            r0, r1 = A[k:k + 1, :], A[k + 1:k + 2, :]
            n0, n1 = e * r0 - b * r1, a * r1 - c * r0
            upd = A - (A[:, k:k + 1] * n0 + A[:, k + 1:k + 2] * n1) / det
            A = jnp.where(rows == k, n0 / det, jnp.where(rows == k + 1, n1 / det, upd))
            k += 2
        else:
            piv = A[k, k]
            pivots.append(piv[None])
            A = jnp.where(rows == k, A[k:k + 1, :] / piv, A - (A[:, k:k + 1] * A[k:k + 1, :]) / piv)
            k += 1
    return d[:, None] * A[:, n:], jnp.min(jnp.concatenate(pivots))


def _step_scan_unrolled(unroll, save_every=100):
    """``lax.scan`` with ``unroll`` added to the scans of length ``save_every`` (the step loop of ``rk4_solve``,
    for measurement only: it patches ``jax.lax.scan`` as the integrator module sees it)."""
    import types

    real = jax.lax.scan

    def scan(f, init, xs=None, length=None, **kw):
        if length == save_every and "unroll" not in kw:
            kw["unroll"] = unroll
        return real(f, init, xs, length=length, **kw)

    fake = types.SimpleNamespace(**{k: getattr(jax, k) for k in ("tree_util", "checkpoint", "vmap")},
                                 lax=types.SimpleNamespace(scan=scan))
    return _patched(rk4, "jax", fake)


VARIANTS = {
    "current": lambda: contextlib.nullcontext(),  # the code as it is
    "steps-unroll2": lambda: _step_scan_unrolled(2),
    "fuse8k": lambda: _patched(fusion, "MAX_ELEMENTS", 8192),
    "unroll-stages": lambda: _patched(rk4, "rk4_step", _unrolled_stages),
    "gj-block2": lambda: _patched(linalg, "_gauss_jordan", _gauss_jordan_block2),
    "scan-unroll": lambda: _patched(rk4, "rk4_step", _scan_stages(True)),
}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("case")
    ap.add_argument("variants", nargs="+")
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--steps", type=int, default=4000)
    ap.add_argument("--save", help="write the first variant's saved states to this .npy file")
    a = ap.parse_args()
    c = load_case(a.case)
    cfg = c.config.replace(t_end=a.steps * c.config.dt, save_every=100)
    static, traced = cfg.split()
    progs, compile_s = {}, {}
    for v in a.variants:
        with VARIANTS[v]():
            fn = jax.jit(lambda p, tr: S._simulate(p, static.merge(tr), None, jnp.asarray(0.0)).states)
            t = time.perf_counter()
            progs[v] = fn.lower(c.params, traced).compile()
            compile_s[v] = time.perf_counter() - t
    ref = None
    wall = {v: [] for v in a.variants}
    cpu = {v: [] for v in a.variants}
    diff = {}
    for v in a.variants:  # warm-up and values
        states = jax.block_until_ready(progs[v](c.params, traced))
        out = np.concatenate([np.ravel(x) for x in jax.tree_util.tree_leaves(states)])
        if ref is None and a.save:
            np.save(a.save, out)
        ref = out if ref is None else ref
        diff[v] = float(np.max(np.abs(out - ref)) / np.max(np.abs(ref)))
    for _ in range(a.rounds):
        for v in a.variants:
            t, c0 = time.perf_counter(), time.process_time()
            jax.block_until_ready(progs[v](c.params, traced))
            wall[v].append(time.perf_counter() - t)
            cpu[v].append(time.process_time() - c0)
    us = 1e6 / a.steps
    for v in a.variants:
        print(json.dumps({"case": a.case, "variant": v, "wall_us_min": round(min(wall[v]) * us, 1),
                          "wall_us_med": round(statistics.median(wall[v]) * us, 1),
                          "cpu_us_min": round(min(cpu[v]) * us, 1),
                          "cpu_us_med": round(statistics.median(cpu[v]) * us, 1),
                          "compile_s": round(compile_s[v], 1), "max_diff": diff[v]}), flush=True)


if __name__ == "__main__":
    main()
