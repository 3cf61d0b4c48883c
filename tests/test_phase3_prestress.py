"""Centrifugal stiffness of the Phase III complex-mode form (issue 12): the default ``centrifugal="exact"``
(``complex_station.preload_stiffness`` and the node inertias' centrifugal terms) against Euler's equations (closed
form), and the report's point-mass convention (``centrifugal="report"``) against the same.

A rigid spinner (a station with no elastic modes, ``rigid=True``) of point masses, with and without node inertias.
The torque-free rigid body spinning at ``Omega`` about its principal axis ``z`` has, in the spinning frame, the
nutation root ``lambda = Omega sqrt((C - A)(C - B) / (A B))`` and the root ``Omega`` (the inertially fixed angular
momentum seen from the spinning frame), all on the imaginary axis (major-axis spin is stable). Closed form from the
inertia computed here with NumPy (``sum m (|x|^2 I - x x^T) + sum J``). Tolerances: 1e-10 relative on the nutation
root (a 12 x 12 eigenproblem, round-off ~1e-15 observed); 1e-6 on the roots at ``Omega`` and ``1e-6 Omega`` on the
real parts (the in-plane translation ``r`` has a double, defective root at ``Omega``, so round-off enters as its
square root: ~5e-10 observed).
"""

from __future__ import annotations

import jax.numpy as jnp
import numpy as np
import pytest

from stariss_jax.multibody import complex_station as cs

OMEGA = 0.7  # [rad/s]


def _spinner(inertias: bool):
    # each point with its images (-x, -y, z), (x, y, -z), (-x, -y, -z): the mass centre at the origin and z
    # principal (no x z, y z products); x-y products remain (A, B from the 2x2 block). Node inertias (optional)
    # have x-y products only, so z stays principal.
    x = np.array([[1.0, 0.2, 0.0], [0.3, 2.0, 0.0], [0.5, -0.4, 0.8], [-0.6, 0.9, 0.5]])
    m = np.array([2.0, 1.0, 1.5, 0.7])
    x = np.concatenate([x * np.array(s) for s in ((1, 1, 1), (-1, -1, 1), (1, 1, -1), (-1, -1, -1))])
    m = np.tile(m, 4)
    J = np.zeros((len(m), 3, 3))
    if inertias:
        rng = np.random.default_rng(0)
        for k in range(len(m)):
            J[k] = np.diag(rng.uniform(0.2, 0.8, 3))
            J[k, 0, 1] = J[k, 1, 0] = rng.uniform(-0.1, 0.1)
    return x, m, J


def _euler_roots(x, m, J):
    I = sum(mk * (xk @ xk * np.eye(3) - np.outer(xk, xk)) for mk, xk in zip(m, x)) + J.sum(0)
    assert abs(I[0, 2]) < 1e-12 and abs(I[1, 2]) < 1e-12  # z principal
    A, B = np.linalg.eigvalsh(I[:2, :2])
    C = I[2, 2]
    assert C > max(A, B)  # spin about the major axis (stable)
    return OMEGA * np.sqrt((C - A) * (C - B) / (A * B))


def _eigs(inertias, **kw):
    x, m, J = _spinner(inertias)
    st = cs.station_modal(x, m, J, np.zeros((len(m), 6, 0)), np.zeros(0))
    p = cs.ComplexStationParams(st, (), jnp.array([0.0, 0.0, 1.0]), jnp.asarray(OMEGA))
    S = np.asarray(cs.complex_model(p, OMEGA, (0,), rigid=True, **kw).state_matrix())
    return np.linalg.eigvals(S), _euler_roots(x, m, J)


def _is_euler(lam, lam_e):
    w = np.sort(lam.imag[lam.imag > 1e-6])
    return (len(w) == 4 and abs(w[0] / lam_e - 1) < 1e-10 and np.allclose(w[1:], OMEGA, rtol=1e-6)
            and np.max(np.abs(lam.real)) < 1e-6 * OMEGA)


@pytest.mark.parametrize("inertias", [False, True])
def test_default_gives_euler_nutation(inertias):
    """The DEFAULT model (``centrifugal="exact"``) is Euler's torque-free spinner: nutation root to 1e-10, the
    other roots at ``Omega`` (1e-6) and no real parts (stable). With node inertias both of its terms are needed."""
    lam, lam_e = _eigs(inertias)
    assert lam_e < OMEGA
    w = np.sort(lam.imag[lam.imag > 1e-6])
    assert len(w) == 4
    np.testing.assert_allclose(w[0], lam_e, rtol=1e-10)
    np.testing.assert_allclose(w[1:], OMEGA, rtol=1e-6)
    assert np.max(np.abs(lam.real)) < 1e-6 * OMEGA
    # the explicit switch is the default, and the booleans override one term each
    assert _is_euler(_eigs(inertias, centrifugal="exact")[0], lam_e)
    assert _is_euler(_eigs(inertias, centrifugal="report", rotational_centrifugal=True, preload=True)[0], lam_e)


def test_preload_alone_is_euler_for_point_masses():
    """Point masses only: ``preload_stiffness`` alone (``rotational_centrifugal`` off) gives Euler (as session 7's
    check): the node inertias' terms are zero without node inertias."""
    lam, lam_e = _eigs(False, centrifugal="report", preload=True)
    assert _is_euler(lam, lam_e)


def test_report_convention_is_not_euler():
    """The report's point-mass matrices (``centrifugal="report"``: Tables A-11/12, the FE free-spin analysis) give
    neither Euler's nutation frequency nor its stability: the nutation pair moves off the imaginary axis (observed
    -0.3 +- 0.16j and 0.3 +- 0.16j for point masses: 54 % off in frequency) and the spin-axis rotation has a real
    pair +-Omega instead of the ignorable spin angle's zero. With node inertias one term alone is not enough
    either: without the pre-load the nutation is off by 11 % and unstable, without the node inertias' terms it is
    off by 7e-4 (observed)."""
    for inertias in (False, True):
        lam, lam_e = _eigs(inertias, centrifugal="report")
        assert np.max(np.abs(lam.real)) > 0.1 * OMEGA  # unstable: exponential growth
        w = lam.imag[lam.imag > 1e-6]
        assert np.min(np.abs(w - lam_e)) > 1e-2 * lam_e
    lam, lam_e = _eigs(True, preload=False)
    assert np.max(np.abs(lam.real)) > 0.1 * OMEGA
    lam, lam_e = _eigs(True, rotational_centrifugal=False)
    w = np.sort(lam.imag[lam.imag > 1e-6])
    assert abs(w[0] / lam_e - 1) > 1e-4


def test_unknown_convention_is_refused():
    x, m, J = _spinner(False)
    p = cs.ComplexStationParams(cs.station_modal(x, m, J, np.zeros((len(m), 6, 0)), np.zeros(0)), (),
                                jnp.array([0.0, 0.0, 1.0]), jnp.asarray(OMEGA))
    with pytest.raises(ValueError, match="centrifugal"):
        cs.second_order_model(p, OMEGA, centrifugal="Report")
