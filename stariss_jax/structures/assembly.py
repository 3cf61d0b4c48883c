"""Structure model, DOF bookkeeping, assembly of K and M, boundary conditions, rigid links, condensation.

A :class:`Structure` is an ``eqx.Module`` pytree: every numeric member property (positions, EA, EI, GJ,
tension, masses, spring rates) is a float leaf one can differentiate or ``vmap``; connectivity and the DOF
partition are static. Every node has 6 DOFs ``(x, y, z, rx, ry, rz)`` in the global (structure) frame,
full DOF index ``6 * node + k``. The reduced (analysis) coordinates ``q`` relate to the full displacement
vector by ``u = T q`` (:func:`reduction`), where ``T`` removes

1. slave DOFs of rigid links (``u_s = u_m + theta_m x (x_s - x_m)``, ``theta_s = theta_m``),
2. fixed DOFs (clamped root = cantilever) and inactive DOFs (no stiffness and no mass, e.g. rotations of
   string nodes),
3. massless DOFs by static (Guyan) condensation ``q_c = -K_cc^-1 K_ca q_a`` -- exact for modes when those
   DOFs carry no mass (section 5 models lump all mass at translations, e.g. Table 6-2).

Units: SI throughout (m, kg, N, s, rad). Citations: NASA CR-112145 section 5 (lines 3819-4934).

:func:`assemble` and :func:`reduction` are wrapped in ``eqx.filter_jit``: they are pure, the wrapper only
caches their compilation per topology (eager dispatch of the many small scatter operations costs seconds)
and is transparent under the caller's ``jit``/``grad``/``vmap``.
"""

from __future__ import annotations

import dataclasses
from typing import Optional

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.structures import elements as el

__all__ = [
    "DOF_NAMES",
    "Beams",
    "Rods",
    "Membranes",
    "Triangles",
    "PointMasses",
    "Springs",
    "Structure",
    "Reduction",
    "make_structure",
    "assemble",
    "geometric_stiffness",
    "reduction",
    "reduce_matrix",
    "node_lumped_masses",
    "rigid_body_vectors",
    "dof_index",
]

DOF_NAMES = ("x", "y", "z", "rx", "ry", "rz")


def dof_index(node: int, name: str) -> int:
    """Full DOF index of ``name`` (one of :data:`DOF_NAMES`) at 0-based ``node``."""
    return 6 * int(node) + DOF_NAMES.index(name)


def _arr(x, n, shape=()):
    a = jnp.asarray(x, dtype=float)
    return jnp.broadcast_to(a, (n,) + shape) + 0.0


class Beams(eqx.Module):
    """A set of 3-D beam (beam-column) elements.

    Attributes (``ne`` elements):
        conn: static tuple of ``(i, j)`` 0-based node pairs.
        EA [N], EIy [N m^2] (about local y), EIz [N m^2] (about local z), GJ [N m^2]: (ne,).
        GAy, GAz: (ne,) shear stiffness kGA [N]; ``inf`` = Euler-Bernoulli.
        mass_per_length: (ne,) [kg/m]. polar_inertia_per_length: (ne,) rho*J [kg m].
        ref: (ne, 3) orientation vectors (global), see :func:`elements.beam_frame`.
        axial_force: (ne,) pre-load [N], tension positive, entering the geometric stiffness (Fig 5-4b).
    """

    conn: tuple = eqx.field(static=True)
    EA: jax.Array
    EIy: jax.Array
    EIz: jax.Array
    GJ: jax.Array
    GAy: jax.Array
    GAz: jax.Array
    mass_per_length: jax.Array
    polar_inertia_per_length: jax.Array
    ref: jax.Array
    axial_force: jax.Array

    def __init__(self, conn, EA, EIy, EIz, GJ, ref=(0.0, 0.0, 1.0), mass_per_length=0.0,
                 polar_inertia_per_length=0.0, axial_force=0.0, GAy=np.inf, GAz=np.inf):
        self.conn = tuple((int(i), int(j)) for i, j in conn)
        n = len(self.conn)
        self.EA, self.EIy, self.EIz, self.GJ = (_arr(v, n) for v in (EA, EIy, EIz, GJ))
        self.GAy, self.GAz = _arr(GAy, n), _arr(GAz, n)
        self.mass_per_length = _arr(mass_per_length, n)
        self.polar_inertia_per_length = _arr(polar_inertia_per_length, n)
        self.ref = _arr(ref, n, (3,))
        self.axial_force = _arr(axial_force, n)


