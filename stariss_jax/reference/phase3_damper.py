"""NumPy reference of a rigid spinning station with the wobble damper, linearised about its tilted steady spin
(issue 12, "the coning angle decays at the rate the damper's linear analysis predicts"). Never imports JAX.

Written from the law's description in ``control/wobble.py`` (report 3.1.1, Fig 3-3, lines 266-276): Euler's
equations of the station with the device momentum ``h_s = h (0, cos a, sin a) + J a' x``, the gimbal servo
``T_M = k_motor (a'_cmd - a')``, the steering ``a'_cmd = k_lag sin(a_d - a) |w_T| / sqrt(|w_T|^2 + eps^2)``,
linearised by central differences about the tilted steady spin ``w_T = -h_T / (I_T - I_x)``.
"""

from __future__ import annotations

import numpy as np


def damper_linearisation(I, h, Jg, km, klag, eps, Om):
    """``(A (5, 5), x0 (5,))`` for the state ``(w (3) [rad/s], alpha [rad], alpha' [rad/s])`` of a rigid station
    (inertia ``I`` (3, 3) about its mass centre [kg m^2], principal, spin about X at ``Om`` [rad/s]) with the
    damper (wheel momentum ``h`` [N m s], gimbal inertia ``Jg`` [kg m^2], motor gain ``km`` [N m s], steering gain
    ``klag`` [1/s], regularisation ``eps`` [rad/s]); ``x0`` the tilted steady spin (``alpha = -pi/2``)."""
    I = np.asarray(I, dtype=float)
    di = np.diag(I)
    ex = np.array([1.0, 0.0, 0.0])

    def f(x):
        w, a, ad = x[:3], x[3], x[4]
        hw = h * np.array([0.0, np.cos(a), np.sin(a)])
        wy, wz = w[1] + hw[1] / (di[1] - di[0]), w[2] + hw[2] / (di[2] - di[0])
        cmd = klag * (-(np.cos(a) * wy + np.sin(a) * wz)) / np.sqrt(wy**2 + wz**2 + eps**2)
        add = (km * (cmd - ad) - np.cross(w, hw)[0]) / Jg
        H = hw + Jg * ad * ex
        T = -(ad * np.cross(ex, hw) + Jg * add * ex + np.cross(w, H))
        return np.concatenate([np.linalg.solve(I, T - np.cross(w, I @ w)), [ad, add]])

    x0 = np.array([Om, 0.0, h / (di[2] - di[0]), -np.pi / 2, 0.0])
    A = np.zeros((5, 5))
    for i in range(5):
        dx = np.zeros(5)
        dx[i] = 1e-7 * max(1.0, abs(x0[i]))
        A[:, i] = (f(x0 + dx) - f(x0 - dx)) / (2 * dx[i])
    if np.max(np.abs(f(x0))) >= 1e-15:
        raise AssertionError("the tilted steady spin is not an equilibrium of the reference model")
    return A, x0


def nutation_mode(A, guess=-0.0096 + 0.454j):
    """``(lambda, l)``: the nutation eigenvalue of ``A`` (the one nearest ``guess``, |Im| ~ the nutation
    frequency) and its left eigenvector (``l^T (x - x0)`` is the pair's modal coordinate)."""
    lam, L = np.linalg.eig(np.asarray(A).T)
    k = int(np.argmin(np.abs(lam - guess)))
    return lam[k], L[:, k]
