"""The Phase II NumPy references (issue 11): the mass-point flexible-station reference
(:mod:`stariss_jax.reference.flex_station`) and the corrected 4.2.4 block twin (:mod:`stariss_jax.reference.phase2_blocks`).

Independent checks only: the Phase I mass-point reference (a separate, older code) for N_s = 0; conservation laws of
free motion (energy, linear and angular momentum) integrated by SciPy's DOP853; the twin (closed-form blocks) against
the reference (particle kinematics summed into Kane's equations), which share only the input numbers; the T-beam twin
against the scalar component-mode code of ``reference.tbeam``. The verify cases ``phase2-cms`` and ``tbeam-6-1-3``
(run reduced by tests/test_verify_all.py) compare the twin with one-piece FE models and the direct FE transient.
All data are random but seeded; no JAX is imported here.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from stariss_jax.reference.flex_points import FlexPoints, FlexPointsReference
from stariss_jax.reference.flex_station import FixedAppendage, FlexStationReference, StationModes, so3_exp, \
    station_from_modes, station_from_rigid
from stariss_jax.reference.phase1 import MIRROR, Phase1Data, tilde
from stariss_jax.reference.phase2_blocks import Phase2Blocks

# rigid state layout of Phase1Reference: R0 0:3, R0' 3:6, C0 6:15, w0 15:18, theta 18:22, w_hat 22:26, controls 26:41
W0, WHAT, NR = slice(15, 18), slice(22, 26), 41


def _spd(rng, s):
    A = rng.normal(size=(3, 3))
    return s * (A @ A.T + 3 * np.eye(3))


def _data(rng, locks=((False, False), (False, False))):
    return Phase1Data(
        m0=5000.0, I0=_spd(rng, 2e4), r0=np.array([0.3, -0.2, 0.1]), m_d=np.array([50.0, 60.0]),
        I_d=np.stack([_spd(rng, 5), _spd(rng, 6)]), h=np.array([[1.0, 4.0, 0.5], [1.2, -4.0, 0.3]]),
        r_d=np.array([[0, 0.5, 0.0], [0, -0.4, 0.1]]), l=np.array([[0, 1.0, 0], [0, -1.0, 0]]), KG=np.array([20.0, 25.0]),
        m_a=np.zeros(2), I_a=np.zeros((2, 3, 3)), c_a=np.zeros((2, 3)),
        acs=dict(k_attitude=0.0, k_rate=0.0, tau_lag=1.0, torque_limit=1.0),
        ocs=dict(k_angle=0, k_rate=0, tau_error=1, tau_rate=1, tau_torque=1),
        orbit=dict(altitude=5e5, inclination=0.5, raan=0.1, u0=0.0), sun=dict(gamma=0.3, delta=0.2),
        guidance=dict(alpha_c=0.0, beta_c=0.0, gamma_c=0.0), controller="none", ocs_kind="none", locks=locks)


def _points(rng, N=2, npts=5):
    pos = np.stack([np.c_[rng.uniform(-1, 1, npts), rng.uniform(0.5, 6, npts) * s, rng.uniform(-0.2, 0.2, npts)]
                    for s in (1, -1)])
    return FlexPoints(position=pos, mass=rng.uniform(2, 5, (2, npts)), shapes=rng.normal(size=(2, npts, 3, N)) * 0.3,
                      frequency=rng.uniform(1, 3, (2, N)), damping=np.zeros((2, N)), stiffness_scale=1.0)


def _station(rng, n=4, Ns=3):
    A = rng.normal(size=(n, 3, 3))
    shapes = rng.normal(size=(n, 6, Ns)) * 0.05
    shapes[:, 3:, :] *= 0.3
    return StationModes(rng.normal(size=(n, 3)) * 3, rng.uniform(500, 1500, n),
                        np.einsum("nij,nkj->nik", A, A) * 50 + 100 * np.eye(3), shapes, rng.uniform(2, 6, Ns), np.zeros(Ns))


def _fixed(rng, node, base, nF=2, npts=3):
    return FixedAppendage(node=node, base=base, frame=np.linalg.qr(rng.normal(size=(3, 3)))[0],
                          position=np.c_[np.zeros(npts), np.linspace(0.5, 3, npts), np.zeros(npts)],
                          mass=rng.uniform(3, 6, npts), shapes=rng.normal(size=(npts, 3, nF)) * 0.3,
                          frequency=rng.uniform(1, 4, nF), damping=np.zeros(nF))


def _system(seed=0, locks=((False, False), (False, False)), **kw):
    rng = np.random.default_rng(seed)
    d, pts = _data(rng, locks), _points(rng, **kw)
    st = _station(rng)
    fx = [_fixed(rng, 2, st.position[2] + [0.2, 0.0, 0.0]), _fixed(rng, 3, st.position[3])]
    args = (d, pts, st, [1, 3])
    return rng, FlexStationReference(*args, fixed=fx, cmg_node=0), Phase2Blocks(*args, fixed=fx, cmg_node=0)


def test_so3_map_and_its_left_jacobian():
    # R = exp(t~) is orthogonal with det 1 and R' = (J_l t')~ R: checked against central differences of R along a
    # path (step 1e-5: truncation 1e-10, round-off 1e-11), on both branches (|t| below and above the series switch)
    rng = np.random.default_rng(3)
    for scale in (1e-3, 0.7):
        t, td = rng.normal(size=3) * scale, rng.normal(size=3)
        R, Jl = so3_exp(t)
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-15) and np.linalg.det(R) == pytest.approx(1.0, abs=1e-14)
        h = 1e-5
        Rd = (so3_exp(t + h * td)[0] - so3_exp(t - h * td)[0]) / (2 * h)
        np.testing.assert_allclose(Rd @ R.T, tilde(Jl @ td), atol=1e-9)


def test_no_station_modes_equals_the_phase1_mass_point_reference():
    # N_s = 0 and the station as one node at Phase I's CG: the same Kane equations as FlexPointsReference (an older,
    # separate code), to round-off (1e-13 of the largest derivative), at a random state, also with one locked axis;
    # energy, angular momentum and root loads likewise
    for locks in (((False, False), (False, False)), ((True, False), (False, True))):
        rng = np.random.default_rng(1)
        d, pts = _data(rng, locks), _points(rng)
        ref0 = FlexPointsReference(d, pts)
        ref1 = FlexStationReference(d, pts, station_from_rigid(d.m0, d.I0, d.r0), [0, 0])
        y = ref0.initial((0.1, 0.2, -0.1), rng.normal(size=3) * 0.01, [[0.2, 0.3], [-0.1, 0.4]],
                         [[0.01, 0.02], [-0.01, 0.03]], False, eta=rng.normal(size=(2, 2)) * 0.1,
                         etad=rng.normal(size=(2, 2)) * 0.1)
        y[0:6] = rng.normal(size=6)
        y1 = np.concatenate([y, np.zeros(0)])
        f0, f1 = ref0.rhs(0.0, y), ref1.rhs(0.0, y1)
        assert np.max(np.abs(f0 - f1)) < 1e-13 * np.max(np.abs(f0))
        o0, o1 = ref0.outputs(0.0, y), ref1.outputs(0.0, y1)
        assert o1["energy"] == pytest.approx(o0["energy"], rel=1e-14)
        np.testing.assert_allclose(o1["angular_momentum"], o0["angular_momentum"], rtol=1e-13)
        np.testing.assert_allclose(o1["root_moment"], o0["root_moment"], atol=1e-12 * np.abs(o0["root_moment"]).max())
        np.testing.assert_allclose(o1["constraint_torque"], o0["constraint_torque"], atol=1e-9)


def test_free_motion_conserves_energy_and_momentum():
    # free flexible station (4 nodes, 3 modes with finite node rotations) + two arrays on their drivers + two fixed
    # appendages, no damping, no control: kinetic + elastic energy, linear and angular momentum (ECI, about the CG)
    # are invariants of the exact equations. DOP853 at rtol = atol = 1e-10 over 1 s (about 2 periods of the slowest
    # mode): the observed drifts are ~1e-12 relative; the bound 1e-9 (energy) and 1e-10 (momenta, relative to their
    # magnitude) leaves margin for the integrator's global error, which is what limits them
    rng, ref, _ = _system(4, N=1, npts=3)
    y = ref.initial((0.1, 0.2, -0.1), 0.0, [[0.2, 0.3], [-0.1, 0.4]], [[0.02, 0.05], [-0.03, 0.04]], False,
                    eta=rng.normal(size=(2, 1)) * 0.1, etad=rng.normal(size=(2, 1)) * 0.1,
                    eta_s=rng.normal(size=3) * 0.5, etad_s=rng.normal(size=3), eta_F=rng.normal(size=4) * 0.1,
                    etad_F=rng.normal(size=4) * 0.1)
    y[W0] = rng.normal(size=3) * 0.1
    y[3:6] = rng.normal(size=3) * 0.1
    o0 = ref.outputs(0.0, y)
    assert np.abs(o0["angular_momentum"]).max() > 100 and o0["energy"] > 100  # a non-trivial motion
    sol = solve_ivp(ref.rhs, (0.0, 1.0), y, method="DOP853", rtol=1e-10, atol=1e-10)
    assert sol.success
    o1 = ref.outputs(sol.t[-1], sol.y[:, -1])
    assert abs(o1["energy"] - o0["energy"]) < 1e-9 * o0["energy"]
    H, P = np.linalg.norm(o0["angular_momentum"]), np.linalg.norm(o0["linear_momentum"])
    assert np.linalg.norm(o1["angular_momentum"] - o0["angular_momentum"]) < 1e-10 * H
    assert np.linalg.norm(o1["linear_momentum"] - o0["linear_momentum"]) < 1e-10 * P
    # the station really deformed and turned its nodes (so the test exercises the node-frame terms)
    assert np.max(np.abs(sol.y[NR + 4:NR + 7, :])) > 0.3


def _rest_state(ref, rng):
    """Undeformed, all rates zero, driver angles and R0 non-zero (the orbit rate removed)."""
    y = ref.initial((0.1, 0.2, -0.1), 0.0, [[0.2, 0.3], [-0.1, 0.4]], [[0, 0], [0, 0]], False)
    y[0:3] = rng.normal(size=3)
    y[W0] = 0.0
    return y


def test_block_twin_equals_the_reference_at_rest():
    # eta = 0 and zero rates: the twin's closed-form blocks (4.2.4 corrected) are the reference's Kane mass matrix
    # (1e-14 of its largest entry: sums of the same products in another order) and the accelerations under a CMG
    # torque at a node and drive torques agree to round-off. M is symmetric (correction 1: M21 = M12^T) and the
    # array modes load the driver rows (correction 3: M13's driver rows are M31's driver columns transposed, non-zero)
    for locks in (((False, False), (False, False)), ((False, True), (True, False))):
        rng, ref, tw = _system(0, locks=locks)
        s = ref.unpack(_rest_state(ref, rng))
        T, tau = rng.normal(size=3) * 100, rng.normal(size=(2, 2)) * 10
        Mr, rhs, _, _ = ref.mass_and_forces(s, T, tau)
        Mt = tw.mass_matrix(s["theta"], s["R0"])
        assert np.max(np.abs(Mr - Mt)) < 1e-14 * np.max(np.abs(Mr))
        np.testing.assert_allclose(Mt, Mt.T, atol=1e-14 * np.max(np.abs(Mt)))
        np.testing.assert_allclose(rhs, tw.applied(T, tau, R0=s["R0"]), atol=1e-12 * np.max(np.abs(rhs)))
        zr, _, _ = ref.kane(s, T, tau)
        zt = tw.accelerations(s, T, tau)
        assert np.max(np.abs(zr - zt)) < 1e-12 * np.max(np.abs(zr))
        # loads of a jet fixed at an offset from node 2 (P1 and P2 = (G' - d~ G'')^T F + G''^T T) and the fixed
        # appendages' root loads (linear in the accelerations at rest: exact)
        ext = [(2, np.array([0.3, -0.5, 0.2]), rng.normal(size=3) * 50, rng.normal(size=3) * 20)]
        _, rhs_e, _, _ = ref.mass_and_forces(s, T, tau, external=ext)
        np.testing.assert_allclose(rhs_e, tw.applied(T, tau, ext, R0=s["R0"]), atol=1e-12 * np.max(np.abs(rhs_e)))
        base_controls = ref.controls
        ref.controls = lambda t, s_: dict(base_controls(t, s_), T=T, tau=tau)  # the same loads in outputs()
        out = ref.outputs(0.0, ref.pack(s))
        ref.controls = base_controls
        zr0, _, _ = ref.kane(s, T, tau)
        assert np.abs(out["fixed_root_force"]).max() > 1e-2  # non-trivial loads (0.12 N here)
        for f in range(2):
            Ft, Mt_ = tw.fixed_root_loads(f, zr0, s["R0"])
            np.testing.assert_allclose(out["fixed_root_force"][f], Ft, atol=1e-12 * (1 + np.abs(Ft).max()))
            np.testing.assert_allclose(out["fixed_root_moment"][f], Mt_, atol=1e-12 * (1 + np.abs(Mt_).max()))
        b = tw.blocks(s["theta"], s["R0"])
        tol = 1e-14 * np.max(np.abs(Mt))  # T^T A T is symmetric up to the summation order
        np.testing.assert_allclose(b["M21"], b["M12"].T, atol=tol)
        np.testing.assert_allclose(b["M13"][6:10], b["M31"][:, 6:10].T, atol=tol)
        assert np.max(np.abs(b["M13"][6:10])) > 1e-3 * np.max(np.abs(b["M13"]))
        assert np.max(np.abs(b["M12"][6:10])) > 1e-3 * np.max(np.abs(b["M12"]))  # driver rows of M12 (correction 1)


def test_printed_drive_torque_term_in_p2_would_be_wrong():
    # correction 5: the report's P2 adds G''_RJ (-T_J). With it the twin no longer equals the exact reference: only
    # a drive torque acts, the system is at rest, so the exact accelerations are those of the twin without the term
    rng, ref, tw = _system(2)
    s = ref.unpack(_rest_state(ref, rng))
    tau = np.array([[30.0, -20.0], [15.0, 25.0]])
    zr, _, _ = ref.kane(s, np.zeros(3), tau)
    M = tw.mass_matrix(s["theta"], s["R0"])
    P = tw.applied(np.zeros(3), tau, R0=s["R0"])
    assert np.max(np.abs(np.linalg.solve(M, P) - zr)) < 1e-12 * np.max(np.abs(zr))
    Pr = P.copy()
    for J in range(2):
        C, _ = tw.driver_map(J, s["theta"][J])
        axes = np.stack([np.array([1.0, 0.0, 0.0]), C @ MIRROR[J] @ np.array([0.0, 0.0, 1.0])])  # roll, vane
        Pr[tw.s_cols] -= tw.st.shapes[tw.array_nodes[J], 3:, :].T @ (axes.T @ tau[J])
    assert np.max(np.abs(np.linalg.solve(M, Pr) - zr)) > 1e-3 * np.max(np.abs(zr))


def test_block_twin_agrees_to_second_order_at_small_states():
    # all rates, modal coordinates and loads O(eps): the twin (M at eta = 0, velocity products dropped, the report's
    # linearisation) differs from the exact reference by O(eps^2) while the accelerations are O(eps), so the relative
    # difference is O(eps): below 5 eps at eps = 1e-3 (observed 1.6 eps) and halving with eps (ratio 2 +- 5 %)
    rng, ref, tw = _system(0)
    y = _rest_state(ref, rng)
    T, tau = rng.normal(size=3) * 100, rng.normal(size=(2, 2)) * 10
    errs = []
    for eps in (1e-3, 5e-4):
        r2 = np.random.default_rng(5)
        y2 = y.copy()
        y2[3:6] = r2.normal(size=3) * eps
        y2[W0] = r2.normal(size=3) * eps
        y2[WHAT] = r2.normal(size=4) * eps
        y2[NR:] = r2.normal(size=len(y2) - NR) * eps
        s2 = ref.unpack(y2)
        zr, _, _ = ref.kane(s2, T * eps, tau * eps)
        zt = tw.accelerations(s2, T * eps, tau * eps)
        errs.append(np.max(np.abs(zr - zt)) / np.max(np.abs(zr)))
    assert errs[0] < 5e-3
    assert errs[0] / errs[1] == pytest.approx(2.0, rel=0.05)


def test_free_free_station_modes_have_no_rigid_coupling():
    # correction 6 / report 4.2.5.1: for true free-free elastic modes (the CMS station of the phase2-cms case, from the
    # SciPy reference assembly) the station's own rigid-elastic coupling vanishes (1e-10 of sqrt(mass) scale)
    from stariss_jax.verify.cases_phase2_ref import cms_components, cms_example, cms_twin

    ex = cms_example(4, 2)
    tw = cms_twin(ex, cms_components(ex), 6, 2)
    lin, ang = tw.station_rigid_coupling()
    m = tw.st.mass.sum()
    assert np.max(np.abs(lin)) < 1e-10 * np.sqrt(m) and np.max(np.abs(ang)) < 1e-10 * np.sqrt(m) * 12.0  # lever arms up to 12 m
    st = tw.st
    G1, G2 = st.shapes[:, :3, :], st.shapes[:, 3:, :]
    gm = np.einsum("i,ian,iam->nm", st.mass, G1, G1) + np.einsum("ian,iab,ibm->nm", G2, st.inertia, G2)
    np.testing.assert_allclose(gm, np.eye(6), atol=1e-12)  # mass-normalised: the station's own part of M22


def test_tbeam_twin_small_size_equals_the_scalar_component_mode_code():
    # the report's small size (rigid centre + 1 cantilever mode per appendage): the 3-D block twin and the scalar
    # X-only CMS of reference.tbeam use the same Ritz basis, so the root moment histories agree to 1e-9 of the peak
    from stariss_jax.paths import data_dir
    from stariss_jax.reference import tbeam
    from stariss_jax.reference import tbeam_phase2 as tp2
    from stariss_jax.structures import io

    spec = io.load_spec(data_dir() / "structures" / "tbeam-6-1-3" / "model.toml")
    t = np.linspace(0.0, 3.0, 61)
    tw, info = tp2.tbeam_twin(spec, 0, 1)
    r = tp2.step_response(tw, info, 0, [10.0, 0.0, 0.0], t)
    c = tbeam.component_mode_transient(spec, 0, 0, 10.0, t, 1, 1)
    peak = np.max(np.abs(c["moment_acc"]))
    assert np.max(np.abs(r["moment"] - c["moment_acc"])) < 1e-9 * peak
    assert np.max(np.abs(r["shear"] - c["shear_acc"])) < 1e-9 * np.max(np.abs(c["shear_acc"]))


def test_station_from_modes_drops_rigid_modes_and_checks_orthogonality():
    # modal data in the modes.npz form (the CMS station's free-free modes from the SciPy reference assembly): six
    # rigid modes dropped; the elastic ones are orthogonal to the rigid motions about any origin (1e-8); a mode
    # polluted by a rigid translation, a missing field and a wrong rigid count are rejected by name
    from stariss_jax.verify.cases_phase2_ref import cms_components, cms_example

    ex = cms_example(4, 2)
    w, shapes, m, J = cms_components(ex)["station"]
    data = {"node_xyz": ex["Xs"], "node_mass": m, "node_inertia": J, "shapes": shapes, "omega": w}
    st = station_from_modes(data, n_modes=5, damping=0.01, origin=[1.0, 2.0, 0.0])
    np.testing.assert_allclose(st.frequency, w[6:11])
    assert st.n_modes == 5 and np.all(st.damping == 0.01)
    bad = dict(data, shapes=shapes.copy())
    bad["shapes"][:, 0, 7] += 1e-3  # rigid x-translation added to elastic mode 7
    with pytest.raises(ValueError, match="shapes.*mode 7"):
        station_from_modes(bad)
    with pytest.raises(ValueError, match="node_mass"):
        station_from_modes({k: v for k, v in data.items() if k != "node_mass"})
    with pytest.raises(ValueError, match="omega"):
        station_from_modes(dict(data, omega=np.r_[w[:5], 1.0, w[6:]]))


def test_stiff_station_tends_to_the_rigid_station():
    # issue 11's limit: the locked linear system of the CMS structure with the station's modal stiffness scaled by s
    # tends to the rigid-station system (N_s = 0, same appendages, Phase I's form) as s grows; the frequency change is
    # a static-correction effect O(1/s) (the elastic station adds a flexibility ~ 1/(s omega_s^2) in series with the
    # appendages), so it must fall by ~10x per decade of s (checked 7x..13x), below 1e-4 at s = 1e4
    from stariss_jax.verify.cases_phase2_ref import cms_components, cms_example, cms_frequencies, cms_twin

    ex = cms_example(4, 2)
    comps = cms_components(ex)
    rigid = cms_frequencies(cms_twin(ex, comps, 0, 2))
    errs = []
    for s in (1e2, 1e3, 1e4):
        tw = cms_twin(ex, comps, 18, 2)
        tw.st.frequency = tw.st.frequency * np.sqrt(s)
        w = cms_frequencies(tw)[:len(rigid)]
        errs.append(np.max(np.abs(w - rigid) / rigid))
    assert errs[-1] < 1e-4
    for a, b in zip(errs, errs[1:]):
        assert 7.0 < a / b < 13.0
