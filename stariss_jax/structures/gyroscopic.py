"""Spinning structures: Coriolis matrix G, centrifugal matrix K_c, spin pre-stress, complex (gyroscopic) modes.

Equation of motion in the frame spinning at constant ``Omega`` (NASA CR-112145 section 4.3.1 Eq 2, lines
3062-3076; section 5.2.2 lines 4712-4714; 5.2.4 line 4847):

    m u'' + G u' + K' u = F',      K' = K_e + K_c + B

with ``G`` skew (Coriolis), ``K_c`` symmetric (centrifugal) and ``B`` the geometric stiffness of the spin
pre-load. Derivation used here, node by node, from lumped node masses ``m_i`` and inertias ``J_i`` (the
report generated both matrices "by hand" from the node masses and inertias, 5.2.2):

- translation: the acceleration of a node in the rotating frame gives ``m (u'' + 2 W u' + W W u)`` with
  ``W = Omega~``, so ``G_tt = 2 m W`` and ``K_c,tt = m W W = -m Omega^2 (I - n n^T)``. For spin about ``z``
  this is ``G[x, y] = -2 m Omega``, ``K_c[x, x] = K_c[y, y] = -m Omega^2``, exactly Tables A-11/A-12 and
  A-16/A-17 ("(e.g. -43.15581 = 2 x 21.57791)", ERRATA.md).
- rotation (small rotation vector ``theta`` of a body of inertia ``J`` spinning with ``Omega``), from
  linearising Euler's equations: ``J theta'' + [J W + W J - (J Omega)~] theta' + [W J W - sym((J Omega)~ W)]
  theta``. For ``J = diag(Jx, Jy, Jz)``, spin about z: ``G[rx, ry] = -(Jx + Jy - Jz) Omega`` (Table A-11's
  rotational entries equal the node inertias, -41621.02691 at node 9) and ``K_c = Omega^2 diag(Jz - Jy,
  Jz - Jx, 0)``. The report's tables list no rotational centrifugal terms: ``rotational_centrifugal=False``
  reproduces them; the symmetric part is the Hessian of the centrifugal potential (an antisymmetric
  remainder appears only for a node inertia not principal about the spin axis and is dropped).

The spin point only enters the pre-load (centrifugal body force ``m Omega^2 (I - n n^T)(x - p)``); the
report neglected the pre-stress of the station (5.2.2) and held the array strip tension fixed (5.2.4), so
``prestress=False`` is its convention, ``True`` adds ``B`` from a linear static solution (Southwell
stiffening of rotating beams).

Complex modes: with ``M = L L^T``, ``K~ = L^-1 K' L^-T = C C^T`` (needs ``K'`` positive definite: a supported
structure below its divergence spin) and ``G~ = L^-1 G L^-T``, the state ``z = [C^T p, p']`` obeys
``z' = H z`` with the real skew matrix ``H = [[0, C^T], [-C, -G~]]``. ``-i H`` is Hermitian, so the
frequencies are its real eigenvalues (pairs ``+-w``) and :func:`.modal.eigh_safe` gives them with
cluster-safe derivatives. This replaces the first-order pencil ``D U' + E U = F`` of Eq 3 (with the
corrected ``D = [[0, -m], [m, G]]``, ERRATA) by an equivalent Hermitian problem.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.structures import assembly as asm
from stariss_jax.structures.elements import skew
from stariss_jax.structures.modal import eigh_safe

__all__ = [
    "rpm_to_rad_s",
    "spin_matrices",
    "structure_spin_matrices",
    "centrifugal_prestress",
    "GyroModes",
    "gyroscopic_modes",
    "gyroscopic_modes_general",
    "spinning_modal_analysis",
    "spin_sweep",
]


def rpm_to_rad_s(rpm):
    """Spin rate in rpm -> rad/s."""
    return jnp.asarray(rpm) * (2.0 * jnp.pi / 60.0)


def spin_matrices(masses, inertias, spin, rotational_centrifugal=True):
    """Coriolis ``G`` and centrifugal ``K_c`` (6n, 6n) from node masses and inertias.

    Args:
        masses: (n,) node masses [kg].
        inertias: (n, 3, 3) node inertias [kg m^2], structure axes.
        spin: (3,) spin vector ``Omega`` [rad/s] in structure axes.
        rotational_centrifugal: include the rotational centrifugal terms (the report's tables omit them).

    Returns:
        ``(G, K_c)``: G [N s/m, N m s/rad] skew, K_c [N/m, N m/rad] symmetric, full DOF order.
    """
    W = skew(spin)
    n = masses.shape[0]

    def node(m, J):
        Jw = J @ spin
        g = jnp.zeros((6, 6)).at[:3, :3].set(2.0 * m * W)
        g = g.at[3:, 3:].set(J @ W + W @ J - skew(Jw))
        kc = jnp.zeros((6, 6)).at[:3, :3].set(m * W @ W)
        kr = W @ J @ W - skew(Jw) @ W
        kr = 0.5 * (kr + kr.T)
        if rotational_centrifugal:
            kc = kc.at[3:, 3:].set(kr)
        return g, kc

    g, kc = jax.vmap(node)(masses, inertias)
    # block diagonal (n, 6, 6) -> (6n, 6n)
    eye = jnp.eye(n)
    G = jnp.einsum("ab,aij->aibj", eye, g).reshape(6 * n, 6 * n)
    Kc = jnp.einsum("ab,aij->aibj", eye, kc).reshape(6 * n, 6 * n)
    return G, Kc


def structure_spin_matrices(s: "asm.Structure", spin, rotational_centrifugal=True):
    """``G, K_c`` (6n, 6n) of structure ``s`` from its lumped node masses/inertias
    (:func:`assembly.node_lumped_masses`); ``spin`` (3,) [rad/s]."""
    m, J = asm.node_lumped_masses(s)
    return spin_matrices(m, J, jnp.asarray(spin, dtype=float), rotational_centrifugal)


def centrifugal_prestress(s: "asm.Structure", spin, point=(0.0, 0.0, 0.0)):
    """Geometric stiffness ``B`` (6n, 6n) of the steady centrifugal pre-load (linear static solution).

    The body force on node i is ``-m_i W W (x_i - p)`` [N]; ``K u = f`` is solved in reduced coordinates
    (the structure must be supported), element axial forces follow from the displacements (beams ``EA/l``
    elongation, rods/strings likewise, added to their pre-tension through :func:`assembly.geometric_stiffness`).

    Returns:
        ``(B, forces)``: B (6n, 6n); forces dict with ``beams`` (ne_b,) and ``rods`` (ne_r,) axial forces [N].
    """
    spin = jnp.asarray(spin, dtype=float)
    W = skew(spin)
    m, _ = asm.node_lumped_masses(s)
    r = s.nodes - jnp.asarray(point)[None, :]
    f_t = -m[:, None] * (r @ (W @ W).T)  # (n, 3)
    f = jnp.concatenate([f_t, jnp.zeros_like(f_t)], 1).reshape(-1)
    K, _ = asm.assemble(s)
    red = asm.reduction(s, K)
    Kr = asm.reduce_matrix(red, K)
    u = red.T @ jnp.linalg.solve(Kr, red.T.T @ f)
    forces = asm.axial_forces(s, u)
    B = asm.geometric_stiffness(s, forces["beams"], forces["rods"])
    return B, forces


class GyroModes(eqx.Module):
    """Complex modes of ``M q'' + G q' + K q = 0``.

    Attributes:
        omega: (N,) positive frequencies [rad/s], ascending.
        shapes: (n_r, N) complex mode shapes ``q`` (``q(t) = Re(shape e^{i w t})``), normalised so that
            ``w^2 q^H M q + q^H K q = 1`` (unit total energy scale).
        velocity_shapes: (n_r, N) ``i w q``.
    """

    omega: jax.Array
    shapes: jax.Array
    velocity_shapes: jax.Array

    @property
    def frequencies_hz(self):
        return self.omega / (2.0 * jnp.pi)


def gyroscopic_modes(M, G, K, n_modes=None, cluster_rtol=1e-8) -> GyroModes:
    """Complex modes via the Hermitian first-order form (module docstring). ``K`` must be positive definite.

    Args:
        M: (n, n) mass, symmetric PD. G: (n, n) skew. K: (n, n) symmetric PD (``K_e + K_c + B``).
        n_modes: number of lowest positive frequencies kept.
    """
    n = M.shape[0]
    M = 0.5 * (M + M.T)
    K = 0.5 * (K + K.T)
    G = 0.5 * (G - G.T)
    L = jnp.linalg.cholesky(M)
    Li = jax.scipy.linalg.solve_triangular(L, jnp.eye(n), lower=True)
    Kt = Li @ K @ Li.T
    Kt = 0.5 * (Kt + Kt.T)
    Gt = Li @ G @ Li.T
    C = jnp.linalg.cholesky(Kt)
    H = jnp.block([[jnp.zeros((n, n)), C.T], [-C, -Gt]])
    w, Z = eigh_safe(-1j * H.astype(complex), cluster_rtol)
    w, Z = w[n:], Z[:, n:]  # the positive half (H is real: -w's vectors are the conjugates)
    if n_modes is not None:
        w, Z = w[:n_modes], Z[:, :n_modes]
    Ci = jax.scipy.linalg.solve_triangular(C, jnp.eye(n), lower=True)
    p = Ci.T.astype(Z.dtype) @ Z[:n]
    q = Li.T.astype(Z.dtype) @ p
    return GyroModes(omega=w, shapes=q, velocity_shapes=1j * w.astype(q.dtype)[None, :] * q)


def gyroscopic_modes_general(M, G, K, n_modes=None):
    """Complex eigenvalues of the first-order form by a general (non-symmetric) eigensolver.

    For indefinite ``K`` (free-free, beyond divergence). Returns ``(lam, shapes)``: eigenvalues ``lam``
    (2n,) [1/s] (``i w`` for stable modes) sorted by ``|Im|`` then ``Re``, shapes (n, 2n). No derivative
    guarantees (use :func:`gyroscopic_modes` for gradients).
    """
    n = M.shape[0]
    Mi = jnp.linalg.inv(M)
    A = jnp.block([[jnp.zeros((n, n)), jnp.eye(n)], [-Mi @ K, -Mi @ G]])
    lam, V = jnp.linalg.eig(A)
    order = jnp.lexsort((jnp.real(lam), jnp.abs(jnp.imag(lam))))
    lam, V = lam[order], V[:, order]
    if n_modes is not None:
        lam, V = lam[: 2 * n_modes], V[:, : 2 * n_modes]
    return lam, V[:n]


def spinning_modal_analysis(s: "asm.Structure", spin_rate, axis=(0.0, 0.0, 1.0), point=(0.0, 0.0, 0.0),
                            prestress=False, rotational_centrifugal=True, n_modes=None,
                            cluster_rtol=1e-8) -> GyroModes:
    """Complex modes of structure ``s`` spinning at ``spin_rate`` [rad/s] about ``axis`` through ``point`` [m].

    Args:
        s: supported structure (``K'`` must stay positive definite).
        spin_rate: scalar [rad/s] (differentiable; ``vmap`` over it for frequency against spin rate).
        axis: (3,) spin axis (normalised here), structure axes.
        point: (3,) a point of the spin axis [m] (enters only the pre-stress).
        prestress: add the centrifugal geometric stiffness (see module docstring).
        rotational_centrifugal: see :func:`spin_matrices`.

    Returns:
        :class:`GyroModes` in reduced coordinates (expand with :func:`assembly.reduction`'s ``T``).
    """
    ax = jnp.asarray(axis, dtype=float)
    spin = spin_rate * ax / jnp.linalg.norm(ax)
    K, M = asm.assemble(s)
    Kp = K
    if prestress:
        B, _ = centrifugal_prestress(s, spin, point)
        Kp = Kp + B
    G, Kc = structure_spin_matrices(s, spin, rotational_centrifugal)
    Kp = Kp + Kc
    red = asm.reduction(s, Kp)
    r = lambda A: asm.reduce_matrix(red, A)  # noqa: E731
    return gyroscopic_modes(r(M), r(G), r(Kp), n_modes, cluster_rtol)


def spin_sweep(s: "asm.Structure", spin_rates, n_modes, **kwargs):
    """Frequencies [rad/s] (n_rates, n_modes) against spin rate: ``jax.vmap`` of
    :func:`spinning_modal_analysis` over ``spin_rates`` (n_rates,) [rad/s]; ``kwargs`` as there.
    Frequencies are sorted per rate, so a curve follows the k-th lowest mode (not a mode identity)."""
    return jax.vmap(lambda o: spinning_modal_analysis(s, o, n_modes=n_modes, **kwargs).omega)(
        jnp.asarray(spin_rates, dtype=float))


def free_spin_frequencies(s: "asm.Structure", rpm, n_elastic: int, f_min: float = 0.5) -> np.ndarray:
    """Elastic frequencies [Hz] (len(rpm), n_elastic) of a free-free structure spinning about its Z axis.

    Solves the general first-order eigenproblem with NumPy (``K - K_c`` is indefinite on the rigid-body modes of a
    free structure, so the Hermitian form of :func:`gyroscopic_modes` does not apply); roots below ``f_min`` [Hz]
    (the rigid-body ones) are dropped. No centrifugal pre-stress. Host-side (not differentiable).
    """
    K, M = asm.assemble(s)
    red = asm.reduction(s, K)
    out = []
    for o in rpm_to_rad_s(np.asarray(rpm, float)):
        G, Kc = structure_spin_matrices(s, o * np.array([0.0, 0.0, 1.0]), False)
        Mr, Gr, Kr = (np.asarray(asm.reduce_matrix(red, A)) for A in (M, G, K + Kc))
        m = len(Mr)
        A = np.block([[np.zeros((m, m)), np.eye(m)], [-np.linalg.solve(Mr, Kr), -np.linalg.solve(Mr, Gr)]])
        lam = np.linalg.eigvals(A)
        f = np.sort(lam.imag[lam.imag > 0]) / (2 * np.pi)
        out.append(f[f > f_min][:n_elastic])
    return np.array(out)
