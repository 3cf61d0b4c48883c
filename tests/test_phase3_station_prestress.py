"""The station's own spin pre-stress (issue 12): ``structures/free_prestress.py`` (free-free inertia relief) and
its use in Phase III (``Phase3Params.station_geometric``, ``sim/phase3.py``), against references that do not use
the code under test.

1. Closed form: a free-free beam of lumped masses spinning about a perpendicular axis through its centre; each
   element's axial force is ``Omega^2 sum m_k x_k`` over the masses outboard of it (attached masses at the tips
   included), computed by hand; the pre-stress equals the clamped half-beam's (``gyroscopic.centrifugal_prestress``).
2. A spatial frame with an attached offset mass spinning about a NON-principal axis through an arbitrary point:
   the relieved loads have zero resultant; the rigid accelerations are Euler's torque-free ones (NumPy inertia);
   the element forces do not depend on the support (bordered solve, three different clamped nodes).
3. The attached mass's root reaction equals the same mass on an extra node carried by a rigid link
   (``assembly`` links: the transfer is the FE model's own).
4. Phase III: the steady-spin deflection of a small planar free-free station (with a rigid mass fixed at a node)
   from ``phase3.initial_state`` against a NumPy FE static solve ``(K_e + K_c + B) u = f_c`` with the rigid-body
   multipliers, ``B`` from NumPy's own inertia-relief forces; with the station pre-stress on and off.
5. Momentum: with the station pre-stress on, the inertial linear and angular momentum have zero time derivative
   along the vector field at a random state (forward-mode derivative of the channels).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from stariss_jax.structures import assembly as asm
from stariss_jax.structures import export, free_prestress as fp, gyroscopic as gy, modal


def _sk(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


def _beam_forces_by_hand(s, u):
    X, U = np.asarray(s.nodes), np.asarray(u).reshape(-1, 6)[:, :3]
    i, j = (np.array(c) for c in zip(*s.beams.conn))
    e = X[j] - X[i]
    l = np.linalg.norm(e, axis=1)
    return np.asarray(s.beams.EA) / l * np.sum((U[j] - U[i]) * e, 1) / l


# ------------------------------------------------------------------------------------------- 1. closed form
def test_free_beam_closed_form_and_clamped_half():
    """Axial forces of the free-free spinning beam vs ``Omega^2 sum_outboard m_k x_k`` (by hand, attached tip
    masses at a radial offset d included): 1e-10 relative (a 54-DOF bordered solve, round-off). Without attached
    masses the pre-stress (forces and the geometric stiffness of each half's elements) equals the clamped
    half-beam's from ``gyroscopic.centrifugal_prestress`` (spin about the clamp): 1e-10."""
    L, k, O, d, ma = 10.0, 4, 0.5, 1.5, 3.0
    x = np.linspace(-L, L, 2 * k + 1)
    m = 5.0 + 0.3 * np.abs(x)  # symmetric, non-uniform
    X = np.stack([x, 0 * x, 0 * x], 1)
    J = np.stack([0.2 + 0 * x, 0 * x, 0 * x], 1)  # torsional inertia only (no free rotation mechanism)
    bm = asm.Beams([(i, i + 1) for i in range(2 * k)], EA=1e7, EIy=1e4, EIz=1e4, GJ=1e4, ref=(0.0, 0.0, 1.0))
    s = asm.make_structure(X, beams=bm, masses=asm.PointMasses(range(2 * k + 1), m, inertia=J))
    w = jnp.array([0.0, 0.0, O])
    att = fp.AttachedMasses.of([2 * k, 0], [ma, ma], [[L + d, 0.0, 0.0], [-L - d, 0.0, 0.0]])
    _, F, ex = eqx.filter_jit(fp.free_centrifugal_prestress)(s, w, jnp.zeros(3), att)
    ref = []
    for i in range(2 * k):
        a, b = x[i], x[i + 1]
        out = (x >= b) if a >= 0 else (x <= a) if b <= 0 else None
        ref.append(O**2 * (np.sum(m[out] * np.abs(x[out])) + ma * (L + d)))
    np.testing.assert_allclose(np.asarray(F["beams"]), ref, rtol=1e-10)
    assert np.max(np.abs(np.asarray(ex["acc"]))) < 1e-12  # symmetric: nothing to relieve

    B, F, _ = eqx.filter_jit(fp.free_centrifugal_prestress)(s, w, jnp.zeros(3))
    h = asm.make_structure(X[k:], beams=asm.Beams([(i, i + 1) for i in range(k)], EA=1e7, EIy=1e4, EIz=1e4,
                                                  GJ=1e4, ref=(0.0, 0.0, 1.0)),
                           masses=asm.PointMasses(range(k + 1), m[k:], inertia=J[k:]), fixed=[(0, "all")])
    Bh, Fh = eqx.filter_jit(gy.centrifugal_prestress)(h, w, jnp.zeros(3))
    np.testing.assert_allclose(np.asarray(F["beams"])[k:], np.asarray(Fh["beams"]), rtol=1e-10)
    np.testing.assert_allclose(np.asarray(F["beams"])[:k], np.asarray(Fh["beams"])[::-1], rtol=1e-10)
    # the outer half's nodes (beyond the centre node, which both halves load) carry the half-beam's B
    Bo, Bho = np.asarray(B)[6 * (k + 1):, 6 * (k + 1):], np.asarray(Bh)[6:, 6:]
    np.testing.assert_allclose(Bo, Bho, rtol=0, atol=1e-10 * np.max(np.abs(Bho)))


# ------------------------------------------------------------------------- 2./3. a frame, non-principal spin
def _frame(extra_node=False):
    X = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 1.5, 0.0], [0.0, 1.5, 0.5], [1.0, 0.7, 2.0]])
    conn = [(0, 1), (1, 2), (2, 3), (3, 0), (0, 4), (2, 4), (1, 4)]
    m = np.array([10.0, 7.0, 12.0, 5.0, 8.0])
    J = np.zeros((5, 3, 3))
    J[1] = [[2.0, 0.3, 0.0], [0.3, 1.0, 0.1], [0.0, 0.1, 1.5]]
    J[4] = np.diag([0.5, 0.8, 0.3])
    y, my, Jy = np.array([1.5, 0.4, 2.8]), 4.0, np.diag([0.7, 0.2, 0.4])
    links = ()
    if extra_node:
        X = np.vstack([X, y])
        m, J = np.append(m, my), np.concatenate([J, Jy[None]])
        links = ((4, 5),)
    s = asm.make_structure(X, beams=asm.Beams(conn, EA=np.linspace(1e6, 3e6, 7), EIy=2e4, EIz=3e4, GJ=1e4,
                                              ref=(0.3, 0.2, 1.0)),
                           masses=asm.PointMasses(range(X.shape[0]), m, inertia=J), links=links)
    att = None if extra_node else fp.AttachedMasses.of([4], [my], [y], Jy[None])
    return s, att, (X, m, J, y, my, Jy)


