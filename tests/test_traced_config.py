"""Traced step, horizon and sharpness (issue 10): changing them does not recompile; RK4 step-size check; failure
reporting of a run that blows up.

One static configuration of ``phase1-rigid`` (400 steps, outputs every 20) serves every run here: dt = 0.005,
0.004 and 0.05 s share one compiled program.
"""

import json

import jax
import numpy as np
import pytest

from stariss_jax.cli import main
from stariss_jax.sim.case import load_case
from stariss_jax.sim.model import TRACED, Config
from stariss_jax.sim.run import run_case
from stariss_jax.sim.simulate import simulate
from stariss_jax.sim.stability import (
    RK4_IMAGINARY_LIMIT,
    RK4_REAL_LIMIT,
    StepTooLargeError,
    check_step,
    fastest_declared,
    fastest_mode,
    rk4_amplification,
    rk4_max_step,
)
from tests.helpers import Compiles

N_STEPS = 400


@pytest.fixture(scope="module")
def rigid():
    case = load_case("phase1-rigid")
    return case.params, case.config.replace(save_every=20)


def _cfg(config, dt, **kw):
    return config.replace(dt=dt, t_end=N_STEPS * dt, **kw)


_counter = Compiles(events=Compiles.TRACES_AND_COMPILES)


def _run_counted(params, config):
    """``(solution, traces + XLA compilations it took)``."""
    with _counter as seen:
        sol = simulate(params, config)
        jax.block_until_ready(sol)
    return sol, len(seen.names)


def test_split_keeps_counts_static_and_values_traced():
    a, _ = _cfg(Config(), 0.005).split()
    b, traced_b = _cfg(Config(), 0.004).split()
    assert a == b and hash(a) == hash(b)  # one compilation for both
    assert a.n_steps == N_STEPS and a.dt is TRACED
    assert float(traced_b["dt"]) == 0.004 and float(traced_b["t_end"]) == pytest.approx(N_STEPS * 0.004)
    exact, _ = Config(actuator_sharpness=None).split()
    assert exact.actuator_sharpness is None  # None selects the exact form: static
    assert b.merge(traced_b).dt == traced_b["dt"]


def test_changing_dt_or_sharpness_does_not_recompile(rigid):
    params, config = rigid
    base = _cfg(config, 0.005, limiter_sharpness=4.0)
    sol1, _ = _run_counted(params, base)  # compiles (or loads from the persistent cache)
    sol2, n_dt = _run_counted(params, _cfg(config, 0.004, limiter_sharpness=4.0))
    sol3, n_sharp = _run_counted(params, _cfg(config, 0.005, limiter_sharpness=8.0))
    assert n_dt == 0 and n_sharp == 0
    # the traced values are the ones used: the save grid follows dt, and the sharper limiter changes the torque
    np.testing.assert_allclose(np.asarray(sol2.ts)[-1], N_STEPS * 0.004, rtol=1e-14)
    assert not np.allclose(np.asarray(sol3.channels["control_torque"]), np.asarray(sol1.channels["control_torque"]),
                           rtol=0, atol=1e-12)


def test_rk4_max_step_closed_forms():
    # undamped oscillator: |R(i y)|^2 = 1 - y^6/72 + y^8/576 <= 1 exactly for y <= sqrt(8)
    np.testing.assert_allclose(rk4_max_step(np.array([3.0j]))[0], np.sqrt(8.0) / 3.0, rtol=1e-12)
    # first-order lag: the real root of R(-x) = 1, 1 - x + x^2/2 - x^3/6 + x^4/24 = 1 -> x^3 - 4 x^2 + 12 x - 24 = 0
    x = np.roots([1.0, -4.0, 12.0, -24.0])
    x = float(x[np.argmin(np.abs(x.imag))].real)
    np.testing.assert_allclose(RK4_REAL_LIMIT, x, rtol=1e-12)
    np.testing.assert_allclose(rk4_max_step(np.array([-10.0]))[0], x / 10.0, rtol=1e-12)
    assert RK4_IMAGINARY_LIMIT == pytest.approx(np.sqrt(8.0), rel=1e-15)
    # a damped mode: the limit is where |R| first reaches 1 on a brute-force scan along the ray
    lam = -0.3 + 2.0j
    h = np.linspace(1e-6, 3.0, 300001)
    first = h[np.argmax(rk4_amplification(lam * h) > 1.0)]
    np.testing.assert_allclose(rk4_max_step(np.array([lam]))[0], first, atol=2e-5)
    assert rk4_max_step(np.array([0.0]))[0] == np.inf


def test_declared_rates_match_the_linearised_system(rigid):
    # the fastest declared rate (a 10 ms lag) against the eigenvalues of the vector field's central-difference
    # Jacobian at the initial state (an independent route through the coupled dynamics); the lag couples weakly
    # to the rest, so its eigenvalue moves by < 1 % (observed 0.09 %)
    params, config = rigid
    declared = fastest_declared(params, config)
    linear = fastest_mode(params, config)
    np.testing.assert_allclose(linear.frequency_rad_s, declared.frequency_rad_s, rtol=0.01)
    np.testing.assert_allclose(linear.dt_max, declared.dt_max, rtol=0.01)


def test_check_step_refuses_and_accepts(rigid):
    params, config = rigid
    mode = check_step(params, config)  # the report's 5 ms is fine
    assert mode.dt_max > config.dt
    with pytest.raises(StepTooLargeError, match=r"config\.dt.*tau.*dt <= 0\.02"):
        check_step(params, config.replace(dt=0.5))


def test_cli_refuses_an_unstable_step_before_running(capsys, tmp_path):
    rc = main(["run", "phase1-baseline", "--dt", "0.5", "--out", str(tmp_path / "o"), "--no-progress"])
    err = capsys.readouterr().err
    assert rc == 2
    assert "stability limit" in err and "time constant 0.01 s" in err and "use dt <=" in err
    assert not (tmp_path / "o").exists()  # refused before anything ran


def test_blow_up_reports_first_nonfinite_step_and_summarises_finite_part(rigid, tmp_path):
    # dt = 50 ms is 5x the 10 ms lags: |R(-5)| = 13.7 per step, the state overflows after about 270 steps
    params, config = rigid
    cfg = _cfg(config, 0.05)
    ts, ch, summ, ok = run_case(params, cfg, progress=False, check=False)
    assert not ok
    t_fail = summ["failure_time_s"]
    assert 0.0 < t_fail < N_STEPS * 0.05
    # resolved to one step: the failure time is a multiple of dt, inside the output interval after the last row
    assert abs(t_fail / 0.05 - round(t_fail / 0.05)) < 1e-9
    assert ts[-1] < t_fail <= ts[-1] + 20 * 0.05 + 1e-12
    for v in ch.values():
        assert np.all(np.isfinite(v))
    assert np.isfinite(summ["max_pointing_error_deg"]) and np.isfinite(summ["rms_root_moment_Nm"])
    # the failure time survives the JSON summary
    from stariss_jax.outputs import write_json_atomic

    write_json_atomic(tmp_path / "s.json", {k: (v.tolist() if hasattr(v, "tolist") else v) for k, v in summ.items()})
    assert json.loads((tmp_path / "s.json").read_text())["failure_time_s"] == pytest.approx(t_fail)
