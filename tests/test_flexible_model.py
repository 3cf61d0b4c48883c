"""Flexible arrays (issue 3): modal integrals, stand-in data, case loading, ZOH coefficients.

The checks here are instantaneous (no long simulations): direct sums over the mass points of the NPZ file
(NumPy, independent of the JAX tensor contractions), Table 5-5, scipy's ZOH discretisation, closed forms.
"""

from __future__ import annotations

import csv

import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.signal import cont2discrete

from stariss_jax.bodies import flexible
from stariss_jax.paths import data_dir
from stariss_jax.sim.case import CaseError, apply_overrides, builtin_cases, load_case

NPZ = data_dir() / "arrays" / "phase1-standin" / "modes.npz"
FT, LBM = 0.3048, 0.45359237


@pytest.fixture(scope="module")
def standin():
    return dict(np.load(NPZ))


def test_standin_reproduces_table_5_5(standin):
    """Frequencies and participation factors (5.1.1.3 definitions, lines 3922-3928) equal Table 5-5's."""
    rows = list(csv.reader(line for line in open(data_dir() / "structures/phase1-rollup/table_5_5_interaction_modes.csv")
                           if not line.startswith("#")))[1:]
    table = sorted((2 * np.pi * float(r[3]), float(r[4]), r[0], r[1]) for r in rows)
    m, r, S = standin["point_mass"], standin["point_position"], standin["shapes"]
    mu = np.einsum("k,kai,kai->i", m, S, S)
    np.testing.assert_allclose(mu, 1.0, rtol=1e-12)  # mass-normalised
    M = np.einsum("k,kai,kaj->ij", m, S, S)
    np.testing.assert_allclose(M, np.eye(12), atol=1e-12)  # mass-orthogonal
    for i, (w, pct, motion, sym) in enumerate(table):
        assert standin["frequency"][i] == pytest.approx(w, rel=1e-12)
        if motion == "out-of-plane" and sym == "symmetric":  # (sum m phi)^2 / (R_n M), base translation Y_A
            p = np.sum(m * S[:, 1, i]) ** 2 / (mu[i] * m.sum())
        elif motion == "out-of-plane":  # (sum m phi r)^2 / (R_n I): base rotation about the root axis Z_A
            p = np.sum(m * S[:, 1, i] * r[:, 0]) ** 2 / (mu[i] * np.sum(m * r[:, 0] ** 2))
        elif sym == "symmetric":  # in-plane, axial load: translation Z_A
            p = np.sum(m * S[:, 2, i]) ** 2 / (mu[i] * m.sum())
        else:  # in-plane, shear: translation X_A
            p = np.sum(m * S[:, 0, i]) ** 2 / (mu[i] * m.sum())
        assert 100 * p == pytest.approx(pct, rel=1e-9), (i, motion, sym)


def test_standin_mass_properties_match_rigid_plate(standin):
    """Total mass is the rigid case's 3795 lbm; CG at L/2 outward; inertia = the lumped uniform plate.

    A plate lumped at the centres of NX x NZ cells has the continuous plate's moments times (1 - 1/NX^2) (about
    Z_A) and (1 - 1/NZ^2) (about X_A), exactly (sum of squared cell centres).
    """
    rigid = load_case("phase1-rigid").params.arrays
    mass, cg, inertia = (np.asarray(x) for x in flexible.rigid_equivalent(load_case("phase1-standin").params.arrays))
    np.testing.assert_allclose(mass, np.asarray(rigid.mass), rtol=1e-12)
    np.testing.assert_allclose(cg, np.asarray(rigid.cg), atol=1e-12)
    I_rigid = np.asarray(rigid.inertia[0])
    Izz, Ixx = I_rigid[2, 2] * (1 - 1 / 12**2), I_rigid[0, 0] * (1 - 1 / 6**2)
    np.testing.assert_allclose(np.diag(inertia[0]), [Ixx, Ixx + Izz, Izz], rtol=2e-4)  # case file rounds to 6 digits


