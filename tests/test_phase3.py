"""Phase III (spinning artificial-G station, hybrid coordinates; stariss_jax/sim/phase3.py), each check against
something independent of the code under test: Euler's equations integrated by scipy, conservation laws, the closed
form m Omega^2 r_perp, central differences, separate runs."""

from __future__ import annotations

from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from stariss_jax.paths import data_dir
from stariss_jax.reference.phase3_damper import damper_linearisation, nutation_mode
from stariss_jax.sim import phase3 as p3
from stariss_jax.sim.case import CaseError
from tests.helpers import Compiles, phase3_rigid_damped_source

RPM = 2 * np.pi / 60
_compiles = Compiles()


@pytest.fixture(scope="module")
def rigid():
    return p3.load_phase3_case("phase3-rigid")


def _inertia_numpy():
    """Inertia of the artificial-G node masses about their mass centre, station axes (X = structure Z), from the
    raw modal data file with NumPy (independent of phase3.rigid_totals)."""
    with np.load(data_dir() / "stations/artificial-g/modes.npz") as d:
        m, q, J = d["node_mass"], d["node_xyz"], d["node_inertia"]
    P = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    q = q @ P.T
    J = np.einsum("ab,kbc,dc->kad", P, J, P)
    c = (m[:, None] * q).sum(0) / m.sum()
    r = q - c
    return sum(mk * (rk @ rk * np.eye(3) - np.outer(rk, rk)) for mk, rk in zip(m, r)) + J.sum(0)


# in the xdist group of the verify case ``phase3-euler`` (one worker): its reduced run is this one (phase3-rigid,
# 1000 steps, saves every 100), compiled once for both (CI time, docs/testing.md)
@pytest.mark.xdist_group("verify-phase3")
def test_rigid_spinner_against_euler(rigid):
    """Torque-free rigid spinner (no modes, no appendage; 10 s) against Euler's equations I w' + w x I w = 0 integrated
    by scipy (DOP853, rtol 1e-12). RK4 at dt = 0.01 s with |w| dt = 4e-3: global error ~1e-11 relative, so 1e-9
    on w. Angular momentum (inertial) conserved to 1e-10 relative (exact for the scheme up to round-off and the
    O(dt^4) drift)."""
    name, params, config, _ = rigid
    cfg = config.replace(n_steps=1000, save_every=100)
    ts, ys, ch = jax.jit(lambda p: p3.simulate(p, cfg))(params)
    I = _inertia_numpy()
    w0 = np.asarray(ys.w_s[0])
    assert w0[0] == pytest.approx(4 * RPM, rel=1e-14)
    sol = solve_ivp(lambda t, w: np.linalg.solve(I, -np.cross(w, I @ w)), (0, float(ts[-1])), w0,
                    method="DOP853", rtol=1e-12, atol=1e-15, t_eval=np.asarray(ts))
    np.testing.assert_allclose(np.asarray(ys.w_s), sol.y.T, rtol=0, atol=1e-9 * np.linalg.norm(w0))
    H = np.asarray(ch["angular_momentum"])
    assert np.max(np.linalg.norm(H - H[0], axis=1)) / np.linalg.norm(H[0]) < 1e-10
    # mass centre at rest: linear momentum zero throughout (jitted: run eagerly, the vmap compiled ~280 one-operation
    # programs, ~8 CPU s; CI time, docs/testing.md)
    assert np.max(np.abs(np.asarray(jax.jit(jax.vmap(lambda y: p3.linear_momentum(y, params, cfg)))(ys)))) < 1e-6
    # the summary and the coning-angle channel against NumPy on the saved states
    sm = jax.jit(p3.summary)(ts, ch)
    Hs = np.asarray(ch["angular_momentum_s"])
    con = np.degrees(np.arctan2(np.hypot(Hs[:, 1], Hs[:, 2]), Hs[:, 0]))
    assert float(sm["max_coning_angle_deg"]) == pytest.approx(con.max(), rel=1e-12)
    assert float(sm["final_coning_angle_deg"]) == pytest.approx(con[-1], rel=1e-12)
    assert float(sm["spin_rate_max_rpm"]) == pytest.approx(np.asarray(ys.w_s)[:, 0].max() * 60 / (2 * np.pi))


