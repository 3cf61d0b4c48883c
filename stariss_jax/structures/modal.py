"""Real modal analysis: frequencies, mass-normalised shapes, participation, effective mass, mode selection.

The generalized problem ``K phi = w^2 M phi`` (reduced coordinates, :mod:`.assembly`) is solved by mass
whitening: ``M = L L^T`` (Cholesky), ``A = L^-1 K L^-T``, ``A v = w^2 v`` (``eigh``), ``phi = L^-T v``, so
``phi^T M phi = I`` (generalized masses 1) and ``phi^T K phi = diag(w^2)``.

Gradients and repeated eigenvalues
----------------------------------
The textbook eigenvector derivative contains ``1/(lambda_j - lambda_i)`` and is NaN/inf for repeated
eigenvalues (the rollup array has clusters of identical string modes; free-free structures have six zero
eigenvalues). :func:`eigh_safe` has a custom JVP that treats eigenvalues closer than ``cluster_rtol`` as one
cluster and drops the intra-cluster terms (the rotation inside an eigenspace, which is arbitrary). With that
rule the JVP is *exact* for every quantity that does not depend on the choice of basis inside a cluster:
sums of eigenvalues over a cluster, cluster projectors ``sum_k v_k v_k^T``, responses
``sum_k v_k v_k^T / (lambda_k - s)``, effective masses summed over a cluster (:func:`cluster_sums`). The
derivative of one eigenvalue or one eigenvector *inside* a cluster is not defined and is returned as the
Hellmann-Feynman value ``v_i^T dA v_i`` of the arbitrary basis; do not optimise such quantities.
For nearly (not exactly) repeated eigenvalues inside the tolerance, cluster-invariant derivatives are
exact to first order in the gap.

Participation (NASA CR-112145 section 5.1.1.3, lines 4090-4097 and 4109-4115): for a base motion with
rigid-body influence vector ``r`` (unit base translation, or unit base rotation about an axis through the
constraint point) ``L_n = phi_n^T M r`` and

    percent participation = L_n^2 / (R_n * M_r) * 100,   R_n = phi_n^T M phi_n,   M_r = r^T M r,

which for translation is ``(sum m_i phi_in)^2 / (R_n M)`` and for rotation
``(sum m_i phi_in r_i)^2 / (R_n I_x1)`` as printed. ``L_n^2 / R_n`` is the effective mass; over all
modes the effective masses sum to ``M_r`` (completeness).
"""

from __future__ import annotations

import functools

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.structures import assembly as asm

__all__ = [
    "eigh_safe",
    "ModalResult",
    "solve_modes",
    "modal_analysis",
    "participation",
    "select_modes",
    "cluster_sums",
    "cluster_labels",
    "direct_response",
]


@functools.partial(jax.custom_jvp, nondiff_argnums=(1,))
def eigh_safe(A, cluster_rtol=1e-8):
    """Eigen-decomposition of a symmetric/Hermitian matrix with a cluster-safe derivative.

    Args:
        A: (n, n) symmetric (or complex Hermitian) matrix.
        cluster_rtol: eigenvalues with ``|l_i - l_j| <= cluster_rtol * max(|l|)`` are one cluster.

    Returns:
        ``(w, V)``: ascending eigenvalues (n,) and orthonormal eigenvectors (n, n) as columns.
    """
    w, V = jnp.linalg.eigh(A)
    return w, V


@eigh_safe.defjvp
def _eigh_safe_jvp(cluster_rtol, primals, tangents):
    (A,), (dA,) = primals, tangents
    w, V = jnp.linalg.eigh(A)
    dA = 0.5 * (dA + jnp.conj(dA).T)
    Vh = jnp.conj(V).T
    B = Vh @ dA @ V
    dw = jnp.real(jnp.diagonal(B))
    gap = w[None, :] - w[:, None]  # gap[i, j] = w_j - w_i
    scale = jnp.maximum(jnp.max(jnp.abs(w)), 1e-300)
    same = jnp.abs(gap) <= cluster_rtol * scale
    F = jnp.where(same, 0.0, 1.0 / jnp.where(same, 1.0, gap))
    dV = V @ (F.astype(B.dtype) * B)
    return (w, V), (dw, dV.astype(V.dtype))


