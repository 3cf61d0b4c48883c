"""The JAX hybrid-coordinate flexible arrays against the NumPy mass-point reference (issue 3).

The reference (:mod:`stariss_jax.reference.flex_points`) shares no dynamics code with the JAX core: it sums the
inertia forces of every mass point each evaluation (no modal integrals), projects them with per-particle
partial velocities in station components (Kane), uses the report's station-side gear speeds and nine direction
cosines, and keeps the drivers as separate rigid bodies; the JAX side assembles the modal integrals once and
adds the arrays to a rigid core through its root-point Jacobians.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from phase1_helpers import case, simple_actuator_view, with_simple_actuators
from stariss_jax.frames.rotations import dcm_from_quat
from stariss_jax.reference.case_files import load_reference_case
from stariss_jax.reference.flex_points import FlexPointsReference, _cross, flex_data_from_params
from stariss_jax.sim.dynamics import evaluate, prepare
from stariss_jax.sim.initial import initial_state
from stariss_jax.sim.simulate import RK4_CHECKPOINT, _solve_states

LOCKS = [
    ((False, False), (False, False)),
    ((True, False), (False, True)),
    ((True, True), (True, True)),
]
#: stiffness scale per lock pattern (s and sqrt(s) enter the elastic and damping forces)
SCALES = [1.0, 1.7, 0.6]


def _reference(name, sets=(), **cfg):
    """The mass-point reference of a built-in case, its inputs read from the case file by the reference's own
    loader (not taken from the JAX Params), so that a unit slip in either loader shows as a disagreement."""
    rc = load_reference_case(name, sets, **cfg)
    return FlexPointsReference(rc.data, rc.points)


def _random_state(y0, rng, config, n_modes):
    """Perturb every leaf (rates, filters, translation, modal coordinates and rates) so that all terms act."""
    locked = np.array(config.locks, dtype=bool)
    q = np.asarray(y0.q_is) + rng.normal(0, 0.05, 4)
    r_i = jnp.asarray(rng.normal(0, 1.0, 3))
    v_s = jnp.asarray(rng.normal(0, 0.01, 3))
    w_s = y0.w_s + jnp.asarray(rng.normal(0, 0.003, 3))
    theta = y0.theta + jnp.asarray(rng.normal(0, 0.3, (2, 2)))
    u = jnp.asarray(np.where(locked, 0.0, rng.normal(0, 0.02, (2, 2))))
    sim_draws = (jnp.asarray(rng.normal(0, 1e-4, 3)), jnp.asarray(rng.normal(0, 1e-3, (2, 2))),
                 jnp.asarray(rng.normal(0, 1e-3, (2, 2))), jnp.asarray(rng.normal(0, 5.0, (2, 2))))
    return y0.__class__(
        r_i=r_i,
        q_is=jnp.asarray(q / np.linalg.norm(q)),
        v_s=v_s,
        w_s=w_s,
        theta=theta,
        u=u,
        eta=jnp.asarray(rng.normal(0, 0.05, (2, n_modes))),
        eta_dot=jnp.asarray(rng.normal(0, 0.2, (2, n_modes))),
        syn=y0.syn,
        syn_dot=y0.syn_dot,
        # the simple actuators' states where the case selects them (the full actuators' states: unused here)
        act=with_simple_actuators(y0.act, *sim_draws),
    )


def _to_reference_state(ref, y, p):
    C0 = np.asarray(dcm_from_quat(y.q_is))
    w0 = np.asarray(y.w_s)
    R0 = C0.T @ np.asarray(y.r_i)
    R0d = np.asarray(y.v_s) - np.cross(w0, R0)  # v = R0' + w x R0
    u = np.asarray(y.u)
    what = np.stack([u[:, 0] * ref.d.KG, u[:, 1]], axis=1)  # the reference's own K_G
    return ref.pack(dict(
        R0=R0, R0d=R0d, C0=C0, w0=w0, theta=np.asarray(y.theta), what=what, **simple_actuator_view(y),
        eta=np.asarray(y.eta),
        etad=np.asarray(y.eta_dot),
    ))


_WORST = {}


def _close(a, b, tol, what):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    err = np.abs(a - b).max() / max(np.abs(b).max(), 1e-300)
    _WORST[what] = max(_WORST.get(what, 0.0), err)
    assert err < tol, f"{what}: relative error {err:.3e} >= {tol:.0e}"
    return err


@pytest.mark.parametrize("locks,scale", list(zip(LOCKS, SCALES)))
def test_instantaneous_dynamics_agree(locks, scale):
    # Same state in both -> every state derivative, the root loads, constraint torques, energy and momentum agree
    # to round-off (observed <= ~1e-13). Bound 1e-10 relative: the reference solves a system whose w_hat columns
    # carry 1/K_G (condition ~K_G^2 = 4.6e7 before its Jacobi equilibration), and the two sum ~150 terms in
    # different orders; 1e-10 leaves that margin while any missing or wrong physical term (a Coriolis term of
    # a 0.2/s modal rate, a deflection-dependent inertia of eta = 0.05) shows at >= 1e-4.
    sets = (f"arrays.stiffness_scale={scale}",)
    p, config = case("phase1-baseline", sets, locks=locks)
    assert float(p.arrays.stiffness_scale) == scale and float(np.abs(np.asarray(p.arrays.damping)).min()) > 0
    ref = _reference("phase1-baseline", sets, locks=locks)
    y0 = initial_state(p, config)
    rng = np.random.default_rng(11)
    ys = [_random_state(y0, rng, config, y0.eta.shape[1]) for _ in range(3)]
    KG = ref.d.KG
    # evaluated eagerly (op by op): after the first call this costs ~1 s per state, against ~40 s to compile a
    # jitted evaluate for every lock pattern
    for t, y in zip((3.0, 40.0, 150.0), ys):
        dj, ch = evaluate(t, y, p, config)
        yr = _to_reference_state(ref, y, p)
        s = ref.unpack(yr)
        dr = ref.unpack(ref.rhs(t, yr))
        out = ref.outputs(t, yr)
        _close(dj.w_s, dr["w0"], 1e-10, "w_s'")
        _close(dj.u, np.stack([dr["what"][:, 0] / KG, dr["what"][:, 1]], axis=1), 1e-10, "u'")
        _close(dj.eta_dot, dr["etad"], 1e-10, "eta''")
        _close(dj.eta, dr["eta"], 1e-15, "eta'")
        _close(dj.theta, dr["theta"], 1e-15, "theta'")
        w0, R0, R0d = s["w0"], s["R0"], s["R0d"]
        a_ref = dr["R0d"] + np.cross(dr["w0"], R0) + 2 * np.cross(w0, R0d) + np.cross(w0, np.cross(w0, R0))
        a_jax = np.asarray(dj.v_s) + np.cross(w0, np.asarray(y.v_s))  # transport theorem
        _close(a_jax, a_ref, 1e-10, "reference-point acceleration")
        for k, v in simple_actuator_view(dj).items():  # lag rates (zero for an actuator the case does not select)
            _close(v, dr[k], 1e-10, k)
        keys = ["root_force", "root_moment", "energy", "angular_momentum", "control_torque", "drive_torque"]
        if any(x for pair in locks for x in pair):
            keys.append("constraint_torque")
        for key in keys:
            _close(ch[key], out[key], 1e-10, key)
    print("worst relative errors so far:", {k: f"{v:.0e}" for k, v in _WORST.items()})


def test_reference_reduces_to_rigid_arrays():
    # Limiting case: with no modes (N = 0) the mass points form rigid arrays with the mass, CG and inertia the
    # points define, so the mass-point reference must reproduce the rigid Phase I reference (the report's
    # A1..A16 form with composite driver + array bodies, itself verified against the JAX rigid core).
    from stariss_jax.reference.flex_points import FlexPoints
    from stariss_jax.reference.phase1 import Phase1Reference

    rc = load_reference_case("phase1-baseline", locks=((True, False), (False, False)))
    data, pts = rc.data, rc.points
    rigid_pts = FlexPoints(position=pts.position, mass=pts.mass, shapes=pts.shapes[..., :0],
                           frequency=pts.frequency[:, :0], damping=pts.damping[:, :0], stiffness_scale=1.0)
    flex = FlexPointsReference(data, rigid_pts)
    rig = Phase1Reference(data)
    ini = rc.initial
    y0 = rig.initial(ini["attitude"], ini["rate_offset"], ini["driver_angles"], np.asarray([[0.3, -0.2], [0.4, 0.1]]),
                     rc.start_on_sun)
    s = rig.unpack(y0)
    s["R0"], s["R0d"], s["w0"] = np.array([0.5, -1.0, 2.0]), np.array([0.01, 0.0, -0.02]), s["w0"] + 0.002
    s["ot"] = np.array([[3.0, -2.0], [1.0, 4.0]])
    y_r = rig.pack(s)
    y_f = flex.pack(dict(s, eta=np.zeros((2, 0)), etad=np.zeros((2, 0))))
    d_r, d_f = rig.rhs(5.0, y_r), flex.rhs(5.0, y_f)
    _close(d_f, d_r, 1e-10, "state derivative")
    o_r, o_f = rig.outputs(5.0, y_r), flex.outputs(5.0, y_f)
    for key in ("root_force", "root_moment", "constraint_torque", "energy", "angular_momentum"):
        _close(o_f[key], o_r[key], 1e-10, key)


def _momentum_and_power(ref, t, y):
    """Exact rates of the total angular momentum (inertial frame) and of the total energy, from the
    reference's accelerations by Newton-Euler sums over bodies and points (not from Kane's projection)."""
    s = ref.unpack(y)
    c = ref.controls(t, s)
    z, _, bodies = ref.kane(s, c["T"], c["tau"])
    u = np.concatenate([s["R0d"], s["w0"], s["what"].reshape(-1), s["etad"].reshape(-1)])
    H_dot, power, mt, mp, ma, scale = np.zeros(3), 0.0, 0.0, np.zeros(3), np.zeros(3), 0.0
    lin = []
    for bd in bodies:
        if bd["kind"] == "rigid":
            a = bd["V"] @ z + bd["a"]
            al = bd["W"] @ z + bd["al"]
            Om = bd["W"] @ u
            H_dot += bd["I"] @ al + _cross(Om, bd["I"] @ Om)  # spin rate (station components, inertial rate)
            power += bd["m"] * (bd["V"] @ u) @ a + Om @ (bd["I"] @ al)
            lin.append((np.atleast_1d(bd["m"]), bd["p"][None], a[None]))
        else:
            a = np.einsum("kai,i->ka", bd["V"], z) + bd["a"]
            v = np.einsum("kai,i->ka", bd["V"], u)
            power += np.sum(bd["m"] * np.sum(v * a, axis=1))
            lin.append((bd["m"], bd["p"], a))
    for m, p, a in lin:
        mt += m.sum()
        mp += m @ p
        ma += m @ a
        scale += np.sum(m * np.abs(a).max(axis=1))
    pc = mp / mt
    for m, p, a in lin:
        H_dot += m @ _cross(p - pc, a)
    power += ref.pts.stiffness_scale * np.sum(ref.mu * ref.pts.frequency**2 * s["eta"] * s["etad"])
    return H_dot, power, ma / scale


def test_reference_free_flexible_conserves_momentum_and_energy():
    # phase1-free-flexible (no control, no damping): the reference's accelerations give zero rate of the total
    # angular momentum, linear momentum and energy at random states (exact Newton-Euler sums; a Kane projection
    # error would show here), and a tight DOP853 integration keeps H and E constant over 5 s of modal motion.
    from scipy.integrate import solve_ivp

    p, config = case("phase1-free-flexible")
    ref = _reference("phase1-free-flexible")
    y0 = initial_state(p, config)
    rng = np.random.default_rng(5)
    for _ in range(3):
        y = _to_reference_state(ref, _random_state(y0, rng, config, y0.eta.shape[1]), p)
        H = ref.outputs(0.0, y)["angular_momentum"]
        H_dot, power, ma = _momentum_and_power(ref, 0.0, y)
        E = ref.outputs(0.0, y)["energy"]
        assert np.abs(H_dot).max() < 1e-12 * np.abs(H).max()  # relative to H per second
        assert abs(power) < 1e-12 * E
        assert np.abs(ma).max() < 1e-12  # total force / sum |m a|
    # trajectory from the case's initial state plus a modal excitation
    ini = p.initial
    N = ref.N
    ya = ref.initial(np.asarray(ini.attitude), np.asarray(ini.rate_offset), np.asarray(ini.driver_angles),
                     np.asarray(ini.driver_rates), config.drivers_start_on_sun, eta=np.full((2, N), 0.01),
                     etad=np.full((2, N), -0.02))
    sol = solve_ivp(ref.rhs, (0.0, 5.0), ya, method="DOP853", rtol=1e-12, atol=1e-14, t_eval=[0.0, 2.5, 5.0])
    assert sol.success
    outs = [ref.outputs(t, sol.y[:, k]) for k, t in enumerate(sol.t)]
    H = np.stack([o["angular_momentum"] for o in outs])
    E = np.array([o["energy"] for o in outs])
    assert np.abs(H - H[0]).max() < 1e-10 * np.abs(H[0]).max()
    assert np.abs(E - E[0]).max() < 1e-9 * E[0]


@pytest.mark.slow
def test_trajectory_baseline_200s():
    # phase1-baseline (simplified CMG with its exact limiter, continuous OCS sun tracking, flexible arrays with
    # 12 damped modes each), circular orbit, 200 s, the same fixed-step RK4 on both sides. dt = 0.025 s: the
    # 0.01 s CMG lag and motor lag need dt < 0.028 s for RK4 stability (dt = 0.05 s diverges). The reference
    # carries its attitude as a quaternion in this run (FlexPointsReference.rk4(attitude="quaternion")), so both
    # apply the same discrete map and differ by round-off only (observed <= ~1e-11 relative). With its own nine
    # direction cosines the RK4 truncation errors of the two attitude variables differ, and the CMG's lead
    # (gain I k_rate / tau_lag ~ 8e8 N m/rad) amplifies that to ~1e-7 relative in the acquisition transient at
    # dt = 0.025 s; halving dt divides it by ~70 (~dt^6): a discretisation difference, not a model one.
    p, config = case("phase1-baseline", dt=0.025, t_end=200.0, save_every=200)
    ts_j, ys_j, _, _, _ = jax.jit(lambda: _solve_states(p, config, None, 0.0, prepare(p, config), RK4_CHECKPOINT))()
    assert all(bool(jnp.all(jnp.isfinite(x))) for x in jax.tree_util.tree_leaves(ys_j))
    rc = load_reference_case("phase1-baseline")
    ref = FlexPointsReference(rc.data, rc.points)
    ini = rc.initial
    y0 = ref.initial(ini["attitude"], ini["rate_offset"], ini["driver_angles"], ini["driver_rates"], rc.start_on_sun)
    ts, ys = ref.rk4(y0, config.dt, config.n_steps, config.save_every, attitude="quaternion")
    np.testing.assert_allclose(np.asarray(ts_j), ts, rtol=0, atol=1e-9)
    st = [ref.unpack(y) for y in ys]
    KG = ref.d.KG
    errs = {}
    errs["w_s"] = _close(ys_j.w_s, np.stack([s["w0"] for s in st]), 1e-8, "w_s")
    errs["theta"] = _close(ys_j.theta, np.stack([s["theta"] for s in st]), 1e-8, "theta")
    u_ref = np.stack([np.stack([s["what"][:, 0] / KG, s["what"][:, 1]], 1) for s in st])
    errs["u"] = _close(ys_j.u, u_ref, 1e-8, "u")
    errs["eta"] = _close(ys_j.eta, np.stack([s["eta"] for s in st]), 1e-8, "eta")
    errs["eta_dot"] = _close(ys_j.eta_dot, np.stack([s["etad"] for s in st]), 1e-8, "eta'")
    C = np.asarray(jax.vmap(dcm_from_quat)(ys_j.q_is))
    errs["C_is"] = _close(C, np.stack([s["C0"] for s in st]), 1e-8, "C_is")
    every = range(0, len(ts), 10)
    ch = [evaluate(float(ts_j[k]), jax.tree_util.tree_map(lambda a: a[k], ys_j), p, config)[1] for k in every]
    outs = [ref.outputs(ts[k], ys[k]) for k in every]
    for key in ("root_force", "root_moment", "control_torque", "drive_torque"):
        errs[key] = _close(np.stack([c[key] for c in ch]), np.stack([o[key] for o in outs]), 1e-8, key)
    print("relative errors after 200 s:", {k: f"{v:.1e}" for k, v in errs.items()})


def test_reference_loader_agrees_with_the_jax_loader():
    """The two loaders read phase1-baseline alike (their conversions are separate code): mass points, modes and
    every rigid input. Elementwise rtol 1e-14: each value is a printed number times a product of <= 5 exact unit
    factors (no sums, no cancellation), so the two sides differ by a few roundings (~1e-15) at most; zeros are
    exact zeros on both sides."""
    p, config = case("phase1-baseline")
    jd, jp = flex_data_from_params(p, config)
    rc = load_reference_case("phase1-baseline")
    for f in ("position", "mass", "shapes", "frequency", "damping"):
        np.testing.assert_allclose(getattr(rc.points, f), getattr(jp, f), rtol=1e-14, atol=0, err_msg=f)
    assert rc.points.stiffness_scale == jp.stiffness_scale
    for f in ("m0", "I0", "r0", "m_d", "I_d", "h", "r_d", "l", "KG", "m_a", "I_a", "c_a"):
        np.testing.assert_allclose(getattr(rc.data, f), getattr(jd, f), rtol=1e-14, atol=0, err_msg=f)
    for group in ("acs", "ocs", "orbit", "sun", "guidance"):
        for k, v in getattr(jd, group).items():
            assert getattr(rc.data, group)[k] == pytest.approx(v, rel=1e-14, abs=0), (group, k)
    assert (rc.data.controller, rc.data.ocs_kind, rc.data.locks) == (jd.controller, jd.ocs_kind, jd.locks)