def test_vmap_over_spin_rate_and_gradient(rigid):
    """vmap over spin rates 0, 2, 4 rpm in one compiled batch equals separate runs (to round-off); d(final coning
    angle)/d(spin rate) agrees with a central difference (step 1e-4 rad/s; the coning angle is smooth in Omega,
    truncation ~ h^2 f''' ~ 1e-8 relative, so rtol 1e-5)."""
    name, params, config, _ = rigid
    cfg = config.replace(n_steps=100, save_every=50)

    def final(p, spin):
        p = eqx.tree_at(lambda q: q.initial.spin_rate, p, spin)
        _, ys, ch = p3.simulate(p, cfg)
        return ch["coning_angle"][-1], ys.w_s[-1]

    spins = jnp.array([0.0, 2.0, 4.0]) * RPM
    batch = jax.jit(jax.vmap(final, in_axes=(None, 0)))(params, spins)
    # one unbatched program for the separate runs, the gradient and the difference points (CI time,
    # docs/testing.md): value_and_grad of the coning angle, the final rates as aux; its primal is the plain run
    vg = jax.jit(jax.value_and_grad(lambda s: final(params, s), has_aux=True))
    for i, s in enumerate(spins):
        (c, w), _ = vg(s)
        np.testing.assert_allclose(batch[0][i], c, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(batch[1][i], w, rtol=1e-12, atol=1e-15)
    s4 = spins[2]  # 4 rpm as a float64 array: a Python float argument (weakly typed) would compile again
    _, g = vg(s4)
    h = 1e-4
    fd = (vg(s4 + h)[0][0] - vg(s4 - h)[0][0]) / (2 * h)
    np.testing.assert_allclose(g, fd, rtol=1e-5)


def _free_case(tmp_path, n_station=2, n_array=3, t_end="10 s", geometric=False):
    src = (data_dir() / "cases/phase3/phase3-free.toml").read_text()
    src = src.replace("n_modes = 4\ndamping = 0.0\naxes", f"n_modes = {n_station}\ndamping = 0.0\naxes")
    src = src.replace("n_modes = 4\ndamping = 0.0\n\n[initial]", f"n_modes = {n_array}\ndamping = 0.0\n\n[initial]")
    src = src.replace('t_end = "40 s"', f't_end = "{t_end}"')
    src = src.replace("geometric_stiffness = false", f"geometric_stiffness = {str(geometric).lower()}")
    src = src.replace('"stations/', f'"{data_dir()}/stations/').replace('"structures/', f'"{data_dir()}/structures/')
    f = tmp_path / "free.toml"
    f.write_text(src)
    return p3.load_phase3_case(f)


@pytest.fixture(scope="module")
def free(tmp_path_factory):
    return _free_case(tmp_path_factory.mktemp("p3"))


def test_free_conservation_and_equilibrium(free):
    """phase3-free (flexible station, 2 modes + flexible array, 3 modes, undamped, no damper, stiffening off), 5 s: angular
    momentum conserved to 1e-10 relative and T + U to 1e-8 relative (RK4 drift at dt = 0.005 s with the highest
    kept mode ~0.3 Hz: h w ~ 1e-2, drift ~ (h w)^4 per period). The steady-spin start (zero disturbance) is an
    equilibrium: every acceleration below 1e-9 of its scale."""
    name, params, config, _ = free
    cfg = config.replace(n_steps=1000, save_every=100)
    sim = jax.jit(lambda p: p3.simulate(p, cfg))
    ts, ys, ch = sim(params)
    H = np.asarray(ch["angular_momentum"])
    assert np.max(np.linalg.norm(H - H[0], axis=1)) / np.linalg.norm(H[0]) < 1e-10
    E = np.asarray(ch["energy"])
    assert np.max(np.abs(E - E[0])) / abs(E[0]) < 1e-8
    p0 = eqx.tree_at(lambda p: p.initial.transverse_rate, params, jnp.zeros(3))
    # the steady-spin start p3.initial_state(p0) is the first saved state of the same compiled run (CI time: no
    # separate compilation of the initial-state Newton solve, docs/testing.md)
    y0 = jax.tree_util.tree_map(lambda a: a[0], sim(p0)[1])
    d = jax.jit(lambda p, y: p3.derivative(0.0, y, p, cfg))(p0, y0)
    Om = float(p0.initial.spin_rate)
    assert np.max(np.abs(np.asarray(d.w_s))) < 1e-9 * Om**2
    assert np.max(np.abs(np.asarray(d.eta_s_dot))) < 1e-9
    assert np.max(np.abs(np.asarray(d.eta_f_dot))) < 1e-9
    assert np.max(np.abs(np.asarray(y0.eta_f))) > 1e-3  # the array is deflected by the spin


def test_rigid_appendage_root_load(tmp_path):
    """A rigid point mass fixed at a station node of the spinning rigid station (offset in the spin plane, so X stays
    a principal axis), at steady spin: the root force is
    the centripetal m Omega^2 r_perp (r_perp its distance vector from the spin axis through the system mass centre,
    computed here with NumPy from the file data), directed toward the axis; no moment about the point mass."""
    src = (data_dir() / "cases/phase3/phase3-rigid.toml").read_text()
    src = src.replace("transverse_rate = { value = [0.0, 0.3, 0.2], unit = \"deg/s\" }",
                      "transverse_rate = { value = [0.0, 0.0, 0.0], unit = \"deg/s\" }")
    src = src.replace('"stations/', f'"{data_dir()}/stations/')
    src += '\n[[fixed]]\nnode = 17\nroot = { value = [0.0, 2.0, 0.0], unit = "m" }\nmass = "500 kg"\n'
    f = tmp_path / "rigid_mass.toml"
    f.write_text(src)
    name, params, config, _ = p3.load_phase3_case(f)
    # the start and the evaluation in one program (the start run eagerly compiled ~170 one-operation programs; CI
    # time, docs/testing.md)
    _, ch = jax.jit(lambda p: p3.evaluate(0.0, p3.initial_state(p, config), p, config))(params)
    with np.load(data_dir() / "stations/artificial-g/modes.npz") as d:
        m, q, ids = d["node_mass"], d["node_xyz"], list(d["node_ids"])
    P = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    q = q @ P.T
    xm = q[ids.index(17)] + P @ np.array([0.0, 2.0, 0.0])  # in the spin plane: X stays principal
    c = (np.sum(m[:, None] * q, 0) + 500.0 * xm) / (m.sum() + 500.0)
    r = xm - c
    r_perp = r - r[0] * np.array([1.0, 0.0, 0.0])
    Om = 4 * RPM
    np.testing.assert_allclose(np.asarray(ch["fixed_root_force"][0]), -500.0 * Om**2 * r_perp, rtol=1e-10,
                               atol=1e-9 * 500 * Om**2 * np.linalg.norm(r_perp))
    assert np.max(np.abs(np.asarray(ch["fixed_root_moment"][0]))) < 1e-9 * 500 * Om**2 * np.linalg.norm(r)**2


@pytest.mark.parametrize("edit, field", [
    (('spin_rate = "4 rpm"', 'spin_rate = "-4 rpm"'), "initial.spin_rate"),
    (('spin_rate = "4 rpm"', 'spin_rate = "4 m"'), "initial.spin_rate"),
    (('spin_rate = "4 rpm"', ''), "initial.spin_rate"),
    (("wobble = 12", ""), "station_modes.nodes.wobble"),
    (("wobble = 12", "wobble = 99"), "station_modes.nodes.wobble"),
    (('dt = "0.01 s"', 'dt = "0.01 kg"'), "config.dt"),
    (("n_modes = 0", "n_modes = 0\nbogus = 1"), "station_modes.bogus"),
])
def test_bad_input_names_field(tmp_path, edit, field):
    src = (data_dir() / "cases/phase3/phase3-rigid.toml").read_text()
    assert edit[0] in src
    src = src.replace(edit[0], edit[1]).replace('"stations/', f'"{data_dir()}/stations/')
    f = tmp_path / "bad.toml"
    f.write_text(src)
    with pytest.raises((CaseError, ValueError), match=field.replace(".", r"\.")):
        p3.load_phase3_case(f)


def test_builtin_cases_listed():
    names = sorted(p.stem for p in (data_dir() / "cases/phase3").glob("*.toml"))
    assert names == ["phase3-baseline", "phase3-free", "phase3-rigid"]
    with pytest.raises(FileNotFoundError, match="phase3-rigid"):
        p3.load_phase3_case("no-such-case")
    assert Path(data_dir() / "stations/artificial-g/README.md").is_file()


def test_wobble_damper_decay_rate(tmp_path):
    """Rigid station + wobble damper in its linear regime (eps_rate = 1 rad/s >> the 1e-4 rad/s disturbance, exact
    rate limiter): the modal coordinate of the nutation pair, z = l^T (x - x0) with l the left eigenvector of the
    NumPy linearisation, decays as exp(sigma t); the slope of log|z| over 40 s (a least-squares fit) matches sigma
    to 3 % (nonlinear terms are O(1e-4) relative; the fit averages the residual wobble of the other modes), and
    |z| falls at every saved instant."""
    src = phase3_rigid_damped_source("40 s", 50, '{ value = [0.0, 1e-4, 0.0], unit = "rad/s" }')
    f = tmp_path / "wobble.toml"
    f.write_text(src)
    name, params, config, _ = p3.load_phase3_case(f)
    ts, ys, ch = jax.jit(lambda p: p3.simulate(p, config))(params)
    wp = params.wobble
    A, x0 = damper_linearisation(_inertia_numpy(), float(wp.h), float(wp.j_gimbal), float(wp.k_motor),
                                 float(wp.k_lag), float(wp.eps_rate), 4 * RPM)
    lam_k, l_k = nutation_mode(A)  # the nutation pair (|Im| ~ the nutation frequency), left eigenvector
    assert abs(lam_k.imag) > 0.3 and lam_k.real < 0
    x = np.concatenate([np.asarray(ys.w_s), np.asarray(ys.wobble.alpha)[:, None],
                        np.asarray(ys.wobble.alpha_dot)[:, None]], axis=1)
    z = (x - x0[None]) @ l_k
    slope = np.polyfit(np.asarray(ts), np.log(np.abs(z)), 1)[0]
    assert slope == pytest.approx(lam_k.real, rel=0.03)
    assert np.all(np.diff(np.abs(z)) < 0)  # the nutation amplitude falls at every saved instant
    # The energy is NOT monotone at every instant: the gimbal motor does work (T_M a', of either sign); its
    # balance and falling envelope are tests/test_phase3_energy.py's (docs/phase3.md).
    E = np.asarray(ch["energy"])
    assert np.max(np.abs(E - E[0])) < 1e-5 * abs(E[0])


def test_gradient_damper_gain(tmp_path):
    """d(final nutation angle)/d(k_lag) and d(.)/d(spin rate) of the rigid station + wobble damper (2 s, linear
    regime) against central differences (relative steps 1e-4; the run is smooth in both, truncation ~1e-8
    relative, so rtol 1e-5)."""
    src = phase3_rigid_damped_source("2 s", 100)
    f = tmp_path / "wobble_grad.toml"
    f.write_text(src)
    name, params, config, _ = p3.load_phase3_case(f)

    def obj(x):
        p = eqx.tree_at(lambda q: (q.wobble.k_lag, q.initial.spin_rate), params, (x[0], x[1]))
        return p3.simulate(p, config)[2]["nutation_angle"][-1]

    x0 = jnp.array([float(params.wobble.k_lag), float(params.initial.spin_rate)])
    # the difference points with the primal of the gradient's program (one compilation, CI time)
    vg = jax.jit(jax.value_and_grad(obj))
    g = vg(x0)[1]
    for i in range(2):
        h = 1e-4 * float(x0[i])
        e = jnp.zeros(2).at[i].set(h)
        fd = (vg(x0 + e)[0] - vg(x0 - e)[0]) / (2 * h)
        np.testing.assert_allclose(g[i], fd, rtol=1e-5)


def test_initial_state_is_one_program_and_equals_its_traced_form(rigid):
    """``initial_state`` called outside ``jit`` runs as one compiled program (docs/testing.md, "Session 12"): the
    call compiles at most that one program (none if an earlier test compiled it), never its operations one by one
    (~300 programs on a first call before), and a second call at another spin rate compiles nothing. Its result
    equals the same function traced into a caller's ``jit`` to round-off (1e-12 relative: the same operations in
    two programs, fused differently)."""
    _, p, config, _ = rigid
    p3_rpm, p4_rpm = (eqx.tree_at(lambda q: q.initial.spin_rate, p, jnp.asarray(rpm * RPM)) for rpm in (3.0, 4.0))
    with _compiles as first:
        p3.initial_state(p3_rpm, config)
    assert set(first.names) <= {"jit(_initial_state)"}, first.names
    with _compiles as second:
        y_eager = p3.initial_state(p4_rpm, config)
    assert second.names == []
    y_traced = jax.jit(lambda q: p3.initial_state(q, config))(p4_rpm)
    for a, b in zip(jax.tree_util.tree_leaves(y_eager), jax.tree_util.tree_leaves(y_traced)):
        a, b = np.asarray(a), np.asarray(b)
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12 * float(np.max(np.abs(b), initial=0.0)))
    assert float(y_eager.w_s[0]) == pytest.approx(4.0 * RPM, rel=1e-12)
