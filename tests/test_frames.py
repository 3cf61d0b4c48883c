"""Rotation conventions (report 4.1.1) against the report's printed matrices and closed forms."""

import jax.numpy as jnp
import numpy as np
import pytest
from scipy.linalg import expm

from stariss_jax.frames import (
    dcm_from_quat,
    dcm_station_from_rtn,
    euler_from_dcm_station_rtn,
    quat_derivative,
    quat_from_dcm,
    rot1,
    rot3,
    skew,
)
from stariss_jax.reference.phase1 import C_A_matrix

ANGLES = [(-np.pi / 2, 0.0, 0.0), (0.3, -0.2, 0.7), (-1.2, 0.4, -2.5), (2.0, 1.1, 0.1)]


@pytest.mark.parametrize("a,b,g", ANGLES)
def test_station_dcm_matches_report_expansion(a, b, g):
    # The report expands C_A element by element (4.1.2.2 B, line 709); the reference module types that
    # expansion out independently of our product R1(g) R3(b) R2(a). Round-off only: 1e-14.
    np.testing.assert_allclose(np.asarray(dcm_station_from_rtn(a, b, g)), C_A_matrix(a, b, g), atol=1e-14)


@pytest.mark.parametrize("a,b,g", ANGLES)
def test_euler_extraction_roundtrip(a, b, g):
    # 665-669: alpha = atan(-C13/C11), beta = asin(C12), gamma = atan(-C32/C22); |beta| < 90 deg.
    out = euler_from_dcm_station_rtn(dcm_station_from_rtn(a, b, g))
    np.testing.assert_allclose(np.asarray(out), [a, b, g], atol=1e-12)


def test_earth_pointing_axes():
    # alpha_c = -90 deg (4.1.5.1): roll along the orbit normal N, yaw along -R (nadir), pitch along T.
    C = np.asarray(dcm_station_from_rtn(-np.pi / 2, 0.0, 0.0))
    np.testing.assert_allclose(C[0], [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(C[1], [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(C[2], [-1, 0, 0], atol=1e-15)


def test_passive_rotation_convention():
    # A frame turned by +t about z sees a fixed x-axis vector at angle -t: components (cos t, -sin t, 0).
    t = 0.4
    np.testing.assert_allclose(np.asarray(rot3(t) @ jnp.array([1.0, 0, 0])), [np.cos(t), -np.sin(t), 0], atol=1e-15)
    np.testing.assert_allclose(np.asarray(rot1(t) @ jnp.array([0.0, 1, 0])), [0, np.cos(t), -np.sin(t)], atol=1e-15)
    a, b = jnp.array([1.0, -2.0, 0.5]), jnp.array([0.3, 0.7, -1.1])
    np.testing.assert_allclose(np.asarray(skew(a) @ b), np.cross(a, b), atol=1e-15)


def test_quaternion_roundtrip_and_kinematics():
    rng = np.random.default_rng(0)
    for _ in range(5):
        C = np.asarray(dcm_station_from_rtn(*rng.uniform(-1.5, 1.5, 3)))
        q = quat_from_dcm(jnp.asarray(C))
        np.testing.assert_allclose(np.asarray(dcm_from_quat(q)), C, atol=1e-14)
    # constant body rate: C(t) = C0 expm(t skew(w)) (d/dt C = C skew(w)); integrate q' with small RK4 steps
    w = np.array([0.3, -0.2, 0.5])
    q = quat_from_dcm(jnp.asarray(C))
    h, n = 0.01, 100
    for _ in range(n):
        k1 = quat_derivative(q, w)
        k2 = quat_derivative(q + 0.5 * h * k1, w)
        k3 = quat_derivative(q + 0.5 * h * k2, w)
        k4 = quat_derivative(q + h * k3, w)
        q = q + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    expect = C @ expm(n * h * np.asarray(skew(jnp.asarray(w))))
    # RK4 global error ~ (|w| h)^4 * t ~ 1e-11 here
    np.testing.assert_allclose(np.asarray(dcm_from_quat(q)), expect, atol=1e-10)
