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

How an evaluation sums the particles (:meth:`FlexPointsReference._kinematics`, ``_mass_and_forces``): the
particles of array J are its n points and, as one more, driver J's CG (the driver's translation; zero shape; its
rotary inertia is added separately as ``W^T I W``, ``W = [I, P]`` on ``(w0, w_hat_J)``), both arrays on one
array axis. For each particle the columns of its partial velocities for the ``8 + N`` speeds it depends on
(``R0'``, ``w0``, ``w_hat_J``, ``eta_J'``; the others are zero) and its velocity-product acceleration, all times
``sqrt(m_k)``, are the ``K = 9 + N`` rows ``U_J[:, (a, k)]`` (component a, particle k); the sums over the
particles ``sum_k m_k V_k^T [V_k | a_k]`` are then the one product ``U_J U_J^T`` per array, added into
``[M | f]`` at the global speeds. Precomputed at construction from the input numbers alone: the masses with the
drivers' appended and their square roots, the weighted shapes ``sqrt(m_k) Phi_k``, ``sqrt(m_k) (b + r_k)``,
index arrays, and ``mu`` with the modal stiffness and damping coefficients above; nothing else summed over the
points (no modal mass matrix or modal integral). :meth:`FlexPointsReference.kane` also returns the per-body
list (:meth:`FlexPointsReference._bodies`: every point's ``V`` (3, nz) and ``a`` unweighted) for checks.

Root loads: the force and moment (about the root, driver axes) that the driver exerts on array J are the rates
of change of the array's momenta, ``F = C^T sum m_k a_k`` and ``M = sum m_k rho_k x (C^T a_k)`` with
``rho_k = r_k + Phi_k eta`` (the elastic forces are internal to the array).

The controllers, guidance, sun tracking and circular orbit are those of :class:`Phase1Reference` (the OCS gain
uses the undeformed array as a rigid body, computed here from the points).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy.linalg.lapack import dgesv

from stariss_jax.reference.phase1 import (MIRROR, Phase1Data, Phase1Reference, cross, data_from_params, driver_C,
                                          tilde)

_RIGID_FIELDS = (("R0", 3), ("R0d", 3), ("C0", 9), ("w0", 3), ("theta", 4), ("what", 4), ("acs", 3), ("oe", 4), ("orr", 4), ("ot", 4))
N_RIGID_STATE = sum(n for _, n in _RIGID_FIELDS)
_I3 = np.eye(3)
_MIRROR_DIAG = [np.diag(M).tolist() for M in MIRROR]  # D_J = diag(mx, 1, mz)
_LC = np.zeros((3, 3, 3))  # Levi-Civita symbol eps_ijk
_LC[0, 1, 2] = _LC[1, 2, 0] = _LC[2, 0, 1] = 1.0
_LC[0, 2, 1] = _LC[2, 1, 0] = _LC[1, 0, 2] = -1.0
#: (9, 3), rows (c, a), column b: eps_acb, so that ``(_EPS9 @ v).reshape(3, 3) = v~`` and, for a stack of vectors
#: ``v`` (3, n), ``(_EPS9 @ v)[3 c + a, k] = (-v_k~)[a, c]`` (the columns of ``-v_k~`` in rows)
_EPS9 = np.ascontiguousarray(_LC.transpose(1, 0, 2)).reshape(9, 3)
_EPS9x2 = np.stack([_EPS9, _EPS9])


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


def _vx(a, b):
    """``a x b`` of two 3-vectors given as Python floats (lists or tuples) -> list."""
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def _tl(a):
    """``a~`` (nested list) of a 3-vector of Python floats."""
    return [[0.0, -a[2], a[1]], [a[2], 0.0, -a[0]], [-a[1], a[0], 0.0]]


def _driver_rigid(theta, what, KG, w0):
    """The drivers' rigid kinematics (station components), with Python floats: ``C_J`` (driver J -> station,
    :func:`phase1.driver_C`), ``P_J = C_J C_J*^T G_J``
    (columns ``C_J C_J^T e_x / K_G`` and the vane axis ``v = C_J D_J e_z``), the rate ``Om_J = w0 + P_J w_hat_J``,
    ``alpha_rest_J = phi' psi' (e_x x v) + w0 x (P_J w_hat_J)`` and ``Om_J~``, as nested lists (J first).

    ``theta``, ``what`` (2, 2) lists ``(phi_J, psi_J)`` [rad], ``w_hat_J`` [rad/s]; ``KG`` (2,), ``w0`` (3,) floats.
    """
    Cs, Ps, Oms, als, TOs = [], [], [], [], []
    for J in range(2):
        (wh0, wh1), mz, g = what[J], _MIRROR_DIAG[J][2], KG[J]
        C = driver_C(theta[J], J).tolist()
        r1 = C[0]  # C^T e_x (roll axis, driver axes)
        P = [[(c[0] * r1[0] + c[1] * r1[1] + c[2] * r1[2]) * (1.0 / g), mz * c[2]] for c in C]
        w_rel = [p[0] * wh0 + p[1] * wh1 for p in P]
        Om = [w0[a] + w_rel[a] for a in range(3)]
        q, wx = (wh0 / g) * wh1, _vx(w0, w_rel)
        al = [wx[0], q * -P[2][1] + wx[1], q * P[1][1] + wx[2]]  # e_x x v = (0, -v_z, v_y)
        Cs.append(C)
        Ps.append(P)
        Oms.append(Om)
        als.append(al)
        TOs.append(_tl(Om))
    return Cs, Ps, Oms, als, TOs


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
        sc, sig = points.stiffness_scale, points.frequency
        self._k_el = sc * self.mu * sig**2  # (2, N) modal stiffness s mu sigma^2
        self._c_el = np.sqrt(sc) * 2.0 * points.damping * sig * self.mu  # (2, N) modal damping 2 sqrt(s) zeta sigma mu
        # constant layouts of the input numbers for the per-evaluation particle sums (module docstring): the
        # particles of array J are its n points and, as k = n, driver J's CG (shape zero)
        d, N = self.d, self.N
        n = points.mass.shape[1]
        self._n1 = n + 1
        self._m = np.concatenate([points.mass, d.m_d[:, None]], axis=1)  # (2, n + 1) [kg]
        self._sm = np.sqrt(self._m)[:, None, :]  # (2, 1, n + 1) sqrt(m_k) [kg^0.5]
        base = np.concatenate([(d.r_d + d.l)[:, None, :] + points.position, d.r_d[:, None, :]], axis=1)
        self._base = np.ascontiguousarray(base.transpose(0, 2, 1))  # (2, 3, n + 1) b + r_k [m] (driver axes)
        Phi = np.zeros((2, N, 3, n + 1))  # [J, mode i, component a, particle k] = Phi_k[a, i] (driver axes)
        Phi[..., :n] = points.shapes.transpose(0, 3, 2, 1)
        # per-particle weights of the kinematics (_kinematics): sqrt(m_k), sqrt(m_k) I (rows (c, a)), the
        # mass-weighted shapes sqrt(m_k) Phi_k and sqrt(m_k) (b + r_k); or 1, I, Phi_k, b + r_k
        eye = np.eye(3).reshape(1, 9, 1)
        one = np.ones_like(self._sm)
        self._weights = {True: (self._sm, eye * self._sm, Phi * self._sm[:, None], self._base * self._sm),
                         False: (one, eye * one, Phi, self._base)}
        self._Gd = np.stack([1.0 / d.KG, np.ones(2)], axis=1)  # (2, 2) diagonals of G
        self._KGd = np.stack([d.KG, np.ones(2)], axis=1)
        self._KGl, self._r0l, self._hl = d.KG.tolist(), d.r0.tolist(), d.h.tolist()  # as Python floats
        self._I3x2 = np.stack([_I3, _I3])
        # local speeds of array J's particles -> global speeds; local 8 (the velocity-product acceleration) -> nz
        # (the force column of [M | f], and a unit speed)
        nz = 10 + 2 * N
        self._gidx = np.array([[*range(6), 6 + 2 * J, 7 + 2 * J, nz, *range(10 + J * N, 10 + (J + 1) * N)]
                               for J in range(2)])
        ix = [np.ix_(g, g) for g in self._gidx] + [np.ix_(range(6), [*range(6), nz])]  # arrays, station
        self._flat = np.concatenate([(r * (nz + 1) + c).reshape(-1) for r, c in ix])  # flat indices in [M | f]
        self._free = {}
        self._locked_axes = np.flatnonzero(self.locked)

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
    def _kinematics(self, s, weighted=True):
        """Kinematics of every body at state ``s`` (station components, SI).

        Returns a dict with

        * ``station``: ``m``, ``p`` (3,) CG from O, ``V`` (3, 6) its partial velocities for ``(R0', w0)``, ``a`` (3,)
          velocity-product acceleration, ``I`` (3, 3), ``gyro`` (3,) ``w0 x I w0``;
        * ``drivers`` (driver J on axis 0): ``C`` (2, 3, 3) driver -> station, ``P`` (2, 3, 2), ``I`` (2, 3, 3)
          inertia about the CG in station axes, ``Om`` (2, 3) rate, ``al`` (2, 3) velocity-product angular
          acceleration, ``TO`` (2, 3, 3) ``Om~`` (the CG's translation is one of the particles below);
        * ``points``: the particles of array J (its points ``k < n`` and, as ``k = n``, driver J's CG), with the
          weight ``w_k = sqrt(m_k)`` (``weighted = False``: 1): ``m`` (2, n + 1) masses; ``E`` (2, 7, n + 1), rows
          ``w_k``, ``w_k e_k`` (3, from the hinge) and ``w_k C Phi_k eta'`` (3); ``U`` (2, K, 3, n + 1), their
          weighted partial velocities and velocity-product accelerations over the ``K = 9 + N`` local speeds
          (:attr:`_gidx`): ``U[J, c, :, k] = w_k V_k[:, c]`` for ``c`` = ``R0'`` (0-2), ``w0`` (3-5), ``w_hat_J``
          (6, 7), ``eta_J'`` (9 ...), and ``U[J, 8, :, k] = w_k a_k``.
        """
        d, N, n1 = self.d, self.N, self._n1
        K = 9 + N
        R0 = s["R0"]
        w = s["w0"].tolist()
        # rigid kinematics with Python floats: a_O = 2 w0 x R0' + w0 x (w0 x R0) (velocity-product part)
        aO = [2.0 * x + y for x, y in zip(_vx(w, s["R0d"].tolist()), _vx(w, _vx(w, R0.tolist())))]
        # station: V = [I, -(R0 + r0)~], a = a_O + w0 x (w0 x r0)
        rx, ry, rz = (R0 + d.r0).tolist()
        Vs = np.array([[1.0, 0.0, 0.0, 0.0, rz, -ry], [0.0, 1.0, 0.0, -rz, 0.0, rx], [0.0, 0.0, 1.0, ry, -rx, 0.0]])
        a_s = [x + y for x, y in zip(aO, _vx(w, _vx(w, self._r0l)))]
        gyro = _vx(w, (d.I0 @ s["w0"]).tolist())
        station = dict(m=d.m0, p=d.r0, V=Vs, a=np.array(a_s), I=d.I0, gyro=np.array(gyro))
        # drivers
        Cl, Pl, Oml, all_, TOl = _driver_rigid(s["theta"].tolist(), s["what"].tolist(), self._KGl, w)
        C, P, Om, al, TO = np.array(Cl), np.array(Pl), np.array(Oml), np.array(all_), np.array(TOl)
        drivers = dict(C=C, P=P, I=C @ d.I_d @ C.transpose(0, 2, 1), Om=Om, al=al, TO=TO)
        # per array J, the linear maps of the particle rows below:
        # Lw (2, 9, 4) = [(R0 + h)~ | eps] -> sqrt(m) (-(R0 + h + e_k)~) from (sqrt(m), sqrt(m) e_k), rows (c, a);
        # EP (2, 6, 3) = [p_0~; p_1~] (p_l the columns of P) -> sqrt(m) (-e_k~ P) = sqrt(m) (p_l x e_k), rows (l, a);
        # A (2, 3, 7) = [a_h | al~ + Om~ Om~ | 2 Om~] -> sqrt(m) a_k from (sqrt(m), sqrt(m) e_k, sqrt(m) C Phi_k eta'),
        #    a_k = a_h + al x e_k + Om x (Om x e_k) + 2 Om x (C Phi_k eta'), a_h = a_O + w0 x (w0 x h)
        Lw = np.concatenate([((R0 + d.h) @ _EPS9.T)[:, :, None], _EPS9x2], axis=2)
        EP = (P.transpose(0, 2, 1) @ _EPS9.T).reshape(2, 6, 3)
        ah = np.array([[x + y for x, y in zip(aO, _vx(w, _vx(w, h)))] for h in self._hl])
        A = np.concatenate([ah[:, :, None], (al @ _EPS9.T).reshape(2, 3, 3) + TO @ TO, 2.0 * TO], axis=2)
        # the particles of both arrays (array J on axis 0, particle k on the last axis): each one's position,
        # partial velocities and velocity-product acceleration, weighted by sqrt(m_k)
        sm, smI, smPhi, smb = self._weights[weighted]
        U = np.empty((2, 3 * K, n1))  # rows (local speed c, component a)
        Y = U[:, 27:].reshape(2, N, 3, n1)
        np.matmul(C[:, None], smPhi, out=Y)  # eta_J': C Phi_k
        ERs = np.empty((2, 7, n1))  # rows: sqrt(m_k), sqrt(m_k) e_k, sqrt(m_k) C Phi_k eta' (station axes)
        ERs[:, 0] = sm[:, 0]
        eta2 = np.concatenate((s["eta"], s["etad"]), axis=1).reshape(2, 2, N)
        np.matmul(eta2, Y.reshape(2, N, 3 * n1), out=ERs[:, 1:].reshape(2, 2, 3 * n1))  # C Phi_k (eta, eta')
        ERs[:, 1:4] += C @ smb  # e_k = C (b + r_k + Phi_k eta) from the hinge
        U[:, 0:9] = smI  # R0': I
        np.matmul(Lw, ERs[:, 0:4], out=U[:, 9:18])  # w0: -(R0 + h + e_k)~
        np.matmul(EP, ERs[:, 1:4], out=U[:, 18:24])  # w_hat_J: -e_k~ P
        np.matmul(A, ERs, out=U[:, 24:27])  # the velocity-product acceleration a_k
        points = dict(m=self._m, E=ERs, U=U.reshape(2, K, 3, n1))
        return dict(station=station, drivers=drivers, points=points)

    def _bodies(self, s):
        """Per-body partial velocities and velocity-product accelerations (station components), the form
        :meth:`kane` returns (from :meth:`_kinematics`, unweighted).

        Returns a list of dicts with ``m`` (scalar, or (n,) for a set of points), ``p`` position from O,
        ``V`` translational partial velocities (3, nz) or (n, 3, nz), ``a`` velocity-product acceleration,
        and, for rigid bodies, ``I`` (station axes), ``W`` (3, nz), ``al`` (3,) and ``Om`` (3,).
        """
        N, n = self.N, self._n1 - 1
        nz = 10 + 2 * N
        kin = self._kinematics(s, weighted=False)
        st, dr, pt = kin["station"], kin["drivers"], kin["points"]
        V = np.zeros((3, nz))
        V[:, 0:6] = st["V"]
        Wm = np.zeros((3, nz))
        Wm[:, 3:6] = _I3
        out = [dict(kind="rigid", m=st["m"], p=st["p"].copy(), V=V, a=st["a"], I=st["I"], W=Wm, al=np.zeros(3),
                    Om=s["w0"])]
        loc = np.delete(np.arange(9 + N), 8)  # the local speeds (8: the acceleration)
        pp = pt["E"][:, 1:4] + self.d.h[:, :, None]  # (2, 3, n + 1) positions from O
        for J in range(2):
            Vk = np.zeros((n + 1, 3, nz))
            Vk[:, :, self._gidx[J, loc]] = pt["U"][J, loc].transpose(2, 1, 0)
            ak = pt["U"][J, 8].T
            Wm = np.zeros((3, nz))
            Wm[:, 3:6] = _I3
            Wm[:, 6 + 2 * J : 8 + 2 * J] = dr["P"][J]
            out.append(dict(kind="rigid", m=self.d.m_d[J], p=pp[J, :, n], V=Vk[n], a=ak[n], I=dr["I"][J], W=Wm,
                            al=dr["al"][J], Om=dr["Om"][J]))
            out.append(dict(kind="points", J=J, m=self.pts.mass[J], p=pp[J, :, :n].T, V=Vk[:n], a=ak[:n],
                            C=dr["C"][J]))
        return out

    def _elastic(self, s):
        """Generalised elastic + damping forces on the modal coordinates (2, N) (sign: as applied forces)."""
        return -(self._k_el * s["eta"] + self._c_el * s["etad"])

    def _mass_and_forces(self, s, T_cmg, tau):
        """Kane's ``(M (nz, nz), rhs = Q - f (nz,), kinematics)`` at state ``s`` (unlocked form), ``nz = 10 + 2N``;
        ``f`` the velocity-product inertia forces, ``kinematics`` from :meth:`_kinematics`."""
        nz = 10 + 2 * self.N
        kin = self._kinematics(s)
        st, dr, pt = kin["station"], kin["drivers"], kin["points"]
        # particles: sum_k m_k V_k^T [V_k | a_k] over the local speeds of array J (with the row of a_k^T: unused)
        U = pt["U"].reshape(2, self._gidx.shape[1], -1)
        B = U @ U.transpose(0, 2, 1)  # (2, K, K) rows/columns the local speeds (8: the acceleration)
        # drivers' rotary inertia on (w0, w_hat_J): W = [I, P], W^T (I (W z + al) + Om x I Om)
        WA = np.concatenate([self._I3x2, dr["P"], dr["al"][:, :, None]], axis=2)  # [W | al]
        X = dr["I"] @ WA
        X[:, :, 5:] += dr["TO"] @ (dr["I"] @ dr["Om"][:, :, None])  # + Om x I Om
        R = WA[:, :, :5].transpose(0, 2, 1) @ X  # (2, 5, 6) rows (w0, w_hat_J), columns (w0, w_hat_J, force)
        B[:, 3:8, 3:9] += R
        # station: V = [I, -(R0 + r0)~], W = [0, I]
        S = (st["m"] * st["V"].T) @ np.concatenate([st["V"], st["a"][:, None]], axis=1)  # m V^T [V | a]
        S[3:6, 3:6] += st["I"]
        S[3:6, 6] += st["gyro"]
        # [M | f] (and a last row of no use): the sums of the blocks at their global speeds
        Mf = np.bincount(self._flat, np.concatenate([B.reshape(-1), S.reshape(-1)]), (nz + 1) ** 2)
        Mf = Mf.reshape(nz + 1, nz + 1)
        Q = np.zeros(nz)
        Q[3:6] = T_cmg
        Q[6:10] = (tau / self._KGd).reshape(-1)  # G tau
        Q[10:] = self._elastic(s).reshape(-1)
        return Mf[:nz, :nz], Q - Mf[:nz, nz], kin

    def _solve(self, s, T_cmg, tau):
        """``(z, lambda, kinematics)`` of Kane's equations (:meth:`kane` without the per-body list)."""
        M, rhs, kin = self._mass_and_forces(s, T_cmg, tau)
        z, lam = self.solve_locked(M, rhs)
        return z, lam, kin

    def kane(self, s, T_cmg, tau):
        """Solve Kane's equations. Returns ``(z (10 + 2N,), lambda (2, 2), bodies)`` (see module docstring and
        :meth:`_bodies`)."""
        z, lam, _ = self._solve(s, T_cmg, tau)
        return z, lam, self._bodies(s)

    def solve_locked(self, M, rhs):
        """Solve ``M z = rhs`` with the locked driver speeds held at zero: ``(z (nz,), lambda (2, 2))``, the
        constraint torques on the locked axes (array side). Symmetric Jacobi equilibration first (the w_hat
        columns carry 1/K_G)."""
        nz = M.shape[0]
        free = self._free.get(nz)
        if free is None:
            locked = np.zeros(nz, dtype=bool)
            locked[6:10] = self.locked
            free = self._free[nz] = np.flatnonzero(~locked)
        Mf = M[free[:, None], free] if free.size < nz else M
        sc = 1.0 / np.sqrt(Mf.diagonal())
        _, _, x, info = dgesv(Mf * sc[:, None] * sc[None, :], sc * rhs[free])  # LU with partial pivoting
        if info != 0:
            raise np.linalg.LinAlgError(f"singular mass matrix (LAPACK dgesv info {info})")
        z = np.zeros(nz)
        z[free] = sc * x
        lam = np.zeros(4)
        for i in self._locked_axes:
            lam[i] = (M[6 + i] @ z - rhs[6 + i]) / self._Gd.reshape(-1)[i]
        return z, lam.reshape(2, 2)

    def rhs(self, t, y):
        s = self.unpack(y)
        c = self.controls(t, s)
        z, _, _ = self._solve(s, c["T"], c["tau"])
        N = self.N
        what_d = np.where(self.locked.reshape(2, 2), 0.0, z[6:10].reshape(2, 2))
        theta_d = s["what"] / self._KGd
        ds = dict(
            R0=s["R0d"], R0d=z[0:3], C0=s["C0"] @ tilde(s["w0"]), w0=z[3:6], theta=theta_d, what=what_d,
            acs=c["acs_dot"], oe=c["oe_d"], orr=c["or_d"], ot=c["ot_d"], eta=s["etad"], etad=z[10:].reshape(2, N),
        )
        return self.pack(ds)

    def outputs(self, t, y):
        """Diagnostics: root loads (driver axes, about the root), constraint torques, energy, momentum (ECI)."""
        pts, n = self.pts, self._n1 - 1
        s = self.unpack(y)
        c = self.controls(t, s)
        z, lam, kin = self._solve(s, c["T"], c["tau"])
        st, dr, pt = kin["station"], kin["drivers"], kin["points"]
        w0 = s["w0"]
        u = np.concatenate([s["R0d"], w0, s["what"].reshape(-1), s["etad"].reshape(-1)])
        # sqrt(m_k) times every particle's inertial acceleration V_k z + a_k and velocity V_k u, station axes
        U = pt["U"].reshape(2, self._gidx.shape[1], -1)
        za, ua = np.append(z, 1.0)[self._gidx], np.append(u, 0.0)[self._gidx]
        acc = (za[:, None, :] @ U).reshape(2, 3, -1)
        v = (ua[:, None, :] @ U).reshape(2, 3, -1)
        sm = self._sm[:, 0]  # (2, n + 1)
        root_F, root_M = np.zeros((2, 3)), np.zeros((2, 3))
        for J in range(2):
            a_k = acc[J, :, :n].T @ dr["C"][J]  # (n, 3) sqrt(m_k) a_k of the points, driver axes
            rho = pts.position[J] + pts.shapes[J] @ s["eta"][J]
            root_F[J], root_M[J] = sm[J, :n] @ a_k, sm[J, :n] @ _cross(rho, a_k)
        # energy and momentum: station, drivers (rotation; their CGs are particles), particles
        v0 = st["V"] @ u[:6]
        IOm = (dr["I"] @ dr["Om"][:, :, None])[:, :, 0]
        E = 0.5 * st["m"] * v0 @ v0 + 0.5 * w0 @ st["I"] @ w0 + 0.5 * np.sum(v * v) + 0.5 * np.sum(dr["Om"] * IOm)
        spin = st["I"] @ w0 + IOm.sum(0)
        sp = pt["E"][:, 1:4] + self.d.h[:, :, None] * sm[:, None, :]  # sqrt(m_k) times the positions from O
        mt = st["m"] + pt["m"].sum()
        pc = (st["m"] * st["p"] + (sp * sm[:, None, :]).sum((0, 2))) / mt
        vc = (st["m"] * v0 + (v * sm[:, None, :]).sum((0, 2))) / mt
        dp = (sp - pc[None, :, None] * sm[:, None, :]).transpose(0, 2, 1).reshape(-1, 3)
        dv = (v - vc[None, :, None] * sm[:, None, :]).transpose(0, 2, 1).reshape(-1, 3)
        H = spin + st["m"] * _cross(st["p"] - pc, v0 - vc) + _cross(dp, dv).sum(0)
        E += 0.5 * np.sum(self._k_el * s["eta"] ** 2)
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
        cs, ws = slice(6, 15), slice(15, 18)  # C0 and w0 in the (rigid first) state layout
        if attitude == "dcm":
            f = self.rhs
        elif attitude == "quaternion":
            def f(t_, y_):
                yd = self.rhs(t_, y_)
                yd[cs] = 0.0
                return yd

            q = quat_from_dcm(y[cs].reshape(3, 3))
            y[cs] = dcm_from_quat(q).reshape(-1)  # (and at the end of every step)
        else:
            raise ValueError(f"attitude: {attitude!r}")
        for i in range(n_steps):
            if attitude == "quaternion":
                ks, qs, yi, qi = [], [], y, q
                for c in (0.0, 0.5, 0.5, 1.0):
                    if ks:
                        yi = y + c * dt * ks[-1]
                        qi = q + c * dt * qs[-1]
                        yi[cs] = dcm_from_quat(qi).reshape(-1)
                    k = f(t + c * dt, yi)
                    ks.append(k)
                    qs.append(quat_rate(qi, yi[ws]))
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
    """``q' = q (0, w) / 2`` for a scalar-first quaternion (body -> reference) and body rate ``w`` (real; the
    products written out with Python floats)."""
    q0, q1, q2, q3 = np.asarray(q, dtype=float).tolist()
    w0, w1, w2 = np.asarray(w, dtype=float).tolist()
    return 0.5 * np.array([-(q1 * w0 + q2 * w1 + q3 * w2), q0 * w0 + (q2 * w2 - q3 * w1), q0 * w1 + (q3 * w0 - q1 * w2),
                           q0 * w2 + (q1 * w1 - q2 * w0)])


def dcm_from_quat(q):
    """Body -> reference direction cosines ``(q0^2 - v.v) I + 2 v v^T + 2 q0 v~`` of the normalised scalar-first
    quaternion ``q = (q0, v)`` (real; written out with Python floats)."""
    q0, q1, q2, q3 = np.asarray(q, dtype=float).tolist()
    r = math.sqrt(q0 * q0 + q1 * q1 + q2 * q2 + q3 * q3)
    q0, q1, q2, q3 = q0 / r, q1 / r, q2 / r, q3 / r
    d = q0 * q0 - (q1 * q1 + q2 * q2 + q3 * q3)
    return np.array([
        [d + 2.0 * q1 * q1, 2.0 * q1 * q2 - 2.0 * q0 * q3, 2.0 * q1 * q3 + 2.0 * q0 * q2],
        [2.0 * q2 * q1 + 2.0 * q0 * q3, d + 2.0 * q2 * q2, 2.0 * q2 * q3 - 2.0 * q0 * q1],
        [2.0 * q3 * q1 - 2.0 * q0 * q2, 2.0 * q3 * q2 + 2.0 * q0 * q1, d + 2.0 * q3 * q3],
    ])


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