class ModalResult(eqx.Module):
    """Real normal modes of a structure.

    Attributes:
        omega2: (N,) eigenvalues w^2 [rad^2/s^2] ascending (rigid-body modes ~0, may be slightly negative).
        shapes: (n_r, N) mass-normalised shapes in reduced coordinates (``shapes^T M shapes = I``).
        full_shapes: (6n, N) shapes expanded to all node DOFs (``u = T q``); translations m/sqrt(kg),
            rotations rad/(sqrt(kg) m) per unit modal coordinate.
        generalized_mass: (N,) ``phi^T M phi`` (1 by construction; kept for the output schema).
        dofs: static full DOF index of each reduced coordinate.
    """

    omega2: jax.Array
    shapes: jax.Array
    full_shapes: jax.Array
    generalized_mass: jax.Array
    dofs: tuple = eqx.field(static=True)

    @property
    def omega(self):
        """(N,) circular frequencies [rad/s] (``sqrt(max(w^2, 0))``; gradient-safe at 0)."""
        w2 = jnp.maximum(self.omega2, 0.0)
        return jnp.where(w2 > 0, jnp.sqrt(jnp.where(w2 > 0, w2, 1.0)), 0.0)

    @property
    def frequencies_hz(self):
        return self.omega / (2.0 * jnp.pi)


def solve_modes(K, M, n_modes=None, cluster_rtol=1e-8):
    """Solve ``K phi = w^2 M phi`` for symmetric ``K`` and positive-definite ``M`` (n, n).

    Returns:
        ``(omega2 (N,), phi (n, N))`` with ``phi^T M phi = I``; the lowest ``n_modes`` (all by default).
    """
    K = 0.5 * (K + K.T)
    M = 0.5 * (M + M.T)
    L = jnp.linalg.cholesky(M)
    Li = jax.scipy.linalg.solve_triangular(L, jnp.eye(M.shape[0]), lower=True)
    A = Li @ K @ Li.T
    A = 0.5 * (A + A.T)
    w2, V = eigh_safe(A, cluster_rtol)
    phi = Li.T @ V
    if n_modes is not None:
        w2, phi = w2[:n_modes], phi[:, :n_modes]
    return w2, phi


def modal_analysis(s: "asm.Structure", n_modes=None, cluster_rtol=1e-8, extra_stiffness=None) -> ModalResult:
    """Normal modes of structure ``s`` (cantilever if its root is fixed, free-free if nothing is fixed).

    Args:
        s: the structure (:func:`assembly.make_structure`).
        n_modes: number of lowest modes kept (all by default).
        cluster_rtol: see :func:`eigh_safe`.
        extra_stiffness: optional (6n, 6n) full-DOF stiffness added to ``K`` (e.g. a geometric stiffness).

    Returns:
        :class:`ModalResult`.
    """
    K, M = asm.assemble(s)
    if extra_stiffness is not None:
        K = K + extra_stiffness
    red = asm.reduction(s, K)
    Kr, Mr = asm.reduce_matrix(red, K), asm.reduce_matrix(red, M)
    w2, phi = solve_modes(Kr, Mr, n_modes, cluster_rtol)
    gm = jnp.einsum("in,ij,jn->n", phi, Mr, phi)
    return ModalResult(omega2=w2, shapes=phi, full_shapes=red.T @ phi, generalized_mass=gm, dofs=red.dofs)


