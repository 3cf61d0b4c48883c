"""NumPy/SciPy reference for the orbit generator: the J2..J5 zonal field and its numerical integration.

No JAX here. The potential is ``U = -(mu/r) [1 - sum_{n=2..5} J_n (R/r)^n P_n(s)]`` with ``s = z/r`` (the
convention of the J_n in ``stariss_jax.orbit.constants``), and the acceleration is its negative gradient,

    a = -mu r_vec/r^3 + (mu/r^2) sum_n J_n (R/r)^n [(n+1) P_n(s) r_hat - P_n'(s) (z_hat - s r_hat)],

which reduces to the textbook J2 acceleration (e.g. Vallado, Fundamentals of Astrodynamics, eq. 8-30).
"""

from __future__ import annotations

import numpy as np
from scipy.integrate import solve_ivp


def legendre(n: int, s):
    """Legendre polynomial P_n(s) and its derivative for n = 2..5 (explicit forms)."""
    s = np.asarray(s, dtype=float)
    if n == 2:
        return 0.5 * (3 * s**2 - 1), 3 * s
    if n == 3:
        return 0.5 * (5 * s**3 - 3 * s), 0.5 * (15 * s**2 - 3)
    if n == 4:
        return (35 * s**4 - 30 * s**2 + 3) / 8, (140 * s**3 - 60 * s) / 8
    if n == 5:
        return (63 * s**5 - 70 * s**3 + 15 * s) / 8, (315 * s**4 - 210 * s**2 + 15) / 8
    raise ValueError(f"degree n={n} not in 2..5")


def zonal_potential(r_i, mu, radius, j):
    """Potential U [m^2/s^2] (negative, U = -mu/r for j = 0) at ECI position r_i [m], shape (3,).

    ``j`` = (J2, J3, J4, J5).
    """
    r_i = np.asarray(r_i, dtype=float)
    r = np.linalg.norm(r_i)
    s = r_i[2] / r
    tot = 1.0
    for n, jn in zip(range(2, 6), j):
        tot -= jn * (radius / r) ** n * legendre(n, s)[0]
    return -mu / r * tot


def zonal_acceleration(r_i, mu, radius, j):
    """Acceleration [m/s^2] of the J2..J5 zonal field at ECI position r_i [m], shape (3,)."""
    r_i = np.asarray(r_i, dtype=float)
    r = np.linalg.norm(r_i)
    rh = r_i / r
    s = rh[2]
    zh = np.array([0.0, 0.0, 1.0])
    acc = -mu / r**2 * rh
    for n, jn in zip(range(2, 6), j):
        P, dP = legendre(n, s)
        acc = acc + mu / r**2 * jn * (radius / r) ** n * ((n + 1) * P * rh - dP * (zh - s * rh))
    return acc


def integrate_zonal(r0, v0, t_eval, mu, radius, j, rtol=1e-12, atol_r=1e-6):
    """Integrate the zonal field with scipy DOP853 from (r0 [m], v0 [m/s]); positions [m] at ``t_eval`` [s].

    Absolute tolerance ``atol_r`` [m] on position and ``atol_r * 1e-3`` [m/s] on velocity.  Returns
    ``(r, v)`` of shapes ``(len(t_eval), 3)``.
    """

    def rhs(_, y):
        return np.concatenate([y[3:], zonal_acceleration(y[:3], mu, radius, j)])

    y0 = np.concatenate([np.asarray(r0, float), np.asarray(v0, float)])
    atol = np.array([atol_r] * 3 + [atol_r * 1e-3] * 3)
    t_eval = np.asarray(t_eval, dtype=float)
    sol = solve_ivp(rhs, (0.0, float(t_eval.max())), y0, method="DOP853", rtol=rtol, atol=atol, t_eval=t_eval)
    if not sol.success:
        raise RuntimeError(f"DOP853 failed: {sol.message}")
    return sol.y[:3].T, sol.y[3:].T
