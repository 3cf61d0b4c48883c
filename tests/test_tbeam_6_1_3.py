"""The T-beam of report 6.1.3: the rebuilt structure (data/structures/tbeam-6-1-3) and its reference transient.

Independent checks: the structure built with the JAX structures API against the SciPy reference assembly; the two
uncoupled 1 Hz conditions against the exact discrete (lumped chain) and continuous closed forms; the DOP853 direct
transient in physical coordinates against the exact modal superposition; momentum (free-free: total impulse F t);
the rigid-centre + one-mode closed form against the FE T with a rigid centre.
"""

import sys

import equinox as eqx
import numpy as np
import pytest

from stariss_jax.paths import data_dir
from stariss_jax.reference import structures_ref as sref
from stariss_jax.reference import tbeam
from stariss_jax.structures import assembly as asm
from stariss_jax.structures import io, modal
from stariss_jax.units import quantity_to_si

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

FOLDER = data_dir() / "structures" / "tbeam-6-1-3"


@pytest.fixture(scope="module")
def spec():
    return io.load_spec(FOLDER / "model.toml")


@pytest.fixture(scope="module")
def load():
    d = tomllib.loads((FOLDER / "transient.toml").read_text())
    return {"node": d["force"]["node"] - 1, "dof": 0, "force": float(quantity_to_si(d["force"]["value"], "force", "N")),
            "t_end": float(quantity_to_si(d["time"]["t_end"], "t_end", "s"))}


def test_model_has_79_mass_points_and_the_jax_api_matches_the_reference(spec):
    K, M = sref.assemble_ref(spec)
    m_node = np.diag(M)[0::6]
    assert np.count_nonzero(m_node > 0) == 79
    assert m_node.sum() == pytest.approx(200.0, rel=1e-12)  # 10 kg/m x (10 + 2 x 5) m
    s = io.structure_from_spec(spec)
    res = eqx.filter_jit(modal.modal_analysis)(s, 12)
    w_all, _ = sref.modes_ref(spec)
    w_ref = w_all[:12]
    # same structure through the JAX API and the SciPy reference: 1e-9 relative on the elastic frequencies (eigh of
    # the same matrices). The rigid translation's eigenvalue is zero up to round-off, which is relative to the
    # largest eigenvalue: |lambda_0| <= c eps lambda_max (c = 100 for the assembly and the condensation of the
    # massless DOFs). Here lambda_max = 2.4e7 (rad/s)^2, so |omega_0| <= sqrt(100 eps lambda_max) = 7e-4 rad/s,
    # 2e-4 of the first elastic frequency (3.86 rad/s); session 9 saw 4.9e-5 rad/s (SciPy: lambda_0 = -6e-10).
    np.testing.assert_allclose(np.asarray(res.omega)[1:], w_ref[1:], rtol=1e-9)
    assert float(res.omega[0]) ** 2 <= 100.0 * np.finfo(float).eps * w_all[-1] ** 2


def test_uncoupled_frequencies_are_1_hz(spec):
    # centre beam alone, free-free axial: the lumped chain of N equal elements with half masses at the ends has
    # exactly w_k = (2 c / h) sin(k pi / 2N) (discrete closed form), 0.99971 Hz for k = 1 against the continuous 1 Hz
    X = np.asarray(spec["nodes"])
    b = spec["beams"]
    nc = 38
    centre = asm.make_structure(X[:nc + 1], beams=asm.Beams([(i, i + 1) for i in range(nc)], EA=b["EA"][0],
                                                            EIy=1.0, EIz=1.0, GJ=1.0, mass_per_length=10.0,
                                                            ref=(0.0, 1.0, 0.0)),
                                active={i: "x" for i in range(nc + 1)})
    w = np.asarray(eqx.filter_jit(modal.modal_analysis)(centre, 3).omega)
    c = np.sqrt(b["EA"][0] / 10.0)
    h = 10.0 / nc
    assert w[1] / (2 * np.pi) == pytest.approx(2 * c / h * np.sin(np.pi / (2 * nc)) / (2 * np.pi), rel=1e-10)
    assert w[1] / (2 * np.pi) == pytest.approx(1.0, rel=3e-4)
    # appendage alone, cantilever: the 20-element lumped FE against the continuous 1 Hz (lumped mass, no rotary
    # inertia: 1.15e-3 low)
    na = 20
    Xa = np.zeros((na + 1, 3))
    Xa[:, 1] = np.linspace(0.0, 5.0, na + 1)
    app = asm.make_structure(Xa, beams=asm.Beams([(i, i + 1) for i in range(na)], EA=1e6, EIy=b["EIy"][-1],
                                                 EIz=b["EIz"][-1], GJ=1.0, mass_per_length=10.0, ref=(1.0, 0.0, 0.0)),
                             fixed=[(0, "all")], active={i: "x rz" for i in range(na + 1)})
    wa = float(eqx.filter_jit(modal.modal_analysis)(app, 2).omega[0]) / (2 * np.pi)
    assert wa == pytest.approx(1.0, rel=1.5e-3)