def test_modal_integrals_against_direct_point_sums(standin):
    """Delta' rows, rigid6 and the second-moment tensor against explicit loops over the mass points."""
    p = load_case("phase1-standin").params.arrays
    integ = flexible.modal_integrals(p)
    m, r, S = standin["point_mass"], standin["point_position"], standin["shapes"]
    P = np.einsum("k,kai->ia", m, S)
    H = np.einsum("k,kai->ia", m, np.cross(r[:, :, None], S, axisa=1, axisb=1, axisc=1))
    np.testing.assert_allclose(np.asarray(integ.delta[1]), np.hstack([P, H]), rtol=1e-12, atol=1e-9)
    I_root = sum(mk * (rk @ rk * np.eye(3) - np.outer(rk, rk)) for mk, rk in zip(m, r))
    first = (m[:, None] * r).sum(0)
    R6 = np.asarray(integ.rigid6[0])
    np.testing.assert_allclose(R6[3:, 3:], I_root, rtol=1e-12, atol=1e-12 * np.abs(I_root).max())
    np.testing.assert_allclose(R6[:3, :3], m.sum() * np.eye(3), rtol=1e-12)
    # force from a base angular acceleration: alpha x S = -S~ alpha
    alpha = np.array([0.3, -0.2, 0.5])
    np.testing.assert_allclose(R6[:3, 3:] @ alpha, np.cross(alpha, first), rtol=1e-12, atol=1e-9)


def test_synthetic_rows_complete_the_rigid_mass(standin):
    """Delta''^T Delta'' + Delta'^T Delta' = the ideal Delta^T Delta (4.1.4.3 intent), Delta'' upper triangular."""
    integ = flexible.modal_integrals(load_case("phase1-standin").params.arrays)
    D1, D2, R6 = (np.asarray(x[0]) for x in (integ.delta, integ.synthetic, integ.rigid6))
    np.testing.assert_allclose(D1.T @ D1 + D2.T @ D2, R6, rtol=1e-10, atol=1e-8 * np.abs(R6).max())
    assert np.allclose(np.tril(D2, -1), 0.0)
    # the cantilever modes carry part, not all, of the rigid mass (residual positive): Table 5-5 participations
    assert np.all(np.diag(D1.T @ D1) < np.diag(R6))


EPS = np.finfo(float).eps


def _sum_cond(*terms):
    """Condition number of a floating-point sum: sum |terms| / |sum| (rounding error ~ eps times this)."""
    return sum(abs(t) for t in terms) / abs(sum(terms))


@pytest.mark.parametrize("w,zeta", [(200.0, 0.8), (31.4, 0.02), (5.0, 0.71)])
def test_zoh_coefficients_match_scipy(w, zeta):
    """JAX's ZOH matrices against scipy's ``cont2discrete`` and against the report's difference equation.

    Tolerance (from the conditioning, not from one machine's result): both sides compute ``expm`` of the
    augmented matrix ``[[A, B], [0, 0]] dt`` by scaling and squaring without balancing, so each one's error is
    normwise, about ``eps ||aug dt||_1 ||E||`` (2^s squarings with 2^s ~ ||aug dt|| / 5.4). In the raw
    coordinates the matrix is badly scaled (``Ad[1, 0] ~ -w^2 dt`` = -85 next to ``Ad[1, 1]`` = 0.033, which is a
    small difference of O(1) terms for w = 200), so an element-wise ``rtol`` on ``Ad[1, 1]`` fails on some CPUs
    (AMD EPYC: 3.3e-12 relative). We compare in the balanced coordinates ``(w q, q', u / w)``, where every entry
    of ``E' = D E D^-1`` is O(1), with the absolute bound ``32 eps max(1, ||aug dt||_1) max|E'|``: 1.0e-12 for
    w = 200 (the EPYC discrepancy, 1.1e-13, is 3.5 of its 32 units: 9x margin), 7e-15 for the other two (no
    squaring needed there). A wrong term in the model changes ``E'`` at O(dt) = 5e-3."""
    dt = 0.005
    Ad, Bd = (np.asarray(x) for x in flexible.zoh_coefficients(jnp.asarray(w), jnp.asarray(zeta), dt))
    A = np.array([[0, 1], [-(w**2), -2 * zeta * w]])
    Ad_ref, Bd_ref, *_ = cont2discrete((A, np.array([[0.0], [1.0]]), np.eye(2), np.zeros((2, 1))), dt, method="zoh")
    aug = np.zeros((3, 3))
    aug[:2, :2], aug[1, 2] = A * dt, dt
    D = np.array([w, 1.0, 1.0 / w])
    bal = lambda Ad_, Bd_: np.hstack([Ad_, Bd_.reshape(2, 1)]) * D[:2, None] / D[None, :]  # noqa: E731
    E_ours, E_ref = bal(Ad, Bd), bal(Ad_ref, Bd_ref[:, 0])
    bound = 32 * EPS * max(1.0, np.abs(aug).sum(0).max()) * np.abs(E_ref).max()
    np.testing.assert_allclose(E_ours, E_ref, rtol=0, atol=bound)
    # the report's difference equation (4.1.4.2) with the corrected a1, a2 (divided by b = w^2): same response
    a = 2 * zeta * w
    al, be = a / 2, np.sqrt(w**2 - (a / 2) ** 2)
    E, c, s = np.exp(-al * dt), np.cos(be * dt), np.sin(be * dt)
    a1 = (1 - E * c - al / be * E * s) / w**2
    a2 = (E**2 - E * c + al / be * E * s) / w**2
    a3, a4 = -2 * E * c, E**2
    x, ys = np.zeros(2), []
    for _ in range(6):  # unit step input: q_n from the state-space form
        ys.append(x[0])
        x = Ad @ x + Bd
    ys.append(x[0])
    rec = [0.0, a1]  # C(0) = 0, C(T) = a1 F(0)
    for n in range(2, 7):
        rec.append(a1 + a2 - a3 * rec[-1] - a4 * rec[-2])
    # normwise over the 7 samples (the first is exactly 0): the closed-form a1, a2 and the recurrence cancel O(1)
    # terms (condition numbers below), each sample of the state-space side is within the balanced bound above
    # divided by w^2; 64 eps x (sum of the condition numbers) bounds the first-order rounding of both
    cond = _sum_cond(1, -E * c, -al / be * E * s) + _sum_cond(E**2, -E * c, al / be * E * s) + 7 * _sum_cond(1, a3, a4)
    np.testing.assert_allclose(ys, rec, rtol=0, atol=64 * EPS * cond * np.max(np.abs(rec)))
    # the steady-state gain K = (a1 + a2)/(1 + a3 + a4) is 1/b once a1, a2 carry the 1/b factor; numerator and
    # denominator are both differences of O(1) terms (condition up to ~5e3 for w = 5, zeta = 0.71)
    cond = _sum_cond(1, -2 * E * c, E**2) + _sum_cond(1, a3, a4)
    assert (a1 + a2) / (1 + a3 + a4) == pytest.approx(1 / w**2, rel=16 * EPS * cond)


