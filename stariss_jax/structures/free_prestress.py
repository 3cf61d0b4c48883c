"""Centrifugal pre-stress of a FREE-FREE spinning structure (inertia relief) and its geometric stiffness (issue 12).

:mod:`.spin_stiffening` gives the geometric stiffness of the spin pre-load of a SUPPORTED structure (a cantilevered
appendage). A free-free structure (the Phase III station) has no support to react its centrifugal load: the load is
balanced by the rigid-body (d'Alembert) inertia loads of the whole system, and the element forces follow from the
self-equilibrated remainder ("inertia relief", e.g. MSC Nastran's INREL; Przemieniecki, *Theory of Matrix Structural
Analysis*, 1968, 11.4). Steps, for an angular velocity ``w`` [rad/s] about an axis through ``p`` [m] (structure axes):

1. Centrifugal loads (6 per node: force [N], moment [N m]): on node ``i`` of lumped mass ``m_i`` and inertia ``J_i``
   ``F_i = -m_i W W (x_i - p)`` (``W = w~``) and ``M_i = -w x (J_i w)``; plus the same loads of the ATTACHED masses
   (:class:`AttachedMasses`: undeformed lumped masses of appendages fixed at nodes, e.g. an array's mass points),
   carried to their node as the root reaction ``F``, ``(y - x_node) x F + M``.
2. Rigid-body part: with the system's rigid-body mass ``M_rr = sum_b R_b^T M_b R_b`` (6, 6) about ``p`` (station
   nodes AND attached masses, ``R_b = [[E, -(x_b - p)~], [0, E]]``) and the load's resultant ``Q = sum_b R_b^T f_b``
   (zero net force for ``p`` the system mass centre; the net moment ``-w x (I w)`` of a spin not about a principal
   axis), the rigid accelerations ``a = M_rr^-1 Q`` (linear [m/s^2], angular about ``p`` [rad/s^2]: Euler's
   ``w' = -I^-1 (w x I w)``) give each body the d'Alembert load ``-M_b R_b a``, carried to the nodes as in 1. The
   sum is self-equilibrated (``R^T f = 0`` exactly).
3. ``K u = f_bal``: singular on the rigid-body motions; solved either with the bordered (constrained) system
   ``[[K, R], [R^T, 0]]`` (``u`` orthogonal to the rigid motions, the default) or with a statically determinate
   support (the six DOFs of one node clamped, ``support=node``). The two ``u`` differ by a rigid motion only, so
   the element forces do not depend on the choice (tests/test_phase3_station_prestress.py).
4. Element axial forces (beams and rods: ``EA/l`` times the elongation, :func:`.assembly.axial_forces`, as
   :func:`.gyroscopic.centrifugal_prestress`) and their geometric stiffness :func:`.assembly.geometric_stiffness`.

Every step is linear in the spin tensor ``S = w w^T``, so ``B(w) = sum_b c_b(w) B_b`` with the coefficients
:func:`.spin_stiffening.spin_tensor_coefficients` and six unit matrices (:func:`free_geometric_stiffness_basis`,
by polarisation), projected on the free-free elastic modes by :func:`modal_free_geometric_stiffness`. Everything is
``jnp`` (differentiable in node positions, stiffnesses and masses); the DOF bookkeeping is static.

Limits: as :mod:`.spin_stiffening` (linear static pre-stress of the undeformed structure, beam and rod axial forces
only, no Wagner terms); the attached masses are rigid and undeformed for the pre-load (their own flexibility is
the business of their own pre-stress).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.structures import assembly as asm
from stariss_jax.structures import spin_stiffening as sp
from stariss_jax.structures.elements import skew

__all__ = [
    "AttachedMasses",
    "centrifugal_loads",
    "relieved_loads",
    "free_static_solve",
    "free_centrifugal_prestress",
    "free_geometric_stiffness_basis",
    "modal_free_geometric_stiffness",
]

_PAIRS = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))


class AttachedMasses(eqx.Module):
    """Rigid lumped masses attached to structure nodes (e.g. an appendage's mass points, undeformed).

    Attributes:
        node: static tuple (P,) of the node ROW (0-based) each mass is attached to.
        mass: (P,) [kg]. position: (P, 3) [m], structure coordinates. inertia: (P, 3, 3) [kg m^2] about the
            mass's own point, structure axes.
    """

    node: tuple = eqx.field(static=True)
    mass: jax.Array
    position: jax.Array
    inertia: jax.Array

    @staticmethod
    def of(node, mass, position, inertia=None) -> "AttachedMasses":
        m = jnp.asarray(mass, dtype=float).reshape(-1)
        x = jnp.asarray(position, dtype=float).reshape(-1, 3)
        J = jnp.zeros((m.shape[0], 3, 3)) if inertia is None else jnp.asarray(inertia, dtype=float).reshape(-1, 3, 3)
        return AttachedMasses(tuple(int(k) for k in np.broadcast_to(np.asarray(node), m.shape)), m, x, J)


def _bodies(s, attached):
    m, J = asm.node_lumped_masses(s)
    x = s.nodes
    if attached is None or not len(attached.node):
        return m, J, x
    return (jnp.concatenate([m, attached.mass]), jnp.concatenate([J, attached.inertia]),
            jnp.concatenate([x, attached.position]))


def _to_nodes(s, attached, loads):
    """Body loads (n + P, 6) at their own points -> node loads (n, 6): the attached masses' as root reactions."""
    n = s.n_nodes
    f = loads[:n]
    if attached is None or not len(attached.node):
        return f
    k = np.asarray(attached.node, dtype=int)
    F, M = loads[n:, :3], loads[n:, 3:]
    r = attached.position - s.nodes[k]
    return f.at[k, :3].add(F).at[k, 3:].add(jnp.cross(r, F) + M)


def _body_centrifugal(m, J, x, spin, point):
    W = skew(spin)
    F = -m[:, None] * ((x - jnp.asarray(point)[None, :]) @ (W @ W).T)
    M = -jnp.cross(jnp.broadcast_to(spin[None, :], F.shape), jnp.einsum("kab,b->ka", J, spin))
    return jnp.concatenate([F, M], axis=1)


def centrifugal_loads(s: "asm.Structure", spin, point=(0.0, 0.0, 0.0), attached: AttachedMasses | None = None):
    """Steady-spin centrifugal node loads (n, 6) [N, N m] (step 1 of the module docstring), structure axes;
    ``spin`` (3,) [rad/s], ``point`` (3,) [m] a point of the spin axis."""
    spin = jnp.asarray(spin, dtype=float)
    m, J, x = _bodies(s, attached)
    return _to_nodes(s, attached, _body_centrifugal(m, J, x, spin, point))


def relieved_loads(s: "asm.Structure", spin, point=(0.0, 0.0, 0.0), attached: AttachedMasses | None = None):
    """Self-equilibrated centrifugal node loads by inertia relief (steps 1-2 of the module docstring).

    Returns:
        ``(f, acc)``: f (n, 6) [N, N m] node loads, structure axes; acc (6,) the rigid accelerations of the system
        (linear [m/s^2], angular about ``point`` [rad/s^2]) whose d'Alembert loads balance the centrifugal ones.
    """
    spin = jnp.asarray(spin, dtype=float)
    p = jnp.asarray(point, dtype=float)
    m, J, x = _bodies(s, attached)
    nb = m.shape[0]
    R = jnp.zeros((nb, 6, 6)).at[:, :3, :3].set(jnp.eye(3)[None]).at[:, 3:, 3:].set(jnp.eye(3)[None])
    R = R.at[:, :3, 3:].set(-jax.vmap(skew)(x - p[None, :]))
    Mb = jnp.zeros((nb, 6, 6)).at[:, :3, :3].set(m[:, None, None] * jnp.eye(3)[None]).at[:, 3:, 3:].set(J)
    fc = _body_centrifugal(m, J, x, spin, p)
    Mrr = jnp.einsum("kia,kij,kjb->ab", R, Mb, R)
    Q = jnp.einsum("kia,ki->a", R, fc)
    acc = jnp.linalg.solve(Mrr, Q)
    f = fc - jnp.einsum("kij,kjb,b->ki", Mb, R, acc)
    return _to_nodes(s, attached, f), acc


def _free_map(s):
    free = np.array(asm._free_dofs(s), dtype=int)
    return asm._link_transform(s)[:, free], free


def free_static_solve(s: "asm.Structure", f, support: int | None = None):
    """Solve ``K u = f`` (6n,) for a free-free structure and a self-equilibrated load ``f`` [N, N m].

    Args:
        s: the structure (rigid links, fixed and inactive DOFs honoured; NO static condensation: the solve is
            over every free DOF, so loads on massless DOFs are carried exactly).
        f: (6n,) or (n, 6) node loads.
        support: ``None``: bordered system ``[[K, R], [R^T, 0]]`` (u orthogonal to the rigid-body motions ``R``
            about the origin); a node row: its free DOFs clamped (statically determinate for a free-free
            structure whose node has its six DOFs free).

    Returns:
        u (6n,) full-DOF displacements [m, rad].
    """
    f = jnp.asarray(f, dtype=float).reshape(-1)
    T1, free = _free_map(s)
    K, _ = asm.assemble(s)
    K1 = T1.T @ K @ T1
    f1 = T1.T @ f
    if support is None:
        R1 = asm.rigid_body_vectors(s)[free]
        nr = R1.shape[1]
        A = jnp.block([[K1, R1], [R1.T, jnp.zeros((nr, nr))]])
        q = jnp.linalg.solve(A, jnp.concatenate([f1, jnp.zeros(nr)]))[: free.size]
    else:
        keep = np.array([k for k, d in enumerate(free) if d // 6 != int(support)], dtype=int)
        if keep.size == free.size:
            raise ValueError(f"free_static_solve: support node {support} has no free DOF")
        q = jnp.zeros(free.size).at[keep].set(jnp.linalg.solve(K1[np.ix_(keep, keep)], f1[keep]))
    return T1 @ q


def free_centrifugal_prestress(s: "asm.Structure", spin, point=(0.0, 0.0, 0.0),
                               attached: AttachedMasses | None = None, support: int | None = None):
    """Geometric stiffness (6n, 6n) of the inertia-relieved steady-spin pre-stress of a free-free structure.

    Args:
        s: free-free structure; spin (3,) [rad/s] and point (3,) [m] (a point of the spin axis, usually the
            undeformed SYSTEM mass centre), structure axes; attached: masses fixed at nodes (their centrifugal and
            d'Alembert loads are reacted at their nodes); support: see :func:`free_static_solve`.

    Returns:
        ``(B, forces, extra)``: B (6n, 6n) [N/m, N m/rad]; forces as :func:`.assembly.axial_forces`; extra dict ``loads``
        (n, 6) the balanced node loads, ``acc`` (6,) the rigid accelerations, ``u`` (6n,) the static displacement.
    """
    f, acc = relieved_loads(s, spin, point, attached)
    u = free_static_solve(s, f, support)
    forces = asm.axial_forces(s, u)
    B = asm.geometric_stiffness(s, forces["beams"], forces["rods"])
    return B, forces, {"loads": f, "acc": acc, "u": u}


def free_geometric_stiffness_basis(s: "asm.Structure", point=(0.0, 0.0, 0.0), attached: AttachedMasses | None = None,
                                   support: int | None = None):
    """(6, 6n, 6n) unit matrices ``B_b`` with ``B(w) = sum_b spin_tensor_coefficients(w)_b B_b`` (structure axes)
    of :func:`free_centrifugal_prestress` (polarisation: ``S(e_i + e_j) = E_ii + E_jj + E_ij``)."""
    e = np.eye(3)
    spins = jnp.asarray(np.stack([e[i] for i in range(3)] + [e[i] + e[j] for i, j in _PAIRS[3:]]))
    # one vmapped pre-stress over the six spins (one compiled solve, not six)
    Bs = jax.vmap(lambda w: free_centrifugal_prestress(s, w, point, attached, support)[0])(spins)
    off = [Bs[3 + k] - Bs[i] - Bs[j] for k, (i, j) in enumerate(_PAIRS[3:])]
    return jnp.concatenate([Bs[:3], jnp.stack(off)])


def modal_free_geometric_stiffness(s: "asm.Structure", shapes, point=(0.0, 0.0, 0.0),
                                   attached: AttachedMasses | None = None) -> sp.ModalGeometricStiffness:
    """The six ``Phi^T B_b Phi`` (6, N, N) on the free-free elastic ``shapes`` (6n, N) or (n, 6, N) (any
    normalisation: the result is in the units of the modal stiffness ``Phi^T K Phi``), structure axes."""
    P = jnp.asarray(shapes, dtype=float).reshape(s.n_full, -1)
    Bb = free_geometric_stiffness_basis(s, point, attached)
    return sp.ModalGeometricStiffness(basis=jnp.einsum("in,bij,jm->bnm", P, Bb, P))