class Rods(eqx.Module):
    """Axial rods and pre-tensioned strings/cables (translations only).

    Attributes: conn (static (i, j) pairs); EA (ne,) [N]; tension (ne,) [N] pre-tension giving the lateral
    string stiffness ``T/l``; mass_per_length (ne,) [kg/m].
    """

    conn: tuple = eqx.field(static=True)
    EA: jax.Array
    tension: jax.Array
    mass_per_length: jax.Array

    def __init__(self, conn, EA=0.0, tension=0.0, mass_per_length=0.0):
        self.conn = tuple((int(i), int(j)) for i, j in conn)
        n = len(self.conn)
        self.EA, self.tension, self.mass_per_length = (_arr(v, n) for v in (EA, tension, mass_per_length))


class Membranes(eqx.Module):
    """Ross tensioned membrane strip elements (Fig 5-4a): conn static 4-tuples (counter-clockwise, 1->2 along
    the tension), tension_per_width (ne,) [N/m], mass_per_area (ne,) [kg/m^2] (corner-lumped, or consistent bilinear
    when the structure's mass is consistent)."""

    conn: tuple = eqx.field(static=True)
    tension_per_width: jax.Array
    mass_per_area: jax.Array

    def __init__(self, conn, tension_per_width, mass_per_area=0.0):
        self.conn = tuple(tuple(int(i) for i in c) for c in conn)
        n = len(self.conn)
        self.tension_per_width = _arr(tension_per_width, n)
        self.mass_per_area = _arr(mass_per_area, n)


class Triangles(eqx.Module):
    """Constant-strain plane-stress triangles (section 5.1.1.2's "triangular plate elements which resist in-plane
    forces only"): conn static 3-tuples; E (ne,) [N/m^2]; nu (ne,) [-]; thickness (ne,) [m]; mass_per_area (ne,)
    [kg/m^2]; stress_resultant (ne, 3) in-plane pre-stress ``(N11, N22, N12)`` [N/m] in the element frame
    (``e1`` along edge 1 -> 2), entering the geometric stiffness when ``assemble(include_preload=True)``
    (default 0: the report neglected it, line 3907)."""

    conn: tuple = eqx.field(static=True)
    E: jax.Array
    nu: jax.Array
    thickness: jax.Array
    mass_per_area: jax.Array
    stress_resultant: jax.Array

    def __init__(self, conn, E, nu, thickness, mass_per_area=0.0, stress_resultant=0.0):
        self.conn = tuple(tuple(int(i) for i in c) for c in conn)
        n = len(self.conn)
        self.E, self.nu, self.thickness, self.mass_per_area = (_arr(v, n) for v in (E, nu, thickness, mass_per_area))
        self.stress_resultant = _arr(stress_resultant, n, (3,))


class PointMasses(eqx.Module):
    """Concentrated masses: nodes (static), mass (n,) [kg], inertia (n, 3, 3) [kg m^2] global axes.

    ``inertia`` may be given as a scalar or (n,) (isotropic), (n, 3) (diagonal per node) or (n, 3, 3).
    """

    nodes: tuple = eqx.field(static=True)
    mass: jax.Array
    inertia: jax.Array

    def __init__(self, nodes, mass, inertia=0.0):
        self.nodes = tuple(int(i) for i in nodes)
        n = len(self.nodes)
        self.mass = _arr(mass, n)
        I = jnp.asarray(inertia, dtype=float)
        if I.ndim == 0 or (I.ndim == 1 and I.shape[0] == n):  # isotropic, shared or per node
            I = jnp.broadcast_to(I, (n,))[:, None, None] * jnp.eye(3)[None]
        elif I.ndim == 2 and I.shape == (n, 3):  # principal (diagonal) values per node
            I = jax.vmap(jnp.diag)(I)
        elif I.shape[-2:] != (3, 3):
            raise ValueError(f"inertia of shape {I.shape}: give a scalar, (n,), (n, 3) or (n, 3, 3)")
        self.inertia = jnp.broadcast_to(I, (n, 3, 3)) + 0.0


