"""NumPy reference of the Phase I system with flexible arrays, written in physical mass-point form (4.1.4).

Independent of the JAX core (:mod:`stariss_jax.bodies.flexible`, :mod:`stariss_jax.sim.dynamics`): no modal
integral is precomputed and nothing is shared but the input numbers. Every evaluation builds, for every mass
point of both arrays, its position, its partial velocities and the velocity-product part of its inertial
acceleration in **station** components, and sums the particles' inertia forces into Kane's equations.

Generalised speeds (the report's choice of 4.1.3.2, as :mod:`stariss_jax.reference.phase1`): ``u = (R0', w0,
w_hat_1, w_hat_2, eta_1', eta_2')`` with ``R0'`` the station-relative derivative of the reference-point
position ``R0`` (station components), ``w0`` the station rate, ``w_hat_J = (K_G phi_J', psi_J')`` the
station-side driver speeds (ideal massless gear) and ``eta_J'`` the modal rates of array ``J`` (N each).
Unknowns ``z = u'``. The attitude is the nine direction cosines ``C0`` (station -> ECI), ``C0' = C0 w0~``.

Kinematics (station components; ``C = C_J`` driver J -> station; ``h`` hinge from the reference point O,
``b = r_J + l_J`` root from the hinge, driver axes):

* relative driver rate ``w_rel = P w_hat`` with ``P = C C_J*^T G`` (3, 2), ``C_J*`` rows the roll axis
  ``C^T e_x`` and vane axis ``D_J e_z`` (driver axes), ``G = diag(1/K_G, 1)``; driver rate ``Om = w0 + w_rel``;
* driver angular acceleration ``alpha = w0' + P w_hat' + phi' psi' (e_x x v) + w0 x w_rel`` (``v = C D_J e_z``,
  the vane axis turns with the roll rotation);
* point k of array J at ``e_k = C (b + r_k + Phi_k eta)`` from the hinge:
  ``a_k = a_O + w0' x h + w0 x (w0 x h) + alpha x e_k + Om x (Om x e_k) + 2 Om x (C Phi_k eta') + C Phi_k eta''``
  with ``a_O = R0'' - R0~ w0' + 2 w0 x R0' + w0 x (w0 x R0)``;
* its partial velocities (coefficients of ``u`` in its velocity, which are also the coefficients of ``z`` in
  its acceleration): ``I`` (R0'), ``-(R0 + h + e_k)~`` (w0), ``-e_k~ P`` (w_hat_J), ``C Phi_k`` (eta_J').

Kane's equations ``sum_bodies [V^T m (V z + a_rest) + W^T (I (W z + alpha_rest) + Om x I Om)] = Q`` with the
station (mass, inertia, CG ``r0``), the two rigid drivers (mass, inertia) and the point masses (no rotary
inertia). Generalised applied forces: the control torque on the station (``w0`` rows), the drive torque ``tau``
on each free driver axis (``G tau`` on the ``w_hat`` rows: the reaction on the station has no partial velocity
there), and on each modal coordinate the internal elastic and damping force
``-(s mu_i sigma_i^2 eta_i + sqrt(s) 2 zeta_i sigma_i mu_i eta_i')`` with ``mu_i = sum_k m_k |Phi_k,i|^2``
(its reaction is at the root, so it has no rigid-speed component). A locked axis (4.1.3.3) has its speed and
acceleration zero; its Kane row gives the constraint torque (array side) ``lambda = (row residual) / G_kk``.

Root loads: the force and moment (about the root, driver axes) that the driver exerts on array J are the rates
of change of the array's momenta, ``F = C^T sum m_k a_k`` and ``M = sum m_k rho_k x (C^T a_k)`` with
``rho_k = r_k + Phi_k eta`` (the elastic forces are internal to the array).

The controllers, guidance, sun tracking and circular orbit are those of :class:`Phase1Reference` (the OCS gain
uses the undeformed array as a rigid body, computed here from the points).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from stariss_jax.reference.phase1 import MIRROR, Phase1Data, Phase1Reference, cross, data_from_params, driver_C, tilde

_RIGID_FIELDS = (("R0", 3), ("R0d", 3), ("C0", 9), ("w0", 3), ("theta", 4), ("what", 4), ("acs", 3), ("oe", 4), ("orr", 4), ("ot", 4))
N_RIGID_STATE = sum(n for _, n in _RIGID_FIELDS)


def _cross(a, b):
    """Cross product along the last axis (broadcasting), without numpy.cross's overhead."""
    a, b = np.asarray(a), np.asarray(b)
    if a.ndim == 1 and b.ndim == 1:
        return cross(a, b)
    if a.shape == (3,) and b.shape[-1] == 3 and a.dtype == b.dtype == np.float64:  # real vector x stack: no copies
        a0, a1, a2 = a.tolist()
        out = np.empty(b.shape)
        out[..., 0] = a1 * b[..., 2] - a2 * b[..., 1]
        out[..., 1] = a2 * b[..., 0] - a0 * b[..., 2]
        out[..., 2] = a0 * b[..., 1] - a1 * b[..., 0]
        return out
    a, b = np.broadcast_arrays(a, b)
    out = np.empty(a.shape)
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


