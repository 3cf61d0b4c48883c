"""Kepler equation and two-body element conversions (stariss_jax.orbit.kepler)."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from stariss_jax.orbit import cartesian_to_elements, elements_to_cartesian, solve_kepler

D = math.pi / 180


def test_kepler_residual_and_revolution():
    M = jnp.linspace(-20.0, 20.0, 401)
    for e in (0.0, 1e-6, 0.1, 0.7, 0.95):
        E = solve_kepler(M, e)
        # Newton from Danby's starter reaches round-off: residual within a few ulps of |M| <= 20
        assert float(jnp.max(jnp.abs(E - e * jnp.sin(E) - M))) < 1e-13
        assert float(jnp.max(jnp.abs(E - M))) <= e + 1e-14  # ulp(20) = 3.6e-15


def test_kepler_derivative_is_implicit_function_theorem():
    # dE/dM = 1/(1 - e cos E), dE/de = sin E/(1 - e cos E), against central differences (h=1e-6: error ~1e-11)
    M, e = 1.3, 0.6
    dM, de = jax.grad(solve_kepler, argnums=(0, 1))(M, e)
    h = 1e-6
    fdM = (float(solve_kepler(M + h, e)) - float(solve_kepler(M - h, e))) / (2 * h)
    fde = (float(solve_kepler(M, e + h)) - float(solve_kepler(M, e - h))) / (2 * h)
    assert abs(float(dM) - fdM) < 1e-8 and abs(float(de) - fde) < 1e-8


def test_rv2coe_vallado_example():
    # Vallado, Fundamentals of Astrodynamics and Applications (4th ed.), example 2-5: printed to ~6 digits
    mu = 398600.4418e9
    r = np.array([6524.834, 6862.875, 6448.296]) * 1e3
    v = np.array([4.901327, 5.533756, -1.976341]) * 1e3
    a, e, i, raan, argp, M = np.asarray(cartesian_to_elements(jnp.asarray(r), jnp.asarray(v), mu))
    assert a / 1e3 == pytest.approx(36127.343, rel=1e-6)
    assert e == pytest.approx(0.832853, abs=2e-6)
    assert i / D == pytest.approx(87.870, abs=1e-3)
    assert raan / D == pytest.approx(227.898, abs=1e-3)
    assert argp / D == pytest.approx(53.38, abs=1e-2)
    # true anomaly 92.335 deg
    E = 2 * math.atan(math.sqrt((1 - e) / (1 + e)) * math.tan(92.335 * D / 2))
    assert M == pytest.approx(E - e * math.sin(E), abs=1e-4)


def test_elements_cartesian_roundtrip_and_vis_viva():
    mu = 3.986004415e14
    el = jnp.array([[7.0e6, 0.01, 0.9, 0.3, 1.1, 2.0], [2.6e7, 0.7, 1.1, 4.0, 5.0, 0.3], [4.2e7, 0.2, 2.5, 1.0, 0.2, 6.0]])
    r, v = elements_to_cartesian(el, mu)
    back = cartesian_to_elements(r, v, mu)
    d = np.array(back - el)
    d[:, 0] /= np.asarray(el[:, 0])
    d[:, 3:] = (d[:, 3:] + np.pi) % (2 * np.pi) - np.pi
    assert np.max(np.abs(d)) < 1e-11
    # vis-viva and angular momentum (independent closed forms)
    rn, vn = np.linalg.norm(r, axis=1), np.linalg.norm(v, axis=1)
    a, e = np.asarray(el[:, 0]), np.asarray(el[:, 1])
    assert np.allclose(vn**2, mu * (2 / rn - 1 / a), rtol=1e-13)
    assert np.allclose(np.linalg.norm(np.cross(r, v), axis=1), np.sqrt(mu * a * (1 - e**2)), rtol=1e-13)