W_NP = np.array([0.3, -0.2, 0.5])  # not about a principal axis [rad/s]
P_NP = np.array([0.1, 0.2, -0.3])  # an arbitrary point of the axis [m] (not the mass centre)


def test_inertia_relief_balance_euler_and_support_independence():
    """Non-principal spin about an arbitrary point, an attached offset mass with inertia. (a) The relieved node
    loads have zero net force and moment: 1e-12 of the gross load scale. (b) The rigid accelerations are a free
    rigid body's (NumPy, independent): ``alpha = -I_c^-1 (w x I_c w)`` and ``a_p = -alpha x (c - p) - W W (c - p)``
    (zero mass-centre acceleration): 1e-10 relative. (c) The element forces with the bordered solve and with each
    of three clamped nodes agree to 1e-9 of the largest (a rigid motion apart, which carries no force); the
    displacements really differ (> 1e-3)."""
    s, att, (X, m, J, y, my, Jy) = _frame()
    pre = eqx.filter_jit(fp.free_centrifugal_prestress, )
    _, F0, ex0 = pre(s, jnp.asarray(W_NP), jnp.asarray(P_NP), att)
    f, acc = np.asarray(ex0["loads"]), np.asarray(ex0["acc"])
    gross = np.sum(np.linalg.norm(f[:, :3], axis=1))
    assert np.linalg.norm(f.sum(0)[:3]) < 1e-12 * gross
    mom = np.cross(X - P_NP, f[:, :3]).sum(0) + f[:, 3:].sum(0)
    assert np.linalg.norm(mom) < 1e-12 * gross * np.max(np.abs(X))
    # free rigid body, NumPy
    mb, xb, Jb = np.append(m, my), np.vstack([X, y]), np.concatenate([J, Jy[None]])
    c = (mb[:, None] * xb).sum(0) / mb.sum()
    d = xb - c
    Ic = sum(mk * (dk @ dk * np.eye(3) - np.outer(dk, dk)) for mk, dk in zip(mb, d)) + Jb.sum(0)
    alpha = -np.linalg.solve(Ic, np.cross(W_NP, Ic @ W_NP))
    Wm = _sk(W_NP)
    a_p = -np.cross(alpha, c - P_NP) - Wm @ Wm @ (c - P_NP)
    assert np.linalg.norm(alpha) > 1e-2 * np.linalg.norm(W_NP) ** 2  # a real net moment to relieve
    np.testing.assert_allclose(acc[3:], alpha, rtol=1e-10)
    np.testing.assert_allclose(acc[:3], a_p, rtol=1e-10)
    # support independence
    fb = np.asarray(F0["beams"])
    assert np.max(np.abs(fb)) > 1e-3 * gross
    for sup in (0, 2, 4):
        _, F1, ex1 = eqx.filter_jit(fp.free_centrifugal_prestress, )(s, jnp.asarray(W_NP), jnp.asarray(P_NP), att,
                                                                      sup)
        np.testing.assert_allclose(np.asarray(F1["beams"]), fb, rtol=0, atol=1e-9 * np.max(np.abs(fb)))
        du = np.max(np.abs(np.asarray(ex1["u"]) - np.asarray(ex0["u"])))
        assert du > 1e-3 * np.max(np.abs(np.asarray(ex0["u"])))
    # the forces are those of the displacement (by hand) and the geometric stiffness is symmetric
    np.testing.assert_allclose(_beam_forces_by_hand(s, ex0["u"]), fb, rtol=1e-12, atol=1e-12 * np.max(np.abs(fb)))
    # the basis reproduces B(w) (linearity in w w^T), other spin
    Bb = np.asarray(eqx.filter_jit(fp.free_geometric_stiffness_basis)(s, jnp.asarray(P_NP), att))
    w2 = np.array([-0.4, 0.1, 0.25])
    from stariss_jax.structures.spin_stiffening import spin_tensor_coefficients

    B2 = np.asarray(pre(s, jnp.asarray(w2), jnp.asarray(P_NP), att)[0])
    np.testing.assert_allclose(np.tensordot(np.asarray(spin_tensor_coefficients(w2)), Bb, 1), B2, rtol=0,
                               atol=1e-10 * np.max(np.abs(B2)))
    np.testing.assert_allclose(B2, B2.T, rtol=0, atol=1e-12 * np.max(np.abs(B2)))