def _tilde_n(a):
    """Cross-product matrices of a stack of vectors (n, 3) -> (n, 3, 3)."""
    out = np.zeros(a.shape[:-1] + (3, 3))
    out[..., 0, 1], out[..., 0, 2] = -a[..., 2], a[..., 1]
    out[..., 1, 0], out[..., 1, 2] = a[..., 2], -a[..., 0]
    out[..., 2, 0], out[..., 2, 1] = -a[..., 1], a[..., 0]
    return out


@dataclasses.dataclass
class FlexPoints:
    """Mass-point arrays (SI, driver axes): positions from the root (2, n, 3), masses (2, n), shapes (2, n, 3, N),
    cantilever frequencies at ``stiffness_scale = 1`` (2, N) [rad/s], damping ratios (2, N), stiffness scale s."""

    position: np.ndarray
    mass: np.ndarray
    shapes: np.ndarray
    frequency: np.ndarray
    damping: np.ndarray
    stiffness_scale: float

    def rigid_equivalent(self, J):
        """Mass, CG from the root and inertia about the CG (driver axes) of undeformed array J, from the points."""
        m, r = self.mass[J], self.position[J]
        M = m.sum()
        c = (m[:, None] * r).sum(0) / M
        I = np.zeros((3, 3))
        for mk, rk in zip(m, r):
            d = rk - c
            I += mk * (d @ d * np.eye(3) - np.outer(d, d))
        return M, c, I


