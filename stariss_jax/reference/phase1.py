"""NumPy reference of the Phase I rigid system in the report's matrix form (4.1.3.2-4.1.3.3).

Independent of the JAX core: it uses the report's variables (station-referenced position ``R0`` and its
station-relative derivatives, the direction-cosine matrix ``C0`` integrated as nine numbers with
``C0' = C0 w0~``, the station-side driver speeds ``w_hat_J1 = K_G phi_J'`` of the ideal gear), each driver and
its rigid array lumped into one composite body, and the Newton-Euler equations arranged as the report's
10 x 10 system ``[A1..A16] x = [F1..F4]`` with ``x = (R0'', w0', w_hat_1', w_hat_2')``. Locks follow 4.1.3.3:
the locked speed is replaced by the constraint torque, its row of A11/A16 becomes ``-1`` and its column of
A10/A14 the locked axis in station axes.

Derivation notes (the printed formulas are garbled, see ERRATA.md 4.1.3): for driver J with
``C_J`` (driver -> station components), ``C_J*`` (2 x 3, rows: roll-parallel axis ``C_J^T e_x`` and vane axis
``D_J e_z`` in driver axes), ``G = diag(1/K_G, 1)`` and the relative rate ``w_J = C_J*^T G w_hat_J``:

* station-reference acceleration ``a_O = R0'' - R0~ w0' + 2 w0~ R0' + w0~ w0~ R0``;
* hinge ``a_h = a_O - h~ w0' + w0~ w0~ h``; driver angular acceleration (station axes)
  ``alpha = w0' + C_J C_J*^T G w_hat' + C_J beta + w0~ C_J w_J``, ``beta = -(w_J x row1) w_hat_1 / K_G``;
* composite CG ``a_J = a_h - rho~ alpha + Om~ Om~ rho`` with ``rho = C_J r_J``;
* I (translation): ``m0 a_0 + sum m_J a_J = F_R``;
* II (station moment about its CG): ``I0 w0' + w0~ I0 w0 + sum [C_J** D_J + (h_J - r0)~ m_J a_J]
  = T_CMG - sum T_J`` with ``D_J = I_J C_J^T alpha + Om_d~ I_J Om_d + r_J~ C_J^T m_J a_J`` the driver's moment
  balance and ``C_J** = C_J u u^T`` the always-constrained axis ``u``;
* III/IV (driver J): ``G C_J* D_J = G (tau_roll, tau_vane)``.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy.integrate import solve_ivp

MU_EARTH = 3.986004415e14  # EGM96, as stariss_jax.orbit.DEFAULT_EARTH
R_EARTH = 6378136.3
MIRROR = [np.eye(3), np.diag([-1.0, 1.0, -1.0])]


def tilde(a):
    a = np.asarray(a)
    if a.shape == (3,) and a.dtype == np.float64:  # one real vector: built from Python floats (~2x faster)
        x, y, z = a.tolist()
        return np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.array([[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]])  # complex steps


def cross(a, b):
    """``a x b`` of two 3-vectors. Real vectors: numpy.cross's products and differences in its order (the same
    bits) without its per-call overhead (~10-20x the arithmetic for one pair; the references call it ~10 times
    per evaluation); anything else (complex steps): numpy.cross."""
    a, b = np.asarray(a), np.asarray(b)
    if a.shape == b.shape == (3,) and a.dtype == b.dtype == np.float64:
        a0, a1, a2 = a.tolist()
        b0, b1, b2 = b.tolist()
        return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
    return np.cross(a, b)


def _real_or_as_is(x):
    """A NumPy real scalar as a Python float (np.array builds faster from those); anything else unchanged."""
    return float(x) if isinstance(x, np.floating) else x


def R1(t):
    c, s = _real_or_as_is(np.cos(t)), _real_or_as_is(np.sin(t))
    return np.array([[1, 0, 0], [0, c, s], [0, -s, c]])


def R2(t):
    c, s = _real_or_as_is(np.cos(t)), _real_or_as_is(np.sin(t))
    return np.array([[c, 0, -s], [0, 1, 0], [s, 0, c]])


def R3(t):
    c, s = _real_or_as_is(np.cos(t)), _real_or_as_is(np.sin(t))
    return np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])


def C_A_matrix(alpha, beta, gamma):
    """Station (or commanded) attitude relative to RTN, expanded as in 4.1.2.2 B (line 709)."""
    ca, sa, cb, sb, cg, sg = np.cos(alpha), np.sin(alpha), np.cos(beta), np.sin(beta), np.cos(gamma), np.sin(gamma)
    return np.array(
        [
            [cb * ca, sb, -sa * cb],
            [sg * sa - cg * sb * ca, cg * cb, cg * sb * sa + ca * sg],
            [sg * sb * ca + cg * sa, -sg * cb, cg * ca - sg * sb * sa],
        ]
    )


@dataclasses.dataclass
class Phase1Data:
    """Inputs of the reference in SI units (same meaning as the JAX ``Params``; see stariss_jax.sim.case)."""

    m0: float
    I0: np.ndarray
    r0: np.ndarray
    m_d: np.ndarray
    I_d: np.ndarray
    h: np.ndarray
    r_d: np.ndarray
    l: np.ndarray
    KG: np.ndarray
    m_a: np.ndarray
    I_a: np.ndarray
    c_a: np.ndarray
    acs: dict
    ocs: dict
    orbit: dict
    sun: dict
    guidance: dict
    controller: str
    ocs_kind: str
    locks: tuple

    def composite(self, J):
        """Composite driver J + array J: mass, CG from hinge (driver axes), inertia about composite CG."""
        m = self.m_d[J] + self.m_a[J]
        ra = self.r_d[J] + self.l[J] + self.c_a[J]
        r = (self.m_d[J] * self.r_d[J] + self.m_a[J] * ra) / m
        I = self.I_d[J] + self.I_a[J]
        for mb, rb in ((self.m_d[J], self.r_d[J]), (self.m_a[J], ra)):
            d = rb - r
            I = I + mb * (d @ d * np.eye(3) - np.outer(d, d))
        return m, r, I


def driver_C(theta_J, J):
    """C_J: driver J components -> station components."""
    return (MIRROR[J] @ R3(theta_J[1]) @ R1(theta_J[0])).T


def orbit_rtn(t, orbit):
    a = R_EARTH + orbit["altitude"]
    n = np.sqrt(MU_EARTH / a**3)
    u = orbit["u0"] + n * t
    C_s = R3(u) @ R1(orbit["inclination"]) @ R3(orbit["raan"])  # ECI -> RTN, 4.1.1.2
    return C_s, np.array([0.0, 0.0, n])


def sun_eci(sun):
    G, D = sun["gamma"], sun["delta"]
    return np.array([np.cos(G), np.sin(G) * np.cos(D), np.sin(G) * np.sin(D)])


class Phase1Reference:
    """The Phase I rigid system. State vector layout (see :meth:`pack`)."""

    def __init__(self, data: Phase1Data):
        self.d = data
        self.comp = [data.composite(J) for J in range(2)]
        self.locked = np.array(data.locks, dtype=bool).reshape(-1)

    # state: R0(3) R0dot(3) C0(9) w0(3) theta(4) what(4) acs(3) ocs_e(4) ocs_r(4) ocs_t(4)
    @staticmethod
    def unpack(y):
        i = 0
        out = {}
        for name, n in (("R0", 3), ("R0d", 3), ("C0", 9), ("w0", 3), ("theta", 4), ("what", 4), ("acs", 3), ("oe", 4), ("orr", 4), ("ot", 4)):
            out[name] = y[i : i + n]
            i += n
        out["C0"] = out["C0"].reshape(3, 3)
        out["theta"] = out["theta"].reshape(2, 2)
        out["what"] = out["what"].reshape(2, 2)
        for k in ("oe", "orr", "ot"):
            out[k] = out[k].reshape(2, 2)
        return out

    @staticmethod
    def pack(s):
        return np.concatenate([s["R0"], s["R0d"], s["C0"].reshape(-1), s["w0"], s["theta"].reshape(-1), s["what"].reshape(-1), s["acs"], s["oe"].reshape(-1), s["orr"].reshape(-1), s["ot"].reshape(-1)])

    def initial(self, attitude, rate_offset, driver_angles, driver_rates, start_on_sun):
        d = self.d
        C_s, w_o = orbit_rtn(0.0, d.orbit)
        C_A = C_A_matrix(*attitude)
        C0 = (C_A @ C_s).T  # station -> ECI; C0^T = C_A C_s (4.1.2.2)
        w0 = C_A @ w_o + rate_offset
        theta = np.array(driver_angles, dtype=float)
        if start_on_sun:
            S = C0.T @ sun_eci(d.sun)
            ang = np.array([np.arctan2(S[2], S[1]), np.arcsin(np.clip(-S[0], -1, 1))])
            theta = np.stack([ang, ang])
        rates = np.where(np.array(d.locks, dtype=bool), 0.0, np.asarray(driver_rates, float))
        what = np.stack([rates[:, 0] * d.KG, rates[:, 1]], axis=1)
        z = np.zeros((2, 2))
        return self.pack(dict(R0=np.zeros(3), R0d=np.zeros(3), C0=C0, w0=w0, theta=theta, what=what, acs=np.zeros(3), oe=z, orr=z, ot=z))

    # ------------------------------------------------------------------ controls (NumPy twins)
    def controls(self, t, s):
        d = self.d
        C0, w0 = s["C0"], s["w0"]
        C_s, w_o = orbit_rtn(t, d.orbit)
        g = d.guidance
        C_c = C_A_matrix(g["alpha_c"], g["beta_c"], g["gamma_c"]) @ C_s  # 4.1.5.1
        Cst = C0.T  # ECI -> station
        E1 = cross(Cst[0], C_c[0])
        E2 = cross(Cst[1], C_c[1])
        e1, e2 = Cst @ E1, Cst @ E2
        phi_eps = np.array([e2[0], e1[1], e2[2]])
        rate_err = w0 - Cst @ (C_s.T @ w_o)
        Idiag = np.diag(d.I0)
        a = d.acs
        if d.controller == "simple_cmg":
            acs_dot = (phi_eps - s["acs"]) / a["tau_lag"]
            T = np.clip(Idiag * (a["k_attitude"] * s["acs"] + a["k_rate"] * acs_dot), -a["torque_limit"], a["torque_limit"])
        elif d.controller == "rcs_proportional":
            acs_dot = np.zeros(3)
            T = Idiag * (a["k_attitude"] * phi_eps - a["k_rate"] * rate_err)
        else:
            acs_dot, T = np.zeros(3), np.zeros(3)
        # sun-tracking errors (4.1.5.2), drive (4.1.5.4 as continuous lags)
        S = Cst @ sun_eci(d.sun)
        err = np.zeros((2, 2))
        I_ax = np.zeros((2, 2))
        for J in range(2):
            C = driver_C(s["theta"][J], J)
            Y = C[:, 1]
            E = cross(Y, S)
            axes = [np.array([1.0, 0, 0]), C @ (MIRROR[J] @ np.array([0, 0, 1.0]))]
            m, r, I = self.comp[J]
            rho = C @ r
            Ih = C @ I @ C.T + m * (rho @ rho * np.eye(3) - np.outer(rho, rho))
            for k in range(2):
                err[J, k] = axes[k] @ E
                I_ax[J, k] = axes[k] @ Ih @ axes[k]
        rates = np.stack([s["what"][:, 0] / d.KG, s["what"][:, 1]], axis=1)
        o = d.ocs
        if d.ocs_kind == "continuous":
            oe_d = (err - s["oe"]) / o["tau_error"]
            or_d = (rates - s["orr"]) / o["tau_rate"]
            tc = I_ax * (o["k_angle"] * s["oe"] - o["k_rate"] * s["orr"])
            ot_d = (tc - s["ot"]) / o["tau_torque"]
            tau = s["ot"].copy()
        else:
            oe_d = or_d = ot_d = np.zeros((2, 2))
            tau = np.zeros((2, 2))
        tau = np.where(self.locked.reshape(2, 2), 0.0, tau)
        return dict(T=T, acs_dot=acs_dot, oe_d=oe_d, or_d=or_d, ot_d=ot_d, tau=tau, phi_eps=phi_eps, rate_err=rate_err, err=err)

    # ------------------------------------------------------------------ rigid-body matrix (4.1.3.2)
    def matrix(self, s, T_cmg, tau, F_R=np.zeros(3)):
        """Return ``(A (10,10), F (10,), aux)`` of the report's system with the locks applied."""
        d = self.d
        R0, R0d, w0 = s["R0"], s["R0d"], s["w0"]
        W = tilde(w0)
        mT = d.m0 + sum(c[0] for c in self.comp)
        A = np.zeros((10, 10))
        F = np.zeros(10)
        # station CG and reference-point accelerations: a = cR R0'' + cw w0' + rest
        aO_rest = 2 * W @ R0d + W @ W @ R0
        # Equation I: m0 a0 + sum mJ aJ = F_R
        A[0:3, 0:3] = mT * np.eye(3)
        A[0:3, 3:6] = -d.m0 * (tilde(R0) + tilde(d.r0))
        F[0:3] = F_R - d.m0 * (aO_rest + W @ W @ d.r0)
        # Equation II: station moment
        A[3:6, 3:6] = d.I0.copy()
        F[3:6] = T_cmg - W @ d.I0 @ w0
        aux = []
        for J in range(2):
            m, r, I = self.comp[J]
            KG = d.KG[J]
            G = np.diag([1.0 / KG, 1.0])
            C = driver_C(s["theta"][J], J)
            row1 = C.T @ np.array([1.0, 0, 0])
            row2 = MIRROR[J] @ np.array([0, 0, 1.0])
            Cstar = np.stack([row1, row2])  # (2,3)
            u = cross(row1, row2)
            Css = C @ np.outer(u, u)  # C_J**
            wh = s["what"][J]
            wJ = Cstar.T @ G @ wh
            beta = -cross(wJ, row1) * wh[0] / KG
            Om_d = C.T @ w0 + wJ
            Om_s = C @ Om_d
            rho = C @ r
            h = d.h[J]
            # alpha = w0' + P u' + alpha_rest
            P = C @ Cstar.T @ G  # (3,2)
            alpha_rest = C @ beta + W @ C @ wJ
            # a_J = R0'' + cw w0' + cu u' + aJ_rest
            cw = -tilde(R0) - tilde(h) - tilde(rho)
            cu = -tilde(rho) @ P
            aJ_rest = aO_rest + W @ W @ h - tilde(rho) @ alpha_rest + tilde(Om_s) @ tilde(Om_s) @ rho
            cols = slice(6 + 2 * J, 8 + 2 * J)
            # Equation I
            A[0:3, 3:6] += m * cw
            A[0:3, cols] += m * cu
            F[0:3] -= m * aJ_rest
            # driver moment balance D_J = DR R0'' + Dw w0' + Du u' + D_rest (driver axes)
            DR = m * tilde(r) @ C.T
            Dw = I @ C.T + m * tilde(r) @ C.T @ cw
            Du = I @ C.T @ P + m * tilde(r) @ C.T @ cu
            D_rest = I @ C.T @ alpha_rest + tilde(Om_d) @ I @ Om_d + m * tilde(r) @ C.T @ aJ_rest
            # Equation II: + C** D_J + (h - r0)~ m a_J ; RHS - T_J (drive torques on unlocked axes)
            arm = tilde(h - d.r0)
            A[3:6, 0:3] += Css @ DR + arm * m
            A[3:6, 3:6] += Css @ Dw + arm @ (m * cw)
            A[3:6, cols] += Css @ Du + arm @ (m * cu)
            F[3:6] -= Css @ D_rest + arm @ (m * aJ_rest)
            axes_s = np.stack([np.array([1.0, 0, 0]), C @ row2])  # (2,3)
            F[3:6] -= axes_s.T @ tau[J]
            # Equations III / IV: G C* D_J = G tau
            rows = slice(6 + 2 * J, 8 + 2 * J)
            A[rows, 0:3] = G @ Cstar @ DR
            A[rows, 3:6] = G @ Cstar @ Dw
            A[rows, cols] = G @ Cstar @ Du
            F[rows] = G @ (tau[J] - Cstar @ D_rest)
            # locks (4.1.3.3): unknown becomes the array-side constraint torque T_C of that axis
            for k in range(2):
                if self.locked[2 * J + k]:
                    i = 6 + 2 * J + k
                    unscale = 1.0 / G[k, k]
                    A[i, :] *= unscale  # the locked row is the unscaled axis moment balance
                    F[i] *= unscale
                    A[:, i] = 0.0
                    A[i, i] = -1.0  # row of A11/A16 -> -1
                    A[3:6, i] = axes_s[k]  # column of A10/A14 -> locked axis in station axes
            aux.append(dict(C=C, cw=cw, cu=cu, P=P, alpha_rest=alpha_rest, Om_d=Om_d, rho=rho, aJ_rest=aJ_rest, cols=cols))
        return A, F, aux

    def solve(self, A, F):
        # equilibrate rows and columns (the 1/K_G^2 scaling of the report's form) before LU
        sr = 1.0 / np.max(np.abs(A), axis=1)
        As = A * sr[:, None]
        sc = 1.0 / np.max(np.abs(As), axis=0)
        x = np.linalg.solve(As * sc[None, :], F * sr) * sc
        return x

    def rhs(self, t, y):
        s = self.unpack(y)
        c = self.controls(t, s)
        A, F, _ = self.matrix(s, c["T"], c["tau"])
        x = self.solve(A, F)
        what_d = x[6:10].reshape(2, 2).copy()
        what_d = np.where(self.locked.reshape(2, 2), 0.0, what_d)
        d = self.d
        theta_d = np.stack([s["what"][:, 0] / d.KG, s["what"][:, 1]], axis=1)
        ds = dict(
            R0=s["R0d"], R0d=x[0:3], C0=s["C0"] @ tilde(s["w0"]), w0=x[3:6], theta=theta_d, what=what_d,
            acs=c["acs_dot"], oe=c["oe_d"], orr=c["or_d"], ot=c["ot_d"],
        )
        return self.pack(ds)

    def outputs(self, t, y):
        """Diagnostics at one instant: errors, root loads (driver axes), constraint torques, energy, momentum."""
        d = self.d
        s = self.unpack(y)
        c = self.controls(t, s)
        A, F, aux = self.matrix(s, c["T"], c["tau"])
        x = self.solve(A, F)
        R0dd, w0d = x[0:3], x[3:6]
        W = tilde(s["w0"])
        aO = R0dd - tilde(s["R0"]) @ w0d + 2 * W @ s["R0d"] + W @ W @ s["R0"]
        root_F, root_M, Tc = np.zeros((2, 3)), np.zeros((2, 3)), np.zeros((2, 2))
        C0 = s["C0"]
        v_O = s["R0d"] + W @ s["R0"]  # inertial velocity of the reference point, station axes
        H = np.zeros(3)
        E = 0.0
        mbodies = []
        for J in range(2):
            ax = aux[J]
            ud = np.where(self.locked[2 * J : 2 * J + 2], 0.0, x[ax["cols"]])
            for k in range(2):
                if self.locked[2 * J + k]:
                    Tc[J, k] = x[6 + 2 * J + k]
            C = ax["C"]
            alpha_s = w0d + ax["P"] @ ud + ax["alpha_rest"]
            alpha_d = C.T @ alpha_s
            Om_d = ax["Om_d"]
            Om_s = C @ Om_d
            h = d.h[J]
            rho_a = C @ (d.r_d[J] + d.l[J] + d.c_a[J])
            a_h = aO - tilde(h) @ w0d + W @ W @ h
            a_a = a_h - tilde(rho_a) @ alpha_s + tilde(Om_s) @ tilde(Om_s) @ rho_a
            Fa = d.m_a[J] * (C.T @ a_a)
            root_F[J] = Fa
            root_M[J] = d.I_a[J] @ alpha_d + cross(Om_d, d.I_a[J] @ Om_d) + cross(d.c_a[J], Fa)
            # kinetic energy and momentum of the two physical bodies of this driver
            wJ = Om_d - C.T @ s["w0"]
            for mb, Ib, rb in ((d.m_d[J], d.I_d[J], d.r_d[J]), (d.m_a[J], d.I_a[J], d.r_d[J] + d.l[J] + d.c_a[J])):
                p = h + C @ rb
                v = v_O + W @ p + C @ cross(wJ, rb)
                mbodies.append((mb, p, v, C @ Ib @ Om_d))
                E += 0.5 * mb * v @ v + 0.5 * Om_d @ Ib @ Om_d
        p0 = d.r0
        v0 = v_O + W @ d.r0
        mbodies.append((d.m0, p0, v0, d.I0 @ s["w0"]))
        E += 0.5 * d.m0 * v0 @ v0 + 0.5 * s["w0"] @ d.I0 @ s["w0"]
        mt = sum(b[0] for b in mbodies)
        pc = sum(b[0] * b[1] for b in mbodies) / mt
        vc = sum(b[0] * b[2] for b in mbodies) / mt
        for mb, p, v, Hs in mbodies:
            H += mb * cross(p - pc, v - vc) + Hs
        return dict(
            attitude_error=c["phi_eps"], rate_error=c["rate_err"], array_error=c["err"], drive_torque=c["tau"],
            control_torque=c["T"], root_force=root_F, root_moment=root_M, constraint_torque=Tc,
            energy=E, angular_momentum=C0 @ H, station_rate=s["w0"], driver_angle=s["theta"].copy(),
            r_i=C0 @ s["R0"],
        )

    def integrate(self, y0, t_end, t_eval, rtol=1e-11, atol=1e-13):
        sol = solve_ivp(self.rhs, (0.0, t_end), y0, method="DOP853", t_eval=t_eval, rtol=rtol, atol=atol)
        if not sol.success:
            raise RuntimeError(f"reference integration failed: {sol.message}")
        return sol