class Springs(eqx.Module):
    """Springs between node pairs (``j = -1``: to ground), diagonal in global axes: stiffness (n, 6) in
    N/m for x, y, z and N m/rad for rx, ry, rz. Like NASTRAN's CELAS they couple like DOFs directly, so
    connect *coincident* nodes (a spring between distant nodes resists rigid rotation)."""

    conn: tuple = eqx.field(static=True)
    stiffness: jax.Array

    def __init__(self, conn, stiffness):
        self.conn = tuple((int(i), int(j)) for i, j in conn)
        self.stiffness = _arr(stiffness, len(self.conn), (6,))


class Structure(eqx.Module):
    """A discretised structure.

    Attributes:
        nodes: (n, 3) node positions [m] in the structure frame.
        beams, rods, membranes, triangles, masses, springs: element groups or ``None``.
        links: static tuple of rigid links ``(master, slave)`` (0-based nodes).
        fixed, inactive, condensed: static sorted tuples of full DOF indices (see module docstring).
        lumped: static; True for lumped element mass matrices, False for consistent ones.
        node_ids: static user labels of the nodes (report node numbers), length n.
    """

    nodes: jax.Array
    beams: Optional[Beams] = None
    rods: Optional[Rods] = None
    membranes: Optional[Membranes] = None
    triangles: Optional[Triangles] = None
    masses: Optional[PointMasses] = None
    springs: Optional[Springs] = None
    links: tuple = eqx.field(static=True, default=())
    fixed: tuple = eqx.field(static=True, default=())
    inactive: tuple = eqx.field(static=True, default=())
    condensed: tuple = eqx.field(static=True, default=())
    lumped: bool = eqx.field(static=True, default=True)
    node_ids: tuple = eqx.field(static=True, default=())

    def __check_init__(self):
        n = self.nodes.shape[0]
        for grp in (self.beams, self.rods, self.membranes, self.triangles, self.springs):
            if grp is not None:
                for c in grp.conn:
                    if any((i >= n) or (i < -1) for i in c):
                        raise ValueError(f"element connectivity {c} names a node outside 0..{n - 1}")
        if self.node_ids and len(self.node_ids) != n:
            raise ValueError("node_ids must have one label per node")

    @property
    def n_nodes(self) -> int:
        return int(self.nodes.shape[0])

    @property
    def n_full(self) -> int:
        return 6 * self.n_nodes


def _scatter(A, idx, blocks):
    """Add element matrices ``blocks`` (ne, k, k) at full DOF indices ``idx`` (ne, k) into ``A``."""
    if len(idx) == 0:
        return A
    idx = jnp.asarray(idx)
    r = jnp.broadcast_to(idx[:, :, None], blocks.shape)
    c = jnp.broadcast_to(idx[:, None, :], blocks.shape)
    return A.at[r, c].add(blocks)


def _dofs2(conn, six=True):
    k = 6 if six else 3
    return np.array([[6 * n + d for n in pair for d in range(k)] for pair in conn], dtype=int)