class FlexPointsReference(Phase1Reference):
    """Phase I system with flexible arrays as mass points. State: the rigid layout of :class:`Phase1Reference`,
    then ``eta`` (2 N) and ``eta'`` (2 N)."""

    def __init__(self, data: Phase1Data, points: FlexPoints):
        super().__init__(data)
        self.pts = points
        self.N = points.shapes.shape[-1]
        # generalised masses mu_i = sum_k m_k |Phi_k,i|^2: they define the modal stiffness and damping laws
        self.mu = np.einsum("jk,jkai,jkai->ji", points.mass, points.shapes, points.shapes)

    # ------------------------------------------------------------------ state layout
    def unpack(self, y):
        s = Phase1Reference.unpack(y[:N_RIGID_STATE])
        N = self.N
        s["eta"] = y[N_RIGID_STATE : N_RIGID_STATE + 2 * N].reshape(2, N)
        s["etad"] = y[N_RIGID_STATE + 2 * N : N_RIGID_STATE + 4 * N].reshape(2, N)
        return s

    def pack(self, s):
        if "eta" not in s:  # the rigid part only (Phase1Reference.initial)
            return Phase1Reference.pack(s)
        return np.concatenate([Phase1Reference.pack(s), s["eta"].reshape(-1), s["etad"].reshape(-1)])

    def initial(self, attitude, rate_offset, driver_angles, driver_rates, start_on_sun, eta=None, etad=None):
        y = Phase1Reference.initial(self, attitude, rate_offset, driver_angles, driver_rates, start_on_sun)
        z = np.zeros((2, self.N))
        return np.concatenate([y, (z if eta is None else eta).reshape(-1), (z if etad is None else etad).reshape(-1)])

    # ------------------------------------------------------------------ mechanics
    def _bodies(self, s):
        """Per-body partial velocities and velocity-product accelerations (station components).

        Returns a list of dicts with ``m`` (scalar, or (n,) for a set of points), ``p`` position from O,
        ``V`` translational partial velocities (3, nz) or (n, 3, nz), ``a`` velocity-product acceleration,
        and, for rigid bodies, ``I`` (station axes), ``W`` (3, nz), ``al`` (3,) and ``Om`` (3,).
        """
        d, pts, N = self.d, self.pts, self.N
        nz = 10 + 2 * N
        R0, R0d, w0 = s["R0"], s["R0d"], s["w0"]
        W0 = tilde(w0)
        aO_rest = 2 * W0 @ R0d + W0 @ W0 @ R0
        out = []
        # station
        V = np.zeros((3, nz))
        V[:, 0:3] = np.eye(3)
        V[:, 3:6] = -tilde(R0 + d.r0)
        Wm = np.zeros((3, nz))
        Wm[:, 3:6] = np.eye(3)
        out.append(dict(kind="rigid", m=d.m0, p=d.r0.copy(), V=V, a=aO_rest + W0 @ W0 @ d.r0, I=d.I0, W=Wm, al=np.zeros(3), Om=w0))
        for J in range(2):
            C = driver_C(s["theta"][J], J)
            KG = d.KG[J]
            G = np.diag([1.0 / KG, 1.0])
            row1 = C.T @ np.array([1.0, 0.0, 0.0])
            row2 = MIRROR[J] @ np.array([0.0, 0.0, 1.0])
            P = C @ np.stack([row1, row2]).T @ G
            wh = s["what"][J]
            w_rel = P @ wh
            Om = w0 + w_rel
            vane = C @ row2
            al_rest = (wh[0] / KG) * wh[1] * _cross(np.array([1.0, 0.0, 0.0]), vane) + _cross(w0, w_rel)
            h = d.h[J]
            ah_rest = aO_rest + W0 @ W0 @ h
            cols = slice(6 + 2 * J, 8 + 2 * J)
            # driver body
            e = C @ d.r_d[J]
            V = np.zeros((3, nz))
            V[:, 0:3] = np.eye(3)
            V[:, 3:6] = -tilde(R0 + h + e)
            V[:, cols] = -tilde(e) @ P
            Wm = np.zeros((3, nz))
            Wm[:, 3:6] = np.eye(3)
            Wm[:, cols] = P
            a = ah_rest + _cross(al_rest, e) + _cross(Om, _cross(Om, e))
            out.append(dict(kind="rigid", m=d.m_d[J], p=h + e, V=V, a=a, I=C @ d.I_d[J] @ C.T, W=Wm, al=al_rest, Om=Om))
            # mass points of array J (every point's own kinematics; the loops over points are array axes)
            m = pts.mass[J]
            n = m.size
            b = d.r_d[J] + d.l[J]
            ecols = slice(10 + J * N, 10 + (J + 1) * N)
            Phi = pts.shapes[J]  # (n, 3, N)
            ek = (b + pts.position[J] + Phi @ s["eta"][J]) @ C.T  # (n, 3) from the hinge
            vrel = (Phi @ s["etad"][J]) @ C.T  # deformation velocity relative to the driver frame
            Vp = np.zeros((n, 3, nz))
            Vp[:, :, 0:3] = np.eye(3)
            Vp[:, :, 3:6] = -_tilde_n(R0 + h + ek)
            Vp[:, :, cols] = -_tilde_n(ek) @ P
            Vp[:, :, ecols] = np.einsum("ab,kbi->kai", C, Phi)
            ap = ah_rest + _cross(al_rest, ek) + _cross(Om, _cross(Om, ek)) + 2.0 * _cross(Om, vrel)
            pp = h + ek
            out.append(dict(kind="points", J=J, m=m, p=pp, V=Vp, a=ap, C=C))
        return out

    def _elastic(self, s):
        """Generalised elastic + damping forces on the modal coordinates (2, N) (sign: as applied forces)."""
        pts = self.pts
        sc = pts.stiffness_scale
        Q = np.zeros((2, self.N))
        for J in range(2):
            mu = self.mu[J]
            sig, zeta = pts.frequency[J], pts.damping[J]
            Q[J] = -(sc * mu * sig**2 * s["eta"][J] + np.sqrt(sc) * 2.0 * zeta * sig * mu * s["etad"][J])
        return Q

    def kane(self, s, T_cmg, tau):
        """Solve Kane's equations. Returns ``(z (10 + 2N,), lambda (2, 2), bodies)`` (see module docstring)."""
        N = self.N
        nz = 10 + 2 * N
        bodies = self._bodies(s)
        M = np.zeros((nz, nz))
        f = np.zeros(nz)  # velocity-product inertia forces
        for bd in bodies:
            if bd["kind"] == "rigid":
                M += bd["m"] * bd["V"].T @ bd["V"] + bd["W"].T @ bd["I"] @ bd["W"]
                f += bd["m"] * bd["V"].T @ bd["a"] + bd["W"].T @ (bd["I"] @ bd["al"] + _cross(bd["Om"], bd["I"] @ bd["Om"]))
            else:  # sum of the particle inertia forces
                Vm = (bd["V"] * bd["m"][:, None, None]).reshape(-1, nz)  # rows: m_k times each point's V_k
                Vk = bd["V"].reshape(-1, nz)
                M += Vm.T @ Vk
                f += Vm.T @ bd["a"].reshape(-1)
        Q = np.zeros(nz)
        Q[3:6] = T_cmg
        for J in range(2):
            Q[6 + 2 * J] = tau[J, 0] / self.d.KG[J]
            Q[7 + 2 * J] = tau[J, 1]
        Q[10:] = self._elastic(s).reshape(-1)
        z, lam = self.solve_locked(M, Q - f)
        return z, lam, bodies

    def solve_locked(self, M, rhs):
        """Solve ``M z = rhs`` with the locked driver speeds held at zero: ``(z (nz,), lambda (2, 2))``, the
        constraint torques on the locked axes (array side). Symmetric Jacobi equilibration first (the w_hat
        columns carry 1/K_G)."""
        nz = M.shape[0]
        locked = np.zeros(nz, dtype=bool)
        locked[6:10] = self.locked
        free = ~locked
        Mf = M[np.ix_(free, free)]
        sc = 1.0 / np.sqrt(np.diag(Mf))
        z = np.zeros(nz)
        z[free] = sc * np.linalg.solve(Mf * sc[:, None] * sc[None, :], sc * rhs[free])
        lam = np.zeros(4)
        Gdiag = np.array([1.0 / self.d.KG[0], 1.0, 1.0 / self.d.KG[1], 1.0])
        for i in np.flatnonzero(self.locked):
            lam[i] = (M[6 + i] @ z - rhs[6 + i]) / Gdiag[i]
        return z, lam.reshape(2, 2)

    def rhs(self, t, y):
        s = self.unpack(y)
        c = self.controls(t, s)
        z, _, _ = self.kane(s, c["T"], c["tau"])
        N = self.N
        what_d = np.where(self.locked.reshape(2, 2), 0.0, z[6:10].reshape(2, 2))
        theta_d = np.stack([s["what"][:, 0] / self.d.KG, s["what"][:, 1]], axis=1)
        ds = dict(
            R0=s["R0d"], R0d=z[0:3], C0=s["C0"] @ tilde(s["w0"]), w0=z[3:6], theta=theta_d, what=what_d,
            acs=c["acs_dot"], oe=c["oe_d"], orr=c["or_d"], ot=c["ot_d"], eta=s["etad"], etad=z[10:].reshape(2, N),
        )
        return self.pack(ds)

    def outputs(self, t, y):
        """Diagnostics: root loads (driver axes, about the root), constraint torques, energy, momentum (ECI)."""
        d, pts, N = self.d, self.pts, self.N
        s = self.unpack(y)
        c = self.controls(t, s)
        z, lam, bodies = self.kane(s, c["T"], c["tau"])
        u = np.concatenate([s["R0d"], s["w0"], s["what"].reshape(-1), s["etad"].reshape(-1)])
        root_F, root_M = np.zeros((2, 3)), np.zeros((2, 3))
        E, mt, mp, mv = 0.0, 0.0, np.zeros(3), np.zeros(3)
        rows = []  # (m, p, v) of every particle and body CG, station axes
        spin = np.zeros(3)
        for bd in bodies:
            if bd["kind"] == "rigid":
                v = bd["V"] @ u
                rows.append((bd["m"], bd["p"], v))
                Om = bd["W"] @ u
                spin += bd["I"] @ Om
                E += 0.5 * bd["m"] * v @ v + 0.5 * Om @ bd["I"] @ Om
            else:
                J, C = bd["J"], bd["C"]
                m = bd["m"]
                a_k = (np.einsum("kai,i->ka", bd["V"], z) + bd["a"]) @ C  # inertial accelerations, driver axes
                rho = pts.position[J] + pts.shapes[J] @ s["eta"][J]
                F = m @ a_k
                Mo = m @ _cross(rho, a_k)
                v = np.einsum("kai,i->ka", bd["V"], u)
                rows.extend(zip(m, bd["p"], v))
                E += 0.5 * np.sum(m * np.sum(v * v, axis=1))
                root_F[J], root_M[J] = F, Mo
        for m, p, v in rows:
            mt += m
            mp += m * p
            mv += m * v
        pc, vc = mp / mt, mv / mt
        H = spin.copy()
        for m, p, v in rows:
            H += m * _cross(p - pc, v - vc)
        sc = pts.stiffness_scale
        for J in range(2):
            mu = self.mu[J]
            E += 0.5 * sc * np.sum(mu * pts.frequency[J] ** 2 * s["eta"][J] ** 2)
        return dict(
            root_force=root_F, root_moment=root_M, constraint_torque=lam, energy=E, angular_momentum=s["C0"] @ H,
            attitude_error=c["phi_eps"], array_error=c["err"], control_torque=c["T"], drive_torque=c["tau"],
        )

    # ------------------------------------------------------------------ integration
    def rk4(self, y0, dt, n_steps, save_every, t0=0.0, attitude="dcm"):
        """Classical fixed-step RK4 (the integrator of the JAX ``solver = "rk4"``). Returns ``(ts, ys)`` saved
        every ``save_every`` steps, including the start.

        ``attitude = "dcm"`` advances the nine direction cosines with the rest of the state; ``"quaternion"``
        advances a scalar-first quaternion ``q' = q (0, w0) / 2`` instead (the direction cosines of each stage
        are those of the stage quaternion, normalised), which is the discrete map of an integrator that carries
        the attitude as a quaternion. The two maps agree to the integrator's truncation error only.
        """
        y, t = np.array(y0, dtype=float), float(t0)
        ts, ys = [t], [y.copy()]
        cs = slice(6, 15)  # C0 in the state layout
        if attitude == "dcm":
            f = self.rhs
        elif attitude == "quaternion":
            def f(t_, y_):
                yd = self.rhs(t_, y_)
                yd[cs] = 0.0
                return yd

            q = quat_from_dcm(y[cs].reshape(3, 3))
        else:
            raise ValueError(f"attitude: {attitude!r}")
        for i in range(n_steps):
            if attitude == "quaternion":
                y[cs] = dcm_from_quat(q).reshape(-1)
                ks, qs, yi, qi = [], [], y, q
                for c in (0.0, 0.5, 0.5, 1.0):
                    if ks:
                        yi = y + c * dt * ks[-1]
                        qi = q + c * dt * qs[-1]
                        yi[cs] = dcm_from_quat(qi).reshape(-1)
                    k = f(t + c * dt, yi)
                    ks.append(k)
                    qs.append(quat_rate(qi, self.unpack(yi)["w0"]))
                q = q + dt * (qs[0] / 6.0 + qs[1] / 3.0 + qs[2] / 3.0 + qs[3] / 6.0)
            else:
                ks = [f(t, y)]
                ks.append(f(t + 0.5 * dt, y + 0.5 * dt * ks[0]))
                ks.append(f(t + 0.5 * dt, y + 0.5 * dt * ks[1]))
                ks.append(f(t + dt, y + dt * ks[2]))
            y = y + dt * (ks[0] / 6.0 + ks[1] / 3.0 + ks[2] / 3.0 + ks[3] / 6.0)
            t = t0 + (i + 1) * dt
            if attitude == "quaternion":
                y[cs] = dcm_from_quat(q).reshape(-1)
            if (i + 1) % save_every == 0:
                ts.append(t)
                ys.append(y.copy())
        return np.array(ts), np.array(ys)


