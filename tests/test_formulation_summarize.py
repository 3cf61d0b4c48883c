"""The summary of a failed run's finite part (``Formulation.summarize``, one function for Phase II and III:
stariss_jax.sim.formulations.summarize_channels) on synthetic channels, against NumPy and against the
formulation's own ``summary`` called directly.

Synthetic channels (seeded random numbers of the shapes the summaries read): no case is loaded, nothing is
integrated. Tolerance 1e-12 relative: the same arithmetic in float64 (jitted or not, NumPy or JAX), round-off only.
"""

from __future__ import annotations

import numpy as np
import pytest

from stariss_jax.sim import formulations as F
from stariss_jax.sim import phase2, phase3
from stariss_jax.sim.model import Config

DEG = 180.0 / np.pi
rng = np.random.default_rng(7)


def _phase2_channels(n=11, N=4):
    return {"attitude_error": rng.normal(size=(n, 3)) * 1e-3, "rate_error": rng.normal(size=(n, 3)) * 1e-4,
            "root_moment": rng.normal(size=(n, 2, 3)), "root_force": rng.normal(size=(n, 2, 3)),
            "angular_momentum": rng.normal(size=(n, 3)) + 10.0, "energy": rng.normal(size=n) + 5.0,
            "array_error": rng.normal(size=(n, 2, 2)) * 1e-3, "sensed_attitude_error": rng.normal(size=(n, 3)) * 1e-3,
            "station_modal_coordinate": rng.normal(size=(n, N))}


def _phase3_channels(n=11):
    return {"coning_angle": np.abs(rng.normal(size=n)) * 1e-2, "nutation_angle": np.abs(rng.normal(size=n)) * 1e-2,
            "spin_rate": 0.4 + 1e-3 * rng.normal(size=n), "angular_momentum": rng.normal(size=(n, 3)) + 100.0,
            "g_level": np.abs(rng.normal(size=(n, 2))), "fixed_flex_root_moment": rng.normal(size=(n, 1, 3)),
            "fixed_flex_root_force": rng.normal(size=(n, 1, 3))}


def test_phase2_summarize_uses_the_case_acquisition_time():
    """Phase II: the after-acquisition maxima start at ``config.base.t_acquire`` (NumPy), and every key equals
    :func:`stariss_jax.sim.phase2.summary` with that time."""
    ts = np.linspace(0.0, 10.0, 11)
    ch = _phase2_channels()
    config = phase2.Phase2Config(base=Config(t_acquire=4.5))
    s = F.get("phase2").summarize(ts, ch, config)
    after = ts >= 4.5
    se = np.linalg.norm(ch["sensed_attitude_error"], axis=1) * DEG
    pe = np.linalg.norm(ch["attitude_error"], axis=1) * DEG
    assert float(s["max_sensed_pointing_error_after_acquisition_deg"]) == pytest.approx(se[after].max(), rel=1e-12)
    assert float(s["max_pointing_error_after_acquisition_deg"]) == pytest.approx(pe[after].max(), rel=1e-12)
    assert float(s["max_sensed_pointing_error_deg"]) == pytest.approx(se.max(), rel=1e-12)
    direct = phase2.summary(ts, ch, 4.5)
    assert set(s) == set(direct)
    for k in direct:
        np.testing.assert_allclose(np.asarray(s[k]), np.asarray(direct[k]), rtol=1e-12, err_msg=k)


def test_phase3_summarize_has_no_acquisition_window():
    """Phase III: the maxima run over the whole record (t_acquire = 0; NumPy), and every key equals
    :func:`stariss_jax.sim.phase3.summary` with t_acquire = 0."""
    ts = np.linspace(0.0, 10.0, 11)
    ch = _phase3_channels()
    s = F.get("phase3").summarize(ts, ch, phase3.Phase3Config())
    assert float(s["max_coning_angle_deg"]) == pytest.approx(ch["coning_angle"].max() * DEG, rel=1e-12)
    assert float(s["max_nutation_angle_deg"]) == pytest.approx(ch["nutation_angle"].max() * DEG, rel=1e-12)
    H = ch["angular_momentum"]
    drift = np.max(np.linalg.norm(H - H[0], axis=1)) / np.linalg.norm(H[0])
    assert float(s["momentum_drift"]) == pytest.approx(drift, rel=1e-12)
    direct = phase3.summary(ts, ch, 0.0)
    assert set(s) == set(direct)
    for k in direct:
        np.testing.assert_allclose(np.asarray(s[k]), np.asarray(direct[k]), rtol=1e-12, err_msg=k)
