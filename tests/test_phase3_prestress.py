"""Centrifugal pre-load terms of the Phase III complex-mode form (issue 12): ``complex_station.preload_stiffness``
against Euler's equations (closed form).

A rigid spinner made of point masses (a station with no elastic modes, ``rigid=True``): the point maps alone give
the centrifugal matrix ``sum T^T m W W T``, which for the rigid rotation is NOT the linearisation of Euler's
equations; with ``preload=True`` the model must have the body-frame nutation frequency of a torque-free rigid
body spinning about its principal axis ``z`` at ``Omega``, ``lambda = Omega sqrt((C - A)(C - B) / (A B))``, and the
root ``Omega`` (the inertially fixed angular momentum seen from the spinning frame). Closed form from the inertia
computed here with NumPy; tolerance 1e-10 relative on the nutation root (a 12 x 12 eigenproblem, round-off
~1e-14).
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np

from stariss_jax.multibody import complex_station as cs

OMEGA = 0.7  # [rad/s]


def _spinner():
    # each point with its images (-x, -y, z), (x, y, -z), (-x, -y, -z): the mass centre at the origin and z
    # principal (no x z, y z products); x-y products remain (A, B from the 2x2 block)
    x = np.array([[1.0, 0.2, 0.0], [0.3, 2.0, 0.0], [0.5, -0.4, 0.8], [-0.6, 0.9, 0.5]])
    m = np.array([2.0, 1.0, 1.5, 0.7])
    x = np.concatenate([x * np.array(s) for s in ((1, 1, 1), (-1, -1, 1), (1, 1, -1), (-1, -1, -1))])
    m = np.tile(m, 4)
    return x, m


def _euler_roots(x, m):
    I = sum(mk * (xk @ xk * np.eye(3) - np.outer(xk, xk)) for mk, xk in zip(m, x))
    assert abs(I[0, 2]) < 1e-12 and abs(I[1, 2]) < 1e-12  # z principal
    ev, _ = np.linalg.eigh(I[:2, :2])
    A, B = ev
    C = I[2, 2]
    return OMEGA * np.sqrt((C - A) * (C - B) / (A * B)), (A, B, C)


def _roots(preload):
    x, m = _spinner()
    st = cs.station_modal(x, m, np.zeros((len(m), 3, 3)), np.zeros((len(m), 6, 0)), np.zeros(0))
    p = cs.ComplexStationParams(st, (), jnp.array([0.0, 0.0, 1.0]), jnp.asarray(OMEGA))
    S = np.asarray(cs.complex_model(p, OMEGA, (0,), rigid=True, preload=preload).state_matrix())
    lam = np.linalg.eigvals(S)
    return np.sort(lam.imag[lam.imag > 1e-6])


def test_preload_gives_euler_nutation():
    x, m = _spinner()
    lam_e, (A, B, C) = _euler_roots(x, m)
    assert C > max(A, B)  # spin about the major axis (stable)
    w = _roots(True)
    assert lam_e < OMEGA and len(w) == 4
    np.testing.assert_allclose(w[0], lam_e, rtol=1e-10)
    # the other roots are Omega: the fixed angular momentum direction (theta) and the in-plane translation (r: a
    # double, defective root, so round-off enters as its square root: 1e-6)
    np.testing.assert_allclose(w[1:], OMEGA, rtol=1e-6)
    # the point-mass convention (the report's Tables A-11/12, preload off) does not give Euler's nutation
    w0 = _roots(False)
    assert np.min(np.abs(w0[:, None] - lam_e)) > 1e-2 * lam_e
