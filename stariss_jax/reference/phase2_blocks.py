"""NumPy twin of the report's Phase II total system (NASA CR-112145 4.2.4, lines 2714-2964), printed errors corrected.

    M x'' + C x' + K x = P,      x'' = (R0'', w0', w_hat_1', w_hat_2', eta_s'', eta_R1'', eta_R2'', eta_F1'' .. eta_F4'')

**State ordering** (the report's, line 2722; also that of :class:`.flex_station.FlexStationReference`'s ``z``):
``[0:3]`` ``R0''``, the station-relative second derivative of the reference point O's position (station axes);
``[3:6]`` ``w0'`` (station axes); ``[6:8]``, ``[8:10]`` the station-side driver accelerations
``w_hat_J' = (K_G phi_J'', psi_J'')`` of drivers 1, 2; then ``eta_s`` (N_s station free-free elastic modes),
``eta_R1``, ``eta_R2`` (N cantilever modes per array), ``eta_F1..4`` (the fixed appendages' modes, in order).
``nz = 10 + N_s + 2 N + sum N_Fi`` (the report's N_TT, line 2724).

**What the twin is.** The mass matrix ``M`` is that of the undeformed configuration (``eta = 0``), exact in the
driver angles, built in closed form from the report's ingredients:
- the station nodes (masses, inertias, node shapes ``G'_i`` = translation rows, ``G''_i`` = rotation rows of
  ``gamma``);
- per appendage the rigid spatial inertia about its attachment point (mass, first moment ``s``, inertia) and the
  modal integrals ``D = sum m Phi`` and ``R = sum m r~ Phi`` (about the attachment point, own axes; report
  2846-2858);
- the attachment's 6-row partial map ``T = [[I, -(R0 + a)~, G' - d~ G''], [0, I, P_J, G'']]`` (``a`` the
  attachment point, ``d`` its offset from the node, ``P_J = C_J C_J*^T diag(1/K_G, 1)`` the driver rate map of
  4.1.3 in the driver's columns).

Every block is then ``M = sum T^T [[m I, -s~], [s~, I_a]] T`` plus the modal rows
``[(C D)^T, (C R)^T] T`` and their transposes, plus ``sum m Phi^T Phi`` (identity for mass-normalised shapes).
``C = 2 zeta omega mu (+ Phi^T G Phi)`` and ``K = omega^2 mu (+ Phi^T B Phi)`` as printed (2760-2790), with the
report's rotating-frame terms ``G = 2 m w_J~``, ``B = m w_J~ w_J~`` of the driver's relative rate (``w_J'``
taken as 0). ``P`` holds the applied loads. The velocity-product terms of the rigid motion (the report's
``F'_H``, ``T'_AC``, ``L`` "excluding linear terms") are dropped, as the report's own small-rate linearisation
(4.2.1 assumption (a), 4.2.2 (e)) does with most of them; so the twin agrees with the exact mass-point reference
exactly when all rates and modal coordinates are zero, and to second order in a small state.

**Corrections to the printed equations** (line numbers of ``NASA-CR-112145.txt``; also in
``docs/phase2-references.md``):

1. *M12 / M21 (2832-2870) are not each other's transposes as printed.* Kane's method (and energy: ``T = x'^T M
   x' / 2``) makes ``M`` symmetric, so ``M21 = M12^T``. Printed M12 carries driver-row terms for the *fixed*
   appendages (whose motion does not depend on the driver speeds: those rows are 0) and zero driver rows for the
   *rotating* arrays; printed M21 has driver columns for the arrays (``a_1..a_4``). Correct: the driver rows of
   M12 are ``P_J^T [s_J~, I_J] [G'; G'']`` for array J (its inertia about the hinge seen through the node's modal
   motion), 0 for fixed appendages; M21 = M12^T.
2. *Gear factor.* The driver columns carry ``diag(1/K_G, 1)`` (M21's ``a_i`` at 2874-2880 are right); 4.2.3's
   ``omega_J = C_J*^T [[K_G, 0], [0, 1]] omega_AJ`` (2684) is the inverse (ERRATA.md already notes the clash).
3. *M13's driver rows are printed 0 (2840, "4 x N_R1: 0")* while M31 (2924-2934) has driver columns
   ``R_R^T C_J* diag(1/K_G, 1)``. The array's modal inertia does load the driver axes: M13's driver rows are
   ``diag(1/K_G, 1) C_J* R_RJ`` (= M31's driver columns transposed). (For a locked axis the row is replaced by the
   constraint torque, as in 4.1.3.3.)
4. *M22 (2882-2894).* The appendage's 6 x 6 rigid inertia about its attachment point must be the symmetric spatial
   inertia ``[[m I, -m c~], [m c~, I_c - m c~ c~]]``; as printed (OCR) both off-diagonal blocks carry the same
   sign and the rotating-array block reads ``C_J r C_J r T`` where ``C_J I_J C_J^T`` is meant. The array's block is
   that of the driver + array composite (its hinge inertia), as in M11.
5. *P2's drive torque (2907).* ``G''_RJ (-T_J)`` must be dropped. The drive torque is internal between the node
   and the driver: its generalised force on the station modes is ``(G'' - G'')^T T_J = 0``, because driver and
   node share the station-modal partial velocities. The driver's full inertia is in M12/M22 (item 1, 4), so the
   reaction the printed term stands for is already there; keeping both counts the free-axis inertia twice. The
   same holds for ``T'_AC`` (the constraint torque is workless); P2 keeps only external loads at their nodes
   (``G'^T F``, ``G''^T (T + d x F)``) and ``G''_CMG^T T_CMG``.
6. *Station-modal orthogonality (4.2.5.1, 2968-3002).* The station's own rigid-elastic coupling
   ``sum m_i G'_i`` and ``sum (m_i q_i~ G'_i + J_i G''_i)`` vanish only for elastic modes mass-orthogonal to the
   rigid ones; the twin computes these terms from the nodes rather than assuming them
   (:meth:`Phase2Blocks.station_rigid_coupling` returns them as a check of user data).
7. *Attachment offset.* The report puts every attachment at a station mass point (``h'_J = 0``, 2734); the twin
   accepts an offset ``d`` from the node, which replaces ``G'`` by ``G' - d~ G''`` at the attachment.
8. *Row convention of M11.* The report's M11 is Phase I's A-matrix (moment rows about the station's CG with the
   ``C_J**`` projection and the drive torques on the right-hand side); here the 10 rigid rows are Kane's
   (moment about O, drive torques internal), a row-equivalent form of the same equations that keeps ``M``
   symmetric.

NumPy only; it never imports JAX. Inputs are those of :class:`.flex_station.FlexStationReference`.
"""

