"""Wobble damper (control/wobble.py)."""

import jax.numpy as jnp
import numpy as np

from stariss_jax.control import wobble as W
from stariss_jax.verify.registry import run_cases


def test_case_wobble():
    bad = [r.as_dict() for r in run_cases(["wobble-damper"]) if not r.passed]
    assert not bad, bad


def test_report_torque_decomposition():
    """torque_on_station = T_c + T_s (Fig 3-3) + gimbal reaction terms -J alpha'' x - w x (J alpha' x)."""
    p = W.WobbleParams()
    s = W.WobbleState(jnp.asarray(0.7), jnp.asarray(0.05))
    w = jnp.array([0.4, 3e-3, -2e-3])
    d, o = W.wobble_derivative(0.0, s, p, W.WobbleInputs(w))
    ex = jnp.array([1.0, 0, 0])
    extra = -p.j_gimbal * d.alpha_dot * ex - jnp.cross(w, p.j_gimbal * s.alpha_dot * ex)
    assert np.allclose(o["torque_on_station_s"], o["t_c_s"] + o["t_s_s"] + extra, rtol=0, atol=1e-9)
    # T_s lies along the spin axis (changes the spin rate), T_c is transverse
    assert np.allclose(o["t_s_s"][1:], 0.0, atol=1e-12) and abs(float(o["t_c_s"][0])) < 1e-9


def test_torque_is_minus_inertial_momentum_rate():
    import jax

    p = W.WobbleParams()
    s = W.WobbleState(jnp.asarray(0.7), jnp.asarray(0.05))
    w = jnp.array([0.4, 3e-3, -2e-3])
    inp = W.WobbleInputs(w, jnp.diag(jnp.array([1.76e6, 3.39e6, 5.08e6])))
    ds, o = W.wobble_derivative(0.0, s, p, inp)
    h, hdot = jax.jvp(lambda st: W.wobble_momentum_s(st, p), (s,), (ds,))
    assert np.allclose(o["torque_on_station_s"], -(hdot + jnp.cross(w, h)), rtol=1e-12, atol=1e-9)