def data_from_params(params, config, arrays=None) -> Phase1Data:
    """Build :class:`Phase1Data` from a JAX ``Params``/``Config`` pair (values only; no JAX import here).

    ``arrays`` = ``(mass (2,), cg (2, 3), inertia (2, 3, 3))`` replaces the rigid arrays of ``params`` (used by the
    flexible-array reference, whose ``params.arrays`` are mass points).
    """
    g = lambda x: np.asarray(x, dtype=float)  # noqa: E731
    p = params
    if arrays is None:
        arrays = (g(p.arrays.mass), g(p.arrays.cg), g(p.arrays.inertia))
    return Phase1Data(
        m0=float(g(p.station.mass)), I0=g(p.station.inertia), r0=g(p.station.cg),
        m_d=g(p.drivers.mass), I_d=g(p.drivers.inertia), h=g(p.drivers.hinge), r_d=g(p.drivers.cg),
        l=g(p.drivers.root), KG=g(p.drivers.gear_ratio),
        m_a=arrays[0], I_a=arrays[2], c_a=arrays[1],
        acs={k: float(g(getattr(p.acs, k))) for k in ("k_attitude", "k_rate", "tau_lag", "torque_limit")},
        ocs={k: float(g(getattr(p.ocs, k))) for k in ("k_angle", "k_rate", "tau_error", "tau_rate", "tau_torque")},
        orbit={k: float(g(getattr(p.orbit, k))) for k in ("altitude", "inclination", "raan", "u0")},
        sun={k: float(g(getattr(p.sun, k))) for k in ("gamma", "delta")},
        guidance={k: float(g(getattr(p.guidance, k))) for k in ("alpha_c", "beta_c", "gamma_c")},
        controller=config.controller, ocs_kind=config.ocs, locks=config.locks,
    )