from __future__ import annotations

import numpy as np

from stariss_jax.reference.flex_points import FlexPoints
from stariss_jax.reference.flex_station import FixedAppendage, StationModes
from stariss_jax.reference.phase1 import MIRROR, Phase1Data, driver_C, tilde

__all__ = ["Phase2Blocks", "spatial_inertia"]


def spatial_inertia(m, s, I):
    """6 x 6 rigid inertia about a point: mass ``m``, first moment ``s`` (3,), inertia about the point ``I``."""
    out = np.zeros((6, 6))
    out[:3, :3] = m * np.eye(3)
    out[:3, 3:] = -tilde(s)
    out[3:, :3] = tilde(s)
    out[3:, 3:] = I
    return out


def _points_inertia(m, r, extra=()):
    """Mass, first moment and inertia about the origin of points ``m`` (n,), ``r`` (n, 3), plus rigid bodies
    ``extra`` = ((m, c, I_c), ...)."""
    M = float(np.sum(m))
    s = m @ r
    I = np.einsum("k,kab->ab", m, np.einsum("ka,ka->k", r, r)[:, None, None] * np.eye(3) - r[:, :, None] * r[:, None, :])
    for mb, c, Ic in extra:
        M += mb
        s = s + mb * c
        I = I + Ic + mb * (c @ c * np.eye(3) - np.outer(c, c))
    return M, s, I


