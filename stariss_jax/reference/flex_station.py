"""NumPy mass-point reference of the Phase II system: a flexible station (report 4.2.1) carrying the two
driver-mounted flexible arrays (4.2.3) and up to four fixed flexible appendages (4.2.2), all at station nodes.

It extends :class:`stariss_jax.reference.flex_points.FlexPointsReference` (Phase I, rigid station) and, like it, is
independent of the JAX core: it never imports JAX, precomputes no modal integral and writes every body's and
particle's kinematics out explicitly, then sums the inertia forces into Kane's equations. Nothing is linearised:
the node rotations are finite (Rodrigues), the base motion of every driver and appendage is exact.

**Station** (:class:`StationModes`): ``n`` nodes (rigid bodies) at undeformed positions ``q_i`` (from the
reference point O, station axes), masses ``m_i``, inertias ``J_i`` (station axes, undeformed), and ``N_s`` free-free
elastic mode shapes ``Gamma_i = [Gamma'_i; Gamma''_i]`` (6, N_s) per node (translation, small rotation), their
circular frequencies and damping ratios. Node i sits at ``q_i + Gamma'_i eta_s`` and its frame is turned relative
to the station frame X_s by ``R_i = exp(theta_i~)``, ``theta_i = Gamma''_i eta_s``; its inertia in station axes
is ``R_i J_i R_i^T``. The node frame's angular velocity relative to X_s is ``J_l(theta_i) theta_i'`` with the left
Jacobian ``J_l(t) = I + (1 - cos|t|)/|t|^2 t~ + (|t| - sin|t|)/|t|^3 t~^2`` (exact for ``R' = w~ R``); the
velocity-product part of its angular acceleration ``(d/dt J_l) theta'`` is computed by a complex-step directional
derivative (exact to round-off, no truncation). The rigid modes are not in ``Gamma``: the station's rigid motion is
the reference frame's (R0, C0, w0), as in Phase I.

**Drivers** hang on node frames: driver J (2-DOF, the Phase I gimbal of :mod:`.phase1`) is attached at node
``array_nodes[J]``; its hinge is at the undeformed ``h_J`` (``Phase1Data.h``), i.e. at the node-frame offset
``h_J - q_k``; the driver frame is ``R_k C_J(theta_J)`` (driver -> station). The arrays are the mass points of
:class:`.flex_points.FlexPoints` (driver axes, cantilever modes). **Fixed appendages** (:class:`FixedAppendage`)
are mass points in their own frame ``C_F`` (appendage -> node frame) with a base at the undeformed point ``base``.

**Speeds and ordering** (the report's 4.2.4 ordering, also that of :mod:`.phase2_blocks`):
``u = (R0' (3), w0 (3), w_hat_1 (2), w_hat_2 (2), eta_s' (N_s), eta_R1' (N), eta_R2' (N), eta_F1' .. eta_F4')`` with
``R0'`` the station-relative derivative of the reference point's position (station components), ``w0`` the
station frame's rate and ``w_hat_J = (K_G phi_J', psi_J')`` the station-side driver speeds; unknowns ``z = u'``.
The state vector is Phase I's rigid layout, then ``eta_R, eta_R'`` (2N each, as FlexPointsReference), then
``eta_s, eta_s'`` (N_s each), then ``eta_F, eta_F'`` (sum of the appendages' mode counts each).

**Kinematics** (station components; any point at ``p`` from O with station-relative velocity ``v_r`` and
velocity-product relative acceleration ``a_r``): partial velocities ``[I, -(R0 + p)~, V_r]``, acceleration
remainder ``2 w0 x R0' + w0 x (w0 x (R0 + p)) + 2 w0 x v_r + a_r``; any body with relative angular velocity
``W_r u`` and relative angular-acceleration remainder ``al_r``: angular partials ``[0, I, W_r]``, remainder
``al_r + w0 x (W_r u)``. A point fixed in a node frame at offset ``d`` (node axes, rotated: ``e = R_k d``) gets
``V_r = V_r,k - e~ W_r,k``, ``a_r = a_r,k + al_k x e + w_k x (w_k x e)``.

**Generalised forces**: the CMG torque ``T`` (station axes at rest) acts on the frame of ``cmg_node`` (``R_c T``
through that node's angular partials: on ``w0`` and, via ``Gamma''_c``, on the station modes; ``cmg_node=None``
puts it on the station frame as Phase I does). The drive torque ``tau`` is internal between node and driver: it
has generalised force ``G tau`` on the ``w_hat`` rows and **none** on the station modes (the correction of P2's
``G''(-T_i)`` term, see :mod:`.phase2_blocks`). Elastic and damping forces on every modal coordinate are
``-(mu sigma^2 eta + 2 zeta sigma mu eta')`` with the generalised masses ``mu`` computed from the points (1 for
mass-normalised shapes); the arrays' frequencies carry ``FlexPoints.stiffness_scale`` as in Phase I.

Limits: no gravity, no orbit forces (the reference frame is free), controls as :class:`.phase1.Phase1Reference`
(rigid sensing: the sensed attitude is the station frame's). ``Phase1Data.m0, I0, r0`` are used only by those
controls' gains; the station's inertia comes from the nodes.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from stariss_jax.reference.flex_points import N_RIGID_STATE, FlexPoints, FlexPointsReference, _cross, _tilde_n
from stariss_jax.reference.phase1 import MIRROR, Phase1Data, Phase1Reference, driver_C, tilde

__all__ = ["StationModes", "FixedAppendage", "FlexStationReference", "so3_exp", "station_from_rigid", "station_from_modes"]

_I3 = np.eye(3)


@dataclasses.dataclass
class StationModes:
    """Free-free modal data of the station as discrete bodies (4.2.1), SI, station axes, from O.

    Attributes: position (n, 3) [m]; mass (n,) [kg]; inertia (n, 3, 3) [kg m^2]; shapes (n, 6, N_s)
    (translation [m], rotation [rad] per unit modal coordinate; elastic modes only); frequency (N_s,) [rad/s];
    damping (N_s,) [-].
    """

    position: np.ndarray
    mass: np.ndarray
    inertia: np.ndarray
    shapes: np.ndarray
    frequency: np.ndarray
    damping: np.ndarray

    def __post_init__(self):
        self.position = np.asarray(self.position, float).reshape(-1, 3)
        n = self.position.shape[0]
        self.mass = np.asarray(self.mass, float).reshape(n)
        self.inertia = np.asarray(self.inertia, float).reshape(n, 3, 3)
        self.shapes = np.asarray(self.shapes, float)
        if self.shapes.ndim != 3 or self.shapes.shape[:2] != (n, 6):
            raise ValueError(f"StationModes.shapes: expected (n={n}, 6, N_s), got {self.shapes.shape}")
        ns = self.shapes.shape[2]
        self.frequency = np.asarray(self.frequency, float).reshape(ns)
        self.damping = np.asarray(self.damping, float).reshape(ns)

    @property
    def n_modes(self):
        return self.shapes.shape[2]

    def generalized_mass(self):
        """``diag(Gamma^T M Gamma)`` (N_s,) with the node masses and inertias."""
        G1, G2 = self.shapes[:, :3, :], self.shapes[:, 3:, :]
        return np.einsum("i,ian,ian->n", self.mass, G1, G1) + np.einsum("ian,iab,ibn->n", G2, self.inertia, G2)


@dataclasses.dataclass
class FixedAppendage:
    """A fixed flexible appendage (4.2.2) at station node ``node``: base point ``base`` (3,) [m] from O (station
    axes, undeformed), frame ``frame`` (3, 3) appendage -> node axes, mass points ``position`` (n, 3) [m] from the
    base (appendage axes), ``mass`` (n,) [kg], cantilever shapes ``shapes`` (n, 3, N) (appendage axes),
    ``frequency`` (N,) [rad/s], ``damping`` (N,)."""

    node: int
    base: np.ndarray
    frame: np.ndarray
    position: np.ndarray
    mass: np.ndarray
    shapes: np.ndarray
    frequency: np.ndarray
    damping: np.ndarray

    def __post_init__(self):
        self.base = np.asarray(self.base, float).reshape(3)
        self.frame = np.asarray(self.frame, float).reshape(3, 3)
        self.position = np.asarray(self.position, float).reshape(-1, 3)
        self.mass = np.asarray(self.mass, float).reshape(-1)
        self.shapes = np.asarray(self.shapes, float)
        if self.shapes.ndim != 3 or self.shapes.shape[:2] != (self.mass.size, 3):
            raise ValueError(f"FixedAppendage.shapes: expected (n={self.mass.size}, 3, N), got {self.shapes.shape}")
        self.frequency = np.asarray(self.frequency, float).reshape(-1)
        self.damping = np.asarray(self.damping, float).reshape(-1)

    @property
    def n_modes(self):
        return self.shapes.shape[2]


def station_from_rigid(m0, I0, r0, n_modes=0):
    """A one-node station equal to Phase I's rigid body (mass ``m0``, inertia ``I0`` about its CG ``r0``)."""
    return StationModes(position=np.asarray(r0, float)[None], mass=[float(m0)], inertia=np.asarray(I0, float)[None],
                        shapes=np.zeros((1, 6, n_modes)), frequency=np.ones(n_modes), damping=np.zeros(n_modes))


