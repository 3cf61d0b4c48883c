"""The full actuator sets (issue 5) on the flexible-array baseline (issue 3). The actuator cases ship with the
rigid-array bodies (their own tests); here their [arrays] section is replaced by phase1-baseline's (rebuilt
rollup-array modes, hybrid coordinates).

* ``test_smoke_*``: each closed loop still meets the station requirement of 3.1 (+-0.25 deg pointing, 0.05 deg/s
  rate after acquisition; lines 252-256) and the arrays stay bounded (thresholds only: a smoke test).
* ``test_root_moment_against_the_rigid_equivalent_array``: the physics beside it. The same actuator loop with
  rigid arrays of the flexible arrays' own mass, CG and inertia (the rigid model is independent code, verified
  against the NumPy reference) gives the quasi-static root moment; the flexible arrays' peak must be within a
  factor 3 of it (see the test for why), which a 10x error in the array-station coupling cannot meet.
"""

from __future__ import annotations

import numpy as np
import pytest

from stariss_jax.bodies import flexible
from stariss_jax.sim.case import apply_overrides, builtin_cases, load_case
from stariss_jax.sim.simulate import simulate

CASES = [("phase1-cmg3pm", 60.0), ("phase1-jets16", 120.0), ("phase1-bangbang-ocs", 150.0)]
_RUNS: dict = {}


def _flexible_variant(tmp_path, name):
    base = builtin_cases()["phase1-baseline"].read_text()
    arrays = base[base.index("[arrays]"):base.index("[acs]")]
    src = builtin_cases()[name].read_text()
    src = src[: src.index("[arrays]")] + arrays + src[src.index("[acs]"):]
    src = src.replace("[config]\n", '[config]\narray_model = "hybrid"\n', 1)
    path = tmp_path / f"{name}-flexible.toml"
    path.write_text(src)
    return load_case(str(path))


def _flexible_run(tmp_path_factory, name, t_end):
    """The flexible-array closed loop, run once per module and shared by the smoke and the physics test."""
    if name not in _RUNS:
        c = _flexible_variant(tmp_path_factory.mktemp(name), name)
        assert c.config.array_model == "hybrid"
        _RUNS[name] = (c, simulate(c.params, c.config.replace(t_end=t_end, orbit_model="circular")))
    return _RUNS[name]


def _peak_root_moment(sol):
    return np.linalg.norm(np.asarray(sol.channels["root_moment"]), axis=-1).max(axis=0)  # (2,) N m


@pytest.mark.parametrize("name,t_end", CASES)
def test_smoke_actuator_sets_meet_requirements_with_flexible_arrays(tmp_path_factory, name, t_end):
    """SMOKE TEST: requirement thresholds only (no physics value checked here)."""
    c, sol = _flexible_run(tmp_path_factory, name, t_end)
    assert bool(sol.ok)
    s = {k: float(np.max(v)) for k, v in sol.summary.items() if np.ndim(v) == 0}
    print(name, s["max_pointing_error_after_acquisition_deg"], s["max_rate_error_after_acquisition_deg_s"],
          s["max_root_moment_Nm"])
    assert s["max_pointing_error_after_acquisition_deg"] < 0.25
    assert s["max_rate_error_after_acquisition_deg_s"] < 0.05
    assert np.all(np.isfinite(np.asarray(sol.states.eta)))


@pytest.mark.slow
@pytest.mark.parametrize("name,t_end", CASES)
def test_root_moment_against_the_rigid_equivalent_array(tmp_path_factory, name, t_end):
    """Peak root moment of the flexible arrays against the same loop with rigid arrays of the same mass, CG and
    inertia (:func:`stariss_jax.bodies.flexible.rigid_equivalent` of the mass points, set through the rigid
    case's ``arrays.*``).

    Why a factor 3: in hybrid coordinates the root moment is the rigid-body one plus ``-sum_i H_i eta_i''``, and
    each mode answers a base motion like a lightly damped oscillator: a slow input leaves the rigid moment
    (ratio 1), a step adds or removes at most the mode's participation (ratio within [1 - P, 1 + P], P <= 1
    the summed participation), resonant build-up is limited by the damping and by the loop's short transients.
    So the flexible peak lies within [1/3, 3] of the rigid one (measured: cmg3pm 0.84, jets16 1.17, bang-bang OCS
    0.73), while a coupling that is 10x too strong or too weak (Delta', the modal participation of the station
    motion) moves it by ~10x."""
    c, sol = _flexible_run(tmp_path_factory, name, t_end)
    mass, cg, inertia = (np.asarray(x) for x in flexible.rigid_equivalent(c.params.arrays))
    r = load_case(name)
    p, config = apply_overrides(r.params, r.config, [f"arrays.mass={mass.tolist()}", f"arrays.cg={cg.tolist()}",
                                                     f"arrays.inertia={inertia.tolist()}"])
    rigid = simulate(p, config.replace(t_end=t_end, orbit_model="circular"))
    assert bool(rigid.ok)
    flex_peak, rigid_peak = _peak_root_moment(sol), _peak_root_moment(rigid)
    ratio = flex_peak / rigid_peak
    print(name, "peak root moment flexible", flex_peak, "rigid", rigid_peak, "ratio", ratio)
    assert np.all(rigid_peak > 1.0)  # a loaded root (N m): the comparison is not between two zeros
    assert np.all((ratio > 1 / 3) & (ratio < 3.0)), ratio
