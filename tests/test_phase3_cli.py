"""Phase III through the command line and the formulation registry (stariss_jax/sim/formulations.py, issue 12).

Cheap by construction: the dispatch, params and --set checks use phase3-rigid (no appendage, no modes: fast
load, no compilation); the run uses phase3-rigid for 100 steps; the spin-rate sweep uses a copy of phase3-baseline
with fewer modes (2 station, 3 array: the array's FE modal analysis at load is the same, the compiled programs are
smaller) for 40 steps; the wobble-damper linearisation is a 5 x 5 Jacobian of phase3-rigid with the damper on.
Every physical number is checked against something outside the code path under test: the raw station data with
NumPy, separate unbatched library runs, the NumPy linearisation of tests/test_phase3.py.

CPU seconds (cold, STARISS_JAX_CACHE=off): 0.4, 5.0, 67, 5.3. The sweep test's 67 s are the array's FE modal
analysis and pre-stress basis at load (~12 s) and two compilations (the vmapped batch and the unbatched library
program it is compared with); fewer modes (1 + 2) do not make it cheaper (the array's mass points set the size).

Session 8 (RK4 step check, failed run, batch): each alone, cold, pytest's start (4.5 s) taken off: step check
6.9, appendage modes 11.8 (the small baseline's load; 0.2 s after the sweep test, which shares the fixture),
failed run 10.8 (a second program: every step saved), batch grid 13.2 CPU s. The step check's accepted run, the
failed run and the batch's separate runs share one compiled program (300 steps, saved every 10, damper on; the
step is traced), so in one session they cost less than the sum.
"""

from __future__ import annotations

import json

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from stariss_jax.cli import main
from stariss_jax.paths import data_dir
from stariss_jax.sim import formulations as F
from stariss_jax.sim import phase3 as p3
from stariss_jax.sim.case import CaseError
from tests.helpers import Compiles

RPM = 2 * np.pi / 60
G0 = 9.80665
#: station structure axes -> station axes of the Phase III data [C3] (station X = structure Z)
P_ZX = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


_compiles = Compiles()


def test_dispatch_params_set_and_bad_input(capsys):
    """phase3-* are the registered 'phase3' formulation (cases, params); --set on Phase III paths with units
    (rpm), broadcast and config keys; --t-end/--dt re-derive the step count; bad paths/values name the field."""
    form, case = F.load("phase3-rigid")
    assert form.name == "phase3" and case.name == "phase3-rigid"
    assert main(["cases"]) == 0
    out = capsys.readouterr().out
    rows = {ln.split()[0]: ln.split()[1] for ln in out.splitlines() if ln.strip()}
    assert rows["phase3-baseline"] == rows["phase3-free"] == rows["phase3-rigid"] == "phase3"
    assert "not runnable" not in out
    # stariss-jax params: the declared Phase III paths with their SI units
    assert main(["params", "phase3-rigid"]) == 0
    out = capsys.readouterr().out
    schema = form.param_schema(case.params)
    for path, unit in (("initial.spin_rate", "rad/s"), ("initial.transverse_rate", "rad/s"),
                       ("wobble.eps_rate", "rad/s"), ("wobble.k_lag", "1/s"), ("station.stiffness_scale", "1")):
        assert path in schema and schema[path].unit == unit
        line = next(ln for ln in out.splitlines() if ln.startswith(path + " "))
        assert f"[{unit}]" in line
    assert not any(p.startswith("fixed_flex.") or p == "geometric" for p in schema)  # the rigid case has none
    assert "# formulation: phase3" in out
    # the value printed for the spin rate is the case file's 4 rpm in rad/s
    spin_line = next(ln for ln in out.splitlines() if ln.startswith("initial.spin_rate "))
    assert float(spin_line.split()[1]) == pytest.approx(4 * RPM, rel=1e-15)

    p, c = F.apply_overrides(form, case.params, case.config, [
        "initial.spin_rate=2 rpm", "initial.transverse_rate=0.1 deg/s", "wobble.eps_rate=1", "config.wobble=true",
        "config.t_end=3 s"])
    assert float(p.initial.spin_rate) == pytest.approx(2 * RPM, rel=1e-15)
    np.testing.assert_allclose(np.asarray(p.initial.transverse_rate), np.full(3, np.deg2rad(0.1)), rtol=1e-15)
    assert float(p.wobble.eps_rate) == 1.0 and c.wobble is True
    assert (c.dt, c.n_steps, c.save_every) == (0.01, 300, 10)  # 3 s at the case's 10 ms, whole output intervals
    c2 = F.with_times(form, c, dt=0.005)  # the horizon stays, the count follows
    assert c2.n_steps == 600 and c2.t_end == pytest.approx(3.0)
    assert F.with_times(form, c, t_end=1.234).n_steps == 120  # rounded down to a multiple of save_every

    for sets, field in ((["initial.spin=1 rpm"], "initial.spin"), (["initial.spin_rate=-1 rpm"], "initial.spin_rate"),
                        (["initial.spin_rate=3 kg"], "initial.spin_rate"), (["station.node_mass=1"], "station"),
                        (["config.nope=1"], "config.nope"), (["config.dt=-1 s"], "config.dt"),
                        (["config.wobble=3"], "config.wobble")):
        with pytest.raises(CaseError, match=field.replace(".", r"\.")):
            F.apply_overrides(form, case.params, case.config, sets)
    assert main(["run", "phase3-rigid", "--set", "initial.spin=1 rpm", "--no-progress", "--out", "/nonexistent"]) == 2
    err = capsys.readouterr().err
    assert "'initial.spin'" in err and "initial.spin_rate" in err  # names the path and the group's real paths
    assert main(["sweep", "phase3-rigid", "--param", "initial.spin_rate", "--values", "0,2kg"]) == 2
    assert "--values" in capsys.readouterr().err


