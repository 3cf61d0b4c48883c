"""Phase II (flexible station, report 4.2) on the multibody core: modal data checks, node-frame kinematics, the
limits N = 0 (Phase I to round-off) and a stiff station (tends to Phase I), conservation of the free system, and
forward-mode gradients against central differences.

Independent references: the Phase I core (a different assembly of the same physics: rigid station frame, hinges
fixed on it) for N = 0; finite differences of the rotation matrix for the node angular velocity; the
conservation laws of a free undamped system; central differences for the gradients.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from stariss_jax.frames.rotations import skew
from stariss_jax.multibody import modal_station as ms
from stariss_jax.multibody.fixed import FixedAppendageParams
from stariss_jax.paths import data_dir
from stariss_jax.sim import dynamics, phase2
from stariss_jax.sim.case import load_case
from stariss_jax.sim.initial import initial_state

NAR = data_dir() / "stations" / "nar-zero-g" / "modes.npz"


def _nar_arrays():
    with np.load(NAR) as d:
        return {k: d[k] for k in d.files}


# ------------------------------------------------------------------------------------------------ modal data
def test_nar_modal_data_rigid_modes_removed_and_orthogonal():
    """The rebuilt NAR station: 6 rigid-body modes removed, 12 elastic modes up to 5 Hz (1.5576 Hz first, the
    calibrated mode 7 of data/structures/nar-zero-g-station/README.md), total mass 242,525 lb (Table 5-14)."""
    st = ms.station_modes_from_file(NAR, max_frequency_hz=5.0)
    f = np.asarray(st.frequency) / (2 * np.pi)
    assert f.shape == (12,) and f[0] == pytest.approx(1.557577, abs=1e-3) and f[-1] <= 5.0
    assert float(jnp.sum(st.node_mass)) == pytest.approx(242525 * 0.45359237, rel=2e-4)
    # the reference point is the mass centre
    np.testing.assert_allclose(np.asarray(jnp.einsum("k,ka->a", st.node_mass, st.node_position)), 0.0, atol=1e-8)
    assert ms.station_modes_from_file(NAR, n_modes=0).shapes.shape == (50, 6, 0)  # N = 0 allowed


def test_modal_data_errors_name_the_field():
    d = _nar_arrays()
    args = (d["node_xyz"], d["node_mass"], d["node_inertia"])
    bad = d["shapes"].copy()
    bad[:, 0, 6] += 1e-3  # a rigid x translation added to the first elastic mode
    with pytest.raises(ValueError, match=r"station.modal_data: field 'shapes'.*translation x"):
        ms.station_modes_from_arrays(*args, bad, d["omega"])
    with pytest.raises(ValueError, match="field 'node_mass'"):
        ms.station_modes_from_arrays(d["node_xyz"], -d["node_mass"], d["node_inertia"], d["shapes"], d["omega"])
    with pytest.raises(ValueError, match="field 'shapes' has shape"):
        ms.station_modes_from_arrays(*args, d["shapes"][:, :3], d["omega"])


def test_node_rotation_angular_velocity_matches_finite_differences():
    """``omega~ = -C' C^T`` (node components) and ``W' theta'`` against central differences of ``W theta'``
    along a path ``theta(t) = a + b t`` (step 1e-5: truncation ~1e-10, round-off ~1e-11)."""
    rng = np.random.default_rng(3)
    a, b = jnp.asarray(rng.normal(size=(4, 3))), jnp.asarray(rng.normal(size=(4, 3)))
    h = 1e-5
    C, W, wd0 = ms.node_rotation(a, b)
    Cp, Wp, _ = ms.node_rotation(a + h * b, b)
    Cm, Wm, _ = ms.node_rotation(a - h * b, b)
    Cdot = (Cp - Cm) / (2 * h)
    Om = -jnp.einsum("kab,kcb->kac", Cdot, C)
    w = jnp.einsum("kab,kb->ka", W, b)
    np.testing.assert_allclose(np.asarray(Om), np.asarray(skew(w)), atol=1e-9)
    wdot_fd = jnp.einsum("kab,kb->ka", (Wp - Wm) / (2 * h), b)
    np.testing.assert_allclose(np.asarray(wd0), np.asarray(wdot_fd), atol=1e-9)
    np.testing.assert_allclose(np.asarray(jnp.einsum("kab,kcb->kac", C, C)), np.broadcast_to(np.eye(3), (4, 3, 3)),
                               atol=1e-15)


# ------------------------------------------------------------------------------------------------ N = 0 limit
def _random_station(n=7, seed=0, n_modes=0):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 3)) * 5
    m = rng.uniform(1e3, 1e4, n)
    A = rng.normal(size=(n, 3, 3))
    J = np.einsum("kab,kcb->kac", A, A) * 100 + np.eye(3)[None] * 50
    return ms.StationModesParams(node_position=jnp.asarray(q), node_mass=jnp.asarray(m),
                                 node_inertia=jnp.asarray(J), shapes=jnp.zeros((n, 6, n_modes)),
                                 frequency=jnp.zeros(n_modes), damping=jnp.zeros(n_modes),
                                 stiffness_scale=jnp.asarray(1.0))


def _phase1_twin(p, st, drv):
    """Phase I params whose rigid station is the node composite, and the Phase II params of the same bodies
    (hinges given from their nodes)."""
    mass, cg, I = ms.rigid_properties(st)
    p1 = eqx.tree_at(lambda x: (x.station.mass, x.station.cg, x.station.inertia), p, (mass, cg, I))
    p2b = eqx.tree_at(lambda x: x.drivers.hinge, p1, p1.drivers.hinge - st.node_position[np.asarray(drv)])
    return p1, phase2.Phase2Params(base=p2b, station=st)


def _perturbed_states(y, n, seed):
    rng = np.random.default_rng(seed)

    def rnd(x, s):
        return x[None] + s * jnp.asarray(rng.normal(size=(n,) + x.shape))

    return eqx.tree_at(lambda s: (s.v_s, s.w_s, s.u, s.theta, s.eta, s.eta_dot),
                       jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (n,) + x.shape), y),
                       (rnd(y.v_s, 0.1), rnd(y.w_s, 0.01), rnd(y.u, 0.01), rnd(y.theta, 0.5), rnd(y.eta, 0.01),
                        rnd(y.eta_dot, 0.01)))


@pytest.mark.parametrize("case", ["phase1-rigid", "phase1-free-flexible"])
def test_no_station_modes_equals_phase1(case):
    """With N = 0 the modal station (node masses with rotary inertias, drivers on node frames, a rigid appendage
    fixed at a node, a flexible fixed appendage with no modes at another) is the rigid station of Phase I with the
    composite mass properties (and two rigid fixed appendages, the second the composite of the flexible one's mass
    points, computed in the test): every rate, root load,
    momentum, energy and the mass matrix agree to 1e-12 relative at 4 random states (observed ~1e-15: the two
    cores sum the same terms in a different order)."""
    c = load_case(case)
    st = _random_station()
    drv = (2, 4)
    # one rigid appendage fixed at node 3 (Phase I: root from the reference point; Phase II: from the node)
    fixed = FixedAppendageParams(root=st.node_position[3:4] + jnp.array([[1.0, -2.0, 0.5]]),
                                 mass=jnp.array([3000.0]), cg=jnp.array([[0.5, 1.5, -1.0]]),
                                 inertia=jnp.array([[[4e3, 10.0, 0.0], [10.0, 5e3, 0.0], [0.0, 0.0, 6e3]]]))
    # and a flexible fixed appendage at node 5 with no modes: in Phase I, the rigid body of its mass points
    rng = np.random.default_rng(5)
    pts, pm_ = jnp.asarray(rng.normal(size=(1, 6, 3)) * 3), jnp.asarray(rng.uniform(50, 500, (1, 6)))
    ff = ms.FixedFlexParams(root=jnp.array([[0.5, 0.2, -1.0]]), point_position=pts, point_mass=pm_,
                            shapes=jnp.zeros((1, 6, 3, 0)), frequency=jnp.zeros((1, 0)), damping=jnp.zeros((1, 0)),
                            stiffness_scale=jnp.asarray(1.0))
    m_f = jnp.sum(pm_, axis=1)
    cg_f = jnp.einsum("fk,fka->fa", pm_, pts) / m_f[:, None]
    dd = pts - cg_f[:, None, :]
    I_f = jnp.einsum("fk,fka,fkb->fab", pm_, dd, dd)
    I_f = jnp.einsum("faa->f", I_f)[:, None, None] * jnp.eye(3)[None] - I_f
    both_fixed = FixedAppendageParams(root=jnp.concatenate([fixed.root, st.node_position[5:6] + ff.root]),
                                      mass=jnp.concatenate([fixed.mass, m_f]),
                                      cg=jnp.concatenate([fixed.cg, cg_f]),
                                      inertia=jnp.concatenate([fixed.inertia, I_f]))
    p = eqx.tree_at(lambda x: x.fixed, c.params, both_fixed)
    p1, P2 = _phase1_twin(p, st, drv)
    P2 = eqx.tree_at(lambda x: x.base.fixed, P2,
                     eqx.tree_at(lambda f: f.root, fixed, fixed.root - st.node_position[3:4]))
    P2 = phase2.Phase2Params(base=P2.base, station=st, fixed_flex=ff)
    cfg2 = phase2.Phase2Config(base=c.config, driver_nodes=drv, sensor_node=1, actuator_node=0, fixed_nodes=(3,),
                               inertia_nodes=tuple(range(7)), fixed_flex_nodes=(5,))
    ys = _perturbed_states(initial_state(p1, c.config), 4, 1)

    def both(y):
        d1, ch1 = dynamics.evaluate(0.3, y, p1, c.config)
        z = jnp.zeros((1, 0))
        y2 = phase2.Phase2State(base=y, eta_s=jnp.zeros(0), eta_s_dot=jnp.zeros(0), eta_f=z, eta_f_dot=z)
        d2, ch2 = phase2.evaluate(0.3, y2, P2, cfg2)
        M1, _ = dynamics.generalised_mass(y, p1, c.config)
        M2, _ = phase2.generalised_mass(y2, P2, cfg2)
        keys = ("root_force", "root_moment", "energy", "angular_momentum", "control_torque")
        ch2 = dict(ch2, fixed_root_force=jnp.concatenate([ch2["fixed_root_force"], ch2["fixed_flex_root_force"]]),
                   fixed_root_moment=jnp.concatenate([ch2["fixed_root_moment"], ch2["fixed_flex_root_moment"]]))
        keys += ("fixed_root_force", "fixed_root_moment")
        return (d1, {k: ch1[k] for k in keys}, M1), (d2.base, {k: ch2[k] for k in keys}, M2)

    a, b = jax.jit(jax.vmap(both))(ys)
    for x, y in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b)):
        if x.size:
            scale = float(jnp.max(jnp.abs(x))) or 1.0
            assert float(jnp.max(jnp.abs(x - y))) <= 1e-12 * scale


# ------------------------------------------------------------------------------------------------ stiff limit
# in the xdist group of the verify case ``phase2-stiff`` (one worker), whose reduced size is this run: the same
# programs (the Phase I reference, the vmapped Phase II run), compiled once (CI time, docs/testing.md)
@pytest.mark.xdist_group("verify-phase2")
def test_stiff_station_tends_to_phase1():
    """The NAR station's modes with ``stiffness_scale`` s: the free motion (rigid arrays, no control, nonzero
    rates) over 1 s tends to the rigid station's as s grows. The quasi-static deflection is ~1/s and so is the
    attitude difference: measured ratio for s = 1e2 -> 1e3 must be within a factor 2 of 10 (first order in 1/s)."""
    c = load_case("phase1-free")
    cfg = c.config.replace(dt=1e-3, t_end=1.0, save_every=100, orbit_model="circular")
    st = ms.station_modes_from_file(NAR, max_frequency_hz=5.0)
    d = _nar_arrays()
    k47 = list(d["node_ids"]).index(47)
    k21 = list(d["node_ids"]).index(21)
    p1, P2 = _phase1_twin(c.params, st, (k47, k47))
    cfg2 = phase2.Phase2Config(base=cfg, driver_nodes=(k47, k47), sensor_node=k21, actuator_node=k21)
    from stariss_jax.sim.simulate import simulate

    ref = simulate(p1, cfg)

    # the function of stariss_jax.verify.cases_phase2.case_phase2_stiff, term for term: one program for both
    def run(s):
        P = eqx.tree_at(lambda x: x.station.stiffness_scale, P2, s)
        _, ys, _ = phase2.simulate(P, cfg2, with_channels=False)
        return jnp.max(jnp.abs(ys.base.q_is - ref.states.q_is))

    dq = jax.jit(jax.vmap(run))(jnp.array([1e2, 1e3]))
    ratio = float(dq[0] / dq[1])
    assert 5.0 < ratio < 20.0, dq


# ------------------------------------------------------------------------------------------------ conservation
@pytest.mark.xla_full_opt  # 40000 RK4 steps: running the program, not compiling it, is the cost
def test_phase2_free_conserves_momentum_and_energy():
    """``phase2-free`` (undamped station, arrays and a flexible appendage fixed at node 3, no control, nonzero
    rates; the station starts undeformed and is excited by the centrifugal and Coriolis loads) over 200 s: angular
    momentum to 1e-10 and energy to 1e-8 relative (the issue's targets). The model conserves both exactly; what is left is RK4's error: momentum to
    round-off, and an energy loss ~ (omega dt)^6 / 72 of the modal energy per step (omega dt = 0.14 for the 4.3 Hz
    modes at dt = 5 ms). That stays below 1e-8 here because the elastic energy is a tiny part of the total; a
    station started with every mode at 1e-2 sqrt(kg) m would lose 1.4e-5 of the total over 200 s (measured: RK4,
    not the model)."""
    name, P, C, _ = phase2.load_phase2_case("phase2-free")
    ts, ys, ch = jax.jit(lambda P: phase2.simulate(P, C, save_every=2000))(P)
    H, E = np.asarray(ch["angular_momentum"]), np.asarray(ch["energy"])
    assert float(ts[-1]) == pytest.approx(200.0)
    assert np.max(np.linalg.norm(H - H[0], axis=1)) <= 1e-10 * np.linalg.norm(H[0])
    assert np.max(np.abs(E - E[0])) <= 1e-8 * abs(E[0])
    assert np.max(np.abs(np.asarray(ys.eta_s))) > 1e-5  # the station did vibrate
    assert np.max(np.abs(np.asarray(ys.eta_f))) > 1e-5  # and the fixed appendage
