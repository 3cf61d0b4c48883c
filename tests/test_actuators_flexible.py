"""The full actuator sets (issue 5) on the flexible-array baseline (issue 3): each closed loop still meets the
station requirement of 3.1 (+-0.25 deg pointing, 0.05 deg/s rate after acquisition; lines 252-256), and the
flexible arrays stay bounded. The actuator cases ship with the rigid-array bodies (their own tests); here their
[arrays] section is replaced by phase1-baseline's (rebuilt rollup-array modes, hybrid coordinates)."""

from __future__ import annotations

import numpy as np
import pytest

from stariss_jax.sim.case import builtin_cases, load_case
from stariss_jax.sim.simulate import simulate


def _flexible_variant(tmp_path, name):
    base = builtin_cases()["phase1-baseline"].read_text()
    arrays = base[base.index("[arrays]"):base.index("[acs]")]
    src = builtin_cases()[name].read_text()
    src = src[: src.index("[arrays]")] + arrays + src[src.index("[acs]"):]
    src = src.replace("[config]\n", '[config]\narray_model = "hybrid"\n', 1)
    path = tmp_path / f"{name}-flexible.toml"
    path.write_text(src)
    return load_case(str(path))


@pytest.mark.parametrize("name,t_end", [("phase1-cmg3pm", 60.0), ("phase1-jets16", 120.0), ("phase1-bangbang-ocs", 150.0)])
def test_actuator_sets_meet_requirements_with_flexible_arrays(tmp_path, name, t_end):
    c = _flexible_variant(tmp_path, name)
    assert c.config.array_model == "hybrid"
    sol = simulate(c.params, c.config.replace(t_end=t_end, orbit_model="circular"))
    assert bool(sol.ok)
    s = {k: float(np.max(v)) for k, v in sol.summary.items() if np.ndim(v) == 0}
    print(name, s["max_pointing_error_after_acquisition_deg"], s["max_rate_error_after_acquisition_deg_s"],
          s["max_root_moment_Nm"])
    assert s["max_pointing_error_after_acquisition_deg"] < 0.25
    assert s["max_rate_error_after_acquisition_deg_s"] < 0.05
    assert np.all(np.isfinite(np.asarray(sol.states.eta)))
