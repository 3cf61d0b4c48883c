"""Small dense linear algebra written as straight-line code (vmap- and CPU-friendly).

Generic batched LAPACK solves inside ``lax.scan`` are pathologically slow under ``vmap`` on CPU; the mass
matrices here are small (10 to a few tens of DOF) and symmetric positive definite, so an unrolled Cholesky in
plain array arithmetic vectorises perfectly across a batch and is differentiable.
"""

from __future__ import annotations

import jax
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


def _gauss_jordan(M, rhs):
    """Jacobi-scaled Gauss-Jordan elimination of ``[M | rhs]`` for SPD ``M`` (n, n), ``rhs`` (n, k).

    Returns ``(M^-1 rhs (n, k), smallest pivot)``; see :func:`spd_solve` for the method."""
    n = M.shape[0]
    d = 1.0 / jnp.sqrt(jnp.diagonal(M))
    A = jnp.concatenate([M * d[:, None] * d[None, :], d[:, None] * rhs], axis=1)
    rows = jnp.arange(n)[:, None]
    min_pivot = jnp.min(jnp.diagonal(M))
    for k in range(n):
        piv = A[k, k]
        min_pivot = jnp.minimum(min_pivot, piv)
        row = A[k, :] / piv
        A = jnp.where(rows == k, row[None, :], A - A[:, k:k + 1] * row[None, :])
    return d[:, None] * A[:, n:], min_pivot


@jax.custom_jvp
def spd_solve(M, b):
    """Solve ``M x = b`` for symmetric positive-definite ``M`` (n, n), ``b`` (n,) by Gauss-Jordan elimination
    without pivoting on the Jacobi-scaled system, written as ``n`` whole-matrix updates.

    Scaling: ``D = diag(M)^-1/2``, ``(D M D) y = D b``, ``x = D y``: the scaled matrix has a unit diagonal (the
    mass matrices mix kg, kg m and kg m^2 entries over seven decades), which is close to the best diagonal
    scaling of an SPD matrix. Each elimination step ``k`` is one elementwise update of the augmented matrix
    ``[D M D | D b]``: row ``k`` becomes ``A[k] / A[k, k]`` and every other row ``i`` loses ``A[i, k]`` times it,
    which XLA compiles to a single fused loop. (The unrolled scalar Cholesky of :func:`cholesky_solve` compiles to
    about ``n^2`` separate scalar kernels, and on the CPU each kernel launch costs more than its arithmetic.)
    Elimination without pivoting is backward stable for SPD matrices (the pivots are the positive
    Schur-complement pivots of ``L D L^T``). A non-positive pivot (``M`` not positive definite) gives NaN, as the
    Cholesky form does, so that a run reports it instead of continuing with a wrong solution. Returns ``x`` (n,).

    Derivatives (custom JVP): differentiating the elimination step by step would carry (forward mode) or store
    (reverse mode) all ``n`` intermediate augmented matrices. Instead the JVP eliminates ``[M | b | I]`` once,
    which gives ``x`` and ``M^-1`` in the same ``n`` kernels, and uses ``x' = M^-1 (b' - M' x)``. That rule is
    linear in the tangents, so reverse mode transposes it to ``b_bar = M^-T x_bar``, ``M_bar = -b_bar x^T``: two
    small products against the saved inverse instead of the transposed elimination.
    """
    x, min_pivot = _gauss_jordan(M, b[:, None])
    return jnp.where(min_pivot > 0.0, x[:, 0], jnp.nan)


@spd_solve.defjvp
def _spd_solve_jvp(primals, tangents):
    M, b = primals
    dM, db = tangents
    n = M.shape[0]
    X, min_pivot = _gauss_jordan(M, jnp.concatenate([b[:, None], jnp.eye(n, dtype=M.dtype)], axis=1))
    X = jnp.where(min_pivot > 0.0, X, jnp.nan)
    x, Minv = X[:, 0], X[:, 1:]
    r = db - jnp.sum(dM * x[None, :], axis=1)  # written as multiply-sums: they fuse (no dot kernel)
    return x, jnp.sum(Minv * r[None, :], axis=1)