def test_run_rigid_and_traced_step(tmp_path, capsys):
    """`stariss-jax run phase3-rigid --t-end 1` writes summary, channels and plots; the g-level at t = 0 equals
    |w x (w x d)| / g0 with d the crew node from the mass centre computed with NumPy from the raw station data
    (1e-12 relative: round-off); the summary's extremes are those of the written channels. A second run with
    another --dt and the same step count does not compile the solve again (dt traced) and follows the new step."""
    out = tmp_path / "run"
    with _compiles as c1:
        assert main(["run", "phase3-rigid", "--t-end", "1", "--out", str(out), "--no-progress"]) == 0
    assert c1.count("_solve_split") == 1  # the whole run: one program (also counted on a persistent-cache hit)
    s = json.loads((out / "summary.json").read_text())
    assert s["case"] == "phase3-rigid" and s["formulation"] == "phase3" and s["n_steps"] == 100
    assert s["t_end_s"] == pytest.approx(1.0, rel=1e-12)
    for f in ("spin.png", "g_level.png"):
        assert (out / "plots" / f).read_bytes()[:4] == b"\x89PNG"
    ts = np.load(out / "timeseries.npz")
    assert ts["t"].shape == (11,)
    assert s["max_coning_angle_deg"] == pytest.approx(np.degrees(ts["coning_angle"].max()), rel=1e-12)
    assert s["g_level_max"] == pytest.approx(ts["g_level"].max(), rel=1e-12)

    with np.load(data_dir() / "stations/artificial-g/modes.npz") as d:
        m, q, ids = d["node_mass"], d["node_xyz"] @ P_ZX.T, list(d["node_ids"])
    c = (m[:, None] * q).sum(0) / m.sum()
    w0 = np.array([4 * RPM, 0.0, 0.0]) + np.deg2rad([0.0, 0.3, 0.2])  # phase3-rigid.toml [initial]
    for k, node in enumerate((1, 2)):  # crew = [1, 2]
        dk = q[ids.index(node)] - c
        g = np.linalg.norm(np.cross(w0, np.cross(w0, dk))) / G0
        assert ts["g_level"][0, k] == pytest.approx(g, rel=1e-12)

    out2 = tmp_path / "run2"
    with _compiles as c2:
        assert main(["run", "phase3-rigid", "--t-end", "0.5", "--dt", "0.005", "--out", str(out2), "--no-progress",
                     "--no-plots"]) == 0
    assert c2.count("_solve_split") == 0  # same static half (100 steps), dt traced
    s2 = json.loads((out2 / "summary.json").read_text())
    assert s2["n_steps"] == 100 and s2["dt_s"] == 0.005 and s2["t_end_s"] == pytest.approx(0.5, rel=1e-12)


@pytest.fixture(scope="module")
def small_baseline(tmp_path_factory):
    """phase3-baseline (wobble damper, geometric stiffness, 4 rpm) with 2 station and 3 array modes."""
    src = (data_dir() / "cases/phase3/phase3-baseline.toml").read_text()
    src = src.replace("n_modes = 12", "n_modes = 2").replace("n_modes = 10", "n_modes = 3")
    src = src.replace('"stations/', f'"{data_dir()}/stations/').replace('"structures/', f'"{data_dir()}/structures/')
    assert src.count(str(data_dir())) == 2
    f = tmp_path_factory.mktemp("p3") / "phase3-small.toml"
    f.write_text(src)
    return f


