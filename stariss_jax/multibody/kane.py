"""Kane's equations over a stack of bodies, and their solution with locked joint axes (report 4.1.3.3).

Every body ``b`` is described about its root point, in the components of the frame that carries it: a spatial
inertia ``I6_b`` (6, 6) (mass, first moment ``S`` and inertia about the root), the velocity-product force and
moment ``bias6_b`` (6,), and the base map ``T_b`` (6, n) with ``(a_root, alpha) = T_b nu' + a0_b``
(:func:`stariss_jax.multibody.kinematics.point_maps`). The generalised inertia forces are then

    ``M = sum_b T_b^T I6_b T_b``,   ``q_bias = sum_b T_b^T (I6_b a0_b + bias6_b)``,

one batched contraction over the stack (:func:`kane_sums`), for rigid bodies and flexible appendages alike (a
flexible appendage's ``I6`` follows its deflection and adds modal coupling columns, :mod:`.mechanics`).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.bodies.flexible import spatial_inertia
from stariss_jax.linalg import spd_solve


def spatial_inertia_stack(mass, first, inertia):
    """``[[m E, -S~], [S~, I]]`` (B, 6, 6) for masses (B,), first moments ``S`` (B, 3) and inertias about the
    root (B, 3, 3): :func:`stariss_jax.bodies.flexible.spatial_inertia` over the stack."""
    return jax.vmap(spatial_inertia)(mass, first, inertia)


def inertia_about_root(mass, cg, inertia_cg):
    """Inertia about a root point from the inertia about the CG and the CG offset ``cg`` from the root
    (parallel axes): ``I_cg + m (|c|^2 E - c c^T)``, stacks (B,), (B, 3), (B, 3, 3)."""
    cc = jnp.einsum("ba,bc->bac", cg, cg)
    return inertia_cg + mass[:, None, None] * (jnp.einsum("baa->b", cc)[:, None, None] * jnp.eye(3)[None] - cc)


def rigid_bias6(first, inertia, Om):
    """Velocity-product force and moment about the root of rigid bodies (B, 6):
    ``[Om x (Om x S); Om x (I Om)]`` (frame components)."""
    force = jnp.cross(Om, jnp.cross(Om, first))
    moment = jnp.cross(Om, jnp.einsum("bij,bj->bi", inertia, Om))
    return jnp.concatenate([force, moment], axis=1)


def kane_sums(T, I6, a0, bias6):
    """``M = sum_b T_b^T I6_b T_b`` (n, n) and ``q_bias = sum_b T_b^T (I6_b a0_b + bias6_b)`` (n,)."""
    IT = jnp.einsum("bij,bjn->bin", I6, T)
    M = jnp.einsum("bim,bin->mn", T, IT)
    q = jnp.einsum("bin,bi->n", T, jnp.einsum("bij,bj->bi", I6, a0) + bias6)
    return M, q


def place(values, idx: np.ndarray, n: int):
    """``jnp.zeros(n).at[idx].set(values)`` for static, distinct indices ``idx`` (k,) and ``values`` (k,), written
    as a concatenation and a static gather (same values).

    A scatter inside a loop keeps XLA's CPU backend from compiling the loop as one small call (its
    ``small_while_loop_hoisting`` pass; docs/numerics.md, "Step cost (session 9)"); a gather does not."""
    idx = np.asarray(idx, dtype=int)
    src = np.full(n, idx.size)  # position of entry j in ``values``, or the appended zero
    src[idx] = np.arange(idx.size)
    if idx.size == n and np.array_equal(src, np.arange(n)):
        return values
    return jnp.concatenate([values, jnp.zeros((1,), dtype=values.dtype)])[src]


def solve_locked(M, rhs, free: np.ndarray, locked: np.ndarray, n_joint_axes: int):
    """Solve ``M nu' = rhs + lambda`` with the locked rigid speeds held at zero acceleration.

    Args:
        M (n, n) symmetric positive definite; rhs (n,); free, locked: static indices (``System.free_speeds``,
        ``System.locked_speeds``, speeds past the rigid ones are always free); n_joint_axes: ``2 n_joints``.
    Returns:
        ``(nu_dot (n,), lambda (n_joint_axes,))``: accelerations and the constraint torques on the joint axes
        (array side; zero where an axis is free), 4.1.3.3.
    """
    n = M.shape[0]
    nu_dot_free = spd_solve(M[np.ix_(free, free)], rhs[free])
    nu_dot = place(nu_dot_free, free, n)
    lam = jnp.zeros(n_joint_axes)
    if locked.size:
        lam = place(M[locked] @ nu_dot - rhs[locked], locked - 6, n_joint_axes)
    return nu_dot, lam


def solve_hybrid(M_rr, M_re, Mee_inv, rhs_r, rhs_e, free: np.ndarray, locked: np.ndarray, n_joint_axes: int):
    """Solve ``[[M_rr, M_re], [M_re^T, M_ee]] (nu', eta'') = (rhs_r, rhs_e) + lambda`` (hybrid coordinates).

    The modal block is block diagonal per appendage and constant (``Mee_inv`` (A, N, N) precomputed), so the
    solve eliminates the modal accelerations (Schur complement on the free rigid speeds: one ``n``-square Cholesky
    instead of an ``(n + A N)``-square one): ``(M_rr - sum_a G_a M_re,a^T) nu' = rhs_r - sum_a G_a rhs_e,a`` with
    ``G_a = M_re,a Mee_a^-1``, then ``eta''_a = Mee_a^-1 (rhs_e,a - M_re,a^T nu')``. Locked rigid speeds are held
    at zero acceleration; their constraint torques come from the full (unreduced) rows.

    Args: M_rr (n, n); M_re (A, n, N); Mee_inv (A, N, N); rhs_r (n,); rhs_e (A, N).
    Returns: ``(nu_dot (n,), eta_ddot (A, N), lambda (n_joint_axes,))``.
    """
    G = jnp.einsum("arn,anm->arm", M_re, Mee_inv)
    S = M_rr - jnp.einsum("arn,asn->rs", G, M_re)
    b = rhs_r - jnp.einsum("arn,an->r", G, rhs_e)
    nu_dot, lam = solve_locked(S, b, free, locked, n_joint_axes)
    eta_ddot = jnp.einsum("anm,am->an", Mee_inv, rhs_e - jnp.einsum("arn,r->an", M_re, nu_dot))
    if locked.size:
        full = M_rr @ nu_dot + jnp.einsum("arn,an->r", M_re, eta_ddot) - rhs_r
        lam = place(full[locked], locked - 6, n_joint_axes)
    return nu_dot, eta_ddot, lam


def momentum_about_mass_centre(C, position, mass, first, L, H_root):
    """Angular momentum of a stack of bodies about their common mass centre, station components (3,) [N m s].

    Args (one row per body, frame components of its carrying frame unless said):
        C (B, 3, 3) station -> frame; position (B, 3) root from the reference point, station components;
        mass (B,); first (B, 3) first moment about the root; L (B, 3) linear momentum; H_root (B, 3) angular
        momentum about the (moving) root point.

    ``H_O = sum_b C_b^T H_b + p_b x C_b^T L_b`` about the reference point, then ``H_cm = H_O - p_cm x P``.
    """
    L_s = jnp.einsum("bai,ba->bi", C, L)
    H_s = jnp.einsum("bai,ba->bi", C, H_root) + jnp.cross(position, L_s)
    S_s = jnp.einsum("bai,ba->bi", C, first)
    m_tot = jnp.sum(mass)
    p_cm = (jnp.einsum("b,bi->i", mass, position) + jnp.sum(S_s, axis=0)) / m_tot
    return jnp.sum(H_s, axis=0) - jnp.cross(p_cm, jnp.sum(L_s, axis=0))
