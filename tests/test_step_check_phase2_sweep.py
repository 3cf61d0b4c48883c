"""RK4 step check of Phase II (stariss_jax.sim.phase2.check_step, through the formulation registry) and of
`stariss-jax sweep` for every formulation (stariss_jax.sim.formulations.sweep_notes).

Cheap by construction: every check reads the loaded case's parameters (no compilation, no integration); the one
sweep that is marked, not refused, runs with the batched solve replaced by a stub (the sweep's own program is
tested in tests/test_cli.py, tests/test_phase2_cli.py and tests/test_phase3_cli.py). The limits are computed here
from the raw data files with NumPy and from RK4's amplification polynomial (np.roots), not by the code under test.
Tolerance 1e-9 relative on the limits: the check's bisection resolves them to < 1e-12 and the loaded frequencies
are the data's to round-off (undamped modes with a diagonal modal mass).
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from stariss_jax.cli import main
from stariss_jax.paths import data_dir
from stariss_jax.sim import formulations as F
from stariss_jax.sim.case import CaseError
from stariss_jax.sim.stability import StepTooLargeError

MARGIN = 0.9  # the checks' default margin


def _rk4_limits():
    """RK4's stability limits with NumPy only: the negative real axis ends where R(-x) = 1 again (x^3/24 - x^2/6 +
    x/2 - 1 = 0; a lag, dt / tau), the imaginary axis where |R(iy)| = 1 (y^2 = 8; an undamped mode, omega dt)."""
    roots = np.roots([1 / 24, -1 / 6, 1 / 2, -1.0])
    real = float(min(r.real for r in roots if abs(r.imag) < 1e-9 and r.real > 0))
    return real, np.sqrt(8.0)


REAL, IMAG = _rk4_limits()


def _station_omega_max(max_hz: float = 5.0) -> float:
    """Fastest elastic station mode of phase2-free/-baseline (modes to 5 Hz) from the raw modal data [rad/s]."""
    with np.load(data_dir() / "stations/nar-zero-g/modes.npz") as d:
        f = d["frequencies_hz"]
        return float(np.max(d["omega"][(f > 0.01) & (f <= max_hz)]))


def _array_omega() -> np.ndarray:
    """The rollup wing's cantilever frequencies [rad/s] (raw data of phase2-free's arrays and fixed appendage)."""
    with np.load(data_dir() / "arrays/phase1-rebuilt/modes.npz") as d:
        return np.asarray(d["frequency"], dtype=float)


def _loaded(case: str, sets=(), dt=None):
    form, c = F.load(case)
    params, config = F.apply_overrides(form, c.params, c.config, list(sets))
    return form, params, F.with_times(form, config, dt=dt)


def test_phase2_step_limits_against_closed_forms():
    """phase2-free (undamped station modes to 5 Hz, undamped arrays, a flexible fixed wing with 6 modes, no
    controller): the fastest declared rate is station mode 12, limit sqrt(8) / omega_12; stiffness scale 4 doubles
    the frequency and halves the limit; a fixed wing 10^4 times stiffer (its mode 6 at 100 omega_6 = 183 rad/s)
    takes over; with the NASTRAN three-point scheme for the station modes (unconditionally stable) they drop out
    and array mode 12 limits. phase2-baseline: the CMG lead-lag tau = 0.01 s, limit 2.7853 tau; 0.999 and 1.001
    times the margin's step are accepted and refused."""
    w_st, w_arr = _station_omega_max(), _array_omega()
    form, p, c = _loaded("phase2-free")
    assert form.check_step is not None
    from stariss_jax.sim import phase2

    m = phase2.check_step(p, c)
    assert m.component.startswith("station mode 12") and m.dt_max == pytest.approx(IMAG / w_st, rel=1e-9)
    m4 = phase2.check_step(*_loaded("phase2-free", ["station.stiffness_scale=4"])[1:])
    assert m4.component.startswith("station mode 12") and m4.dt_max == pytest.approx(IMAG / (2 * w_st), rel=1e-9)
    mf = phase2.check_step(*_loaded("phase2-free", ["fixed_flex.stiffness_scale=1e4"])[1:])
    assert mf.component.startswith("fixed_flex mode 6 of appendage 1")
    assert mf.dt_max == pytest.approx(IMAG / (100 * w_arr[5]), rel=1e-9)
    mn = phase2.check_step(*_loaded("phase2-free", ["config.modal_solver=\"nastran3\""])[1:])
    assert mn.component.startswith("arrays mode 12") and mn.dt_max == pytest.approx(IMAG / w_arr[11], rel=1e-9)

    form, p, c = _loaded("phase2-baseline")
    tau = float(np.asarray(p.base.acs.tau_lag))
    assert tau == 0.01
    m = phase2.check_step(p, c)
    assert m.component.startswith("acs.tau_lag") and m.dt_max == pytest.approx(REAL * tau, rel=1e-9)
    safe = MARGIN * REAL * tau
    form.check_step(p, F.with_times(form, c, dt=0.999 * safe))  # accepted
    with pytest.raises(StepTooLargeError, match="acs.tau_lag"):
        form.check_step(p, F.with_times(form, c, dt=1.001 * safe))