def test_attached_mass_equals_rigidly_linked_node():
    """The attached mass's root reaction (force and moment carried to its node by ``free_prestress``) against the
    same mass and inertia on an extra node tied to that node by an FE rigid link (``assembly`` link transform):
    the frame's element forces agree to 1e-10 of the largest, at the non-principal spin."""
    s, att, _ = _frame()
    s2, _, _ = _frame(extra_node=True)
    pre = eqx.filter_jit(fp.free_centrifugal_prestress)
    F = np.asarray(pre(s, jnp.asarray(W_NP), jnp.asarray(P_NP), att)[1]["beams"])
    F2 = np.asarray(pre(s2, jnp.asarray(W_NP), jnp.asarray(P_NP))[1]["beams"])
    np.testing.assert_allclose(F, F2, rtol=0, atol=1e-10 * np.max(np.abs(F)))
    F0 = np.asarray(pre(s, jnp.asarray(W_NP), jnp.asarray(P_NP))[1]["beams"])
    assert np.max(np.abs(F - F0)) > 1e-2 * np.max(np.abs(F))  # the attached mass matters


# ------------------------------------------------------------------------------ 4./5. Phase III, small station
OMEGA = 1.5  # [rad/s] about structure Z = station X (axes "z_to_x")
M_FIX = 50.0  # [kg] rigid mass fixed at node 4 (id), at the node
_IDS = [1, 2, 3, 4, 5, 6, 7, 8]
_XYZ = [[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [5.0, 0.0, 0.0], [9.0, 0.0, 0.0], [2.0, 3.0, 0.0], [2.0, 6.0, 0.0],
        [2.5, -3.0, 0.0], [3.0, -6.0, 0.0]]
_MASS = [80.0, 120.0, 60.0, 90.0, 70.0, 100.0, 65.0, 110.0]


def _station_toml():
    nodes = [[1, 2], [2, 3], [3, 4], [2, 5], [5, 6], [2, 7], [7, 8]]
    return f"""title = "planar free-free test station"
[model]
mass = "lumped"
condense_massless = true
[nodes]
ids = {_IDS}
xyz = {{value = {_XYZ}, unit = "m"}}
[[beams]]
nodes = {nodes}
ref = [0, 0, 1]
EA = "1e8 N"
EIy = "2e5 N*m^2"
EIz = "3e5 N*m^2"
GJ = "1e5 N*m^2"
[[masses]]
nodes = {_IDS}
mass = {{value = {_MASS}, unit = "kg"}}
"""


@pytest.fixture(scope="module")
def station(tmp_path_factory):
    return _load_station(tmp_path_factory.mktemp("station"))


def _load_station(d):
    """Write the planar station's FE model, its modes and a Phase III case into the folder ``d``; load the case:
    ``(structure, params, config)``."""
    from stariss_jax.sim import phase3 as p3
    from stariss_jax.structures import io

    (d / "model.toml").write_text(_station_toml())
    s, _ = io.load_structure(d / "model.toml")
    res = eqx.filter_jit(modal.modal_analysis)(s)
    export.write_modes(d, s, res)
    (d / "case.toml").write_text(f"""[case]
formulation = "phase3"
name = "station-prestress-test"
[config]
dt = "0.01 s"
t_end = "0.1 s"
save_every = 10
wobble = false
geometric_stiffness = true
[station_modes]
modal_data = "{d / 'modes.npz'}"
structure = "{d / 'model.toml'}"
damping = 0.0
axes = "z_to_x"
[station_modes.nodes]
crew = [6]
wobble = 1
[[fixed]]
node = 4
mass = {{value = {M_FIX}, unit = "kg"}}
[initial]
spin_rate = "{OMEGA} rad/s"
""")
    name, params, config, _ = p3.load_phase3_case(d / "case.toml")
    return s, params, config


def _fe_steady(s, geometric, condensed=True):
    """NumPy steady-spin deflection (structure axes) of the planar station + the fixed mass at node 4 spinning at
    OMEGA about Z through the undeformed system mass centre: ``(K_e + K_c + B) u = f_c + M_sys R a`` with
    ``R^T M_st u = 0`` (the station modes' mean-axis condition; ``a`` the rigid-body multipliers), ``B`` from the
    axial forces of the inertia-relieved pre-load solved here with ``lstsq``."""
    X = np.asarray(s.nodes)
    n = X.shape[0]
    m = np.asarray(_MASS, float)
    mfix = np.zeros(n)
    mfix[3] = M_FIX
    msys = m + mfix
    c = (msys[:, None] * X).sum(0) / msys.sum()
    Wm = _sk([0.0, 0.0, OMEGA])
    fc = np.zeros((n, 6))
    fc[:, :3] = -msys[:, None] * ((X - c) @ (Wm @ Wm).T)
    K, M = (np.asarray(a) for a in asm.assemble(s, include_preload=False))
    f = fc.reshape(-1)
    # planar spin about the normal through the mass centre: already balanced (no d'Alembert part)
    R = np.zeros((n, 6, 6))
    R[:, :3, :3] = np.eye(3)
    R[:, 3:, 3:] = np.eye(3)
    R[:, :3, 3:] = -np.array([_sk(x) for x in X])
    R = R.reshape(6 * n, 6)
    assert np.linalg.norm(R.T @ f) < 1e-10 * np.linalg.norm(f)
    u0 = np.linalg.lstsq(K, f, rcond=None)[0]
    A = K.copy()
    Kc = np.zeros((6 * n, 6 * n))
    for i in range(n):
        Kc[6 * i:6 * i + 3, 6 * i:6 * i + 3] = msys[i] * Wm @ Wm
    A = A + Kc
    if geometric:
        A = A + np.asarray(asm.geometric_stiffness(s, jnp.asarray(_beam_forces_by_hand(s, u0))))
    Msys = M.copy()
    for i in range(n):
        Msys[6 * i:6 * i + 3, 6 * i:6 * i + 3] += mfix[i] * np.eye(3)
    T = np.asarray(asm.reduction(s, jnp.asarray(K)).T) if condensed else np.eye(6 * n)
    nr = T.shape[1]
    big = np.block([[T.T @ A @ T, -T.T @ Msys @ R], [R.T @ M @ T, np.zeros((6, 6))]])
    sol = np.linalg.solve(big, np.concatenate([T.T @ f, np.zeros(6)]))
    return (T @ sol[:nr]).reshape(n, 6)[:, :3], sol[nr:]


def test_phase3_steady_deflection_vs_fe_static(station):
    """The steady-spin start (Newton on the modal accelerations, every elastic mode kept) of the planar station
    with its own pre-stress against the NumPy FE solve in the same condensed coordinates (massless rotations
    condensed with K_e, the space the modes span).

    The FE problem carries six rigid-body multipliers ``a``; the hybrid model has exact rigid kinematics instead,
    whose steady spin needs zero angular acceleration. For a free structure the two agree only WITH ``B``: the
    linear ``(K_e + K_c) u = f_c`` misses the moment of the centrifugal loads carried by the deflection,
    ``sum u_i x F_i`` (a rotation multiplier ``a_rot`` appears, and the solution is off by 5e-4 relative here),
    which the geometric stiffness of the balanced pre-stress supplies (``R_rot^T B u``), exactly for rods and up
    to the beam elements' rotation coupling here: the FE's own ``a_rot`` (relative to ``Omega^2``) is the size of
    the remaining difference. Tolerance 1e-7 (observed 1e-8, with ``|a_rot| / Omega^2`` 8e-9). The stiffening
    changes the deflection by > 1e-2 (the model with the station pre-stress zeroed is 0.12 away); against the
    uncondensed solve the difference is the condensation's (B couples the condensed rotations): 1e-4."""
    from stariss_jax.sim import phase3 as p3

    s, params, config = station
    assert params.station_geometric is not None and params.station_geometric.shape[0] == 6
    P = np.array(p3.Z_TO_X)
    ref, a = _fe_steady(s, True)
    sols = {}
    for g in (True, False):
        p = params if g else eqx.tree_at(lambda q: q.station_geometric, params,
                                         jnp.zeros_like(params.station_geometric))
        y0, dy = eqx.filter_jit(lambda q: (lambda y: (y, p3.derivative(0.0, y, q, config)))(
            p3.initial_state(q, config)))(p)
        assert float(jnp.max(jnp.abs(dy.w_s))) < 1e-10 * OMEGA**2  # a steady spin
        assert float(jnp.max(jnp.abs(dy.eta_s_dot))) < 1e-8
        sols[g] = np.einsum("kan,n->ka", np.asarray(params.station.shapes[:, :3]), np.asarray(y0.eta_s)) @ P
    rel = lambda u, r: np.linalg.norm(u - r) / np.linalg.norm(r)  # noqa: E731
    errs = {"on": rel(sols[True], ref), "a_rot": np.linalg.norm(a[3:]) / OMEGA**2,
            "full": rel(sols[True], _fe_steady(s, True, condensed=False)[0]), "off": rel(sols[False], ref)}
    print({k: f"{v:.2e}" for k, v in errs.items()})
    assert errs["on"] < 1e-7
    assert errs["a_rot"] < 1e-7
    assert errs["off"] > 1e-2
    assert errs["full"] < 1e-4


def test_momentum_exact_with_station_prestress(station):
    """At a random state (modal coordinates and rates, a tumbling rate) the inertial linear and angular momentum
    have zero derivative along the vector field with the station pre-stress on (forward-mode derivative of the
    channels): 1e-10 of the gross rate scale ``|H| |w|`` (``|P| |w|``), round-off; the station pre-stress force
    there is not small (> 1 % of the modal elastic force: the deflection is in the three lowest modes)."""
    from stariss_jax.frames.rotations import dcm_from_quat
    from stariss_jax.sim import phase3 as p3

    _, params, config = station
    N = params.station.frequency.shape[0]
    rng = np.random.default_rng(3)
    y = p3.initial_state(params, config)
    y = eqx.tree_at(lambda s: (s.eta_s, s.eta_s_dot, s.w_s, s.v_s, s.q_is), y,
                    (jnp.asarray(rng.normal(size=N) * 0.05 * (np.arange(N) < 3)), jnp.asarray(rng.normal(size=N) * 0.1),
                     jnp.asarray([OMEGA, 0.2, -0.15]), jnp.asarray(rng.normal(size=3) * 0.1),
                     jnp.asarray(np.array([0.9, 0.1, -0.3, 0.2]) / np.linalg.norm([0.9, 0.1, -0.3, 0.2]))))

    def mom(state):
        H = p3.evaluate(0.0, state, params, config)[1]["angular_momentum"]
        Pl = dcm_from_quat(state.q_is) @ p3.linear_momentum(state, params, config)
        return H, Pl

    f = eqx.filter_jit(lambda st: (mom(st), jax.jvp(mom, (st,), (p3.derivative(0.0, st, params, config),))[1]))
    (H, Pl), (dH, dP) = f(y)
    wn = float(np.linalg.norm(np.asarray(y.w_s)))
    assert np.linalg.norm(dH) < 1e-10 * np.linalg.norm(H) * wn
    assert np.linalg.norm(dP) < 1e-10 * (np.linalg.norm(Pl) + 1e-3) * wn
    q = np.asarray(p3._station_geometric_force(params, y.w_s, y.eta_s))
    el = np.asarray(ms_body_stiffness(params)) * np.asarray(y.eta_s)
    assert np.linalg.norm(q) > 1e-2 * np.linalg.norm(el)


def ms_body_stiffness(params):
    from stariss_jax.multibody import modal_station as ms

    return ms.station_body(params.station).integrals.stiffness
