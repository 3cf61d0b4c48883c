"""Small dense linear algebra written as straight-line code (vmap- and CPU-friendly).

Generic batched LAPACK solves inside ``lax.scan`` are pathologically slow under ``vmap`` on CPU; the mass
matrices here are small (10 to a few tens of DOF) and symmetric positive definite, so an unrolled Cholesky in
plain array arithmetic vectorises perfectly across a batch and is differentiable.
"""

from __future__ import annotations

import jax.numpy as jnp


def cholesky_solve(M, b):
    """Solve ``M x = b`` for symmetric positive-definite ``M`` (n, n) and ``b`` (n,) or (n, k).

    Unrolled (static n) Cholesky factorisation, forward and back substitution. Returns ``x`` with the shape of
    ``b``. A non-positive pivot produces NaN (callers check the state for NaN and report it).
    """
    n = M.shape[0]
    L = [[None] * n for _ in range(n)]
    for j in range(n):
        s = M[j, j]
        for k in range(j):
            s = s - L[j][k] * L[j][k]
        d = jnp.sqrt(s)
        L[j][j] = d
        for i in range(j + 1, n):
            s = M[i, j]
            for k in range(j):
                s = s - L[i][k] * L[j][k]
            L[i][j] = s / d
    y = [None] * n
    for i in range(n):
        s = b[i]
        for k in range(i):
            s = s - L[i][k] * y[k]
        y[i] = s / L[i][i]
    x = [None] * n
    for i in reversed(range(n)):
        s = y[i]
        for k in range(i + 1, n):
            s = s - L[k][i] * x[k]
        x[i] = s / L[i][i]
    return jnp.stack(x)