@eqx.filter_jit
def assemble(s: Structure, include_preload: bool = True):
    """Assemble the full (6n, 6n) stiffness ``K`` and mass ``M`` of ``s``.

    ``K`` is the elastic stiffness plus, when ``include_preload``, the geometric stiffness of the beams'
    ``axial_force`` (string/membrane tension is always in ``K``: it is their only lateral stiffness).

    Returns:
        ``(K, M)``: [N/m, N, N m/rad] and [kg, kg m^2] blocks in full DOF order.
    """
    nf = s.n_full
    K = jnp.zeros((nf, nf))
    M = jnp.zeros((nf, nf))
    X = s.nodes
    if s.beams is not None and len(s.beams.conn):
        b = s.beams
        i, j = (np.array(c) for c in zip(*b.conn))
        kb = jax.vmap(el.beam3d_stiffness)(X[i], X[j], b.ref, b.EA, b.EIy, b.EIz, b.GJ, b.GAy, b.GAz)
        if include_preload:
            kb = kb + jax.vmap(el.beam3d_geometric_stiffness)(X[i], X[j], b.ref, b.axial_force)
        mb = jax.vmap(lambda a, c, r, m, jx: el.beam3d_mass(a, c, r, m, jx, s.lumped))(
            X[i], X[j], b.ref, b.mass_per_length, b.polar_inertia_per_length)
        idx = _dofs2(b.conn)
        K, M = _scatter(K, idx, kb), _scatter(M, idx, mb)
    if s.rods is not None and len(s.rods.conn):
        r = s.rods
        i, j = (np.array(c) for c in zip(*r.conn))
        kr = jax.vmap(el.rod_stiffness)(X[i], X[j], r.EA, r.tension)
        mr = jax.vmap(lambda a, c, m: el.rod_mass(a, c, m, s.lumped))(X[i], X[j], r.mass_per_length)
        idx = _dofs2(r.conn, six=False)
        K, M = _scatter(K, idx, kr), _scatter(M, idx, mr)
    if s.membranes is not None and len(s.membranes.conn):
        mm = s.membranes
        cidx = np.array(mm.conn)
        corners = X[cidx]  # (ne, 4, 3)
        km = jax.vmap(el.membrane_strip_stiffness)(corners, mm.tension_per_width)
        ms = jax.vmap(lambda c, m: el.membrane_strip_mass(c, m, s.lumped))(corners, mm.mass_per_area)
        idx = np.array([[6 * n + d for n in c for d in range(3)] for c in mm.conn], dtype=int)
        K, M = _scatter(K, idx, km), _scatter(M, idx, ms)
    if s.triangles is not None and len(s.triangles.conn):
        tr = s.triangles
        corners = X[np.array(tr.conn)]  # (ne, 3, 3)
        kt = jax.vmap(el.cst_stiffness)(corners, tr.E, tr.nu, tr.thickness)
        if include_preload:
            kt = kt + jax.vmap(el.cst_geometric_stiffness)(corners, tr.stress_resultant)
        mt = jax.vmap(lambda c, m: el.cst_mass(c, m, s.lumped))(corners, tr.mass_per_area)
        idx = np.array([[6 * n + d for n in c for d in range(3)] for c in tr.conn], dtype=int)
        K, M = _scatter(K, idx, kt), _scatter(M, idx, mt)
    if s.masses is not None and len(s.masses.nodes):
        pm = s.masses
        blocks = jax.vmap(el.point_mass_matrix)(pm.mass, pm.inertia)
        idx = np.array([[6 * n + d for d in range(6)] for n in pm.nodes], dtype=int)
        M = _scatter(M, idx, blocks)
    if s.springs is not None and len(s.springs.conn):
        sp = s.springs
        for e, (i, j) in enumerate(sp.conn):
            kd = jnp.diag(sp.stiffness[e])
            if j < 0:
                K = K.at[6 * i:6 * i + 6, 6 * i:6 * i + 6].add(kd)
            else:
                blk = jnp.kron(jnp.array([[1.0, -1.0], [-1.0, 1.0]]), kd)
                idx = np.r_[6 * i:6 * i + 6, 6 * j:6 * j + 6]
                K = K.at[np.ix_(idx, idx)].add(blk)
    return K, M


