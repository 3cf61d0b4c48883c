"""NumPy/SciPy twin of the report's complex-mode form of the spinning flexible station (NASA CR-112145 4.3.1-4.3.6).

Independent of :mod:`stariss_jax.multibody.complex_station` (never imports JAX): the physical matrices are assembled
point by point in full (3 per mass point, 3 per node inertia) and projected on the Ritz basis; the complex modes
come from SciPy's general eigen-solver on the report's first-order pencil (Eq 3, ``U = (u', u)``,
``D U' + E U = F`` with the corrected ``D = [[0, -m], [m, G]]`` (ERRATA), ``E = diag(m, K')``); ``W`` is the
report's ``2 [Re Phi, Im Phi]`` (Eqs 12-13, 58) and ``V`` its Eq (70) ``[[0, d'], [-d', 0]] [Re Phi_B^T; Im Phi_B^T]``
with ``d'`` from the diagonal of Eq (69), ``Phi^{*T} D Phi = 2 b j`` (see :func:`complex_modes`). The coupled
first-order equations are written block by block as in 4.3.5 (rigid rows Eq 46, station rows Eq 47, appendage rows
Eq 48), with the corrections listed in docs/phase3-complex.md.

Conventions shared with the JAX model so that the two can be compared state for state: the Ritz coordinates
``q = (r, theta, eta_S, eta_F1, ...)``, the state ``X = (r, theta, v, w, Z_S, Z_F1, ...)``, each complex mode's
phase fixed by ``phi^T phi`` real and positive and its scale by ``W^T E W = I`` (``E = diag(K', m)`` in
``(q, q')`` order), which is the report's ``Phi`` with ``w^2 phi^H m phi + phi^H K' phi = 1/2``. A mode's sign
stays arbitrary (compare through ``W_ref^T E W_jax``, a diagonal of +-1 blocks).

This twin is the REPORT's centrifugal convention (point-mass matrices of Tables A-11/12, no pre-load through the
second-order kinematics; node-inertia centrifugal terms only with ``rotational_centrifugal``): compare it with
``complex_station`` called with ``centrifugal="report"``, whose default ``"exact"`` differs (docs/phase3-complex.md,
"Default convention (session 8)").
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

__all__ = ["Station", "Appendage", "second_order", "complex_modes", "first_order", "full_first_order",
           "free_response", "gyro_frequencies"]


def _skew(a):
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])


class Station:
    """Station modal data: node_position (n, 3), node_mass (n,), node_inertia (n, 3, 3), shapes (n, 6, N)
    (any scale: normalised here), frequency (N,), damping (N,), geometric (N, N) per Omega^2."""

    def __init__(self, node_position, node_mass, node_inertia, shapes, frequency, damping=0.0, geometric=None):
        self.x = np.asarray(node_position, float)
        self.m = np.asarray(node_mass, float)
        self.J = np.asarray(node_inertia, float)
        S = np.asarray(shapes, float).copy()
        for k in range(S.shape[2]):
            mu = sum(self.m[i] * S[i, :3, k] @ S[i, :3, k] + S[i, 3:, k] @ self.J[i] @ S[i, 3:, k]
                     for i in range(len(self.m)))
            S[:, :, k] /= np.sqrt(mu)
        self.S = S
        self.w = np.asarray(frequency, float)
        self.zeta = np.broadcast_to(np.asarray(damping, float), self.w.shape).copy()
        N = len(self.w)
        self.B = np.zeros((N, N)) if geometric is None else np.asarray(geometric, float)


class Appendage:
    """Appendage: position (p, 3) from the root (own frame), mass (p,), shapes (p, 3, N), frequency (N,), station
    node of the root, frame C_F (appendage -> station), damping, geometric (N, N) per Omega^2."""

    def __init__(self, position, mass, shapes, frequency, node, frame=None, damping=0.0, geometric=None):
        self.rho = np.asarray(position, float)
        self.m = np.asarray(mass, float)
        S = np.asarray(shapes, float).copy()
        for k in range(S.shape[2]):
            S[:, :, k] /= np.sqrt(sum(self.m[j] * S[j, :, k] @ S[j, :, k] for j in range(len(self.m))))
        self.S = S
        self.w = np.asarray(frequency, float)
        self.node = int(node)
        self.C = np.eye(3) if frame is None else np.asarray(frame, float)
        self.zeta = np.broadcast_to(np.asarray(damping, float), self.w.shape).copy()
        N = len(self.w)
        self.B = np.zeros((N, N)) if geometric is None else np.asarray(geometric, float)


def second_order(st: Station, apps, axis, spin, rigid=True, rotational_centrifugal=False):
    """Full model ``M q'' + (G + C) q' + K q = f`` (M, G, C, K) and the block sizes, by physical assembly.

    Physical coordinates: the translation of every mass point (station nodes, then appendage points) and the
    rotation of every station node. Spin ``w = spin * axis`` in the station frame; per point
    ``G = 2 m w~``, ``K_c = m w~ w~`` (4.3.3 Eq 30), per node inertia ``G = J w~ + w~ J - (J w)~`` (and, with
    ``rotational_centrifugal``, ``K_c = sym(w~ J w~ - (J w)~ w~)``).
    """
    n_ax = np.asarray(axis, float) / np.linalg.norm(axis)
    wv = spin * n_ax
    Wm = _skew(wv)
    NS = st.S.shape[2]
    sizes = ([6] if rigid else []) + [NS] + [a.S.shape[2] for a in apps]
    nq = sum(sizes)
    o_s = 6 if rigid else 0
    rows_t, masses = [], []  # translation map rows (3, nq) per point
    for k in range(len(st.m)):
        T = np.zeros((3, nq))
        if rigid:
            T[:, :3] = np.eye(3)
            T[:, 3:6] = -_skew(st.x[k])
        T[:, o_s:o_s + NS] = st.S[k, :3]
        rows_t.append(T)
        masses.append(st.m[k])
    o = o_s + NS
    for a in apps:
        Na = a.S.shape[2]
        for j in range(len(a.m)):
            c = a.C @ a.rho[j]
            T = np.zeros((3, nq))
            if rigid:
                T[:, :3] = np.eye(3)
                T[:, 3:6] = -_skew(st.x[a.node] + c)
            T[:, o_s:o_s + NS] = st.S[a.node, :3] - _skew(c) @ st.S[a.node, 3:]
            T[:, o:o + Na] = a.C @ a.S[j]
            rows_t.append(T)
            masses.append(a.m[j])
        o += Na
    rows_r = []
    for k in range(len(st.m)):
        R = np.zeros((3, nq))
        if rigid:
            R[:, 3:6] = np.eye(3)
        R[:, o_s:o_s + NS] = st.S[k, 3:]
        rows_r.append(R)
    P, n = len(masses), len(st.m)
    Tall = np.vstack(rows_t + rows_r)  # (3P + 3n, nq)
    Mp = np.zeros((3 * (P + n),) * 2)
    Gp = np.zeros_like(Mp)
    Kp = np.zeros_like(Mp)
    for i, mi in enumerate(masses):
        b = slice(3 * i, 3 * i + 3)
        Mp[b, b] = mi * np.eye(3)
        Gp[b, b] = 2.0 * mi * Wm
        Kp[b, b] = mi * Wm @ Wm
    for k in range(n):
        b = slice(3 * (P + k), 3 * (P + k) + 3)
        J = st.J[k]
        Mp[b, b] = J
        Gp[b, b] = J @ Wm + Wm @ J - _skew(J @ wv)
        if rotational_centrifugal:
            kr = Wm @ J @ Wm - _skew(J @ wv) @ Wm
            Kp[b, b] = 0.5 * (kr + kr.T)
    M = Tall.T @ Mp @ Tall
    G = Tall.T @ Gp @ Tall
    K = Tall.T @ Kp @ Tall
    C = np.zeros((nq, nq))
    o = o_s
    for comp in [st] + list(apps):
        N = len(comp.w)
        b = slice(o, o + N)
        K[b, b] += np.diag(comp.w**2) + spin**2 * comp.B
        C[b, b] += np.diag(2 * comp.zeta * comp.w)
        o += N
    return 0.5 * (M + M.T), 0.5 * (G - G.T), C, 0.5 * (K + K.T), sizes


def complex_modes(m, G, K, n_modes=None):
    """Report 4.3.1/4.3.6: complex modes of ``m u'' + G u' + K u = 0`` from the pencil of Eq 3.

    Returns ``(omega (N,), W (2n, 2N), V (2N, n))`` in ``(q, q')`` row order: ``W = 2 [Re Phi, Im Phi]`` of the
    retained eigenvectors ``Phi = (Phi_B; Phi_T = lambda Phi_B)`` (report order ``(u', u)`` swapped), and ``V``
    from Eq (70) with ``d'`` from Eq (69).
    """
    n = m.shape[0]
    D = np.block([[np.zeros((n, n)), -m], [m, G]])
    E = np.block([[m, np.zeros((n, n))], [np.zeros((n, n)), K]])
    lam, U = sla.eig(-E, D)  # D U' + E U = 0, U = U0 e^{lam t}: (lam D + E) U0 = 0
    keep = np.nonzero(lam.imag > 0)[0]
    keep = keep[np.argsort(lam.imag[keep])]
    if n_modes is not None:
        keep = keep[:n_modes]
    lam, U = lam[keep], U[:, keep]
    w = lam.imag
    PhiB = U[n:]  # displacement part (u)
    # phase gauge phi^T phi real positive; scale w^2 phi^H m phi + phi^H K phi = 1/2 (the report's Phi)
    c = np.sum(PhiB * PhiB, axis=0)
    PhiB = PhiB * np.conj(np.sqrt(c / np.abs(c)))[None, :]
    s = w**2 * np.einsum("in,ij,jn->n", PhiB.conj(), m, PhiB).real + np.einsum("in,ij,jn->n", PhiB.conj(), K,
                                                                               PhiB).real
    PhiB = PhiB * np.sqrt(0.5 / s)[None, :]
    PhiT = PhiB * (1j * w)[None, :]
    # Eq 69: 2 b j = Phi_B^*T m Phi_T - Phi_T^*T m Phi_B + Phi_B^*T G Phi_B (diagonal, purely imaginary)
    two_bj = (np.einsum("in,ij,jn->n", PhiB.conj(), m, PhiT) - np.einsum("in,ij,jn->n", PhiT.conj(), m, PhiB)
              + np.einsum("in,ij,jn->n", PhiB.conj(), G, PhiB))
    b = (two_bj / 2j).real
    d = 1.0 / (2.0 * b)  # Eq 70: [-2bj, 2bj]^-1 = [d' j, -d' j]
    W = 2.0 * np.block([[PhiB.real, PhiB.imag], [PhiT.real, PhiT.imag]])
    # Eq 70 acting on F = (0; F'): V F' = [[0, d'], [-d', 0]] [Re Phi_B^T; Im Phi_B^T] F'. With lambda = +j w
    # (rather than the report's -j w, Eq 4) the rows come out with the opposite sign of Z2 = Im: V = -that.
    V = -np.vstack([d[:, None] * PhiB.imag.T, -d[:, None] * PhiB.real.T])
    return w, W, V


def first_order(st, apps, axis, spin, nominal_spin, n_modes, rigid=True, damping="modal", variation="exact",
                rotational_centrifugal=False):
    """The coupled first-order complex-mode model ``C X' = A X + B f`` (4.3.5), block by block.

    Returns ``(C, A, B, comps)`` with ``comps`` a list of ``(omega, W, V)`` per flexible component.
    """
    M, G, Cph, K, sizes = second_order(st, apps, axis, spin, rigid, rotational_centrifugal)
    _, G0f, _, K0f, _ = second_order(st, apps, axis, nominal_spin, rigid, rotational_centrifugal)
    nq = M.shape[0]
    if variation == "report":
        # Eq 10a: G' = dG/dOmega, B' = dK'/dOmega at the nominal spin, times dOmega
        h = 1.0
        _, G1, _, Kp, _ = second_order(st, apps, axis, nominal_spin + h, rigid, rotational_centrifugal)
        _, _, _, Km, _ = second_order(st, apps, axis, nominal_spin - h, rigid, rotational_centrifugal)
        dK = (Kp - Km) / (2 * h)  # exact: K is quadratic in the spin
        Gf = G0f + (G1 - G0f) / h * (spin - nominal_spin)
        Kf = K0f + dK * (spin - nominal_spin)
    else:
        Gf, Kf = G, K
    Cd = Cph if damping == "physical" else np.zeros_like(Cph)
    offs = np.cumsum([0] + sizes)
    blocks = [slice(offs[i], offs[i + 1]) for i in range(len(sizes))]
    flex = blocks[1:] if rigid else blocks
    comps = []
    for bl, Nk in zip(flex, n_modes):
        nb = bl.stop - bl.start
        if nb == 0:  # a component without modes
            comps.append((np.zeros(0), np.zeros((0, 0)), np.zeros((0, 0))))
            continue
        comps.append(complex_modes(np.eye(nb), G0f[bl, bl], K0f[bl, bl], Nk))
    nr = 6 if rigid else 0
    nx = 2 * nr + 2 * sum(n_modes)
    # q = Pq X, q' = Pv X
    Pq = np.zeros((nq, nx))
    Pv = np.zeros((nq, nx))
    if rigid:
        Pq[:6, :6] = np.eye(6)
        Pv[:6, 6:12] = np.eye(6)
    zs, o = [], 2 * nr
    for bl, (w, W, V) in zip(flex, comps):
        nb = bl.stop - bl.start
        z = slice(o, o + W.shape[1])
        zs.append(z)
        Pq[bl, z] = W[:nb]
        Pv[bl, z] = W[nb:]
        o += W.shape[1]
    C = np.zeros((nx, nx))
    A = np.zeros((nx, nx))
    B = np.zeros((nx, nq))
    if rigid:  # Eq 46 (linearised): r' = v, theta' = w; M_r. q'' = f_r - (G + C)_r. q' - K_r. q
        r = blocks[0]
        C[:6, :6] = np.eye(6)
        A[:6, 6:12] = np.eye(6)
        C[6:12] = M[r] @ Pv
        A[6:12] = -(G[r] + Cd[r]) @ Pv - K[r] @ Pq
        B[6:12, r] = np.eye(6)
    zetas = [st.zeta] + [a.zeta for a in apps]
    for bl, z, (w, W, V), zeta in zip(flex, zs, comps, zetas):
        Nk = len(w)
        if Nk == 0:
            continue
        L = np.block([[np.zeros((Nk, Nk)), np.diag(w)], [-np.diag(w), np.zeros((Nk, Nk))]])
        if damping == "modal":  # Eq 11
            L[Nk:, Nk:] -= np.diag(2 * zeta[:Nk] * w)
        # Eqs 47/48: Z' + V (couplings) q'' = L Z + V (f - coupling and spin-variation terms)
        Mc = M[bl].copy()
        Mc[:, bl] -= np.eye(bl.stop - bl.start)
        Dc = Gf[bl] + Cd[bl]
        Dc[:, bl] -= G0f[bl, bl]
        Kc = Kf[bl].copy()
        Kc[:, bl] -= K0f[bl, bl]
        C[z, z] += np.eye(2 * Nk)
        C[z] += V @ Mc @ Pv
        A[z] = -V @ (Dc @ Pv + Kc @ Pq)
        A[z, z] += L
        B[z, bl] = V
    return C, A, B, comps, Pq, Pv


def full_first_order(M, G, C, K):
    """``x' = A x`` of ``M q'' + (G + C) q' + K q = 0``, ``x = (q, q')``."""
    n = M.shape[0]
    Mi = np.linalg.inv(M)
    return np.block([[np.zeros((n, n)), np.eye(n)], [-Mi @ K, -Mi @ (G + C)]])


def free_response(A, x0, ts):
    """Exact ``x(t) = expm(A t) x0`` at the times ``ts`` (len(ts), n)."""
    return np.array([sla.expm(A * t) @ x0 for t in ts])


def gyro_frequencies(M, G, K, f_min=0.0):
    """Positive frequencies [rad/s] of ``M q'' + G q' + K q = 0`` (general eigen-solver), above ``f_min``."""
    A = full_first_order(M, G, np.zeros_like(M), K)
    lam = np.linalg.eigvals(A)
    w = np.sort(lam.imag[lam.imag > 1e-9])
    return w[w > f_min]