def station_from_modes(modes, n_modes=None, damping=0.0, origin=np.zeros(3), frame=np.eye(3), rigid_rtol=1e-6,
                       ortho_tol=1e-8):
    """:class:`StationModes` from free-free modal data in the form of ``stariss-jax modes``' ``modes.npz``
    (:func:`stariss_jax.structures.export.write_modes`; a path or a mapping with ``node_xyz`` (n, 3) [m],
    ``node_mass`` (n,) [kg], ``node_inertia`` (n, 3, 3) [kg m^2], ``shapes`` (n, 6, N), ``omega`` (N,) [rad/s]).

    The rigid modes (``omega < rigid_rtol * max(omega)``; there must be six) are removed and the lowest ``n_modes``
    elastic ones kept. Positions are taken from ``origin`` (structure axes) and every vector is turned into station
    axes by ``frame`` (3, 3) = C_sx (structure -> station). The kept modes are checked mass-orthogonal to the six
    rigid motions about O (report 4.2.5.1): ``|Gamma_k^T M r_j| <= ortho_tol * sqrt(r_j^T M r_j)`` for each unit
    rigid motion ``r_j`` (mass-normalised shapes have ``Gamma_k^T M Gamma_k = 1``).

    Raises:
        ValueError: a missing key, not exactly six rigid modes, more modes asked than there are, or a mode that is
        not orthogonal to the rigid motions (naming the offending field).
    """
    if isinstance(modes, (str, bytes)) or hasattr(modes, "__fspath__"):
        with np.load(modes) as z:
            modes = {k: z[k] for k in z.files}
    for k in ("node_xyz", "node_mass", "node_inertia", "shapes", "omega"):
        if k not in modes:
            raise ValueError(f"modal data: missing field {k!r}")
    C = np.asarray(frame, float)
    X = (np.asarray(modes["node_xyz"], float) - np.asarray(origin, float)) @ C.T
    m = np.asarray(modes["node_mass"], float)
    J = C @ np.asarray(modes["node_inertia"], float) @ C.T
    sh = np.asarray(modes["shapes"], float)
    sh = np.concatenate([np.einsum("ab,ibn->ian", C, sh[:, :3]), np.einsum("ab,ibn->ian", C, sh[:, 3:])], axis=1)
    w = np.asarray(modes["omega"], float)
    rigid = w < rigid_rtol * w.max()
    if rigid.sum() != 6:
        raise ValueError(f"modal data 'omega': expected six rigid (zero-frequency) modes of a free-free station, "
                         f"found {int(rigid.sum())}")
    el = np.flatnonzero(~rigid)
    if n_modes is not None:
        if n_modes > el.size:
            raise ValueError(f"n_modes = {n_modes}: the modal data have only {el.size} elastic modes")
        el = el[:n_modes]
    st = StationModes(X, m, J, sh[:, :, el], w[el], np.broadcast_to(np.asarray(damping, float), el.shape))
    G1, G2 = st.shapes[:, :3, :], st.shapes[:, 3:, :]
    for j in range(6):
        e = np.zeros(3)
        e[j % 3] = 1.0
        r_t = np.broadcast_to(e, X.shape) if j < 3 else np.cross(e, X)
        r_r = np.zeros(3) if j < 3 else e
        g = np.einsum("i,ia,ian->n", m, r_t, G1) + np.einsum("a,iab,ibn->n", r_r, J, G2)
        norm = np.sqrt(np.sum(m * np.sum(r_t * r_t, axis=1)) + np.einsum("a,iab,b->", r_r, J, r_r))
        bad = np.flatnonzero(np.abs(g) > ortho_tol * norm)
        if bad.size:
            raise ValueError(f"modal data 'shapes': elastic mode {int(el[bad[0]])} is not mass-orthogonal to the rigid "
                             f"motion {j} (|Gamma^T M r| = {abs(g[bad[0]]):.3g}, tolerance {ortho_tol * norm:.3g})")
    return st