def axial_forces(s: Structure, u) -> dict:
    """Axial forces [N] (tension positive) of the beams and rods for node displacements ``u`` (6n,) or (n, 6):
    ``{"beams": (ne_b,) or None, "rods": (ne_r,) or None}``, ``EA/l`` times the elongation along the undeformed
    element axis (linear; the input of :func:`geometric_stiffness` for a static pre-stress)."""
    U = jnp.asarray(u).reshape(-1, 6)[:, :3]
    X = s.nodes
    out = {"beams": None, "rods": None}
    for key, grp in (("beams", s.beams), ("rods", s.rods)):
        if grp is not None and len(grp.conn):
            i, j = (np.array(c) for c in zip(*grp.conn))
            e = X[j] - X[i]
            l = jnp.linalg.norm(e, axis=1)
            out[key] = grp.EA / l * jnp.sum((U[j] - U[i]) * e, 1) / l
    return out


def geometric_stiffness(s: Structure, beam_forces=None, rod_forces=None):
    """Full (6n, 6n) geometric stiffness of beams carrying ``beam_forces`` (ne_b,) and rods/strings
    carrying ``rod_forces`` (ne_r,) axial force [N], tension positive (used for spin pre-stress)."""
    nf = s.n_full
    K = jnp.zeros((nf, nf))
    X = s.nodes
    if beam_forces is not None and s.beams is not None and len(s.beams.conn):
        i, j = (np.array(c) for c in zip(*s.beams.conn))
        kg = jax.vmap(el.beam3d_geometric_stiffness)(X[i], X[j], s.beams.ref, beam_forces)
        K = _scatter(K, _dofs2(s.beams.conn), kg)
    if rod_forces is not None and s.rods is not None and len(s.rods.conn):
        i, j = (np.array(c) for c in zip(*s.rods.conn))
        kg = jax.vmap(lambda a, b, t: el.rod_stiffness(a, b, 0.0, t))(X[i], X[j], rod_forces)
        K = _scatter(K, _dofs2(s.rods.conn, six=False), kg)
    return K


def _link_transform(s: Structure):
    """(6n, 6n) matrix ``T_L`` with ``u = T_L u`` enforcing rigid links; columns of slave DOFs are zero."""
    nf = s.n_full
    T = jnp.eye(nf)
    for m, sl in s.links:
        r = s.nodes[sl] - s.nodes[m]
        blk = jnp.zeros((6, 6)).at[:3, :3].set(jnp.eye(3)).at[:3, 3:].set(-el.skew(r)).at[3:, 3:].set(jnp.eye(3))
        rows = slice(6 * sl, 6 * sl + 6)
        T = T.at[rows, :].set(0.0)
        T = T.at[rows, 6 * m:6 * m + 6].set(blk)
    # resolve chains of links (a slave that is a master of another link): iterate to a fixed point
    for _ in range(len(s.links)):
        T = T @ T
    return T


def _slave_dofs(s: Structure):
    return sorted({6 * sl + k for _, sl in s.links for k in range(6)})


class Reduction(eqx.Module):
    """Map between the reduced analysis coordinates ``q`` (n_r,) and the full DOF vector ``u = T q`` (6n,).

    Attributes:
        T: (6n, n_r) transformation (links, BCs, condensation).
        dofs: static tuple (n_r,) full DOF index that each reduced coordinate equals.
    """

    T: jax.Array
    dofs: tuple = eqx.field(static=True)


def retained_dofs(s: Structure) -> tuple:
    """Full DOF indices of the reduced coordinates (static)."""
    drop = set(_slave_dofs(s)) | set(s.fixed) | set(s.inactive) | set(s.condensed)
    return tuple(d for d in range(s.n_full) if d not in drop)


def _free_dofs(s: Structure) -> tuple:
    drop = set(_slave_dofs(s)) | set(s.fixed) | set(s.inactive)
    return tuple(d for d in range(s.n_full) if d not in drop)


