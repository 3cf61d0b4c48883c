"""RTN frame convention and its angular velocity/acceleration (stariss_jax.orbit.rtn)."""

import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.orbit import DEFAULT_EARTH, orbit_rtn, rtn_frame
from stariss_jax.reference.orbit_zonal import integrate_zonal, zonal_acceleration


def test_rtn_convention():
    r = jnp.array([7.0e6, 0.0, 0.0])
    v = jnp.array([0.0, 7.5e3, 0.0])
    C, w, dw = rtn_frame(r, v)
    # R along r, T along the in-plane velocity, N = +z for prograde; x_i = C_io x_o
    assert np.allclose(C, np.eye(3))
    assert np.allclose(w, [0.0, 0.0, 7.5e3 / 7.0e6])  # |h|/r^2 = v/r for a circular state; no roll
    assert np.allclose(dw, 0.0)
    assert np.allclose(C @ jnp.array([1.0, 0, 0]), r / 7.0e6)


def test_rtn_rates_against_finite_differences_of_integrated_orbit():
    """w_o and dw_o from r, v, a, jerk of a DOP853 trajectory of the zonal field vs differences of C_io."""
    E = DEFAULT_EARTH
    j = [float(E.j2), float(E.j3), float(E.j4), float(E.j5)]
    r0 = np.array([6.0e6, 2.0e6, 2.5e6])
    v0 = np.array([-2.7e3, 4.5e3, 4.8e3])
    h = 0.5
    ts = np.array([100.0 - 2 * h, 100.0 - h, 100.0, 100.0 + h, 100.0 + 2 * h])
    rs, vs = integrate_zonal(r0, v0, ts, float(E.mu), float(E.radius), j, rtol=1e-13, atol_r=1e-7)
    accs = np.array([zonal_acceleration(x, float(E.mu), float(E.radius), j) for x in rs])
    jerk = (accs[3] - accs[1]) / (2 * h)
    Cs, ws, _ = (np.asarray(x) for x in rtn_frame(rs, vs, accs))
    C, w, dw = (np.asarray(x) for x in rtn_frame(rs[2], vs[2], accs[2], jerk))
    # dC/dt = C [w_o x]  ->  [w_o x] = C^T dC/dt (central difference, error ~ h^2 w^3 ~ 1e-10 relative)
    dC = (Cs[3] - Cs[1]) / (2 * h)
    W = C.T @ dC
    w_fd = np.array([W[2, 1], W[0, 2], W[1, 0]])
    assert np.allclose(w, w_fd, atol=1e-12), (w, w_fd)
    assert abs(w[0]) > 1e-8  # the zonal field rolls the orbit plane: w_R != 0 is really tested
    dw_fd = (ws[3] - ws[1]) / (2 * h)
    assert np.allclose(dw, dw_fd, atol=1e-14), (dw, dw_fd)


def test_orbit_rtn_matches_rtn_frame_of_propagate():
    el = jnp.array([6778137.0, 1e-3, 0.9, 0.5, 0.7, 0.2])
    r, v, C, w, dw = orbit_rtn(el, 1234.0)
    assert np.allclose(np.asarray(C).T @ np.asarray(C), np.eye(3), atol=1e-14)
    assert np.isclose(np.linalg.det(np.asarray(C)), 1.0)
    # w_N = |h|/r^2 ~ mean motion; w_R ~ r a_N/|h| of J2 (~1e-6 rad/s)
    assert abs(float(w[2]) - float(jnp.linalg.norm(jnp.cross(r, v)) / jnp.sum(r * r))) < 1e-15
    assert 1e-8 < abs(float(w[0])) < 1e-5