def test_direct_transient_matches_modal_superposition_and_momentum(spec, load):
    # DOP853 (rtol 1e-12) in physical coordinates against the exact step response mode by mode over 0..10 s: 1e-7
    # of the peak displacement; 1e-6 of the peak root loads (element end forces weigh the high modes, up to ~400 Hz,
    # where the integrator's relative error is largest)
    t = np.linspace(0.0, load["t_end"], 401)
    args = (spec, load["node"], load["dof"], load["force"], t)
    _, u_d = tbeam.direct_transient(*args, rtol=1e-12, atol=1e-15)
    _, u_m = tbeam.modal_superposition(*args)
    assert np.max(np.abs(u_d - u_m)) < 1e-7 * np.max(np.abs(u_m))
    S_d, M_d = tbeam.root_loads(spec, u_d)
    S_m, M_m = tbeam.root_loads(spec, u_m)
    assert np.max(np.abs(M_d - M_m)) < 1e-6 * np.max(np.abs(M_m))
    assert np.max(np.abs(S_d - S_m)) < 1e-6 * np.max(np.abs(S_m))
    # free-free: sum m_i x_i = F t^2 / 2 (impulse), 1e-8 relative
    _, M = sref.assemble_ref(spec)
    m_node = np.diag(M)[0::6]
    first = np.sum(u_d[:, 0::6] * m_node[None, :], axis=1)
    np.testing.assert_allclose(first[1:], load["force"] * t[1:] ** 2 / 2, rtol=1e-8)
    # the +Y and -Y appendages carry the same loads (symmetry), to 1e-5 of the peak: the high appendage modes come in
    # nearly degenerate symmetric/antisymmetric pairs (weakly coupled through the junction), so eigh mixes them at
    # eps ||K|| / gap (observed 9e-7 of the peak shear) and DOP853 excites the unloaded antisymmetric ones likewise
    for u, tol in ((u_m, 1e-5), (u_d, 1e-5)):
        S1, M1 = tbeam.root_loads(spec, u)
        S2, M2 = tbeam.root_loads(spec, u, element=(38, 59))
        np.testing.assert_allclose(S2, S1, atol=tol * np.max(np.abs(S1)))
        np.testing.assert_allclose(M2, -M1, atol=tol * np.max(np.abs(M1)))  # mirror image: Z moment changes sign


def test_rigid_centre_one_mode_closed_form(spec):
    # report's first comparison (Figure 6-7): rigid centre + 1 cantilever mode per appendage. Its coupled frequency is
    # a one-mode Rayleigh-Ritz estimate of the T with a rigid centre: it must lie above the FE T with a (nearly) rigid
    # centre beam (EA x 1e4) and within 1 % of it (Table 6-1 shows the 1-mode estimate is 0.5-1 % high for a
    # free-free beam; the lumped FE appendage is 1.15e-3 low)
    stiff = dict(spec)
    b = dict(spec["beams"])
    b["EA"] = np.where(np.arange(len(b["EA"])) < 38, b["EA"] * 1e4, b["EA"])
    stiff["beams"] = b
    w_fe, P = sref.modes_ref(stiff, 6)
    # keep the symmetric modes (both appendage tips deflect alike): the model's antisymmetric modes have the junction
    # rotation held (it is the symmetric reduction, README) and are not excited by the axial load
    sym = np.abs(P[6 * 58] - P[6 * 78]) < 1e-6 * np.abs(P[6 * 58]) + 1e-12
    w_fe = w_fe[sym]
    ref = tbeam.rigid_centre_one_mode(m_centre=100.0, mu=10.0, L_a=5.0, EI=spec["beams"]["EIy"][-1], force=10.0,
                                      t=np.linspace(0, 5, 11))
    assert ref["omega_cantilever"] / (2 * np.pi) == pytest.approx(1.0, rel=1e-9)
    assert ref["omega_coupled"] > w_fe[1]
    assert ref["omega_coupled"] == pytest.approx(w_fe[1], rel=1e-2)
    # at t = 0 the appendage moves rigidly with the base: shear = m_a F / m_tot - (its modal part), both closed forms
    # agree with the FE step response's initial shear only through the mass fraction; here check the exact t = 0
    # value of the closed form: a_x(0) = F / (m_tot - 2 L^2), eta''(0) = -L a_x(0)
    beta, l1, _ = tbeam.cantilever_mode_integrals(0)
    L = 10.0 * 5.0 * l1 / np.sqrt(50.0)
    ax0 = 10.0 / (200.0 - 2 * L**2)
    assert ref["shear"][0] == pytest.approx(50.0 * ax0 - L**2 * ax0, rel=1e-12)