@eqx.filter_jit
def reduction(s: Structure, K_full=None) -> Reduction:
    """Build ``T`` for ``s``; ``K_full`` (6n, 6n) is the stiffness used for the condensation (default:
    :func:`assemble`'s). Condensation is exact for the modes only if the condensed DOFs are massless."""
    TL = _link_transform(s)
    free = np.array(_free_dofs(s), dtype=int)
    T1 = TL[:, free]
    if not s.condensed:
        return Reduction(T=T1, dofs=tuple(int(d) for d in free))
    if K_full is None:
        K_full, _ = assemble(s)
    K1 = T1.T @ K_full @ T1
    cset = set(s.condensed)
    a = np.array([k for k, d in enumerate(free) if d not in cset], dtype=int)
    c = np.array([k for k, d in enumerate(free) if d in cset], dtype=int)
    Kcc = K1[np.ix_(c, c)]
    Kca = K1[np.ix_(c, a)]
    T2 = jnp.zeros((len(free), len(a)))
    T2 = T2.at[a, jnp.arange(len(a))].set(1.0)
    T2 = T2.at[c, :].set(-jnp.linalg.solve(Kcc, Kca))
    return Reduction(T=T1 @ T2, dofs=tuple(int(free[k]) for k in a))


def reduce_matrix(red: Reduction, A_full):
    """``T^T A T``: a full (6n, 6n) matrix in reduced coordinates."""
    return red.T.T @ A_full @ red.T


@eqx.filter_jit
def node_lumped_masses(s: Structure):
    """Lumped translational node masses (n,) [kg] and rotational inertias (n, 3, 3) [kg m^2].

    Called outside ``jit`` (the Phase III case loader does) it runs as one compiled program per topology, as
    :func:`assemble` does (``equinox.filter_jit``: the arrays of ``s`` traced, its topology static), instead of
    one small program per operation after the assembly; inside a caller's trace it is traced inline.

    Mass of node i: row sum over all nodes of the x-translation block of ``M`` (equals the diagonal for a
    lumped model; the row-sum lumping of the consistent matrix otherwise). Inertia: node i's rotational
    diagonal block of ``M``. Used for the spin matrices (report 5.2.2/5.2.4 build G, K_c from node masses
    and inertias) and for the appendage modal data of the simulation.
    """
    _, M = assemble(s)
    n = s.n_nodes
    Mx = M[0::6, 0::6]
    masses = jnp.sum(Mx, axis=1)
    blocks = M.reshape(n, 6, n, 6)
    inert = blocks[jnp.arange(n), 3:, jnp.arange(n), 3:]
    return masses, inert


def rigid_body_vectors(s: Structure, point=(0.0, 0.0, 0.0)):
    """(6n, 6) full-DOF displacement of the six unit rigid motions about ``point`` [m]:
    columns = translations x, y, z, then rotations about axes through ``point`` (x, y, z)."""
    n = s.n_nodes
    r = s.nodes - jnp.asarray(point)[None, :]
    cols = []
    for k in range(3):
        e = jnp.zeros(3).at[k].set(1.0)
        cols.append(jnp.concatenate([jnp.broadcast_to(e, (n, 3)), jnp.zeros((n, 3))], 1).reshape(-1))
    for k in range(3):
        e = jnp.zeros(3).at[k].set(1.0)
        tr = jnp.cross(jnp.broadcast_to(e, (n, 3)), r)
        cols.append(jnp.concatenate([tr, jnp.broadcast_to(e, (n, 3))], 1).reshape(-1))
    return jnp.stack(cols, 1)


@eqx.filter_jit
def _free_matrices(s: Structure):
    # compiled once per topology: make_structure inspects K and M of the free DOFs (build-time only; the
    # analysis functions themselves are not jitted -- callers add jit/vmap/grad).
    K, M = assemble(s)
    T1 = _link_transform(s)[:, np.array(_free_dofs(s), dtype=int)]
    return T1.T @ K @ T1, T1.T @ M @ T1


