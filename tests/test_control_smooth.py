"""Exact vs smooth nonsmooth elements (control/smooth.py): pointwise bounds and convergence of responses."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from stariss_jax.control import smooth as sm

X = jnp.linspace(-3.0, 3.0, 2001)


@pytest.mark.parametrize("k", [1.0, 10.0, 100.0, 1000.0])
def test_deadband_and_saturation_within_log2_over_k(k):
    for fn, arg in ((sm.deadband, 1.0), (sm.saturation, 1.0)):
        err = np.max(np.abs(fn(X, arg, smooth=True, sharpness=k) - fn(X, arg)))
        assert err <= np.log(2.0) / k * (1 + 1e-12)
        assert err >= 0.3 * np.log(2.0) / k  # the bound is attained near the corners: it is the rate


def test_sign_step_relay_converge_away_from_switch():
    far = jnp.abs(X) > 0.05
    rel_far = (jnp.abs(jnp.abs(X) - 0.5) > 0.05) & far
    errs = []
    for k in (10.0, 100.0, 1000.0):
        e_sign = np.max(np.abs(np.where(far, sm.sign(X, smooth=True, sharpness=k) - sm.sign(X), 0.0)))
        e_step = np.max(np.abs(np.where(far, sm.step(X, smooth=True, sharpness=k) - sm.step(X), 0.0)))
        e_rel = np.max(np.abs(np.where(rel_far, sm.relay(X, 0.5, smooth=True, sharpness=k) - sm.relay(X, 0.5), 0.0)))
        errs.append((e_sign, e_step, e_rel))
        assert e_sign <= 2 * np.exp(-2 * k * 0.05) + 1e-15
        assert e_step <= np.exp(-k * 0.05) + 1e-15
    errs = np.array(errs)
    assert np.all(np.diff(errs, axis=0) < 0)


def test_step_is_zero_at_zero_as_report():
    assert float(sm.step(0.0)) == 0.0 and float(sm.step(1e-300)) == 1.0


def test_friction_exact_logic():
    # stuck, below breakaway -> 0; stuck above -> T - T_run sign(T); sliding -> T - T_run sign(v)
    assert float(sm.friction_torque(0.0, 0.9, 1.0, 0.7, 1.0)) == 0.0
    assert float(sm.friction_torque(0.0, -1.2, 1.0, 0.7, 1.0)) == pytest.approx(-0.5)
    assert float(sm.friction_torque(0.3, -0.2, 1.0, 0.7, 0.0)) == pytest.approx(-0.9)
    assert float(sm.stick_latch(0.0, 0.1, -0.1, 0.5, 1.0)) == 1.0
    assert float(sm.stick_latch(0.0, 0.1, 0.05, 0.5, 1.0)) == 0.0
    assert float(sm.stick_latch(0.0, 0.1, 0.05, 0.5, 1.0, v_window=0.06)) == 1.0
    assert float(sm.stick_latch(1.0, 0.0, 0.0, 1.5, 1.0)) == 0.0


def _stick_slip_response(smooth, k, dt=1e-3, t_end=6.0):
    """Unit inertia with stiction 1.0 / running 0.7 driven by 1.5 sin(t): rate history."""
    def acc(t, v, stuck):
        return sm.friction_torque(v, 1.5 * jnp.sin(t), 1.0, 0.7, stuck, smooth=smooth, sharpness=k,
                                  v_stribeck=10.0 / max(k, 1.0))

    def body(c, i):
        v, stuck = c
        t = i * dt
        k1 = acc(t, v, stuck)
        k2 = acc(t + dt / 2, v + dt / 2 * k1, stuck)
        k3 = acc(t + dt / 2, v + dt / 2 * k2, stuck)
        k4 = acc(t + dt, v + dt * k3, stuck)
        vn = v + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if not smooth:
            stuck = sm.stick_latch(stuck, v, vn, 1.5 * jnp.sin(t + dt), 1.0, v_window=dt * 0.7)
            vn = jnp.where(stuck > 0.5, 0.0, vn)
        return (vn, stuck), vn

    _, v = jax.lax.scan(body, (0.0, 1.0), jnp.arange(int(t_end / dt), dtype=float))
    return np.asarray(v)


def test_smooth_stick_slip_response_converges_to_exact():
    exact = _stick_slip_response(False, 0.0)
    assert np.sum(exact == 0.0) > 500 and np.max(np.abs(exact)) > 0.3  # sticks and slips
    errs = [np.sqrt(np.mean((_stick_slip_response(True, k) - exact) ** 2)) for k in (10.0, 100.0, 1000.0)]
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 0.02 * np.max(np.abs(exact))  # RMS error ~ k^-0.6 with v_s = 10/k