def test_spin_rate_sweep_one_batch(small_baseline, tmp_path, capsys):
    """`stariss-jax sweep CASE --param initial.spin_rate --values 0,2,4,8,12rpm`: one compiled (vmapped) program
    for the five spin rates, five rows, the sweep plot; each row's peak root moment equals a separate, unbatched
    library run at that spin rate (phase3.simulate, the moment's peak taken here with NumPy from its channel):
    1e-9 relative (round-off of the vmapped vs unbatched program over 40 RK4 steps). Each member starts from its
    own steady-spin equilibrium: the steady root moment grows with the spin rate."""
    out = tmp_path / "sweep"
    with _compiles as cc:
        rc = main(["sweep", str(small_baseline), "--param", "initial.spin_rate", "--values", "0,2,4,8,12rpm",
                   "--t-end", "0.2", "--out", str(out)])
    assert rc == 0
    assert cc.count("_sweep_batch") == 1 and cc.count("_solve_split") == 0  # one compiled batch, no single runs
    text = capsys.readouterr().out
    assert "peak_root_moment_Nm" in text and "rpm" in text
    res = json.loads((out / "sweep.json").read_text())
    assert res["unit"] == "rad/s" and res["unit_as_given"] == "rpm" and res["values_as_given"] == [0, 2, 4, 8, 12]
    np.testing.assert_allclose(res["values"], np.array([0, 2, 4, 8, 12]) * RPM, rtol=1e-15)
    assert len(res["runs"]) == 5 and all(r["ok"] for r in res["runs"])
    assert (out / "sweep.png").read_bytes()[:4] == b"\x89PNG"

    form, case = F.load(str(small_baseline))
    cfg = F.with_times(form, case.config, t_end=0.2)
    run = jax.jit(lambda p: p3.simulate(p, cfg)[2]["fixed_flex_root_moment"])
    peaks = []
    for v, row in zip(res["values"], res["runs"]):
        p = eqx.tree_at(lambda q: q.initial.spin_rate, case.params, jnp.asarray(v))
        M = np.linalg.norm(np.asarray(run(p)), axis=-1)
        peaks.append(M.max())
        assert row["peak_root_moment_Nm"] == pytest.approx(M.max(), rel=1e-9)
    assert np.all(np.diff(peaks[1:]) > 0)  # 2 -> 12 rpm: the centrifugal root load grows


def test_wobble_damper_gain_linearisation():
    """The wobble damper's steering regularisation (docs/phase3.md, [C8]): jax.jacfwd of the Phase III vector field
    (phase3-rigid with the damper on, exact limiter) about the tilted steady spin, state (w, alpha, alpha').
    At the default eps_rate = 1e-4 rad/s it has a pair with positive real part (the limit cycle), at the cases'
    1 rad/s none (the largest real part is the neutral spin-magnitude mode, |Re| < 1e-12 1/s: round-off).
    Both spectra equal the NumPy central-difference linearisation of tests/test_phase3.py (an independent model
    of the same law): 1e-5 relative to the largest eigenvalue (its difference step at eps = 1e-4 rad/s gives
    ~5e-7)."""
    from test_phase3 import _inertia_numpy

    from stariss_jax.reference.phase3_damper import damper_linearisation

    _, params, config, _ = p3.load_phase3_case("phase3-rigid")
    config = config.replace(wobble=True, smooth=False)
    params = eqx.tree_at(lambda p: p.initial.transverse_rate, params, jnp.zeros(3))

    @jax.jit
    def jacobian(eps):
        p = eqx.tree_at(lambda q: q.wobble.eps_rate, params, eps)
        prep = p3.prepare(p, config)
        y0 = p3.initial_state(p, config, prep)
        pick = lambda s: (s.w_s, s.wobble.alpha, s.wobble.alpha_dot)  # noqa: E731  (q, r: cyclic; v_s: at rest)

        def f(x):
            d = p3.derivative(0.0, eqx.tree_at(pick, y0, (x[:3], x[3], x[4])), p, config, prep)
            return jnp.concatenate([d.w_s, jnp.stack([d.wobble.alpha, d.wobble.alpha_dot])])

        x0 = jnp.concatenate([y0.w_s, jnp.stack(pick(y0)[1:])])
        return jax.jacfwd(f)(x0), jnp.max(jnp.abs(f(x0)))

    wp = params.wobble
    spectra = {}
    for eps in (1e-4, 1.0):
        A, resid = jacobian(jnp.asarray(eps))
        assert float(resid) < 1e-15  # the start is the equilibrium
        lam = np.linalg.eigvals(np.asarray(A))
        An, _ = damper_linearisation(_inertia_numpy(), float(wp.h), float(wp.j_gimbal), float(wp.k_motor),
                                      float(wp.k_lag), eps, float(params.initial.spin_rate))
        ref = np.linalg.eigvals(An)
        scale = np.abs(ref).max()
        for z in ref:
            assert np.min(np.abs(lam - z)) < 1e-5 * scale
        spectra[eps] = lam
    unstable = spectra[1e-4][spectra[1e-4].real > 0.1]
    assert unstable.size == 2 and np.all(np.abs(unstable.imag) > 1.0)  # an oscillatory growing pair
    assert np.max(spectra[1.0].real) < 1e-12