def participation(s: "asm.Structure", res: ModalResult, point=(0.0, 0.0, 0.0)):
    """Participation of each mode in the six base motions about ``point`` (section 5.1.1.3).

    The influence vectors are full-DOF rigid motions ``r`` (:func:`assembly.rigid_body_vectors`) and the
    shapes are expanded to full DOFs (zero at the constraint), so ``L_n = phi_n^T M r`` includes the
    consistent-mass coupling to the constrained node (the exact base-excitation load of a cantilever).

    Args:
        s: structure; res: its :class:`ModalResult`; point: (3,) constraint point [m] (the rotation axes
            pass through it).

    Returns:
        dict with
          ``L``: (N, 6) modal participation factors ``phi^T M r`` [kg^1/2, kg^1/2 m],
          ``effective_mass``: (N, 6) ``L^2 / R_n`` [kg for translations, kg m^2 for rotations],
          ``total``: (6,) ``r^T M r``: the whole model's mass and its inertias about the axes through
          ``point`` (the report's ``M`` and ``I_x1``; the constrained node's own mass is included, so for a
          cantilever the effective masses over all modes sum to ``total`` minus what never moves),
          ``percent``: (N, 6) effective mass / total * 100 (the report's percent participation; 0 where
          the total is 0).
        Columns: base translation x, y, z, base rotation about x, y, z.
    """
    _, M = asm.assemble(s)
    R = asm.rigid_body_vectors(s, point)
    L = res.full_shapes.T @ M @ R
    eff = L**2 / res.generalized_mass[:, None]
    total = jnp.einsum("ik,ij,jk->k", R, M, R)
    safe = jnp.where(total > 0, total, 1.0)
    pct = jnp.where(total[None, :] > 0, 100.0 * eff / safe[None, :], 0.0)
    return {"L": L, "effective_mass": eff, "total": total, "percent": pct}


def cluster_labels(omega2, rtol=1e-6, atol=None) -> np.ndarray:
    """Integer cluster label of each eigenvalue (concrete values; not traced): consecutive sorted eigenvalues
    closer than ``rtol * max|omega2|`` (or ``atol``) share a label. Use outside ``jit``."""
    w = np.asarray(omega2, dtype=float)
    tol = atol if atol is not None else rtol * max(float(np.max(np.abs(w))), 1e-300)
    lab = np.zeros(len(w), dtype=int)
    for k in range(1, len(w)):
        lab[k] = lab[k - 1] + (0 if abs(w[k] - w[k - 1]) <= tol else 1)
    return lab


def cluster_sums(values, labels):
    """Sum ``values`` (N, ...) over clusters given by static ``labels`` (N,) -> (n_clusters, ...).

    Differentiable; cluster sums are the basis-independent quantities whose gradients are exact."""
    labels = np.asarray(labels)
    nc = int(labels.max()) + 1 if labels.size else 0
    onehot = jnp.asarray((labels[None, :] == np.arange(nc)[:, None]).astype(float))
    return jnp.tensordot(onehot, values, axes=1)


def select_modes(percent, threshold=1.0, max_modes=None, columns=None):
    """Indices of the modes that matter: any participation column (``columns``, default all) >= ``threshold``
    percent, ordered by mode number; at most ``max_modes`` (largest participation first, then re-sorted).
    The report chose 12 modes per array this way (Table 5-5, lines 4140-4160). Concrete values only."""
    p = np.asarray(percent)
    if columns is not None:
        p = p[:, list(columns)]
    best = p.max(axis=1)
    idx = np.nonzero(best >= threshold)[0]
    if max_modes is not None and len(idx) > max_modes:
        idx = idx[np.argsort(-best[idx])[:max_modes]]
    return np.sort(idx)


def direct_response(s: "asm.Structure", omega, force_full):
    """Harmonic response ``u = T (K_r - w^2 M_r)^-1 T^T f`` (full DOFs) to a full-DOF force ``f`` (6n,) [N, N m]
    at circular frequency ``omega`` [rad/s]: exact and differentiable with no eigen-decomposition (use it for
    symmetry-breaking studies of clustered structures). Returns (6n,) [m, rad]."""
    K, M = asm.assemble(s)
    red = asm.reduction(s, K)
    A = asm.reduce_matrix(red, K) - omega**2 * asm.reduce_matrix(red, M)
    return red.T @ jnp.linalg.solve(A, red.T.T @ force_full)
