"""Phase II through the command line and the formulation registry (stariss_jax/sim/formulations.py).

The dispatch tests are cheap (no compilation). The run + sweep test compiles the Phase II program twice
(unbatched and vmapped over 2 values) for a 2 s horizon: the heaviest part of this file.
"""

import json

import numpy as np
import pytest

from stariss_jax.cli import main
from stariss_jax.sim import formulations as F
from stariss_jax.sim.case import CaseError


def test_formulation_dispatch_and_paths(tmp_path):
    """Which formulation a file uses (key, folder, [station_modes], default), case discovery by name in
    data/cases/phase2/, the public paths of Phase II and --set / --t-end on them."""
    form, case = F.load("phase2-baseline")
    assert form.name == "phase2" and case.name == "phase2-baseline"
    assert F.load("phase1-rigid")[0].name == "phase1"
    assert {"phase2-baseline", "phase2-free", "phase2-noncollocated", "phase1-baseline"} <= set(F.builtin_cases())
    assert F.formulation_of({"station_modes": {}}).name == "phase2"  # detect
    assert F.formulation_of({"case": {"formulation": "phase1"}, "station_modes": {}}).name == "phase1"  # key wins
    assert F.formulation_of({}).name == "phase1"
    with pytest.raises(CaseError, match="case.formulation"):
        F.formulation_of({"case": {"formulation": "phase9"}})
    # public paths: Phase I groups under base, the modal station and flexible fixed appendages at the top
    schema = form.param_schema(case.params)
    assert "station.stiffness_scale" in schema and "acs.k_rate" in schema and "station.mass" not in schema
    assert float(form.get_path(case.params, "acs.k_rate")) == float(case.params.base.acs.k_rate)
    p, c = F.apply_overrides(form, case.params, case.config,
                             ["station.stiffness_scale=4", "acs.k_rate=2.5", "config.save_every=10"])
    assert float(p.station.stiffness_scale) == 4.0 and float(p.base.acs.k_rate) == 2.5
    assert c.base.save_every == 10 and c.sensor_node == case.config.sensor_node
    c = F.with_times(form, c, t_end=3.0)
    assert c.base.t_end == 3.0
    with pytest.raises(CaseError, match="station.modal_data|station.node_mass"):
        F.apply_overrides(form, case.params, case.config, ["station.node_mass=1"])  # data, not a case key
    with pytest.raises(CaseError, match="unknown parameter path"):
        F.apply_overrides(form, case.params, case.config, ["station.mass=1"])
    # stariss-jax params lists the Phase II paths
    assert main(["params", "phase2-free"]) == 0


def test_run_and_sweep_phase2_baseline(tmp_path, capsys):
    """`stariss-jax run phase2-baseline --t-end 2` writes its channels and summary; the summary is recomputed
    from the written channels (independent of the summary code path); a 2-value sweep over
    station.stiffness_scale equals the separate runs (vmapped vs unbatched program: 1e-9 relative, round-off of
    400 RK4 steps with different fusion) and the stiffness matters."""
    out = tmp_path / "run"
    assert main(["run", "phase2-baseline", "--t-end", "2", "--out", str(out), "--no-progress", "--no-plots"]) == 0
    s = json.loads((out / "summary.json").read_text())
    assert s["case"] == "phase2-baseline" and s["formulation"] == "phase2" and s["n_steps"] == 400
    ts = np.load(out / "timeseries.npz")
    n = ts["t"].shape[0]
    assert n == 21  # 400 steps saved every 20, plus t = 0
    N = 12  # station modes to 5 Hz (docs/phase2.md)
    assert ts["station_modal_coordinate"].shape == (n, N) and ts["sensed_attitude_error"].shape == (n, 3)
    assert ts["node_deflection"].shape[0] == n and ts["root_moment"].shape == (n, 2, 3)
    assert np.all(ts["station_modal_coordinate"][0] == 0.0)  # undeformed at t = 0
    se = np.degrees(np.linalg.norm(ts["sensed_attitude_error"], axis=1))
    assert s["max_sensed_pointing_error_deg"] == pytest.approx(se.max(), rel=1e-12)
    rm = np.linalg.norm(ts["root_moment"], axis=-1).max(axis=0)
    assert s["peak_root_moment_Nm"] == pytest.approx(rm.tolist(), rel=1e-12)

    sweep_out = tmp_path / "sweep"
    assert main(["sweep", "phase2-baseline", "--param", "station.stiffness_scale", "--values", "1,4", "--t-end",
                 "2", "--objective", "max_root_moment_Nm", "--out", str(sweep_out)]) == 0
    sw = json.loads((sweep_out / "sweep.json").read_text())
    assert sw["formulation"] == "phase2" and [r["ok"] for r in sw["runs"]] == [True, True]
    assert sw["objective_values"][0] == pytest.approx(max(rm), rel=1e-9)
    form, case = F.load("phase2-baseline")
    p4, c = F.apply_overrides(form, case.params, case.config, ["station.stiffness_scale=4"])
    c = F.with_times(form, c, t_end=2.0)
    one = F.run(form, p4, c, progress=False)[2]  # the program the run above compiled (same structure)
    assert sw["objective_values"][1] == pytest.approx(float(one["max_root_moment_Nm"]), rel=1e-9)
    assert abs(sw["objective_values"][1] - sw["objective_values"][0]) > 1e-6 * sw["objective_values"][0]