# ------------------------------------------------------------------------------------------------ RK4 step check
def _rk4_limits():
    """RK4's stability limits from its amplification polynomial, with NumPy only: the negative real axis ends
    where R(-x) = 1 again (x^3/24 - x^2/6 + x/2 - 1 = 0), the imaginary axis where |R(iy)| = 1 (y^2 = 8)."""
    roots = np.roots([1 / 24, -1 / 6, 1 / 2, -1.0])
    real = float(min(r.real for r in roots if abs(r.imag) < 1e-9 and r.real > 0))
    return real, np.sqrt(8.0)


def _rigid_with_station_modes(tmp_path, n_modes: int):
    """phase3-rigid with its station's ``n_modes`` lowest elastic modes, undamped (the modal data only: no FE
    analysis at load)."""
    src = (data_dir() / "cases/phase3/phase3-rigid.toml").read_text()
    src = src.replace("n_modes = 0", f"n_modes = {n_modes}\ndamping = 0.0")
    src = src.replace('"stations/', f'"{data_dir()}/stations/')
    f = tmp_path / "phase3-rigid-modes.toml"
    f.write_text(src)
    return f


def test_step_check_refuses_naming_the_mode_and_accepts_just_below(tmp_path, capsys):
    """`stariss-jax run` refuses a Phase III step above RK4's stability limit of the case's fastest rate (margin
    0.9), naming it and the largest safe step, before anything runs; a step just below is accepted and runs.
    The limits are computed here with NumPy from the case data: (1) phase3-rigid with two undamped station modes
    (frequencies read from the raw modes.npz): the fastest is station mode 2, limit sqrt(8) / omega_2; (2)
    phase3-rigid with the wobble damper: the gimbal motor lag k_motor / J (400 slug ft^2/s over 8 slug ft^2 in
    data/control/constants.toml: 50 1/s), limit 2.7853 / 50 s (the real root of R(-x) = 1). The check's
    bisection resolves the limit to < 1e-12 relative; the printed step has 4 significant digits."""
    real_limit, imag_limit = _rk4_limits()
    # (1) a station mode
    with np.load(data_dir() / "stations/artificial-g/modes.npz") as d:
        omega = np.sort(d["omega"][d["frequencies_hz"] > 0.01])[:2]
    safe = 0.9 * imag_limit / omega[1]
    case = _rigid_with_station_modes(tmp_path, 2)
    from stariss_jax.sim.stability import StepTooLargeError, check_step_phase3, fastest_phase3

    form, c = F.load(str(case))

    m = fastest_phase3(c.params, c.config)
    assert m.component.startswith("station mode 2") and m.dt_max == pytest.approx(imag_limit / omega[1], rel=1e-12)
    check_step_phase3(c.params, F.with_times(form, c.config, dt=0.999 * safe))  # just below: accepted
    with pytest.raises(StepTooLargeError):
        check_step_phase3(c.params, F.with_times(form, c.config, dt=1.001 * safe))
    out = tmp_path / "refused"
    assert main(["run", str(case), "--dt", f"{1.01 * safe:.6g}", "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "stability limit" in err and "station mode 2" in err
    assert f"{omega[1]:.4g} rad/s" in err and f"use dt <= {safe:.4g} s" in err
    assert not out.exists()  # refused before anything ran

    # (2) the wobble damper's motor lag, refused and accepted through the command line
    from stariss_jax.sim.formulations import tomllib  # tomllib, or tomli on Python 3.10

    wob = tomllib.loads((data_dir() / "control/constants.toml").read_text())["wobble"]
    assert (wob["k_motor"]["unit"], wob["j_gimbal"]["unit"]) == ("slug*ft^2/s", "slug*ft^2")  # the ratio is 1/s
    lag = wob["k_motor"]["value"] / wob["j_gimbal"]["value"]
    safe = 0.9 * real_limit / lag
    argv = ["run", "phase3-rigid", "--set", "config.wobble=true", "--no-progress", "--no-plots"]
    assert main(argv + ["--dt", f"{1.01 * safe:.6g}", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "wobble.k_motor / wobble.j_gimbal" in err and "time constant 0.02 s" in err
    assert f"use dt <= {safe:.4g} s" in err and not out.exists()
    ok = tmp_path / "accepted"
    assert main(argv + ["--dt", f"{0.99 * safe:.6g}", "--t-end", f"{300 * 0.99 * safe:.6g}", "--out", str(ok)]) == 0
    s = json.loads((ok / "summary.json").read_text())
    assert s["n_steps"] == 300 and s["solver_ok"] and s["dt_s"] == pytest.approx(0.99 * safe, rel=1e-5)


def test_appendage_modes_with_geometric_stiffness(small_baseline):
    """The declared flexible-appendage modes of the small baseline (3 array modes, 4 rpm, geometric stiffness on)
    equal the generalised eigenvalues of (K + K_g, M) computed here with scipy from the loaded modal data
    (mass-point modal mass, K = diag(mu omega^2), K_g from the pre-stress basis at the initial rate): 1e-4
    relative (the declared ones include the 0.5 % modal damping: |lambda| moves by O(zeta^2) ~ 3e-5 where K_g
    couples the modes). The stiffening raises the spin-plane mode (geometric stiffness positive at 4 rpm)."""
    import scipy.linalg

    from stariss_jax.sim.stability import phase3_declared_rates

    form, case = F.load(str(small_baseline))
    p = case.params
    ff = p.fixed_flex
    m, Phi, w = np.asarray(ff.point_mass[0]), np.asarray(ff.shapes[0]), np.asarray(ff.frequency[0])
    M = np.einsum("k,kai,kaj->ij", m, Phi, Phi)
    K = np.diag(np.diag(M) * w**2)
    spin = np.array([float(p.initial.spin_rate), 0, 0]) + np.asarray(p.initial.transverse_rate)
    coef = np.array([spin[0] ** 2, spin[1] ** 2, spin[2] ** 2, spin[0] * spin[1], spin[0] * spin[2],
                     spin[1] * spin[2]])
    Kg = np.einsum("b,bnm->nm", coef, np.asarray(p.geometric[0]))
    ref = np.sqrt(scipy.linalg.eigh(K + Kg, M, eigvals_only=True))
    rates = [(lbl, lam) for lbl, lam in phase3_declared_rates(p, case.config) if lbl.startswith("fixed_flex")]
    assert len(rates) == 3 and all("geometric stiffness" in lbl for lbl, _ in rates)
    np.testing.assert_allclose(np.sort([abs(lam) for _, lam in rates]), ref, rtol=1e-4)
    unstiffened = np.sqrt(scipy.linalg.eigh(K, M, eigvals_only=True))
    assert ref.max() > unstiffened.max() * (1 + 1e-6)


def test_failed_run_reports_the_first_nonfinite_step_and_summarises_the_finite_part(tmp_path):
    """phase3-rigid with the wobble damper at 60 ms, 1.08x its motor lag's RK4 limit (|R(-3)| = 1.375 per step),
    run past the check (run_whole): the state overflows at step 49 (t = 2.94 s, inside the output interval
    after the fifth row); the run reports the end of the first non-finite step, keeps only the finite rows and
    the summary written is that of the kept channels (recomputed here with NumPy, 1e-12: round-off). The failure
    time equals the first non-finite state of the same run with every step saved (one step: 1e-12 relative)."""
    form, case = F.load("phase3-rigid")
    _, c = F.apply_overrides(form, case.params, case.config, ["config.wobble=true"])
    c = c.with_horizon(t_end=18.0, dt=0.06)
    assert (c.n_steps, c.save_every) == (300, 10)
    ts, ch, summ, ok = F.run_whole(form, case.params, c, progress=False)
    assert not ok
    t_fail = summ["failure_time_s"]
    assert abs(t_fail / 0.06 - round(t_fail / 0.06)) < 1e-9
    assert ts[-1] < t_fail <= ts[-1] + 10 * 0.06 + 1e-12 and len(ts) > 2
    for v in ch.values():
        assert np.all(np.isfinite(v))
    # the same run with every step saved (another program, no channels): its first non-finite state
    c1 = c.with_horizon(save_every=1)
    ts1, ys1, _ = jax.jit(lambda p: p3.simulate(p, c1, with_channels=False))(case.params)
    rows = np.all(np.concatenate([np.isfinite(np.asarray(a)).reshape(len(ts1), -1)
                                  for a in jax.tree_util.tree_leaves(ys1)], axis=1), axis=1)
    assert t_fail == pytest.approx(float(ts1[np.argmin(rows)]), rel=1e-12)
    s = F.write_outputs(form, tmp_path, "x", c, ts, ch, summ, plots=False)
    disk = json.loads((tmp_path / "summary.json").read_text())
    assert disk["failure_time_s"] == pytest.approx(t_fail, rel=1e-15) and disk["solver_ok"] is False
    assert s["max_coning_angle_deg"] == pytest.approx(np.degrees(ch["coning_angle"].max()), rel=1e-12)
    assert s["spin_rate_max_rpm"] == pytest.approx(ch["spin_rate"].max() * 60 / (2 * np.pi), rel=1e-12)
    assert np.isfinite(disk["max_nutation_angle_deg"]) and np.isfinite(disk["momentum_drift"])


def test_batch_grid_of_spin_rate_and_damper_gain_equals_separate_runs(tmp_path, capsys):
    """`stariss-jax batch phase3-rigid --grid initial.spin_rate=... --grid wobble.k_lag=...` (damper on, 300
    steps of 10 ms): a 2 x 2 grid in one vmapped program, every Phase III scalar key the case has (no root loads:
    no appendage), the store unstacked into (spin rate, gain); each cell equals a separate `run` of the same
    configuration (the registry's unbatched program): 1e-9 relative (round-off of the vmapped vs unbatched
    program over 300 RK4 steps), the momentum drift (itself round-off, ~1e-9) to 1e-13 absolute (observed
    3e-18). The spin rates move the spin-rate extremes, the gains the nutation."""
    from stariss_jax.analysis.batch import open_results
    from stariss_jax.sim.phase3 import SCALAR_KEYS

    spins, gains = [3 * RPM, 5 * RPM], [2.0, 5.0]
    out = tmp_path / "batch"
    argv = ["batch", "phase3-rigid", "--grid", f"initial.spin_rate={spins[0]!r},{spins[1]!r}", "--grid",
            "wobble.k_lag=2,5", "--set", "config.wobble=true", "--t-end", "3", "--dt", "0.01", "--chunk", "4",
            "--no-progress", "--out", str(out)]
    assert main(argv) == 0
    assert "1 chunks computed" in capsys.readouterr().out
    ds = open_results(out / "results.zarr")
    assert ds["max_coning_angle_deg"].dims == ("initial.spin_rate", "wobble.k_lag")
    present = {k for k in SCALAR_KEYS if k in ds} | {"ok"}
    assert present == set(ds.data_vars) and "peak_root_moment_Nm" not in present
    assert bool(ds["ok"].values.all())
    form, case = F.load("phase3-rigid")
    for i, w in enumerate(spins):
        for j, k in enumerate(gains):
            p, c = F.apply_overrides(form, case.params, case.config, [
                f"initial.spin_rate={w!r}", f"wobble.k_lag={k!r}", "config.wobble=true"])
            c = F.with_times(form, c, t_end=3.0, dt=0.01)
            one = F.run(form, p, c, progress=False)[2]
            for key in present - {"ok", "momentum_drift"}:
                np.testing.assert_allclose(ds[key].values[i, j], float(one[key]), rtol=1e-9, err_msg=key)
            # the drift (~1e-9) is itself round-off: |H - H0| / |H0| agrees to ~1e-15 absolute, not relative
            np.testing.assert_allclose(ds["momentum_drift"].values[i, j], float(one["momentum_drift"]), rtol=0,
                                       atol=1e-13)
    rpm = ds["spin_rate_max_rpm"].values
    assert rpm[1, 0] > rpm[0, 0] * 1.5  # 5 rpm vs 3 rpm
    nut = ds["final_nutation_angle_deg"].values
    assert abs(nut[0, 1] - nut[0, 0]) > 1e-6 * abs(nut[0, 0])  # the steering gain acts
    assert (out / "summary.csv").read_text().splitlines()[0].startswith("initial.spin_rate,wobble.k_lag")