def test_stiffness_scale_scales_frequencies_through_the_coupled_model():
    """Linearised free vibration of the hybrid system with a near-inertial base: drivers locked and a station
    1e9 times heavier, so the arrays are cantilevered; the eigenfrequencies are then sigma sqrt(s) (closed form
    of a clamped base) to ~1e-7 (base-motion coupling is O(array mass / station mass))."""
    from stariss_jax.sim import dynamics
    from stariss_jax.sim.initial import initial_state

    c = load_case("phase1-free-flexible")
    p, config = apply_overrides(c.params, c.config, ["arrays.stiffness_scale=2.25"])
    big = lambda x: x * 1e9  # noqa: E731
    p = jax.tree_util.tree_map(lambda x: x, p)
    import equinox as eqx

    p = eqx.tree_at(lambda q: (q.station.mass, q.station.inertia), p, (big(p.station.mass), big(p.station.inertia)))
    p = eqx.tree_at(lambda q: q.initial.driver_rates, p, jnp.zeros((2, 2)))
    p = eqx.tree_at(lambda q: q.initial.rate_offset, p, jnp.zeros(3))
    config = config.replace(locks=((True, True), (True, True)), orbit_model="circular")
    y0 = initial_state(p, config)
    y0 = eqx.tree_at(lambda s: s.w_s, y0, jnp.zeros(3))
    prep = dynamics.prepare(p, config)

    def modal_acc(x):
        eta, eta_dot = x[:24].reshape(2, 12), x[24:].reshape(2, 12)
        y = eqx.tree_at(lambda s: (s.eta, s.eta_dot), y0, (eta, eta_dot))
        d = dynamics.derivative(0.0, y, p, config, None, prep)
        return jnp.concatenate([d.eta.reshape(-1), d.eta_dot.reshape(-1)])

    A = np.asarray(jax.jit(jax.jacfwd(modal_acc))(jnp.zeros(48)))  # one program, not ~600 eager ones
    w = np.sort(np.abs(np.linalg.eigvals(A).imag))[::2]
    expected = np.sort(np.concatenate([np.asarray(p.arrays.frequency[0])] * 2)) * 1.5
    np.testing.assert_allclose(w, expected, rtol=1e-6)


def _write_case(tmp_path, npz_body=None, arrays_extra=""):
    src = builtin_cases()["phase1-standin"].read_text()
    if npz_body is not None:
        np.savez(tmp_path / "m.npz", **npz_body)
        src = src.replace('modal_data = "arrays/phase1-standin/modes.npz"', 'modal_data = "m.npz"' + arrays_extra)
    else:
        src = src.replace('modal_data = "arrays/phase1-standin/modes.npz"', 'modal_data = "missing.npz"')
    f = tmp_path / "c.toml"
    f.write_text(src)
    return f


