"""NumPy/SciPy reference of the structural analysis (no JAX), in the report's notation.

Independent re-implementation of ``stariss_jax.structures`` for comparison: element matrices written out
term by term (Przemieniecki's 12x12 beam), assembly by loops, boundary conditions by deleting rows and
columns, Guyan condensation of massless DOFs, ``scipy.linalg.eigh(K, M)`` for the normal modes, and for
spinning structures the first-order pencil of NASA CR-112145 section 4.3.1 Eq (3),
``D U' + E U = 0`` with ``U = [u', u]``, ``D = [[0, -m], [m, G]]`` (sign corrected per ERRATA.md),
``E = [[m, 0], [0, K']]``, solved by ``scipy.linalg.eig``.

Input is the plain spec of :func:`stariss_jax.structures.io.load_spec` (SI, 0-based nodes).
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sl

__all__ = ["beam_local_stiffness", "beam_local_geometric", "assemble_ref", "reduce_ref", "modes_ref",
           "spin_matrices_ref", "gyroscopic_modes_ref", "cst_matrices_ref", "participation_ref", "rigid_body_modes_ref",
           "mass_properties_ref"]

_NAMES = ("x", "y", "z", "rx", "ry", "rz")


def beam_local_stiffness(l, EA, EIy, EIz, GJ, GAy=np.inf, GAz=np.inf):
    """12x12 local beam stiffness, DOFs (u, v, w, tx, ty, tz) at node 1 then node 2 (Przemieniecki 5.1)."""
    py = 12 * EIz / (GAy * l * l)
    pz = 12 * EIy / (GAz * l * l)
    k = np.zeros((12, 12))
    k[0, 0] = k[6, 6] = EA / l
    k[0, 6] = -EA / l
    k[3, 3] = k[9, 9] = GJ / l
    k[3, 9] = -GJ / l
    a = EIz / ((1 + py) * l**3)
    k[1, 1] = k[7, 7] = 12 * a
    k[1, 7] = -12 * a
    k[1, 5] = k[1, 11] = 6 * l * a
    k[5, 7] = k[7, 11] = -6 * l * a
    k[5, 5] = k[11, 11] = (4 + py) * l * l * a
    k[5, 11] = (2 - py) * l * l * a
    b = EIy / ((1 + pz) * l**3)
    k[2, 2] = k[8, 8] = 12 * b
    k[2, 8] = -12 * b
    k[2, 4] = k[2, 10] = -6 * l * b
    k[4, 8] = k[8, 10] = 6 * l * b
    k[4, 4] = k[10, 10] = (4 + pz) * l * l * b
    k[4, 10] = (2 - pz) * l * l * b
    return np.triu(k) + np.triu(k, 1).T


def beam_local_geometric(l, P):
    """12x12 local geometric stiffness of axial force P (tension > 0), both bending planes."""
    k = np.zeros((12, 12))
    c = P / (30 * l)
    for (v1, t1, v2, t2, s) in ((1, 5, 7, 11, 1.0), (2, 4, 8, 10, -1.0)):
        k[v1, v1] = k[v2, v2] = 36 * c
        k[v1, v2] = -36 * c
        k[v1, t1] = k[v1, t2] = s * 3 * l * c
        k[t1, v2] = k[v2, t2] = -s * 3 * l * c
        k[t1, t1] = k[t2, t2] = 4 * l * l * c
        k[t1, t2] = -l * l * c
    return np.triu(k) + np.triu(k, 1).T


def _beam_R(x1, x2, ref):
    e1 = (x2 - x1) / np.linalg.norm(x2 - x1)
    e2 = ref - ref.dot(e1) * e1
    e2 /= np.linalg.norm(e2)
    return np.vstack([e1, e2, np.cross(e1, e2)])


def _skew(v):
    return np.array([[0, -v[2], v[1]], [v[2], 0, -v[0]], [-v[1], v[0], 0]])


def assemble_ref(spec):
    """Full (6n, 6n) K and M of a spec (see module docstring)."""
    X = np.asarray(spec["nodes"], float)
    n = len(X)
    K = np.zeros((6 * n, 6 * n))
    M = np.zeros((6 * n, 6 * n))
    lumped = spec["lumped"]
    b = spec.get("beams")
    if b is not None:
        for e, (i, j) in enumerate(b["conn"]):
            l = np.linalg.norm(X[j] - X[i])
            R = _beam_R(X[i], X[j], b["ref"][e])
            T = np.kron(np.eye(4), R)
            kl = beam_local_stiffness(l, b["EA"][e], b["EIy"][e], b["EIz"][e], b["GJ"][e], b["GAy"][e], b["GAz"][e])
            kl = kl + beam_local_geometric(l, b["axial_force"][e])
            m = b["mass_per_length"][e] * l
            jx = b["polar_inertia_per_length"][e] * l
            if lumped:
                ml = np.diag(np.r_[m / 2, m / 2, m / 2, jx / 2, 0, 0, m / 2, m / 2, m / 2, jx / 2, 0, 0])
            else:
                ml = np.zeros((12, 12))
                for (a1, a2, val) in ((0, 6, m), (3, 9, jx)):
                    ml[a1, a1] = ml[a2, a2] = val / 3
                    ml[a1, a2] = ml[a2, a1] = val / 6
                for (v1, t1, v2, t2, s) in ((1, 5, 7, 11, 1.0), (2, 4, 8, 10, -1.0)):
                    c = m / 420
                    blk = c * np.array([[156, 22 * l * s, 54, -13 * l * s], [22 * l * s, 4 * l * l, 13 * l * s, -3 * l * l],
                                        [54, 13 * l * s, 156, -22 * l * s], [-13 * l * s, -3 * l * l, -22 * l * s, 4 * l * l]])
                    idx = [v1, t1, v2, t2]
                    ml[np.ix_(idx, idx)] += blk
            d = np.r_[6 * i:6 * i + 6, 6 * j:6 * j + 6]
            K[np.ix_(d, d)] += T.T @ kl @ T
            M[np.ix_(d, d)] += T.T @ ml @ T
    r = spec.get("rods")
    if r is not None:
        for e, (i, j) in enumerate(r["conn"]):
            dx = X[j] - X[i]
            l = np.linalg.norm(dx)
            u = dx / l
            k3 = r["EA"][e] / l * np.outer(u, u) + r["tension"][e] / l * (np.eye(3) - np.outer(u, u))
            m = r["mass_per_length"][e] * l
            for (a, bb, sgn) in ((i, i, 1), (j, j, 1), (i, j, -1), (j, i, -1)):
                K[6 * a:6 * a + 3, 6 * bb:6 * bb + 3] += sgn * k3
            if lumped:
                for a in (i, j):
                    M[6 * a:6 * a + 3, 6 * a:6 * a + 3] += m / 2 * np.eye(3)
            else:
                for (a, bb, f) in ((i, i, 1 / 3), (j, j, 1 / 3), (i, j, 1 / 6), (j, i, 1 / 6)):
                    M[6 * a:6 * a + 3, 6 * bb:6 * bb + 3] += f * m * np.eye(3)
    mm = spec.get("membranes")
    if mm is not None:
        for e, c in enumerate(mm["conn"]):
            P = X[list(c)]
            a, bvec = P[1] - P[0], P[3] - P[0]
            l1, l2 = np.linalg.norm(a), np.linalg.norm(bvec)
            nrm = np.cross(a, bvec)
            nrm /= np.linalg.norm(nrm)
            # w = sum N_k w_k, N bilinear; K_ab = T int dN_a/dx1 dN_b/dx1 dA (Gauss 2x2, exact)
            g = np.array([-1, 1]) / np.sqrt(3)
            ks = np.zeros((4, 4))
            xi_n = np.array([-1, 1, 1, -1.0])
            eta_n = np.array([-1, -1, 1, 1.0])
            for xi in g:
                for eta in g:
                    dN = xi_n * (1 + eta * eta_n) / 4 * (2 / l1)
                    ks += np.outer(dN, dN) * (l1 * l2 / 4)
            ks *= mm["tension_per_width"][e]
            for p_, a_ in enumerate(c):
                for q_, b_ in enumerate(c):
                    K[6 * a_:6 * a_ + 3, 6 * b_:6 * b_ + 3] += ks[p_, q_] * np.outer(nrm, nrm)
                    # mass: corner-lumped, or consistent int N_a N_b dA (bilinear, same Gauss rule)
                    if lumped:
                        mab = l1 * l2 / 4 if p_ == q_ else 0.0
                    else:
                        mab = 0.0
                        for xi in g:
                            for eta in g:
                                Na = (1 + xi * xi_n[p_]) * (1 + eta * eta_n[p_]) / 4
                                Nb = (1 + xi * xi_n[q_]) * (1 + eta * eta_n[q_]) / 4
                                mab += Na * Nb * (l1 * l2 / 4)
                        # Gauss 2x2 integrates the biquadratic N_a N_b exactly
                    M[6 * a_:6 * a_ + 3, 6 * b_:6 * b_ + 3] += mm["mass_per_area"][e] * mab * np.eye(3)
    tr = spec.get("triangles")
    if tr is not None:
        for e, c in enumerate(tr["conn"]):
            ke, me = cst_matrices_ref(X[list(c)], tr["E"][e], tr["nu"][e], tr["thickness"][e],
                                      tr["mass_per_area"][e], tr["stress_resultant"][e], lumped)
            d = np.array([6 * a_ + k for a_ in c for k in range(3)])
            K[np.ix_(d, d)] += ke
            M[np.ix_(d, d)] += me
    pm = spec.get("masses")
    if pm is not None:
        for k_, i in enumerate(pm["nodes"]):
            M[6 * i:6 * i + 3, 6 * i:6 * i + 3] += pm["mass"][k_] * np.eye(3)
            M[6 * i + 3:6 * i + 6, 6 * i + 3:6 * i + 6] += pm["inertia"][k_]
    sp = spec.get("springs")
    if sp is not None:
        for e, (i, j) in enumerate(sp["conn"]):
            kd = np.diag(sp["stiffness"][e])
            K[6 * i:6 * i + 6, 6 * i:6 * i + 6] += kd
            if j >= 0:
                K[6 * j:6 * j + 6, 6 * j:6 * j + 6] += kd
                K[6 * i:6 * i + 6, 6 * j:6 * j + 6] -= kd
                K[6 * j:6 * j + 6, 6 * i:6 * i + 6] -= kd
    return K, M


def cst_matrices_ref(P, E, nu, t, mu=0.0, N=(0.0, 0.0, 0.0), lumped=True):
    """Plane-stress constant-strain triangle (Przemieniecki ch. 5), written out in area coordinates.

    ``P`` (3, 3) node positions; returns ``(K, M)`` (9, 9) on the three nodes' global translations: elastic
    ``t A B^T D B`` plus the geometric stiffness of the in-plane stress resultants ``N = (N11, N22, N12)``
    (local frame: x1 along edge 1 -> 2), ``A N_i,a N_ij N_j,b`` on each displacement component; mass lumped
    (``mu A / 3``) or consistent (``mu A / 12 (1 + delta_ab)``).
    """
    P = np.asarray(P, float)
    e1 = (P[1] - P[0]) / np.linalg.norm(P[1] - P[0])
    nrm = np.cross(P[1] - P[0], P[2] - P[0])
    A = 0.5 * np.linalg.norm(nrm)
    e2 = np.cross(nrm / (2 * A), e1)
    x = (P - P[0]) @ e1
    y = (P - P[0]) @ e2
    b = np.array([y[1] - y[2], y[2] - y[0], y[0] - y[1]])  # 2A dN/dx
    c = np.array([x[2] - x[1], x[0] - x[2], x[1] - x[0]])  # 2A dN/dy
    B = np.zeros((3, 6))
    for a in range(3):
        B[0, 2 * a] = b[a]
        B[1, 2 * a + 1] = c[a]
        B[2, 2 * a] = c[a]
        B[2, 2 * a + 1] = b[a]
    B /= 2 * A
    D = E / (1 - nu * nu) * np.array([[1, nu, 0], [nu, 1, 0], [0, 0, (1 - nu) / 2]])
    kl = t * A * B.T @ D @ B
    T = np.zeros((6, 9))
    for a in range(3):
        T[2 * a, 3 * a:3 * a + 3] = e1
        T[2 * a + 1, 3 * a:3 * a + 3] = e2
    K = T.T @ kl @ T
    N11, N22, N12 = N
    g = np.zeros((3, 3))
    for a in range(3):
        for bb in range(3):
            g[a, bb] = A * (N11 * b[a] * b[bb] + N22 * c[a] * c[bb] + N12 * (b[a] * c[bb] + c[a] * b[bb])) / (4 * A * A)
    K = K + np.kron(g, np.eye(3))
    pat = np.eye(3) / 3 if lumped else (np.ones((3, 3)) + np.eye(3)) / 12
    return K, np.kron(mu * A * pat, np.eye(3))


def _dofset(spec_dofs):
    if spec_dofs in ("all", None):
        return list(range(6))
    if spec_dofs == "translations":
        return [0, 1, 2]
    if spec_dofs == "rotations":
        return [3, 4, 5]
    names = spec_dofs.replace(",", " ").split() if isinstance(spec_dofs, str) else list(spec_dofs)
    return [_NAMES.index(nm) for nm in names]


def reduce_ref(spec, K, M, extra=()):
    """Apply links, fixed/active DOFs, drop unsupported DOFs and condense massless ones.

    Returns ``(Kr, Mr, T, dofs)`` with ``u = T q`` and ``dofs`` the full index of each retained coordinate;
    ``extra`` are further full matrices (e.g. G) returned reduced as a list after them.
    """
    X = np.asarray(spec["nodes"], float)
    n = len(X)
    TL = np.eye(6 * n)
    slaves = set()
    for m_, s_ in spec.get("links", []):
        blk = np.eye(6)
        blk[:3, 3:] = -_skew(X[s_] - X[m_])
        TL[6 * s_:6 * s_ + 6, :] = 0
        TL[6 * s_:6 * s_ + 6, 6 * m_:6 * m_ + 6] = blk
        slaves |= set(range(6 * s_, 6 * s_ + 6))
    for _ in spec.get("links", []):
        TL = TL @ TL
    fixed = set()
    for node, d in spec.get("fixed", []):
        fixed |= {6 * node + k for k in _dofset(d)}
    for node, d in spec.get("active", {}).items():
        keep = _dofset(d)
        fixed |= {6 * node + k for k in range(6) if k not in keep}
    free = [k for k in range(6 * n) if k not in fixed and k not in slaves]
    T1 = TL[:, free]
    K1, M1 = T1.T @ K @ T1, T1.T @ M @ T1
    kz = np.all(np.abs(K1) <= 1e-13 * np.abs(K1).max(), axis=1)
    mz = np.all(np.abs(M1) <= 1e-13 * np.abs(M1).max(), axis=1)
    live = ~(kz & mz)
    cond = mz & ~kz if spec.get("condense_massless", True) else np.zeros_like(mz)
    a = np.nonzero(live & ~cond)[0]
    c = np.nonzero(live & cond)[0]
    T2 = np.zeros((len(free), len(a)))
    T2[a, np.arange(len(a))] = 1.0
    if len(c):
        T2[c, :] = -np.linalg.solve(K1[np.ix_(c, c)], K1[np.ix_(c, a)])
    T = T1 @ T2
    out = [T.T @ K @ T, T.T @ M @ T, T, [free[k] for k in a]]
    return tuple(out) + tuple(T.T @ A @ T for A in extra)


def modes_ref(spec, n_modes=None):
    """``(omega [rad/s], full shapes (6n, N) mass-normalised)`` by ``scipy.linalg.eigh``."""
    K, M = assemble_ref(spec)
    Kr, Mr, T, _ = reduce_ref(spec, K, M)
    w2, V = sl.eigh(Kr, Mr)
    if n_modes:
        w2, V = w2[:n_modes], V[:, :n_modes]
    return np.sqrt(np.clip(w2, 0, None)), T @ V


def rigid_body_modes_ref(X, point=np.zeros(3)):
    """(6n, 6) unit rigid translations x, y, z and rotations about axes through ``point``."""
    X = np.asarray(X, float) - point
    n = len(X)
    R = np.zeros((6 * n, 6))
    for i in range(n):
        R[6 * i:6 * i + 3, :3] = np.eye(3)
        R[6 * i:6 * i + 3, 3:] = -_skew(X[i])
        R[6 * i + 3:6 * i + 6, 3:] = np.eye(3)
    return R


def mass_properties_ref(spec):
    """``(mass, centre of mass (3,), inertia about the CM (3, 3))`` from the assembled mass matrix."""
    _, M = assemble_ref(spec)
    R = rigid_body_modes_ref(spec["nodes"])
    S = R.T @ M @ R
    m = S[0, 0]
    c = np.array([S[1, 5], S[2, 3], S[0, 4]]) / m  # translation-rotation coupling m (e_j . (e_k x c))
    Rc = rigid_body_modes_ref(spec["nodes"], c)
    return m, c, (Rc.T @ M @ Rc)[3:, 3:]


def participation_ref(spec, full_shapes, point=np.zeros(3)):
    """Effective masses (N, 6) and totals (6,) for base motions about ``point`` (section 5.1.1.3)."""
    K, M = assemble_ref(spec)
    R = rigid_body_modes_ref(spec["nodes"], point)
    L = full_shapes.T @ M @ R
    gm = np.einsum("in,ij,jn->n", full_shapes, M, full_shapes)
    return L**2 / gm[:, None], np.einsum("ik,ij,jk->k", R, M, R)


def spin_matrices_ref(masses, inertias, spin, rotational_centrifugal=True):
    """G, K_c (6n, 6n) for node masses (n,), inertias (n, 3, 3) and spin vector (3,) [rad/s]:
    translations ``2 m W`` and ``m W W``; rotations ``J W + W J - (J w)~`` and sym(``W J W - (J w)~ W``)."""
    n = len(masses)
    W = _skew(np.asarray(spin, float))
    G = np.zeros((6 * n, 6 * n))
    Kc = np.zeros((6 * n, 6 * n))
    for i in range(n):
        J = np.asarray(inertias[i], float)
        Jw = _skew(J @ spin)
        G[6 * i:6 * i + 3, 6 * i:6 * i + 3] = 2 * masses[i] * W
        G[6 * i + 3:6 * i + 6, 6 * i + 3:6 * i + 6] = J @ W + W @ J - Jw
        Kc[6 * i:6 * i + 3, 6 * i:6 * i + 3] = masses[i] * W @ W
        if rotational_centrifugal:
            kr = W @ J @ W - Jw @ W
            Kc[6 * i + 3:6 * i + 6, 6 * i + 3:6 * i + 6] = (kr + kr.T) / 2
    return G, Kc


def gyroscopic_modes_ref(m, G, Kp):
    """Frequencies [rad/s] of ``m u'' + G u' + K' u = 0`` from the pencil of section 4.3.1 Eq (3).

    ``D U' + E U = 0``, ``U = [u'; u]``, ``D = [[0, -m], [m, G]]`` (ERRATA sign), ``E = [[m, 0], [0, K']]``:
    the first block row reads ``-m u' + m u' = 0`` (an identity), the second is the equation of motion;
    eigenvalues ``s`` of ``(s D + E) U = 0`` are ``+- i w``. Returns the positive ``w`` ascending.
    """
    n = m.shape[0]
    Z = np.zeros((n, n))
    D = np.block([[Z, -m], [m, G]])
    E = np.block([[m, Z], [Z, Kp]])
    s = sl.eig(-E, D, right=False)
    s = s[np.isfinite(s)]
    return np.sort(np.imag(s)[np.imag(s) > 0])