def so3_exp(theta):
    """``(R, J_l)`` of the rotation vector ``theta`` (3,), real or complex (complex-step safe): ``R = exp(theta~)``
    and the left Jacobian ``J_l`` with ``d/dt exp(theta~) = (J_l theta')~ exp(theta~)``."""
    theta = np.asarray(theta)
    s = theta @ theta
    if abs(s) < 1e-4:  # Taylor series in s = |theta|^2 (error < s^4 / 1e6, i.e. below round-off here)
        sinc = 1.0 - s / 6.0 + s * s / 120.0 - s**3 / 5040.0
        a = 0.5 - s / 24.0 + s * s / 720.0 - s**3 / 40320.0
        b = 1.0 / 6.0 - s / 120.0 + s * s / 5040.0 - s**3 / 362880.0
    else:
        t = np.sqrt(s)
        sinc = np.sin(t) / t
        a = (1.0 - np.cos(t)) / s
        b = (t - np.sin(t)) / (s * t)
    T = tilde(theta)
    T2 = T @ T
    return _I3 + sinc * T + a * T2, _I3 + a * T + b * T2


def _jl_rate(theta, theta_dot, h=1e-30):
    """``(d/dt J_l(theta)) theta_dot`` by a complex-step directional derivative (exact to round-off)."""
    Jc = so3_exp(theta + 1j * h * theta_dot)[1]
    return (Jc.imag / h) @ theta_dot