def test_flexible_case_errors_name_the_field(tmp_path, standin):
    with pytest.raises(CaseError, match="arrays.modal_data.*not found"):
        load_case(str(_write_case(tmp_path)))
    bad = dict(standin)
    bad["point_mass"] = -bad["point_mass"]
    with pytest.raises(CaseError, match="point_mass"):
        load_case(str(_write_case(tmp_path, bad)))
    bad = dict(standin)
    bad["shapes"] = bad["shapes"][:, :2]
    with pytest.raises(CaseError, match="shapes"):
        load_case(str(_write_case(tmp_path, bad)))
    bad = dict(standin)
    bad["frequency"] = bad["frequency"].copy()
    bad["frequency"][3] = np.nan
    with pytest.raises(CaseError, match="frequency"):
        load_case(str(_write_case(tmp_path, bad)))
    with pytest.raises(CaseError, match="arrays.n_modes"):
        load_case(str(_write_case(tmp_path, dict(standin), "\nn_modes = 13")))
    c = load_case(str(_write_case(tmp_path, dict(standin), "\nn_modes = 4")))
    assert c.params.arrays.frequency.shape == (2, 4)
    with pytest.raises(CaseError, match="config.array_model"):
        apply_overrides(c.params, c.config, ["config.array_model=rigid"])
    with pytest.raises(CaseError, match="arrays.stiffness_scale"):
        apply_overrides(c.params, c.config, ["arrays.stiffness_scale=-1"])
    with pytest.raises(CaseError, match="arrays.shapes"):
        apply_overrides(c.params, c.config, ["arrays.shapes=1"])


def test_analytic_uniform_beam_modal_data_from_a_case(tmp_path):
    """``modal_data = { kind = "uniform-beam", ... }``: frequencies (beta_i l)^2 sqrt(EI / (m l^4)) (closed form
    of the clamped-free Euler-Bernoulli beam) and mass m l (minus the clamped root half-segment, m l / 2n)."""
    src = builtin_cases()["phase1-standin"].read_text().replace(
        'modal_data = "arrays/phase1-standin/modes.npz"',
        'modal_data = { kind = "uniform-beam", length = "10 m", mass_per_length = "2 kg/m", '
        'bending_stiffness = "5e4 N*m^2", n_points = 25, n_modes = 3 }',
    )
    f = tmp_path / "beam.toml"
    f.write_text(src)
    a = load_case(str(f)).params.arrays
    beta = np.array([1.87510407, 4.69409113, 7.85475744])
    np.testing.assert_allclose(np.asarray(a.frequency[0]), beta**2 * np.sqrt(5e4 / (2.0 * 10.0**4)), rtol=1e-8)
    assert float(np.sum(a.point_mass[0])) == pytest.approx(20.0 * (1 - 0.5 / 25), rel=1e-12)
    f.write_text(src.replace('length = "10 m"', 'length = "10 s"'))
    with pytest.raises(CaseError, match="arrays.modal_data.length"):
        load_case(str(f))


def test_modes_cli_output_plugs_into_a_case(tmp_path):
    """``stariss-jax modes STRUCTURE.toml`` writes modes.npz; a case naming it as ``arrays.modal_data`` loads the
    appendage mass points, shapes and frequencies (Table 6-2 cantilever: NASTRAN 55.5349 rad/s first mode; the
    model reproduces it to 1e-6, tests/test_structures_*), with the structure frame rotated into the driver frame."""
    from stariss_jax.cli import main

    structure = data_dir() / "structures" / "examples" / "table-6-2-cantilever.toml"
    assert main(["modes", str(structure), "--out", str(tmp_path / "modes")]) == 0
    src = builtin_cases()["phase1-standin"].read_text().replace(
        'modal_data = "arrays/phase1-standin/modes.npz"',
        f'modal_data = "{tmp_path / "modes" / "modes.npz"}"\nframe = [[0, 0, -1], [0, 1, 0], [1, 0, 0]]',
    )
    f = tmp_path / "c.toml"
    f.write_text(src)
    a = load_case(str(f)).params.arrays
    assert float(a.frequency[0, 0]) == pytest.approx(55.5349, rel=1e-5)
    pos = np.asarray(a.point_position[0])
    np.testing.assert_allclose(pos[:, 2].max(), 40 * 0.0254, rtol=1e-12)  # the beam (structure X) along +Z_A
    total = 4 * 0.1 * 4.4482216152605 / 0.0254  # four 0.1 lb-s^2/in masses [kg]
    assert float(np.sum(a.point_mass[0])) == pytest.approx(total, rel=1e-9)