class Phase2Blocks:
    """The corrected 4.2.4 block system (module docstring). Same inputs as
    :class:`.flex_station.FlexStationReference`."""

    def __init__(self, data: Phase1Data, points: FlexPoints, station: StationModes, array_nodes, fixed=(),
                 cmg_node=None):
        self.d, self.pts, self.st = data, points, station
        self.array_nodes = [int(k) for k in array_nodes]
        self.fixed = list(fixed)
        self.cmg_node = cmg_node
        self.Ns = station.n_modes
        self.N = points.shapes.shape[-1]
        self.nF = [f.n_modes for f in self.fixed]
        self.nz = 10 + self.Ns + 2 * self.N + sum(self.nF)
        self.s_cols = slice(10, 10 + self.Ns)
        self.R_cols = [slice(10 + self.Ns + J * self.N, 10 + self.Ns + (J + 1) * self.N) for J in range(2)]
        o = 10 + self.Ns + 2 * self.N
        self.F_cols = []
        for nf in self.nF:
            self.F_cols.append(slice(o, o + nf))
            o += nf
        self.locked = np.array(data.locks, dtype=bool).reshape(-1)
        # array integrals about the hinge, driver axes (driver body + mass points)
        self.arr = []
        for J in range(2):
            b = data.r_d[J] + data.l[J]
            r = b + points.position[J]
            m, Phi = points.mass[J], points.shapes[J]
            mJ, sJ, IJ = _points_inertia(m, r, ((data.m_d[J], data.r_d[J], data.I_d[J]),))
            D = np.einsum("k,kai->ai", m, Phi)
            Rm = np.einsum("k,kab,kbi->ai", m, _tilde_stack(r), Phi)
            Mee = np.einsum("k,kai,kaj->ij", m, Phi, Phi)
            self.arr.append(dict(m=mJ, s=sJ, I=IJ, D=D, R=Rm, Mee=Mee, Phi=Phi, r=r, mass=m))
        self.fix = []
        for F in self.fixed:
            m, Phi, r = F.mass, F.shapes, F.position
            mF, sF, IF = _points_inertia(m, r)
            C = F.frame
            self.fix.append(dict(m=mF, s=C @ sF, I=C @ IF @ C.T, D=C @ np.einsum("k,kai->ai", m, Phi),
                                 R=C @ np.einsum("k,kab,kbi->ai", m, _tilde_stack(r), Phi),
                                 Mee=np.einsum("k,kai,kaj->ij", m, Phi, Phi)))

    # ------------------------------------------------------------------ partial maps
    def _node_map(self, k, offset, R0):
        """6 x nz partial map of the point ``q_k + offset`` moving with node ``k`` (station axes, eta = 0)."""
        st = self.st
        T = np.zeros((6, self.nz))
        T[:3, :3] = np.eye(3)
        T[:3, 3:6] = -tilde(R0 + st.position[k] + offset)
        T[3:, 3:6] = np.eye(3)
        G1, G2 = st.shapes[k, :3, :], st.shapes[k, 3:, :]
        T[:3, self.s_cols] = G1 - tilde(offset) @ G2
        T[3:, self.s_cols] = G2
        return T

    def driver_map(self, J, theta_J):
        """``(C_J (3, 3) driver -> station, P_J (3, 2))`` at driver angles ``theta_J`` (2,)."""
        C = driver_C(theta_J, J)
        row1 = C.T @ np.array([1.0, 0.0, 0.0])
        row2 = MIRROR[J] @ np.array([0.0, 0.0, 1.0])
        return C, C @ np.stack([row1, row2]).T @ np.diag([1.0 / self.d.KG[J], 1.0])

    def hinge_map(self, J, theta, R0=np.zeros(3)):
        k = self.array_nodes[J]
        T = self._node_map(k, self.d.h[J] - self.st.position[k], R0)
        _, P = self.driver_map(J, theta[J])
        T[3:, 6 + 2 * J:8 + 2 * J] = P
        return T

    def fixed_map(self, f, R0=np.zeros(3)):
        F = self.fixed[f]
        return self._node_map(F.node, F.base - self.st.position[F.node], R0)

    # ------------------------------------------------------------------ the blocks
    def mass_matrix(self, theta, R0=np.zeros(3)):
        """``M`` (nz, nz) at driver angles ``theta`` (2, 2) and reference-point position ``R0`` (3,), eta = 0."""
        st, nz = self.st, self.nz
        M = np.zeros((nz, nz))
        for k in range(st.position.shape[0]):
            T = self._node_map(k, np.zeros(3), R0)
            M += T.T @ spatial_inertia(st.mass[k], np.zeros(3), st.inertia[k]) @ T
        for J in range(2):
            a = self.arr[J]
            C, _ = self.driver_map(J, theta[J])
            T = self.hinge_map(J, theta, R0)
            M += T.T @ spatial_inertia(a["m"], C @ a["s"], C @ a["I"] @ C.T) @ T
            L = np.hstack([(C @ a["D"]).T, (C @ a["R"]).T]) @ T
            c = self.R_cols[J]
            M[c, :] += L
            M[:, c] += L.T
            M[c, c] += a["Mee"]
        for f, a in enumerate(self.fix):
            T = self.fixed_map(f, R0)
            M += T.T @ spatial_inertia(a["m"], a["s"], a["I"]) @ T
            L = np.hstack([a["D"].T, a["R"].T]) @ T
            c = self.F_cols[f]
            M[c, :] += L
            M[:, c] += L.T
            M[c, c] += a["Mee"]
        return M

    def damping_stiffness(self, driver_rates=None, theta=None):
        """``(C, K)`` (nz, nz): modal ``2 zeta omega mu`` and ``omega^2 mu`` (stiffness scale on the arrays), plus
        the report's ``Phi^T G Phi`` and ``Phi^T B Phi`` of the arrays when ``driver_rates`` (2, 2) = the
        driver-axes relative rates are given as ``w_hat`` (station-side speeds)."""
        st, pts = self.st, self.pts
        Cm = np.zeros((self.nz, self.nz))
        Km = np.zeros((self.nz, self.nz))
        G1, G2 = st.shapes[:, :3, :], st.shapes[:, 3:, :]
        mu_s = np.einsum("i,ian,ian->n", st.mass, G1, G1) + np.einsum("ian,iab,ibn->n", G2, st.inertia, G2)
        i = np.arange(self.Ns) + 10
        Km[i, i] = mu_s * st.frequency**2
        Cm[i, i] = 2 * st.damping * st.frequency * mu_s
        sc = pts.stiffness_scale
        for J in range(2):
            a = self.arr[J]
            mu = np.diag(a["Mee"])
            i = np.arange(self.R_cols[J].start, self.R_cols[J].stop)
            Km[i, i] = sc * mu * pts.frequency[J] ** 2
            Cm[i, i] = np.sqrt(sc) * 2 * pts.damping[J] * pts.frequency[J] * mu
            if driver_rates is not None:
                C, P = self.driver_map(J, np.asarray(theta)[J])
                wJ = C.T @ P @ np.asarray(driver_rates)[J]  # relative driver rate, driver axes
                W = tilde(wJ)
                Phi, m = a["Phi"], a["mass"]
                Cm[np.ix_(i, i)] += 2 * np.einsum("k,kai,ab,kbj->ij", m, Phi, W, Phi)
                Km[np.ix_(i, i)] += np.einsum("k,kai,ab,kbj->ij", m, Phi, W @ W, Phi)
        for f, F in enumerate(self.fixed):
            mu = np.diag(self.fix[f]["Mee"])
            i = np.arange(self.F_cols[f].start, self.F_cols[f].stop)
            Km[i, i] = mu * F.frequency**2
            Cm[i, i] = 2 * F.damping * F.frequency * mu
        return Cm, Km

    def applied(self, T_cmg=np.zeros(3), tau=np.zeros((2, 2)), external=(), R0=np.zeros(3)):
        """``P`` (nz,) of the applied loads: CMG torque ``T_cmg`` at ``cmg_node`` (P1 and ``G''_CMG^T T``), drive
        torques ``tau`` (2, 2) (``diag(1/K_G, 1) tau`` on the driver rows only, correction 5), and ``external``
        = ((node, offset (3,), force (3,), torque (3,)), ...) at node-fixed points."""
        P = np.zeros(self.nz)
        P[3:6] += T_cmg
        if self.cmg_node is not None:
            P[self.s_cols] += self.st.shapes[self.cmg_node, 3:, :].T @ T_cmg
        for J in range(2):
            P[6 + 2 * J] += tau[J][0] / self.d.KG[J]
            P[7 + 2 * J] += tau[J][1]
        for node, off, F, T in external:
            P += self._node_map(node, np.asarray(off, float), R0).T @ np.r_[F, T]
        return P

    def blocks(self, theta, R0=np.zeros(3), driver_rates=None):
        """The report's partition: dict of ``M11 .. M44``, ``C``, ``K`` (4 x 4 grids of arrays) with the index
        ranges ``rigid (10), s (N_s), R (2N), F (sum N_F)``."""
        M = self.mass_matrix(theta, R0)
        Cm, Km = self.damping_stiffness(driver_rates, theta)
        o = [0, 10, 10 + self.Ns, 10 + self.Ns + 2 * self.N, self.nz]
        out = {}
        for a in range(4):
            for b in range(4):
                out[f"M{a + 1}{b + 1}"] = M[o[a]:o[a + 1], o[b]:o[b + 1]]
        out.update(M=M, C=Cm, K=Km, offsets=o)
        return out

    def station_rigid_coupling(self):
        """``(sum m_i G'_i (3, N_s), sum (m_i q_i~ G'_i + J_i G''_i) (3, N_s))``: zero for free-free elastic modes
        mass-orthogonal to the rigid modes (4.2.5.1)."""
        st = self.st
        G1, G2 = st.shapes[:, :3, :], st.shapes[:, 3:, :]
        lin = np.einsum("i,ian->an", st.mass, G1)
        ang = np.einsum("i,iab,ibn->an", st.mass, _tilde_stack(st.position), G1) + np.einsum("iab,ibn->an", st.inertia, G2)
        return lin, ang

    # ------------------------------------------------------------------ solutions
    def modal_vector(self, s):
        """``(x (nz,), x' (nz,))`` from a :class:`.flex_station.FlexStationReference` state dict: the modal
        coordinates (rigid entries of ``x`` are 0: ``K`` has no rigid stiffness) and the speeds."""
        x = np.zeros(self.nz)
        x[self.s_cols] = s["eta_s"]
        for J in range(2):
            x[self.R_cols[J]] = s["eta"][J]
        if self.fixed:
            x[self.F_cols[0].start:] = s["eta_F"]
        xd = np.concatenate([s["R0d"], s["w0"], s["what"].reshape(-1), s["etad_s"], s["etad"].reshape(-1),
                             s["etad_F"]])
        return x, xd

    def accelerations(self, s, T_cmg=np.zeros(3), tau=np.zeros((2, 2)), external=(), driver_rates=True):
        """``x''`` (nz,) of ``M x'' = P - C x' - K x`` at the state dict ``s`` (locked driver axes removed)."""
        M = self.mass_matrix(s["theta"], s["R0"])
        Cm, Km = self.damping_stiffness(s["what"] if driver_rates else None, s["theta"])
        x, xd = self.modal_vector(s)
        rhs = self.applied(T_cmg, tau, external, s["R0"]) - Cm @ xd - Km @ x
        free = np.ones(self.nz, bool)
        free[6:10] = ~self.locked
        z = np.zeros(self.nz)
        Mf = M[np.ix_(free, free)]
        sc = 1.0 / np.sqrt(np.diag(Mf))
        z[free] = sc * np.linalg.solve(Mf * sc[:, None] * sc[None, :], sc * rhs[free])
        return z

    def linear_system(self, theta, lock_drivers=True, R0=np.zeros(3)):
        """``(M, C, K, keep)`` of the linearised system (zero rates) restricted to ``keep`` (all coordinates, or
        without the four driver speeds when ``lock_drivers``): the locked-driver system of a modal synthesis."""
        M = self.mass_matrix(theta, R0)
        Cm, Km = self.damping_stiffness()
        keep = np.ones(self.nz, bool)
        if lock_drivers:
            keep[6:10] = False
        ix = np.ix_(keep, keep)
        return M[ix], Cm[ix], Km[ix], keep

    def fixed_point_accelerations(self, f, xdd, R0=np.zeros(3)):
        """Linear accelerations (n, 3) (station axes) of the mass points of fixed appendage ``f`` for ``x''``."""
        F = self.fixed[f]
        T = self.fixed_map(f, R0)
        ab, al = T[:3] @ xdd, T[3:] @ xdd
        e = F.position @ F.frame.T
        return ab[None] + np.cross(al[None], e) + np.einsum("ab,kbi,i->ka", F.frame, F.shapes, xdd[self.F_cols[f]])

    def fixed_root_loads(self, f, xdd, R0=np.zeros(3)):
        """Force and moment (appendage axes, about the base) that the base exerts on fixed appendage ``f``, linear
        part (the report's F_H + F' + F-hat with the sign of the load on the appendage; 4.2.5.3)."""
        F = self.fixed[f]
        a = self.fixed_point_accelerations(f, xdd, R0) @ F.frame
        return F.mass @ a, F.mass @ np.cross(F.position, a)


def _tilde_stack(r):
    r = np.asarray(r, float)
    out = np.zeros(r.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -r[..., 2], r[..., 1]
    out[..., 1, 0], out[..., 1, 2] = r[..., 2], -r[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -r[..., 1], r[..., 0]
    return out