def _parse_dofset(spec) -> tuple:
    if spec in ("all", None):
        return tuple(range(6))
    if isinstance(spec, str):
        spec = spec.replace(",", " ").split()
    out = []
    for nme in spec:
        if isinstance(nme, (int, np.integer)):
            out.append(int(nme))
        elif nme == "translations":
            out.extend([0, 1, 2])
        elif nme == "rotations":
            out.extend([3, 4, 5])
        else:
            if nme not in DOF_NAMES:
                raise ValueError(f"unknown DOF name {nme!r}; use one of {DOF_NAMES}, 'all', 'translations'")
            out.append(DOF_NAMES.index(nme))
    return tuple(sorted(set(out)))


def make_structure(nodes, *, beams=None, rods=None, membranes=None, triangles=None, masses=None, springs=None, links=(),
                   fixed=(), active=None, lumped=True, condense_massless=True, node_ids=None,
                   drop_unsupported=True) -> Structure:
    """Build a :class:`Structure` and settle its DOF partition (run outside ``jit``: it inspects values).

    Args:
        nodes: (n, 3) positions [m].
        beams, rods, membranes, triangles, masses, springs: element groups (or None).
        links: ``(master, slave)`` rigid links (0-based).
        fixed: iterable of ``(node, dofs)``; ``dofs`` is ``"all"``, a list of names from :data:`DOF_NAMES`
            or ``"translations"``/``"rotations"``. Clamping a root node's six DOFs makes a cantilever; no
            fixed DOFs gives a free-free structure with rigid-body modes.
        active: optional ``{node: dofs}`` restricting a node to the DOFs the model allows (the report's
            "degrees of freedom given the membrane nodes", 5.1.1.1 line 3866); other DOFs of that node are
            treated as fixed.
        lumped: lumped (True) or consistent (False) element mass.
        condense_massless: statically condense free DOFs whose mass row and column are zero.
        drop_unsupported: mark as inactive the free DOFs with zero stiffness and zero mass (e.g. rotations of
            string-only nodes), which would make ``K`` singular without carrying any physics.
        node_ids: labels (report node numbers) for outputs; default ``0..n-1``.

    Raises:
        ValueError: bad DOF names, a massless DOF without stiffness (mechanism), or nodes out of range.
    """
    nodes = jnp.asarray(nodes, dtype=float)
    n = nodes.shape[0]
    fx = set()
    for node, dofs in fixed:
        fx.update(6 * int(node) + d for d in _parse_dofset(dofs))
    if active:
        for node, dofs in dict(active).items():
            keep = _parse_dofset(dofs)
            fx.update(6 * int(node) + d for d in range(6) if d not in keep)
    ids = tuple(node_ids) if node_ids is not None else tuple(range(n))
    s = Structure(nodes=nodes, beams=beams, rods=rods, membranes=membranes, triangles=triangles, masses=masses,
                  springs=springs,
                  links=tuple((int(a), int(b)) for a, b in links), fixed=tuple(sorted(fx)), lumped=bool(lumped),
                  node_ids=ids)
    K1, M1 = (np.asarray(a) for a in _free_matrices(s))
    free = np.array(_free_dofs(s), dtype=int)
    kscale = max(float(np.max(np.abs(np.diag(K1)))) if K1.size else 0.0, 1e-300)
    mscale = max(float(np.max(np.abs(np.diag(M1)))) if M1.size else 0.0, 1e-300)
    kz = np.all(np.abs(K1) <= 1e-13 * kscale, axis=1)
    mz = np.all(np.abs(M1) <= 1e-13 * mscale, axis=1)
    inactive = [int(free[k]) for k in np.nonzero(kz & mz)[0]] if drop_unsupported else []
    condensed = []
    if condense_massless:
        condensed = [int(free[k]) for k in np.nonzero(mz & ~kz)[0]]
    s = dataclasses.replace(s, inactive=tuple(sorted(inactive)), condensed=tuple(sorted(condensed)))
    if condensed:
        c = [k for k, d in enumerate(free) if d in set(condensed)]
        Kcc = K1[np.ix_(c, c)]
        if np.linalg.matrix_rank(Kcc) < len(c):
            raise ValueError("massless DOFs form a mechanism (singular K_cc); fix or add stiffness to them")
    return s