def quat_rate(q, w):
    """``q' = q (0, w) / 2`` for a scalar-first quaternion (body -> reference) and body rate ``w``."""
    q0, v = q[0], q[1:]
    return 0.5 * np.concatenate([[-v @ w], q0 * w + cross(v, w)])


def dcm_from_quat(q):
    """Body -> reference direction cosines of the normalised scalar-first quaternion ``q``."""
    q = q / np.linalg.norm(q)
    q0, v = q[0], q[1:]
    return (q0 * q0 - v @ v) * np.eye(3) + 2.0 * np.outer(v, v) + 2.0 * q0 * tilde(v)


def quat_from_dcm(C):
    """Scalar-first quaternion of body -> reference direction cosines ``C`` (largest-component branch)."""
    tr = np.trace(C)
    k = int(np.argmax([tr, C[0, 0], C[1, 1], C[2, 2]]))
    if k == 0:
        q0 = 0.5 * np.sqrt(1.0 + tr)
        q = np.array([q0, (C[2, 1] - C[1, 2]) / (4 * q0), (C[0, 2] - C[2, 0]) / (4 * q0), (C[1, 0] - C[0, 1]) / (4 * q0)])
    else:
        i, j, l = (k - 1, k % 3, (k + 1) % 3)
        qi = 0.5 * np.sqrt(1.0 + 2.0 * C[i, i] - tr)
        q = np.zeros(4)
        q[1 + i] = qi
        q[0] = (C[l, j] - C[j, l]) / (4 * qi)
        q[1 + j] = (C[j, i] + C[i, j]) / (4 * qi)
        q[1 + l] = (C[l, i] + C[i, l]) / (4 * qi)
    return q


def flex_data_from_params(params, config):
    """``(Phase1Data, FlexPoints)`` from a JAX ``Params``/``Config`` with flexible arrays (values only)."""
    g = lambda x: np.asarray(x, dtype=float)  # noqa: E731
    a = params.arrays
    pts = FlexPoints(
        position=g(a.point_position), mass=g(a.point_mass), shapes=g(a.shapes), frequency=g(a.frequency),
        damping=g(a.damping), stiffness_scale=float(g(a.stiffness_scale)),
    )
    rig = [pts.rigid_equivalent(J) for J in range(2)]
    arrays = (np.array([r[0] for r in rig]), np.stack([r[1] for r in rig]), np.stack([r[2] for r in rig]))
    data = data_from_params(params, config, arrays)
    return data, pts
