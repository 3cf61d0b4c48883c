"""Reaction jets (control/jets.py): geometry, switching signs, minimum on-time, limit cycle, propellant."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from stariss_jax.control import jets as J
from stariss_jax.verify import cases_control as K


# (the case's run_cases check lives in tests/test_verify_all.py: rcs-limit-cycle has one size, so the reduced run there
# is the same run; running it here too would only repeat it)


def _channel_wrench(p):
    f = np.asarray(p.directions * p.thrust[:, None])
    tau = np.cross(np.asarray(p.positions - p.cg_s[None, :]), f)
    m = np.asarray(p.channel_map)
    return m.T @ tau, m.T @ f


def test_rcs16_couples_pure_and_longest_lever():
    p = J.rcs16_params()
    assert p.positions.shape == (16, 3)
    tau, force = _channel_wrench(p)
    couple = 2 * 10.0 * J.LBF * 400 * J.IN
    expected = np.kron(np.eye(3), np.array([[1.0], [-1.0]])) * couple
    assert np.allclose(tau, expected, atol=1e-9)
    assert np.allclose(force, 0.0, atol=1e-12)  # couples: no net force
    assert np.all(np.asarray(p.channel_map).sum(0) == 2)


def test_rcs6_one_jet_per_channel_with_force():
    p = J.rcs6_params()
    tau, force = _channel_wrench(p)
    assert np.allclose(tau, np.kron(np.eye(3), np.array([[1.0], [-1.0]])) * 10 * J.LBF * 400 * J.IN, atol=1e-9)
    assert np.allclose(np.linalg.norm(force, axis=1), 10 * J.LBF)


def test_both_signs_and_deadband():
    p = J.rcs16_params()
    db = float(p.e_db[0])
    for phi, want in ((0.0, 0.0), (1.2 * db / 0.1, 1.0), (-1.2 * db / 0.1, -1.0), (0.8 * db / 0.1, 0.0)):
        js = J.jets_discrete_update(J.jets_initial_state(), p, J.JetsInputs(jnp.array([phi, 0, 0]), jnp.zeros(3)),
                                    0.01)
        _, out = J.jets_derivative(0.0, js, p, J.JetsInputs(jnp.zeros(3), jnp.zeros(3)))
        assert np.sign(float(out["torque_on_station_s"][0])) == want
    # the rate term: positive rate error (station turning negatively) also commands positive torque
    js = J.jets_discrete_update(J.jets_initial_state(), p, J.JetsInputs(jnp.zeros(3), jnp.array([2 * db, 0, 0])),
                                0.01)
    assert float(js.on[0]) == 1.0 and float(js.on[1]) == 0.0


def test_minimum_on_time_and_impulse():
    p = J.rcs16_params(min_on_time=0.35)
    dt = 0.01
    big = J.JetsInputs(jnp.array([0.0, 1.0, 0.0]), jnp.zeros(3))
    zero = J.JetsInputs(jnp.zeros(3), jnp.zeros(3))

    def body(js, k):
        d, _ = J.jets_derivative(0.0, js, p, zero)
        js = K._add(js, d, dt)
        js = J.jets_discrete_update(js, p, jax.tree.map(lambda a, b: jnp.where(k == 0, a, b), big, zero), dt)
        return js, js.on[2]

    js, on = jax.lax.scan(body, J.jets_initial_state(), jnp.arange(100))
    on_time = float(np.sum(np.asarray(on))) * dt
    assert on_time == pytest.approx(np.ceil(0.35 / dt) * dt)
    thrust2 = 2 * 10.0 * J.LBF
    assert float(js.impulse) == pytest.approx(thrust2 * on_time, rel=1e-12)
    assert float(js.propellant) == pytest.approx(thrust2 * on_time / (220.0 * J.G0), rel=1e-12)


def test_limit_cycle_switching_error_within_one_step_bound():
    """Event handling by per-step latching: each turn-on is late by < dt, so the amplitude error is < rate * dt."""
    for dt in (0.1, 0.02):
        sim, cf = K.jets_limit_cycle(dt=dt, n_periods=1.2)
        assert abs(sim["theta_max"] - cf["theta_max"]) <= cf["rate_a"] * dt + 1e-12
        assert abs(sim["period"] - cf["period"]) <= 4 * dt


def test_smooth_jets_converge_to_exact_relay():
    """Without minimum on-time the smooth switch response converges to the exact relay response (bang, switch and
    sliding phases, 100 s). Later the exact solution rests exactly on the deadband edge, where the smooth switch is
    half on: the smooth one creeps at O(1/k) there, so long-horizon comparisons need a larger sharpness."""
    base = dict(min_on_time=0.0)
    inertia = float(K.I_BASE[1])
    exact, _, _ = K.simulate_jets_axis(J.rcs16_params(**base), 1, inertia, 0.02, 0.0, 100.0, 0.01)
    errs = []
    for k in (2e3, 2e4, 2e5):
        sm, _, _ = K.simulate_jets_axis(J.rcs16_params(sharpness=k, **base), 1, inertia, 0.02, 0.0, 100.0, 0.01,
                                        smooth=True)
        errs.append(np.max(np.abs(sm[:, 0] - exact[:, 0])))
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 0.02 * 0.02