def test_run_phase2_refuses_a_too_large_step(tmp_path, capsys):
    """`stariss-jax run phase2-baseline --dt` above the margin's step is refused (exit 2) before anything runs,
    naming the lag and the largest safe step; phase2-free at 0.1 s is refused naming station mode 12 and its
    frequency (27.2 rad/s from the raw data)."""
    safe = MARGIN * REAL * 0.01
    out = tmp_path / "refused"
    assert main(["run", "phase2-baseline", "--dt", f"{1.01 * safe:.6g}", "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "stability limit" in err and "acs.tau_lag" in err and "time constant 0.01 s" in err
    assert f"use dt <= {safe:.4g} s" in err and not out.exists()
    w = _station_omega_max()
    assert main(["run", "phase2-free", "--dt", "0.1", "--t-end", "20", "--out", str(out), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "station mode 12" in err and f"{w:.4g} rad/s" in err
    assert f"use dt <= {MARGIN * IMAG / w:.4g} s" in err and not out.exists()


# ------------------------------------------------------------------------------------------------ sweeps
@pytest.mark.parametrize("case, sets, path, values, beyond, dt, label, limit", [
    # Phase I: the CMG lead-lag; member 2's tau = 1 ms allows 0.9 * 2.785 ms < 5 ms
    ("phase1-baseline", [], "acs.tau_lag", [0.01, 0.001], 0.0005, None, "acs.tau_lag", lambda v: MARGIN * REAL * v),
    # Phase II: the station stiffness; scale 100 puts mode 12 at 272 rad/s: 0.9 sqrt(8) / 272 = 9.4 ms < 20 ms
    ("phase2-free", [], "station.stiffness_scale", [1.0, 100.0], 400.0, 0.02, "station mode 12",
     lambda v: MARGIN * IMAG / (_station_omega_max() * np.sqrt(v))),
    # Phase III: the wobble damper's motor gain; 10x the nominal lag (50 1/s) allows 0.9 * 2.785 / 500 < 10 ms
    ("phase3-rigid", ["config.wobble=true"], "wobble.k_motor", [542.327, 5423.27], 1e4, None, "wobble.k_motor",
     lambda v: MARGIN * REAL * 10.8465 / v),
])
def test_sweep_notes_mark_the_members_past_the_bound(case, sets, path, values, beyond, dt, label, limit):
    """Each formulation: a sweep member whose step exceeds its own bound (which depends on the swept value) is
    marked with the step check's message; the others are valid; the bounds are the closed forms above (wobble:
    J = 8 slug ft^2 = 10.8465 kg m^2, data/control/constants.toml). Every member past the bound: refused."""
    form, p, c = _loaded(case, sets, dt)
    dt_case = float(c.dt) if hasattr(c, "dt") else float(c.base.dt)  # Phase I and III; Phase II: its base
    expect_valid = [dt_case <= limit(v) for v in values + [beyond]]
    assert expect_valid == [True, False, False]  # the test's premise, from the closed forms
    notes = F.sweep_notes(form, p, c, path, np.asarray(values))
    assert notes[0] is None
    assert "step not stable" in notes[1] and label in notes[1] and f"use dt <= {limit(values[1]):.4g} s" in notes[1]
    with pytest.raises(StepTooLargeError, match="every member of the sweep"):
        F.sweep_notes(form, p, c, path, np.asarray([values[1], beyond]))


def test_cli_sweep_refused_or_marked(tmp_path, capsys, monkeypatch):
    """`stariss-jax sweep`: a step too large for every member is refused (exit 2, nothing written); a member
    past its bound is run and marked "valid": false with the reason in sweep.json and on the screen (the batched
    solve is a stub here: the marking, not the simulation, is under test)."""
    out = tmp_path / "sw"
    argv = ["sweep", "phase2-free", "--param", "station.stiffness_scale", "--dt", "0.02", "--out", str(out)]
    assert main(argv + ["--values", "100,400"]) == 2
    err = capsys.readouterr().err
    assert "every member of the sweep over station.stiffness_scale" in err and "station mode 12" in err
    assert not (out / "sweep.json").exists()

    def stub(form, params, config, path, values):
        n = len(values)
        return {"ok": np.ones(n, dtype=bool), "max_pointing_error_deg": np.arange(n, dtype=float)}

    monkeypatch.setattr(F, "sweep", stub)
    assert main(["sweep", "phase1-baseline", "--param", "acs.tau_lag", "--values", "0.01,0.001", "--out", str(out),
                 "--no-plots"]) == 0
    text = capsys.readouterr().out
    sw = json.loads((out / "sweep.json").read_text())
    assert [r["valid"] for r in sw["runs"]] == [True, False] and "note" not in sw["runs"][0]
    assert "step not stable" in sw["runs"][1]["note"] and "acs.tau_lag" in sw["runs"][1]["note"]
    assert "NOT VALID" in text and "warning: acs.tau_lag = 0.001" in text


def test_phase3_validity_limit_refuses_runs_and_marks_sweep_members():
    """Phase III's slack-string limit (config.spin_limit, here set to 0.3 rad/s on phase3-rigid): `run` refuses a
    spin rate at or above it with the reason, before anything is compiled (formulations.refuse_invalid); a sweep
    over initial.spin_rate marks only the member past it; the step check alone does not refuse it."""
    form, p, c = _loaded("phase3-rigid")
    c = c.replace(spin_limit=0.3, spin_limit_reason="fixed_flex[0]: string 1-2 goes slack (test)")
    assert float(np.asarray(p.initial.spin_rate)) > 0.3  # 4 rpm
    form.check_step(p, c)  # the step is fine
    with pytest.raises(CaseError, match="string 1-2 goes slack"):
        F.run(form, p, c, progress=False)
    notes = F.sweep_notes(form, p, c, "initial.spin_rate", np.asarray([0.2, 0.4]))
    assert notes[0] is None and "string 1-2 goes slack" in notes[1] and "step not stable" not in notes[1]