def test_report_figure_6_7_discrepancy_is_the_three_point_period_and_recovery_error():
    # the report blames Figure 6-7's amplitude and phase differences on dt = 0.05 s with the NASTRAN algorithm. The
    # rigid-centre + one-mode system (x, eta) integrated with the three-point scheme (dense M, a rigid mode) equals
    # the closed form evaluated at the scheme's discrete frequency (frequency_error) with the oscillating part of the
    # recovered loads scaled by acceleration_amplitude_ratio, to 1e-9 of the peak moment; against the true closed
    # form it is off by ~50 % of the peak after 10 s (phase drift)
    import jax.numpy as jnp

    from stariss_jax.integrate import three_point as tp

    EI, mu, La, mc, F = 19958.97568, 10.0, 5.0, 100.0, 10.0
    beta, l1, l2 = tbeam.cantilever_mode_integrals(0)
    s = np.sqrt(mu * La)
    L, LM = mu * La * l1 / s, mu * La**2 * l2 / s
    w = beta**2 * np.sqrt(EI / (mu * La**4))
    mt = mc + 2 * mu * La
    M = jnp.array([[mt, 2 * L], [2 * L, 2.0]])  # T = m_t x'^2/2 + 2 L x' eta' + eta'^2 (two appendages)
    K = jnp.diag(jnp.array([0.0, 2 * w**2]))
    dt, n = 0.05, 200
    sol = tp.three_point_solve(M, jnp.zeros((2, 2)), K, jnp.zeros(2), jnp.zeros(2), dt, n,
                               force=jnp.tile(jnp.array([F, 0.0]), (n + 1, 1)))
    t, a = np.asarray(sol.ts), np.asarray(sol.a)
    moment = -(mu * La**2 / 2 * a[:, 0] + LM * a[:, 1])
    ex = tbeam.rigid_centre_one_mode(mc, mu, La, EI, F, t)
    wc = ex["omega_coupled"]
    N = 2 * np.pi / (wc * dt)
    mean, amp = np.linalg.lstsq(np.stack([np.ones_like(t), np.cos(wc * t)], 1), ex["moment"], rcond=None)[0]
    pred = mean + float(tp.acceleration_amplitude_ratio(N)) * amp * np.cos(wc * (1 + float(tp.frequency_error(N))) * t)
    peak = np.max(np.abs(ex["moment"]))
    assert np.max(np.abs(moment - pred)[1:-1]) < 1e-9 * peak  # interior points (central differences)
    assert np.max(np.abs(moment - ex["moment"])[1:-1]) > 0.3 * peak


def test_component_mode_synthesis_converges_to_the_direct_transient(spec, load):
    # the report's modal model of the T (free-free centre modes + cantilever appendage modes, the appendage base moving
    # with the junction): with all modes it is the whole T in other coordinates, so its root moment equals the
    # assembled T's modal superposition (1e-6 of the peak: both solutions' eigen-conditioning, see above). Truncated,
    # it is a Rayleigh-Ritz model: the first symmetric frequency lies above the exact one and falls as modes are added.
    # The report's small size (1, 1) is the rigid-centre + one-mode system: its coupled frequency matches the closed
    # form with the continuous cantilever mode to 2e-3 (the 20-element lumped mode is 1.15e-3 low).
    t = np.linspace(0.0, load["t_end"], 201)
    _, u = tbeam.modal_superposition(spec, load["node"], load["dof"], load["force"], t)
    _, M_ref = tbeam.root_loads(spec, u)
    full = tbeam.component_mode_transient(spec, load["node"], load["dof"], load["force"], t, 39, 20)
    peak = np.max(np.abs(M_ref))
    assert np.max(np.abs(full["moment_acc"] - M_ref)) < 1e-6 * peak
    assert np.max(np.abs(tbeam.root_loads(spec, full["u_full"])[1] - M_ref)) < 1e-6 * peak

    def first_symmetric(r):  # skip the rigid mode and the antisymmetric cantilever pair at 0.9989 Hz
        w = r["omega"][1:] / (2 * np.pi)
        return w[np.abs(w - 0.99885) > 1e-3][0]

    f = [first_symmetric(tbeam.component_mode_transient(spec, 0, 0, 10.0, t[:2], nc, na))
         for nc, na in ((11, 2), (20, 5), (39, 20))]
    assert f[0] > f[1] > f[2]
    small = tbeam.component_mode_transient(spec, 0, 0, 10.0, t[:2], 1, 1)
    closed = tbeam.rigid_centre_one_mode(100.0, 10.0, 5.0, spec["beams"]["EIy"][-1], 10.0, t[:2])
    assert first_symmetric(small) * 2 * np.pi == pytest.approx(closed["omega_coupled"], rel=2e-3)
