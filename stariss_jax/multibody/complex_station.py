"""The report's complex-mode form of a flexible station spinning about a body axis (NASA CR-112145 4.3.1, 4.3.5).

Second formulation of issue 12 (the default is the hybrid-coordinate model of ``sim/phase3.py``). It is the
*linear perturbation model about steady spin* written the way the report wrote it: first-order equations in the real
modal coordinates of the complex modes of each component, coupled through the component accelerations
(``C X' + K X = P``, 4.3.5 Eq 45 with ``M = 0``). docs/phase3-complex.md has the derivation, the report's printed
errors and what is verified.

Geometry and coordinates (station frame ``S``, spinning at ``Omega n`` about an axis through the station
reference point ``O``; SI units)
----------------------------------------------------------------------------------------------------------------
- Station: ``n`` node bodies (mass ``m_k`` at ``x_k`` from ``O``, inertia ``J_k``), free-free elastic modes
  ``Gamma'_k`` (translation, (3, N_S)) and ``Gamma''_k`` (rotation, (3, N_S)) -- the data of
  :class:`~stariss_jax.multibody.modal_station.StationModesParams` (normalised here to unit generalised mass).
- Appendage ``i`` (4.3.3): mass points ``m_j`` at ``rho_j`` from its root (appendage frame ``F``, ``C_F``: F -> S),
  cantilever modes ``Phi_j`` ((3, N_F), frame F), root at station node ``a`` (its base translates with
  ``Gamma'_a eta_S`` and turns with ``Gamma''_a eta_S``).
- Generalised coordinates of the second-order model, ``q = (r, theta, eta_S, eta_F1, ...)``: ``r`` and ``theta``
  (3 + 3, only with ``rigid=True``) are the small rigid translation and rotation of the station frame relative to
  the nominally spinning frame (the linearised Newton-Euler equations of 4.3.2 Eqs 23-25 of the station plus the
  appendages' rigid mass), ``eta_S`` the station's and ``eta_F`` the appendages' modal coordinates.
  A station point moves by ``u_k = r - x~_k theta + Gamma'_k eta_S`` (rotation ``theta + Gamma''_k eta_S``), an
  appendage point by ``r - x~ theta + (Gamma'_a - (C_F rho_j)~ Gamma''_a) eta_S + C_F Phi_j eta_F``.

Second-order model (the "full" model; :func:`second_order_model`)
----------------------------------------------------------------
``M q'' + (G + C) q' + K q = f`` with, summed over mass points with ``W = Omega n~`` (report 4.3.1 Eq 2 and 4.3.3
Eq 30; the node matrices of :func:`stariss_jax.structures.gyroscopic.spin_matrices`):
``M = sum m T^T T + sum R^T J R``; ``G = sum T^T 2 m W T + sum R^T (J W + W J - (J w)~) R`` (skew);
``K = K_e + sum T^T m W W T + Omega^2 B_1 [+ K_J + K_pre]``, ``K_e = diag(0, w_S^2, w_F^2)``,
``B_1`` the modal geometric stiffness of the spin pre-load per ``Omega^2`` (input; 0 = the report's convention,
line 4714); ``C = diag(0, 2 zeta w)``. Without ``K_J + K_pre`` (``centrifugal="report"``) and with every mode of
every component this is the component-mode synthesis of the linear spinning FE model of the assembled structure
(exact for lumped masses).

Centrifugal stiffness: ``centrifugal="exact"`` (default) or ``"report"`` (session 8)
-----------------------------------------------------------------------------------
- ``"exact"`` adds ``K_J`` (the centrifugal terms ``sym(W J W - (J n)~ W)`` of the station node inertias,
  ``rotational_centrifugal``) and ``K_pre`` (:func:`preload_stiffness`: the steady centrifugal load through the
  second-order kinematics, ``preload``). The model is then the linearisation of the exact kinematics of the
  hybrid-coordinate model (``sim/phase3.py``) about the undeformed steady spin, and its rigid rows are Euler's
  equations. ``"report"`` is the report's point-mass convention (Tables A-11/12, the FE free-spin analysis
  :func:`.gyroscopic.free_spin_frequencies`, the NumPy twin ``reference/phase3_complex.py``): neither term.
- Evidence (docs/phase3-complex.md "Default convention (session 8)"). A rigid spinner about its major axis
  (tests/test_phase3_prestress.py): ``"exact"`` gives Euler's nutation root to 1e-15 and no real parts;
  ``"report"`` makes the torque-free major-axis spin unstable (nutation pair at Re = +-0.3 rad/s at
  Omega = 0.7 rad/s, the spin angle a real pair +-Omega) and 54 % off in frequency; with node inertias the
  pre-load alone is 7e-4 off and the node-inertia terms alone 11 % off and unstable. Against the hybrid
  model (``phase3-hybrid-complex``, all modes, half a spin period): station rate 8e-10 / 3.6 (exact / report),
  1.4e-2 (pre-load only), 3.6 (node-inertia terms only).
- The booleans ``rotational_centrifugal`` and ``preload`` (``None``: from ``centrifugal``) override one term each.
  The geometric stiffness ``B_1`` of the elastic pre-stress is input data in both conventions (0 by default).

Complex-mode form (:func:`complex_model`)
-----------------------------------------
Each flexible component ``b`` (station, each appendage) has its complex modes of its *own* spinning system
``(I, G_b0, K_b0)`` at the nominal spin ``Omega_0`` (report Eqs 3-13, 31-33; :func:`.complex_modes.real_modal_form`:
``(q_b, q_b') = W_b z_b``, ``W_b^T E_b W_b = I``, ``V_b = W_bv^T``), truncated to ``N_b`` modes at a cluster
boundary (:func:`.complex_modes.cluster_safe_count`). Exactly (for any state),
``z_b' = L_b z_b + V_b (q_b'' + G_b0 q_b' + K_b0 q_b)``; substituting the rows ``b`` of the full equations gives

    z_b' + V_b (M_b. - E_b) q'' = L_b z_b - V_b [(D_b. - G_b0 E_b) q' + (K_b. - K_b0 E_b) q] + V_b f_b,

with ``q = P_q X``, ``q' = P_v X``, ``q'' = P_v X'`` (station acceleration ``W_Sv Z_S'``: Eq 34 / 4.3.4's "W_S Z_S'"
is exact here, not an approximation). ``M_b. - E_b`` holds the couplings (the appendage mass on the station rows:
the report's ``C22 - I``, ``C23``, ``C21``; the station base motion on the appendage rows: ``C32``, ``C31``),
``K_b. - K_b0 E_b`` and ``D_b. - G_b0 E_b`` are zero at ``Omega = Omega_0`` except for the couplings, and for
``Omega != Omega_0`` they are the spin-variation terms of Eq (10a) as corrected in the design notes,
``-V [0; dOmega (G' u' + B' u)]``: ``variation="exact"`` uses ``G(Omega)``, ``K(Omega)`` (exact for any offset),
``"report"`` the first-order Taylor terms ``G_1 dOmega`` and ``2 Omega_0 K_2 dOmega`` of (10a). Damping:
``damping="modal"`` puts Eq (11)'s ``-2 zeta |L|`` on the ``Z2`` rows of ``L_b``; ``"physical"`` keeps
``C = diag(2 zeta w)`` in ``D`` (projected: exact with all modes, used for the convergence checks).
The rigid rows are the full ``M_r. q'' + D_r. q' + K_r. q = f_r`` (4.3.5 Eq 46), and ``r' = v``, ``theta' = w``.
State ``X = (r, theta, v, w, Z_S, Z_F1, ...)`` (rigid part only with ``rigid=True``; ``rigid=False`` locks the
station frame to the steady spin, the "constant spin" model of the convergence checks).

All functions are pure and differentiable in every leaf, in particular in the spin rate and the nominal spin (the
complex modes go through :func:`.modal.eigh_safe`, safe at clusters); the mode counts are static. ``vmap`` over the
spin rate works (tests).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.frames.rotations import skew
from stariss_jax.integrate.rk4 import rk4_solve
from stariss_jax.structures import complex_modes as cm

__all__ = [
    "StationModal", "AppendageModal", "ComplexStationParams", "SecondOrderModel", "ComplexModel",
    "station_modal", "appendage_modal", "second_order_model", "complex_model", "component_frequencies",
    "truncate_form", "component_forms", "derivative", "simulate", "linear_frequencies", "first_order_full",
    "node_force", "point_displacement", "preload_stiffness", "centrifugal_terms", "CENTRIFUGAL",
    "modal_data_from_structures",
]


class StationModal(eqx.Module):
    """Free-free station modal data (station frame, about ``O``), unit generalised masses.

    Attributes:
        node_position (n, 3) [m]; node_mass (n,) [kg]; node_inertia (n, 3, 3) [kg m^2];
        shapes (n, 6, N) [m or rad per unit]; frequency (N,) [rad/s]; damping (N,) [-];
        geometric (N, N): modal geometric stiffness of the spin pre-load per ``Omega^2`` [-] (0: the report).
    """

    node_position: jax.Array
    node_mass: jax.Array
    node_inertia: jax.Array
    shapes: jax.Array
    frequency: jax.Array
    damping: jax.Array
    geometric: jax.Array


class AppendageModal(eqx.Module):
    """Cantilever modal data of a fixed appendage (mass points, 4.3.3), unit generalised masses.

    Attributes:
        position (p, 3) [m] from the root, appendage frame; mass (p,) [kg]; shapes (p, 3, N) [m per unit],
        appendage frame; frequency (N,) [rad/s]; damping (N,) [-]; frame (3, 3) ``C_F`` (appendage -> station);
        geometric (N, N) per ``Omega^2`` [-]; node: station node index of the root (static).
    """

    position: jax.Array
    mass: jax.Array
    shapes: jax.Array
    frequency: jax.Array
    damping: jax.Array
    frame: jax.Array
    geometric: jax.Array
    node: int = eqx.field(static=True)


class ComplexStationParams(eqx.Module):
    """Station + appendages + spin axis (unit vector, station frame) + nominal spin ``Omega_0`` [rad/s] at which
    the complex modes are computed."""

    station: StationModal
    appendages: tuple
    axis: jax.Array
    nominal_spin: jax.Array


def station_modal(node_position, node_mass, node_inertia, shapes, frequency, damping=0.0, geometric=None):
    """:class:`StationModal` from arrays (or ``StationModesParams`` fields); the shapes are scaled to unit
    generalised mass ``sum m G'^T G' + G''^T J G''`` (any input normalisation)."""
    x, m, J, S = (jnp.asarray(a, dtype=float) for a in (node_position, node_mass, node_inertia, shapes))
    w = jnp.asarray(frequency, dtype=float)
    mu = jnp.einsum("k,kan,kan->n", m, S[:, :3], S[:, :3]) + jnp.einsum("kan,kab,kbn->n", S[:, 3:], J, S[:, 3:])
    S = S / jnp.sqrt(mu)[None, None, :]
    N = w.shape[0]
    B = jnp.zeros((N, N)) if geometric is None else jnp.asarray(geometric, dtype=float)
    return StationModal(x, m, J, S, w, jnp.broadcast_to(jnp.asarray(damping, dtype=float), (N,)), B)


def appendage_modal(position, mass, shapes, frequency, node: int, frame=None, damping=0.0, geometric=None):
    """:class:`AppendageModal` from arrays; shapes scaled to unit generalised mass ``sum m Phi^T Phi``."""
    r, m, S = (jnp.asarray(a, dtype=float) for a in (position, mass, shapes))
    w = jnp.asarray(frequency, dtype=float)
    mu = jnp.einsum("j,jan,jan->n", m, S, S)
    S = S / jnp.sqrt(mu)[None, None, :]
    N = w.shape[0]
    C = jnp.eye(3) if frame is None else jnp.asarray(frame, dtype=float)
    B = jnp.zeros((N, N)) if geometric is None else jnp.asarray(geometric, dtype=float)
    return AppendageModal(r, m, S, w, jnp.broadcast_to(jnp.asarray(damping, dtype=float), (N,)), C, B, int(node))


# ------------------------------------------------------------------------------------------ second-order model
class SecondOrderModel(eqx.Module):
    """``M q'' + (G + C) q' + K q = f`` at one spin rate, with its spin-rate parts (``G = Omega G1``,
    ``K = K0 + Omega^2 K2``). ``sizes``: static block sizes ``(n_rigid, N_S, N_F1, ...)``."""

    M: jax.Array
    G1: jax.Array
    K0: jax.Array
    K2: jax.Array
    C: jax.Array
    spin: jax.Array
    sizes: tuple = eqx.field(static=True)

    @property
    def G(self):
        return self.spin * self.G1

    @property
    def K(self):
        return self.K0 + self.spin**2 * self.K2

    def at(self, spin):
        return eqx.tree_at(lambda m: m.spin, self, jnp.asarray(spin, dtype=float))

    def slices(self):
        out, i = [], 0
        for s in self.sizes:
            out.append(slice(i, i + s))
            i += s
        return out


def _point_maps(p: ComplexStationParams, rigid: bool):
    """Translation maps of every mass point (P, 3, n_q), their masses (P,), and the rotation maps (n, 3, n_q) of
    the station nodes (for their inertias)."""
    st = p.station
    n, N_S = st.node_position.shape[0], st.shapes.shape[2]
    nA = [a.shapes.shape[2] for a in p.appendages]
    n_q = (6 if rigid else 0) + N_S + sum(nA)
    o_s = 6 if rigid else 0

    def rig(x):  # (P, 3) -> (P, 3, 6): u = r - x~ theta
        P = x.shape[0]
        return jnp.concatenate([jnp.broadcast_to(jnp.eye(3), (P, 3, 3)), -jax.vmap(skew)(x)], axis=2)

    T = jnp.zeros((n, 3, n_q)).at[:, :, o_s:o_s + N_S].set(st.shapes[:, :3])
    R = jnp.zeros((n, 3, n_q)).at[:, :, o_s:o_s + N_S].set(st.shapes[:, 3:])
    if rigid:
        T = T.at[:, :, :6].set(rig(st.node_position))
        R = R.at[:, :, 3:6].set(jnp.broadcast_to(jnp.eye(3), (n, 3, 3)))
    Ts, ms = [T], [st.node_mass]
    o = o_s + N_S
    for a, Na in zip(p.appendages, nA):
        c = a.position @ a.frame.T  # (p, 3) root -> point, station frame
        x = st.node_position[a.node][None, :] + c
        Ta = jnp.zeros((c.shape[0], 3, n_q))
        base = st.shapes[a.node, :3][None] - jnp.einsum("pab,bn->pan", jax.vmap(skew)(c), st.shapes[a.node, 3:])
        Ta = Ta.at[:, :, o_s:o_s + N_S].set(base)
        Ta = Ta.at[:, :, o:o + Na].set(jnp.einsum("ab,pbn->pan", a.frame, a.shapes))
        if rigid:
            Ta = Ta.at[:, :, :6].set(rig(x))
        Ts.append(Ta)
        ms.append(a.mass)
        o += Na
    sizes = ((6,) if rigid else ()) + (N_S,) + tuple(nA)
    return jnp.concatenate(Ts), jnp.concatenate(ms), R, sizes


#: Values of the ``centrifugal`` switch: which centrifugal stiffness terms the model carries
CENTRIFUGAL = {"exact": (True, True), "report": (False, False)}


def centrifugal_terms(centrifugal: str = "exact", rotational_centrifugal: bool | None = None,
                      preload: bool | None = None) -> tuple[bool, bool]:
    """``(rotational_centrifugal, preload)`` of the ``centrifugal`` switch (``"exact"``: both, ``"report"``:
    neither; module docstring), each overridden by an explicit boolean (host-side, static)."""
    if centrifugal not in CENTRIFUGAL:
        raise ValueError(f"centrifugal = {centrifugal!r}: one of {tuple(CENTRIFUGAL)}")
    rc, pre = CENTRIFUGAL[centrifugal]
    return (rc if rotational_centrifugal is None else bool(rotational_centrifugal),
            pre if preload is None else bool(preload))


def preload_stiffness(p: ComplexStationParams, rigid: bool = True):
    """Load stiffness of the steady centrifugal pre-load through the second-order kinematics, per ``Omega^2``.

    The point-map model (``u = T q``, linear) has ``K_c = sum T^T m W W T``: the Hessian of the centrifugal
    potential ``-m |W x(q)|^2 / 2`` only for positions LINEAR in ``q``. The hybrid coordinates' kinematics
    (``sim/phase3.py``) are not: a station node sits at ``r + R(theta) (x_k + Gamma'_k eta_S)`` and an appendage
    point at ``r + R(theta) (x_a + Gamma'_a eta_S + C_n(Gamma''_a eta_S)^T C_F (rho + Phi eta_F))`` with ``R`` and
    the node-frame rotation ``C_n`` (the 1-2-3 sequence of :func:`.modal_station.node_rotation`, as the hybrid
    model) exact. Their second-order parts ``H`` pick up the steady centrifugal load ``F_k = -m_k W W x_k`` (per
    ``Omega^2``, outward) and add ``K_pre = -sum_k F_k . H_k`` (the Hessian of ``-sum F_k . x_k(q)`` at
    ``q = 0``; jax.hessian). For the rigid rotation this is ``sum (F . x) I - sym(F x^T)``, the term that turns
    the point masses' ``T^T m W W T`` into the rigid body's ``W I W - (I n)~ W`` of Euler's equations; it also
    couples ``theta`` to ``eta_S`` (``sum F~ Gamma'``) and, through the node rotation, to the appendage modes
    (zero where an appendage's centrifugal root moment is zero). The report's point-mass matrices (Tables
    A-11/12) and the FE free-spin analysis (:func:`.gyroscopic.spin_matrices` on a free-free structure) do not
    have it. Returns (n_q, n_q) [-] symmetric, in the coordinates of :func:`second_order_model`.
    """
    from stariss_jax.multibody.modal_station import node_rotation

    st = p.station
    n_ax = p.axis / jnp.linalg.norm(p.axis)
    WW = skew(n_ax) @ skew(n_ax)
    N_S = st.shapes.shape[2]
    nA = [a.shapes.shape[2] for a in p.appendages]
    o_s = 6 if rigid else 0
    n_q = o_s + N_S + sum(nA)

    def R2(th):  # rotation to second order (the Hessian at 0 needs no more)
        T = skew(th)
        return jnp.eye(3) + T + 0.5 * T @ T

    def work(q):
        r, th = (q[:3], q[3:6]) if rigid else (jnp.zeros(3), jnp.zeros(3))
        eta = q[o_s:o_s + N_S]
        R = R2(th)
        x = st.node_position
        F = -st.node_mass[:, None] * (x @ WW.T)
        pos = r[None] + (x + jnp.einsum("kan,n->ka", st.shapes[:, :3], eta)) @ R.T
        out = jnp.sum(F * pos)
        o = o_s + N_S
        for a, Na in zip(p.appendages, nA):
            ef = q[o:o + Na]
            o += Na
            xa = st.node_position[a.node]
            rho0 = a.position @ a.frame.T
            F = -a.mass[:, None] * ((xa[None] + rho0) @ WW.T)
            Cn, _, _ = node_rotation((st.shapes[a.node, 3:] @ eta)[None], jnp.zeros((1, 3)))
            rho = (a.position + jnp.einsum("jan,n->ja", a.shapes, ef)) @ a.frame.T @ Cn[0]  # C_n^T applied
            base = xa + st.shapes[a.node, :3] @ eta
            pos = r[None] + (base[None] + rho) @ R.T
            out = out + jnp.sum(F * pos)
        return out

    H = -jax.hessian(work)(jnp.zeros(n_q))
    return 0.5 * (H + H.T)


def second_order_model(p: ComplexStationParams, spin_rate, rigid: bool = True,
                       rotational_centrifugal: bool | None = None, preload: bool | None = None,
                       centrifugal: str = "exact") -> SecondOrderModel:
    """The full linear model (module docstring) at ``spin_rate`` [rad/s] (traced).

    ``centrifugal`` (module docstring, "Centrifugal stiffness"): ``"exact"`` (default) includes both terms below,
    ``"report"`` neither. ``rotational_centrifugal`` / ``preload`` (``None``: from ``centrifugal``) switch one term:
    ``rotational_centrifugal``, the centrifugal terms of the station node inertias (the report's Tables A-11/A-12
    and :func:`.gyroscopic.free_spin_frequencies` have none); ``preload``, :func:`preload_stiffness` (the steady
    centrifugal load through the second-order kinematics of the hybrid model; the report's and the FE free-spin
    analysis' point-mass matrices have none). With both the model is the linearisation of the hybrid-coordinate
    model of ``sim/phase3.py`` about the undeformed steady spin (docs/phase3-complex.md, hybrid comparison).
    """
    rotational_centrifugal, preload = centrifugal_terms(centrifugal, rotational_centrifugal, preload)
    n_ax = p.axis / jnp.linalg.norm(p.axis)
    W = skew(n_ax)
    T, m, R, sizes = _point_maps(p, rigid)
    st = p.station
    J = st.node_inertia
    M = jnp.einsum("p,pai,paj->ij", m, T, T) + jnp.einsum("kai,kab,kbj->ij", R, J, R)
    Jn = jnp.einsum("kab,b->ka", J, n_ax)
    g_rot = jnp.einsum("kab,bc->kac", J, W) + jnp.einsum("ab,kbc->kac", W, J) - jax.vmap(skew)(Jn)
    G1 = jnp.einsum("p,pai,ab,pbj->ij", 2.0 * m, T, W, T) + jnp.einsum("kai,kab,kbj->ij", R, g_rot, R)
    K2 = jnp.einsum("p,pai,ab,pbj->ij", m, T, W @ W, T)
    if rotational_centrifugal:
        kr = jnp.einsum("ab,kbc,cd->kad", W, J, W) - jnp.einsum("kab,bc->kac", jax.vmap(skew)(Jn), W)
        kr = 0.5 * (kr + jnp.swapaxes(kr, 1, 2))
        K2 = K2 + jnp.einsum("kai,kab,kbj->ij", R, kr, R)
    comps = [(st.frequency, st.damping, st.geometric)] + [(a.frequency, a.damping, a.geometric)
                                                            for a in p.appendages]
    k0 = [jnp.zeros(6)] if rigid else []
    c0 = [jnp.zeros(6)] if rigid else []
    Bs = [jnp.zeros((6, 6))] if rigid else []
    for w, z, B in comps:
        k0.append(w**2)
        c0.append(2.0 * z * w)
        Bs.append(B)
    K2 = K2 + jax.scipy.linalg.block_diag(*Bs)
    if preload:
        K2 = K2 + preload_stiffness(p, rigid)
    return SecondOrderModel(M=M, G1=0.5 * (G1 - G1.T), K0=jnp.diag(jnp.concatenate(k0)), K2=0.5 * (K2 + K2.T),
                            C=jnp.diag(jnp.concatenate(c0)), spin=jnp.asarray(spin_rate, dtype=float),
                            sizes=sizes)


def first_order_full(model: SecondOrderModel, damped: bool = True):
    """``x' = A x`` of the full model, ``x = (q, q')`` (the reference of the convergence checks)."""
    D = model.G + (model.C if damped else 0.0 * model.C)
    return cm.first_order_matrix(model.M, D, model.K)


# ------------------------------------------------------------------------------------------ complex-mode form
class ComplexModel(eqx.Module):
    """First-order complex-mode model ``C_m X' = A X + B f`` (4.3.5; module docstring).

    Attributes:
        Cm, A: (n_x, n_x); B: (n_x, n_q); Pq, Pv: (n_q, n_x) maps ``q = Pq X``, ``q' = Pv X``;
        omega: tuple of each component's retained complex-mode frequencies [rad/s] (station first);
        forms: tuple of :class:`.complex_modes.RealModalForm`; rigid: static flag.
    """

    Cm: jax.Array
    A: jax.Array
    B: jax.Array
    Pq: jax.Array
    Pv: jax.Array
    forms: tuple
    rigid: bool = eqx.field(static=True)

    @property
    def n_state(self) -> int:
        return int(self.A.shape[0])

    def state_matrix(self):
        """``C_m^-1 A`` (n_x, n_x): the linearised spinning system in the modal state."""
        return jnp.linalg.solve(self.Cm, self.A)

    def input_matrix(self):
        return jnp.linalg.solve(self.Cm, self.B)


def component_frequencies(p: ComplexStationParams, spin, rigid: bool = False, n_modes=None,
                          rotational_centrifugal: bool | None = None, cluster_rtol=1e-8, preload: bool | None = None,
                          centrifugal: str = "exact"):
    """Complex-mode frequencies [rad/s] of each flexible component at ``spin`` (tuple; station first);
    ``n_modes``: tuple of counts (``None``: all); ``centrifugal`` and overrides as :func:`second_order_model`.
    Differentiable (cluster-safe)."""
    mod = second_order_model(p, spin, rigid=False, rotational_centrifugal=rotational_centrifugal, preload=preload,
                             centrifugal=centrifugal)
    out = []
    for i, s in enumerate(mod.slices()):
        n = mod.sizes[i]
        if n == 0:
            out.append(jnp.zeros(0))
            continue
        Nk = None if n_modes is None else n_modes[i]
        f = cm.real_modal_form(jnp.eye(n), spin * mod.G1[s, s], mod.K0[s, s] + spin**2 * mod.K2[s, s], Nk,
                               cluster_rtol)
        out.append(f.omega)
    return tuple(out)


def truncate_form(f: cm.RealModalForm, N: int) -> cm.RealModalForm:
    """The lowest ``N`` modes of a :class:`.complex_modes.RealModalForm` (the same as computing ``N`` modes)."""
    n_all = f.omega.shape[0]
    cols = np.r_[np.arange(N), n_all + np.arange(N)]
    return cm.RealModalForm(omega=f.omega[:N], shapes=f.shapes[:, :N], W=f.W[:, cols], V=f.V[cols], E=f.E)


def component_forms(p: ComplexStationParams, rigid: bool = False, rotational_centrifugal: bool | None = None,
                    cluster_rtol: float = 1e-8, preload: bool | None = None, centrifugal: str = "exact"):
    """Every complex mode of each flexible component at ``p.nominal_spin`` (tuple of
    :class:`.complex_modes.RealModalForm`, ``None`` for a component without modes): pass them (or
    :func:`truncate_form` of them) to :func:`complex_model` (with the same ``centrifugal`` and overrides) to build
    several truncations from one eigen-solve."""
    O0 = jnp.asarray(p.nominal_spin, dtype=float)
    mod = second_order_model(p, O0, rigid=rigid, rotational_centrifugal=rotational_centrifugal, preload=preload,
                             centrifugal=centrifugal)
    out = []
    for s in (mod.slices()[1:] if rigid else mod.slices()):
        nb = s.stop - s.start
        out.append(None if nb == 0 else cm.real_modal_form(jnp.eye(nb), O0 * mod.G1[s, s],
                                                           mod.K0[s, s] + O0**2 * mod.K2[s, s], None, cluster_rtol))
    return tuple(out)


def complex_model(p: ComplexStationParams, spin_rate, n_modes: tuple, rigid: bool = True,
                  damping: str = "modal", variation: str = "exact", rotational_centrifugal: bool | None = None,
                  cluster_rtol: float = 1e-8, forms=None, preload: bool | None = None,
                  centrifugal: str = "exact") -> ComplexModel:
    """The complex-mode model at spin ``spin_rate`` with modes computed at ``p.nominal_spin``.

    Args:
        p: :class:`ComplexStationParams`. spin_rate: actual (constant) spin [rad/s], traced.
        n_modes: static ``(N_S, N_F1, ...)`` complex modes kept per component (choose with
            :func:`.complex_modes.cluster_safe_count`; truncating inside a cluster makes the model basis-dependent).
        rigid: include the rigid rows (linearised 4.3.2 Newton-Euler); ``False``: station frame at steady spin.
        damping: ``"modal"`` (Eq 11 on the ``Z2`` rows) or ``"physical"`` (``C = diag(2 zeta w)`` projected).
        variation: ``"exact"`` or ``"report"`` (Eq 10a, first order in ``Omega - Omega_0``).
        centrifugal: ``"exact"`` (default: the linearisation of the exact kinematics, Euler's equations for the
            rigid rows) or ``"report"`` (the report's point-mass matrices); module docstring.
        rotational_centrifugal, preload: overrides of one term each (``None``: from ``centrifugal``); see
            :func:`second_order_model`.
        forms: optional output of :func:`component_forms` (same ``p``, ``rigid`` and flags): the retained modes
            are sliced from it instead of solved again.
    """
    if damping not in ("modal", "physical"):
        raise ValueError(f"damping = {damping!r}: 'modal' or 'physical'")
    if variation not in ("exact", "report"):
        raise ValueError(f"variation = {variation!r}: 'exact' or 'report'")
    O = jnp.asarray(spin_rate, dtype=float)
    O0 = jnp.asarray(p.nominal_spin, dtype=float)
    mod = second_order_model(p, O, rigid=rigid, rotational_centrifugal=rotational_centrifugal, preload=preload,
                             centrifugal=centrifugal)
    sl = mod.slices()
    flex = sl[1:] if rigid else sl
    if len(n_modes) != len(flex):
        raise ValueError(f"n_modes = {n_modes}: expected {len(flex)} counts (station, then each appendage)")
    for k, (s, Nk) in enumerate(zip(flex, n_modes)):
        if not (0 < Nk <= s.stop - s.start or Nk == s.stop - s.start == 0):
            raise ValueError(f"n_modes[{k}] = {Nk}: need 1..{s.stop - s.start}")
    n_q = mod.M.shape[0]
    n_r = 6 if rigid else 0
    n_x = 2 * n_r + 2 * sum(n_modes)
    # full matrices at the actual spin (rigid rows always exact) and the flexible rows' version
    G_ex, K_ex = mod.G, mod.K
    if variation == "exact":
        G_fl, K_fl = G_ex, K_ex
    else:  # (10a): first order in dOmega about Omega_0
        dO = O - O0
        G_fl = O * mod.G1
        K_fl = mod.K0 + O0**2 * mod.K2 + 2.0 * O0 * dO * mod.K2
    Cd = mod.C if damping == "physical" else 0.0 * mod.C
    Pq = jnp.zeros((n_q, n_x))
    Pv = jnp.zeros((n_q, n_x))
    if rigid:
        Pq = Pq.at[:6, :6].set(jnp.eye(6))
        Pv = Pv.at[:6, 6:12].set(jnp.eye(6))
    given, forms, zsl = forms, [], []
    o = 2 * n_r
    for s, Nk in zip(flex, n_modes):
        nb = s.stop - s.start
        if nb == 0:  # a component without modes (a rigid station carrying appendages)
            forms.append(None)
            zsl.append(slice(o, o))
            continue
        if given is None:
            f = cm.real_modal_form(jnp.eye(nb), O0 * mod.G1[s, s], mod.K0[s, s] + O0**2 * mod.K2[s, s], Nk,
                                   cluster_rtol)
        else:
            f = truncate_form(given[len(forms)], Nk)
        forms.append(f)
        zs = slice(o, o + 2 * Nk)
        zsl.append(zs)
        Pq = Pq.at[s, zs].set(f.W[:nb])
        Pv = Pv.at[s, zs].set(f.W[nb:])
        o += 2 * Nk
    Cm = jnp.zeros((n_x, n_x))
    A = jnp.zeros((n_x, n_x))
    B = jnp.zeros((n_x, n_q))
    if rigid:
        r = sl[0]
        Cm = Cm.at[:6, :6].set(jnp.eye(6)).at[6:12].set(mod.M[r] @ Pv)
        A = A.at[:6, 6:12].set(jnp.eye(6))
        A = A.at[6:12].set(-((G_ex[r] + Cd[r]) @ Pv + K_ex[r] @ Pq))
        B = B.at[6:12, r].set(jnp.eye(6))
    for s, zs, f, (zeta, Nk) in zip(flex, zsl, forms, _zetas(p, n_modes)):
        nb = s.stop - s.start
        if nb == 0:
            continue
        E = jnp.zeros((nb, n_q)).at[:, s].set(jnp.eye(nb))
        G0 = O0 * mod.G1[s, s]
        K0 = mod.K0[s, s] + O0**2 * mod.K2[s, s]
        V = f.V
        Cm = Cm.at[zs].set(Cm[zs].at[:, zs].add(jnp.eye(2 * Nk)) + V @ (mod.M[s] - E) @ Pv)
        if damping == "modal":
            # Eq 11 with the component's own zeta per retained complex mode (zeta of the real mode of the same rank)
            L = f.state_matrix(zeta=zeta, damping_form="report")
        else:
            L = f.state_matrix()
        rhs = -V @ (((G_fl[s] + Cd[s]) - G0 @ E) @ Pv + (K_fl[s] - K0 @ E) @ Pq)
        A = A.at[zs].set(rhs.at[:, zs].add(L))
        B = B.at[zs, s].set(V)
    return ComplexModel(Cm=Cm, A=A, B=B, Pq=Pq, Pv=Pv, forms=tuple(forms), rigid=rigid)


def _zetas(p, n_modes):
    """Per-component modal damping ratios of the retained modes (rank-matched to the real modes)."""
    comps = [p.station.damping] + [a.damping for a in p.appendages]
    return [(z[:Nk], Nk) for z, Nk in zip(comps, n_modes)]


# ------------------------------------------------------------------------------------------ running it
def derivative(model: ComplexModel, X, f=None):
    """``X' = C_m^-1 (A X + B f)``; ``X`` (n_x,), ``f`` (n_q,) generalised force (``None``: 0)."""
    rhs = model.A @ X if f is None else model.A @ X + model.B @ f
    return jnp.linalg.solve(model.Cm, rhs)


def simulate(model: ComplexModel, X0, dt, n_save: int, save_every: int, force=None):
    """Fixed-step RK4 (:func:`stariss_jax.integrate.rk4.rk4_solve`) of ``X' = S X + Bf f(t)``.

    ``force(t) -> (n_q,)`` generalised force (``None``: free). Returns ``(ts, Xs)``. The solve of ``C_m`` is done
    once (the model is linear time-invariant)."""
    S = model.state_matrix()
    Bf = model.input_matrix()

    def rhs(t, X):
        return S @ X if force is None else S @ X + Bf @ force(t)

    ts, Xs, _ = rk4_solve(rhs, jnp.asarray(X0, dtype=float), dt, n_save, save_every, checkpoint=False)
    return ts, Xs


def linear_frequencies(model: ComplexModel):
    """Eigenvalues of the linearised spinning system ``C_m^-1 A`` (n_x,) complex (no derivative rule for the
    general eigen-solver on CPU: use :func:`component_frequencies` or the complex modes for gradients)."""
    return jnp.linalg.eigvals(model.state_matrix())


def node_force(p: ComplexStationParams, point: int, force, rigid: bool = True):
    """Generalised force (n_q,) of a force ``force`` (3,) [N] (station frame) applied at mass point ``point``
    (``T_k^T F``); points are numbered station nodes first, then each appendage's points in order."""
    T, _, _, _ = _point_maps(p, rigid)
    return T[point].T @ jnp.asarray(force, dtype=float)


def point_displacement(p: ComplexStationParams, point: int, q, rigid: bool = True):
    """Displacement (3,) [m] of mass point ``point`` (numbered as in :func:`node_force`) for coordinates ``q``."""
    T, _, _, _ = _point_maps(p, rigid)
    return T[point] @ q


def modal_data_from_structures(station_struct, station_modes, appendages=(), axis=(0.0, 0.0, 1.0),
                               nominal_spin=0.0, station_damping=0.0, rigid_below_hz=0.01):
    """:class:`ComplexStationParams` from FE structures and their modes (host-side helper).

    Args:
        station_struct: free-free :class:`.assembly.Structure` (lumped masses); station_modes: its
            :class:`.modal.ModalResult` (rigid-body modes below ``rigid_below_hz`` are dropped).
        appendages: tuples ``(structure, modes, node, frame, root_point, damping)``: a cantilever structure, its
            modes, the station node of the root, ``C_F`` and the root's position in the appendage structure's
            coordinates (node rotational inertias of appendages are not carried: mass points, as 4.3.3).
    """
    from stariss_jax.structures import assembly as asm

    lumped = eqx.filter_jit(asm.node_lumped_masses)
    m, J = lumped(station_struct)
    w = np.sqrt(np.maximum(np.asarray(station_modes.omega2), 0.0))
    keep = np.nonzero(w > 2 * np.pi * rigid_below_hz)[0]
    n = station_struct.n_nodes
    S = np.asarray(station_modes.full_shapes).reshape(n, 6, -1)[:, :, keep]
    st = station_modal(np.asarray(station_struct.nodes), m, J, S, w[keep], station_damping)
    apps = []
    for s, modes, node, frame, root, zeta in appendages:
        ma, _ = lumped(s)
        na = s.n_nodes
        Sa = np.asarray(modes.full_shapes).reshape(na, 6, -1)[:, :3]
        apps.append(appendage_modal(np.asarray(s.nodes) - np.asarray(root)[None], ma, Sa,
                                    np.sqrt(np.maximum(np.asarray(modes.omega2), 0.0)), node, frame, zeta))
    return ComplexStationParams(station=st, appendages=tuple(apps), axis=jnp.asarray(axis, dtype=float),
                                nominal_spin=jnp.asarray(nominal_spin, dtype=float))
