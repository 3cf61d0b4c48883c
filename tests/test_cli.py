"""The command line, in-process (shares compiled code with the other tests) and as ``python -m``."""

import json
import subprocess
import sys

import numpy as np
import pytest

from stariss_jax.cli import main

REQUIRED_SUMMARY = ("case", "t_end_s", "dt_s", "n_steps", "wall_time_s", "max_pointing_error_deg",
                    "rms_pointing_error_deg", "max_rate_error_deg_s", "peak_root_force_N", "peak_root_moment_Nm",
                    "angular_momentum_drift_rel", "energy_drift_rel", "max_root_moment_Nm", "rms_root_moment_Nm")
CHANNEL_SHAPES = {"station_rate": (3,), "attitude_error": (3,), "driver_angle": (2, 2), "driver_rate": (2, 2),
                  "root_force": (2, 3), "root_moment": (2, 3), "constraint_torque": (2, 2),
                  "angular_momentum": (3,), "energy": ()}


def test_run_writes_outputs(tmp_path, capsys):
    out = tmp_path / "run"
    rc = main(["run", "--t-end", "4", "--out", str(out), "--no-progress",
               "--set", "config.save_every=40", "--set", "acs.k_rate=2.5"])
    assert rc == 0
    s = json.loads((out / "summary.json").read_text())
    for key in REQUIRED_SUMMARY:
        assert key in s, key
    assert s["case"] == "phase1-baseline" and s["n_steps"] == 800 and len(s["peak_root_force_N"]) == 2
    ts = np.load(out / "timeseries.npz")
    n = ts["t"].shape[0]
    assert n == 801 // 40 + 1
    for key, shape in CHANNEL_SHAPES.items():
        assert ts[key].shape == (n,) + shape, key
    header = (out / "timeseries.csv").read_text().splitlines()[0].split(",")
    assert header[0] == "t" and "root_moment[1][2]" in header
    for png in ("attitude_errors.png", "array_angles.png", "root_loads.png"):
        assert (out / "plots" / png).stat().st_size > 1000
    # the summary is computed from the written channels (independent recomputation)
    pe = np.degrees(np.linalg.norm(ts["attitude_error"], axis=1))
    assert s["max_pointing_error_deg"] == pytest.approx(pe.max(), rel=1e-12)


def test_params_cases_and_errors(capsys, tmp_path):
    assert main(["params", "phase1-baseline"]) == 0
    text = capsys.readouterr().out
    for path in ("acs.k_attitude", "acs.k_rate", "ocs.k_angle", "ocs.k_rate", "ocs.tau_error", "ocs.tau_rate",
                 "ocs.tau_torque"):
        assert path in text
    assert main(["cases"]) == 0
    assert "phase1-free" in capsys.readouterr().out
    from stariss_jax.sim.case import builtin_cases

    bad = tmp_path / "bad.toml"
    bad.write_text(builtin_cases()["phase1-baseline"].read_text().replace('mass = "210000 lbm"', 'mass = "5 ft"'))
    assert main(["run", str(bad), "--out", str(tmp_path / "x")]) == 2
    assert "station.mass" in capsys.readouterr().err
    assert main(["run", "--set", "acs.nope=1", "--out", str(tmp_path / "y")]) == 2
    assert "acs.nope" in capsys.readouterr().err


def test_smoke_sweep_and_sensitivity_commands(tmp_path, capsys):
    """SMOKE TEST: the commands run and write what they promise; the gradient is only checked finite here (its
    value is tested against central differences in test_cli_gradient_matches_central_difference)."""
    rc = main(["sweep", "phase1-baseline", "--param", "acs.k_rate", "--values", "1.5,3", "--objective",
               "rms_pointing_error_deg", "--t-end", "2", "--set", "config.save_every=40", "--out", str(tmp_path)])
    assert rc == 0
    sw = json.loads((tmp_path / "sweep.json").read_text())
    assert sw["values"] == [1.5, 3.0] and len(sw["runs"]) == 2 and len(sw["objective_values"]) == 2
    assert "max_pointing_error_deg" in sw["runs"][0]
    capsys.readouterr()
    rc = main(["sensitivity", "phase1-baseline", "--objective", "rms_pointing_error_deg", "--wrt", "acs.k_rate",
               "--wrt", "ocs.tau_error", "--t-end", "2", "--set", "config.save_every=40"])
    assert rc == 0
    js = json.loads(capsys.readouterr().out)
    assert js["objective"] == "rms_pointing_error_deg" and set(js["gradient"]) == {"acs.k_rate", "ocs.tau_error"}
    assert all(np.isfinite(v) for v in js["gradient"].values())


def test_cli_gradient_matches_central_difference(tmp_path, capsys):
    """The ``sensitivity`` command's d(RMS pointing error)/d(acs.k_rate) equals the central difference of the
    ``sweep`` command's objective at k_rate -+ h (both through the command line, smooth torque limiter).

    Tolerance 1e-5 relative: with h = 1e-3 (5e-4 of k_rate = 2 1/s) the central difference's truncation error is
    ~(h/k)^2 ~ 3e-7 relative for an objective that varies on the scale of k itself, and its round-off ~eps |f| / h
    ~ 1e-12 relative; a wrong gradient (any factor, a missing term of the coupling) is far outside."""
    sets = ["--t-end", "2", "--set", "config.save_every=40", "--set", "config.limiter_sharpness=4.0"]
    k, h = 2.0, 1e-3
    rc = main(["sensitivity", "phase1-baseline", "--objective", "rms_pointing_error_deg", "--wrt", "acs.k_rate",
               "--set", f"acs.k_rate={k}", *sets])
    assert rc == 0
    grad = json.loads(capsys.readouterr().out)["gradient"]["acs.k_rate"]
    rc = main(["sweep", "phase1-baseline", "--param", "acs.k_rate", "--values", f"{k - h!r},{k + h!r}", "--objective",
               "rms_pointing_error_deg", *sets, "--out", str(tmp_path)])
    assert rc == 0
    f_minus, f_plus = json.loads((tmp_path / "sweep.json").read_text())["objective_values"]
    fd = (f_plus - f_minus) / (2 * h)
    print(f"AD {grad:.12g}  central difference {fd:.12g}")
    assert abs(fd) > 1e-6  # the objective does depend on the gain (a nonzero, testable derivative)
    assert grad == pytest.approx(fd, rel=1e-5)


def test_python_dash_m_entry_point():
    res = subprocess.run([sys.executable, "-m", "stariss_jax", "cases"], capture_output=True, text=True, timeout=300)
    assert res.returncode == 0 and "phase1-baseline" in res.stdout


def test_verify_command(tmp_path, capsys):
    out = tmp_path / "verify.json"
    assert main(["verify", "phase1-reference", "--json", str(out)]) == 0
    text = capsys.readouterr().out
    assert "phase1-reference" in text and "passed, 0 failed" in text
    rows = json.loads(out.read_text())
    assert rows and set(rows[0]) == {"id", "quantity", "ours", "reference", "rel_err", "tol", "pass"}
    assert all(r["pass"] for r in rows)
    assert main(["verify", "no-such-case"]) == 2
    assert "no-such-case" in capsys.readouterr().err