class FlexStationReference(FlexPointsReference):
    """Phase II mass-point reference (module docstring). ``array_nodes`` (2,) station-node index of each driver;
    ``fixed`` up to four :class:`FixedAppendage`; ``cmg_node`` the node the CMG torque acts on (None: station
    frame)."""

    def __init__(self, data: Phase1Data, points: FlexPoints, station: StationModes, array_nodes, fixed=(),
                 cmg_node=None):
        super().__init__(data, points)
        self.st = station
        self.Ns = station.n_modes
        self.array_nodes = [int(k) for k in array_nodes]
        if len(self.array_nodes) != 2:
            raise ValueError(f"array_nodes: expected 2 node indices, got {array_nodes!r}")
        n = station.position.shape[0]
        for k in self.array_nodes + ([cmg_node] if cmg_node is not None else []) + [f.node for f in fixed]:
            if not 0 <= k < n:
                raise ValueError(f"node index {k} out of range (station has {n} nodes)")
        if len(fixed) > 4:
            raise ValueError(f"fixed: at most four fixed appendages (report 4.2), got {len(fixed)}")
        self.fixed = list(fixed)
        self.cmg_node = cmg_node
        self.nF = [f.n_modes for f in self.fixed]
        self.NF = int(sum(self.nF))
        self.mu_s = station.generalized_mass()
        self.mu_F = [np.einsum("k,kai,kai->i", f.mass, f.shapes, f.shapes) for f in self.fixed]
        # column slices of z: (10 rigid, eta_s, eta_R1, eta_R2, eta_F...)
        self.nz = 10 + self.Ns + 2 * self.N + self.NF
        self.s_cols = slice(10, 10 + self.Ns)
        self.R_cols = [slice(10 + self.Ns + J * self.N, 10 + self.Ns + (J + 1) * self.N) for J in range(2)]
        o = 10 + self.Ns + 2 * self.N
        self.F_cols = []
        for nf in self.nF:
            self.F_cols.append(slice(o, o + nf))
            o += nf

    # ------------------------------------------------------------------ state layout
    def unpack(self, y):
        s = FlexPointsReference.unpack(self, y)
        o = N_RIGID_STATE + 4 * self.N
        Ns, NF = self.Ns, self.NF
        s["eta_s"] = y[o:o + Ns]
        s["etad_s"] = y[o + Ns:o + 2 * Ns]
        s["eta_F"] = y[o + 2 * Ns:o + 2 * Ns + NF]
        s["etad_F"] = y[o + 2 * Ns + NF:o + 2 * Ns + 2 * NF]
        return s

    def pack(self, s):
        if "eta" not in s:
            return Phase1Reference.pack(s)
        z = lambda k, n: s.get(k, np.zeros(n))  # noqa: E731
        return np.concatenate([FlexPointsReference.pack(self, s), z("eta_s", self.Ns), z("etad_s", self.Ns),
                               z("eta_F", self.NF), z("etad_F", self.NF)])

    def initial(self, attitude, rate_offset, driver_angles, driver_rates, start_on_sun, eta=None, etad=None,
                eta_s=None, etad_s=None, eta_F=None, etad_F=None):
        y = FlexPointsReference.initial(self, attitude, rate_offset, driver_angles, driver_rates, start_on_sun, eta,
                                        etad)
        f = lambda v, n: np.zeros(n) if v is None else np.asarray(v, float).reshape(n)  # noqa: E731
        return np.concatenate([y, f(eta_s, self.Ns), f(etad_s, self.Ns), f(eta_F, self.NF), f(etad_F, self.NF)])

    def speeds(self, s):
        """The generalised speeds ``u`` (nz,) of state ``s`` in the report's ordering."""
        return np.concatenate([s["R0d"], s["w0"], s["what"].reshape(-1), s["etad_s"], s["etad"].reshape(-1),
                               s["etad_F"]])

    # ------------------------------------------------------------------ kinematics
    def _node(self, k, s):
        """Node ``k``'s frame: position, rotation, relative partials and velocity-product remainders."""
        st, nz = self.st, self.nz
        G1, G2 = st.shapes[k, :3, :], st.shapes[k, 3:, :]
        th, thd = G2 @ s["eta_s"], G2 @ s["etad_s"]
        R, Jl = so3_exp(th)
        Vr = np.zeros((3, nz))
        Wr = np.zeros((3, nz))
        Vr[:, self.s_cols] = G1
        Wr[:, self.s_cols] = Jl @ G2
        al = _jl_rate(th, thd) if self.Ns else np.zeros(3)
        return dict(p=st.position[k] + G1 @ s["eta_s"], R=R, Vr=Vr, Wr=Wr, v=G1 @ s["etad_s"], om=Jl @ thd,
                    ar=np.zeros(3), al=al)

    @staticmethod
    def _offset(nd, d):
        """The point at node-frame offset ``d`` (undeformed station axes) of node frame ``nd``."""
        e = nd["R"] @ d
        return dict(p=nd["p"] + e, Vr=nd["Vr"] - tilde(e) @ nd["Wr"], v=nd["v"] + _cross(nd["om"], e),
                    ar=nd["ar"] + _cross(nd["al"], e) + _cross(nd["om"], _cross(nd["om"], e)))

    def _absolute(self, s, p, Vr, v, ar):
        """Translational partials (.., 3, nz) and acceleration remainders of points (module docstring)."""
        R0, R0d, w0 = s["R0"], s["R0d"], s["w0"]
        V = np.array(Vr, copy=True)
        V[..., 0:3] += _I3
        V[..., 3:6] += -_tilde_n(R0 + p) if np.ndim(p) > 1 else -tilde(R0 + p)
        a = 2 * _cross(w0, R0d) + _cross(w0, _cross(w0, R0 + p)) + 2 * _cross(w0, v) + ar
        return V, a

    def _rigid(self, s, m, I, p, Vr, v, ar, Wr, om, al):
        w0 = s["w0"]
        V, a = self._absolute(s, p, Vr, v, ar)
        W = np.array(Wr, copy=True)
        W[:, 3:6] += _I3
        return dict(kind="rigid", m=m, p=p, V=V, a=a, I=I, W=W, al=al + _cross(w0, om), Om=w0 + om)

    def _points(self, s, hp, RC, Wr, om, al, pos, Phi, eta, etad, cols, m, **extra):
        """Mass points fixed, up to their modal deformation, in a frame ``RC`` (-> station) turning at the relative
        rate ``om`` about the base point ``hp``."""
        ek = (pos + Phi @ eta) @ RC.T
        vdef = (Phi @ etad) @ RC.T
        Vr = hp["Vr"][None] - _tilde_n(ek) @ Wr
        Vr[:, :, cols] += np.einsum("ab,kbi->kai", RC, Phi)
        v = hp["v"] + _cross(om, ek) + vdef
        ar = hp["ar"] + _cross(al, ek) + _cross(om, _cross(om, ek)) + 2.0 * _cross(om, vdef)
        p = hp["p"] + ek
        V, a = self._absolute(s, p, Vr, v, ar)
        return dict(kind="points", m=m, p=p, V=V, a=a, C=RC, rho=pos + Phi @ eta, **extra)

    def _bodies(self, s):
        d, pts, st = self.d, self.pts, self.st
        out = []
        nodes = [self._node(k, s) for k in range(st.position.shape[0])]
        for k, nd in enumerate(nodes):
            out.append(self._rigid(s, st.mass[k], nd["R"] @ st.inertia[k] @ nd["R"].T, nd["p"], nd["Vr"], nd["v"],
                                   nd["ar"], nd["Wr"], nd["om"], nd["al"]))
        for J in range(2):
            k = self.array_nodes[J]
            nd = nodes[k]
            Rk = nd["R"]
            hp = self._offset(nd, d.h[J] - st.position[k])
            C = driver_C(s["theta"][J], J)
            KG = d.KG[J]
            G = np.diag([1.0 / KG, 1.0])
            row1 = C.T @ np.array([1.0, 0.0, 0.0])
            row2 = MIRROR[J] @ np.array([0.0, 0.0, 1.0])
            P = C @ np.stack([row1, row2]).T @ G  # node axes
            wh = s["what"][J]
            wd = Rk @ (P @ wh)
            vane = C @ row2
            cols = slice(6 + 2 * J, 8 + 2 * J)
            Wr = np.array(nd["Wr"], copy=True)
            Wr[:, cols] += Rk @ P
            om = nd["om"] + wd
            al = nd["al"] + _cross(nd["om"], wd) + Rk @ ((wh[0] / KG) * wh[1] * _cross(np.array([1.0, 0, 0]), vane))
            RC = Rk @ C
            e = RC @ d.r_d[J]
            out.append(self._rigid(s, d.m_d[J], RC @ d.I_d[J] @ RC.T, hp["p"] + e, hp["Vr"] - tilde(e) @ Wr,
                                   hp["v"] + _cross(om, e), hp["ar"] + _cross(al, e) + _cross(om, _cross(om, e)),
                                   Wr, om, al))
            out.append(self._points(s, hp, RC, Wr, om, al, d.r_d[J] + d.l[J] + pts.position[J], pts.shapes[J],
                                    s["eta"][J], s["etad"][J], self.R_cols[J], pts.mass[J], J=J,
                                    rho_root=pts.position[J] + pts.shapes[J] @ s["eta"][J]))
        for f, (F, cols) in enumerate(zip(self.fixed, self.F_cols)):
            nd = nodes[F.node]
            hp = self._offset(nd, F.base - st.position[F.node])
            o = cols.start - self.F_cols[0].start
            eta, etad = s["eta_F"][o:o + F.n_modes], s["etad_F"][o:o + F.n_modes]
            out.append(self._points(s, hp, nd["R"] @ F.frame, nd["Wr"], nd["om"], nd["al"], F.position, F.shapes,
                                    eta, etad, cols, F.mass, F=f))
        return out, nodes

    def _elastic_all(self, s):
        Q = np.zeros(self.nz)
        st = self.st
        Q[self.s_cols] = -(self.mu_s * st.frequency**2 * s["eta_s"] + 2 * st.damping * st.frequency * self.mu_s
                           * s["etad_s"])
        QR = self._elastic(s)
        for J in range(2):
            Q[self.R_cols[J]] = QR[J]
        for f, (F, cols) in enumerate(zip(self.fixed, self.F_cols)):
            o = cols.start - self.F_cols[0].start
            eta, etad = s["eta_F"][o:o + F.n_modes], s["etad_F"][o:o + F.n_modes]
            Q[cols] = -(self.mu_F[f] * F.frequency**2 * eta + 2 * F.damping * F.frequency * self.mu_F[f] * etad)
        return Q

    def mass_and_forces(self, s, T_cmg, tau, external=()):
        """Kane's ``(M (nz, nz), rhs = Q - f (nz,), bodies, nodes)`` at state ``s`` (unlocked form).

        ``external`` = ((node, offset (3,), force (3,), torque (3,)), ...): loads fixed in a node frame (e.g. an RCS
        jet) at the node-frame offset from the node, components in the node frame (station axes when undeformed).
        """
        nz = self.nz
        bodies, nodes = self._bodies(s)
        M = np.zeros((nz, nz))
        f = np.zeros(nz)
        for bd in bodies:
            if bd["kind"] == "rigid":
                M += bd["m"] * bd["V"].T @ bd["V"] + bd["W"].T @ bd["I"] @ bd["W"]
                f += bd["m"] * bd["V"].T @ bd["a"] + bd["W"].T @ (bd["I"] @ bd["al"] + _cross(bd["Om"], bd["I"] @ bd["Om"]))
            else:
                Vm = (bd["V"] * bd["m"][:, None, None]).reshape(-1, nz)
                M += Vm.T @ bd["V"].reshape(-1, nz)
                f += Vm.T @ bd["a"].reshape(-1)
        Q = self._elastic_all(s)
        if self.cmg_node is None:
            Q[3:6] += T_cmg
        else:
            nd = nodes[self.cmg_node]
            W = np.array(nd["Wr"], copy=True)
            W[:, 3:6] += _I3
            Q += W.T @ (nd["R"] @ T_cmg)
        for J in range(2):
            Q[6 + 2 * J] += tau[J, 0] / self.d.KG[J]
            Q[7 + 2 * J] += tau[J, 1]
        for node, off, F, T in external:
            nd = nodes[node]
            pt = self._offset(nd, np.asarray(off, float))
            V, _ = self._absolute(s, pt["p"], pt["Vr"], pt["v"], pt["ar"])
            W = np.array(nd["Wr"], copy=True)
            W[:, 3:6] += _I3
            Q += V.T @ (nd["R"] @ np.asarray(F, float)) + W.T @ (nd["R"] @ np.asarray(T, float))
        return M, Q - f, bodies, nodes

    def kane(self, s, T_cmg, tau):
        """Solve Kane's equations: ``(z (nz,), lambda (2, 2) constraint torques, bodies)``."""
        M, rhs, bodies, _ = self.mass_and_forces(s, T_cmg, tau)
        z, lam = self.solve_locked(M, rhs)
        return z, lam, bodies

    def rhs(self, t, y):
        s = self.unpack(y)
        c = self.controls(t, s)
        z, _, _ = self.kane(s, c["T"], c["tau"])
        N = self.N
        what_d = np.where(self.locked.reshape(2, 2), 0.0, z[6:10].reshape(2, 2))
        theta_d = np.stack([s["what"][:, 0] / self.d.KG, s["what"][:, 1]], axis=1)
        etad_R = np.concatenate([z[c_] for c_ in self.R_cols]).reshape(2, N)
        etad_F = np.concatenate([z[c_] for c_ in self.F_cols]) if self.fixed else np.zeros(0)
        ds = dict(R0=s["R0d"], R0d=z[0:3], C0=s["C0"] @ tilde(s["w0"]), w0=z[3:6], theta=theta_d, what=what_d,
                  acs=c["acs_dot"], oe=c["oe_d"], orr=c["or_d"], ot=c["ot_d"], eta=s["etad"], etad=etad_R,
                  eta_s=s["etad_s"], etad_s=z[self.s_cols], eta_F=s["etad_F"], etad_F=etad_F)
        return self.pack(ds)

    def outputs(self, t, y):
        """Diagnostics: ``z``; root loads of the arrays (driver axes, about the root) and of the fixed appendages
        (appendage axes, about the base) — the force and moment the base exerts on the appendage's points, i.e.
        the rates of change of their momenta; kinetic + elastic energy; angular momentum about the system CG
        (ECI); linear momentum (ECI)."""
        s = self.unpack(y)
        c = self.controls(t, s)
        z, lam, bodies = self.kane(s, c["T"], c["tau"])
        u = self.speeds(s)
        root_F, root_M = np.zeros((2, 3)), np.zeros((2, 3))
        fixed_F, fixed_M = np.zeros((len(self.fixed), 3)), np.zeros((len(self.fixed), 3))
        E, rows, spin = 0.0, [], np.zeros(3)
        for bd in bodies:
            if bd["kind"] == "rigid":
                v = bd["V"] @ u
                Om = bd["W"] @ u
                rows.append((bd["m"], bd["p"], v))
                spin += bd["I"] @ Om
                E += 0.5 * bd["m"] * v @ v + 0.5 * Om @ bd["I"] @ Om
                continue
            m = bd["m"]
            a_k = (np.einsum("kai,i->ka", bd["V"], z) + bd["a"]) @ bd["C"]  # own axes
            v = np.einsum("kai,i->ka", bd["V"], u)
            rows.extend(zip(m, bd["p"], v))
            E += 0.5 * np.sum(m * np.sum(v * v, axis=1))
            if "J" in bd:
                root_F[bd["J"]] = m @ a_k
                root_M[bd["J"]] = m @ _cross(bd["rho_root"], a_k)
            else:
                fixed_F[bd["F"]] = m @ a_k
                fixed_M[bd["F"]] = m @ _cross(bd["rho"], a_k)
        mt = sum(r[0] for r in rows)
        pc = sum(r[0] * r[1] for r in rows) / mt
        vc = sum(r[0] * r[2] for r in rows) / mt
        H = spin.copy()
        for m, p, v in rows:
            H += m * _cross(p - pc, v - vc)
        E += 0.5 * self.pts.stiffness_scale * sum(np.sum(self.mu[J] * self.pts.frequency[J] ** 2 * s["eta"][J] ** 2)
                                                  for J in range(2))
        E += 0.5 * np.sum(self.mu_s * self.st.frequency**2 * s["eta_s"] ** 2)
        for f, (F, cols) in enumerate(zip(self.fixed, self.F_cols)):
            o = cols.start - self.F_cols[0].start
            E += 0.5 * np.sum(self.mu_F[f] * F.frequency**2 * s["eta_F"][o:o + F.n_modes] ** 2)
        return dict(z=z, root_force=root_F, root_moment=root_M, fixed_root_force=fixed_F, fixed_root_moment=fixed_M,
                    constraint_torque=lam, energy=E, angular_momentum=s["C0"] @ H, linear_momentum=s["C0"] @ (mt * vc),
                    control_torque=c["T"], drive_torque=c["tau"])
