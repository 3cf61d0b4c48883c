"""Energy with the wobble damper in the loop (Phase III, stariss_jax/sim/phase3.py; report 3.1.1 and 4.3).

The damper is active: its gimbal motor ``T_M = k_motor (alpha'_cmd - alpha')`` does work ``T_M alpha'`` of either
sign, so "energy falls monotonically" is not a theorem of the model at every instant. What is:
* the power balance ``d(energy)/dt = T_M alpha' + J alpha' w_x'`` (the second term is the gimbal's share of the
  spin acceleration, which the damper's gimbal equation ``J alpha'' = T_M - (w x h)_x`` neglects; the wheel's
  constant relative spin is held by its own motor, whose work ``d(w . h)/dt`` is outside the energy), checked at
  random states by differentiating the energy channel along the vector field;
* over a nutation decay the energy never rises above its start, its local maxima (twice per nutation period)
  fall monotonically, and what it loses is the work the gimbal motor took out, integrated independently from the
  sampled motor power.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import trapezoid
from scipy.signal import argrelextrema

from stariss_jax.sim import phase3 as p3
from tests.helpers import phase3_rigid_damped_source


@pytest.fixture(scope="module")
def damped(tmp_path_factory):
    """The rigid spinner (phase3-rigid) at 4 rpm with the wobble damper, a small transverse rate (1e-4 rad/s: the
    linear regime) and the stable steering gain eps_rate = 1 rad/s (docs/phase3.md [C8]), 40 s; the same case as
    tests/test_phase3.py's decay-rate test."""
    src = phase3_rigid_damped_source("40 s", 50, '{ value = [0.0, 1e-4, 0.0], unit = "rad/s" }')
    f = tmp_path_factory.mktemp("phase3_energy") / "wobble.toml"
    f.write_text(src)
    return p3.load_phase3_case(f)


def test_power_balance_at_random_states(damped):
    """``d(energy)/dt`` along the vector field (forward-mode derivative of the energy channel in the direction of
    the state derivative) equals ``wobble_motor_power + J alpha' w_x'`` at random states away from equilibrium.
    Both sides are sums of terms of size ~|w| |I w'| (the gross power exchanged between station and damper); the
    energy itself is ~3e5 J, so round-off in the derivative is ~1e-16 x (sum of the gross term sizes) per
    operation: a tolerance of 1e-9 of the gross power scale |H| |w'| + |P| leaves a wide margin for any CPU."""
    name, params, config, _ = damped
    prep = p3.prepare(params, config)
    y0 = p3.initial_state(params, config, prep)
    rng = np.random.default_rng(7)
    J = float(params.wobble.j_gimbal)

    def energy(y):
        return p3.evaluate(0.0, y, params, config, prep)[1]["energy"]

    @jax.jit
    def sides(y):
        y_dot, ch = p3.evaluate(0.0, y, params, config, prep)
        _, dE = jax.jvp(energy, (y,), (y_dot,))
        rhs = ch["wobble_motor_power"] + J * y.wobble.alpha_dot * y_dot.w_s[0]
        scale = jnp.linalg.norm(ch["angular_momentum_s"]) * jnp.linalg.norm(y_dot.w_s) + jnp.abs(rhs)
        return dE, rhs, scale, ch["wobble_motor_power"]

    for _ in range(4):
        y = eqx.tree_at(lambda s: (s.w_s, s.wobble), y0, (
            y0.w_s + jnp.asarray(rng.normal(0.0, 0.01, 3)),
            type(y0.wobble)(jnp.asarray(rng.uniform(-np.pi, np.pi)), jnp.asarray(rng.normal(0.0, 0.05)))))
        dE, rhs, scale, P = (float(v) for v in sides(y))
        assert abs(P) > 1e-6 * scale  # the motor does measurable work at these states: the check is not 0 = 0
        assert abs(dE - rhs) <= 1e-9 * scale, (dE, rhs, scale)


def test_energy_falls_over_the_nutation_decay(damped):
    """Over the 40-s decay: the energy stays at or below its initial value (to round-off, 1e-14 relative of the
    ~3e5 J), its local maxima fall strictly, it ends lower than it started, and its change equals the gimbal
    motor's work integrated from the saved motor power by the trapezoid rule. The trapezoid error for a power
    oscillating at the nutation frequency (~0.45 rad/s) sampled every 0.5 s is ~(0.45 x 0.5)^2 / 12 ~ 0.4 % of
    the oscillating work, and the neglected ``J alpha' w_x'`` is ~1e-6 of the motor power (measured at random
    states above): so the balance is asserted to 2 % of the work the motor took out."""
    name, params, config, _ = damped
    ts, ys, ch = jax.jit(lambda p: p3.simulate(p, config))(params)
    t = np.asarray(ts)
    E = np.asarray(ch["energy"])
    P = np.asarray(ch["wobble_motor_power"])
    dE = E - E[0]
    assert np.all(dE <= 1e-14 * abs(E[0]))
    peaks = argrelextrema(dE, np.greater)[0]
    assert len(peaks) >= 3  # twice per nutation period (~13.8 s) over 40 s
    assert np.all(np.diff(dE[peaks]) < 0)
    work = np.concatenate([[0.0], np.cumsum(0.5 * (P[1:] + P[:-1]) * np.diff(t))])
    assert work[-1] == pytest.approx(trapezoid(P, t), rel=1e-12)
    assert dE[-1] < 0 and work[-1] < 0
    assert np.max(np.abs(dE - work)) <= 0.02 * abs(work[-1])
