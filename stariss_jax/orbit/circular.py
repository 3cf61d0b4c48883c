"""Circular Keplerian orbit and its RTN frame (report 4.1.1.2 and 4.1.2.2 A).

The Brouwer-Lyddane generator (:mod:`stariss_jax.orbit`) sits behind the same interface:
``orbit_state(t, params) -> (r_i, v_i)`` and :func:`rtn_from_state`.
"""

from __future__ import annotations

import jax.numpy as jnp

from stariss_jax.frames.rotations import rot1, rot3

#: Earth gravitational parameter [m^3/s^2] (EGM96 / WGS-84 value).
MU_EARTH = 3.986004418e14
#: Earth equatorial radius [m] (WGS-84).
R_EARTH = 6378137.0


def circular_orbit_state(t, radius, inclination, raan, u0, mu=MU_EARTH):
    """ECI position [m] and velocity [m/s] on a circular orbit.

    Args:
        t: time after epoch [s], scalar.
        radius: orbit radius [m].
        inclination, raan: orbit inclination and right ascension of the ascending node [rad].
        u0: argument of latitude at epoch [rad] (theta of 4.1.1.2: argument of perigee plus true anomaly).
        mu: gravitational parameter [m^3/s^2].

    Returns:
        ``(r_i, v_i)``, each shape (3,), ECI components.
    """
    n = jnp.sqrt(mu / radius**3)
    u = u0 + n * t
    C_oi = rot3(u) @ rot1(inclination) @ rot3(raan)  # report 4.1.1.2, line 545
    r_i = radius * C_oi[0]
    v_i = radius * n * C_oi[1]
    return r_i, v_i


def rtn_from_state(r_i, v_i):
    """RTN frame of a position/velocity pair (report 4.1.2.2 A, lines 693-705, with the errata fix R/|R|).

    Returns:
        ``(C_oi, w_oi_o)``: ``C_oi`` (3, 3) maps ECI components to RTN components (rows R, T, N);
        ``w_oi_o`` (3,) is the angular velocity of RTN relative to ECI in RTN components [rad/s] for
        Keplerian motion, ``(0, 0, |r x v| / |r|^2)``.
    """
    r_hat = r_i / jnp.linalg.norm(r_i)
    h = jnp.cross(r_i, v_i)
    n_hat = h / jnp.linalg.norm(h)
    t_hat = jnp.cross(n_hat, r_hat)
    C_oi = jnp.stack([r_hat, t_hat, n_hat])
    w = jnp.linalg.norm(h) / jnp.dot(r_i, r_i)
    return C_oi, jnp.array([0.0, 0.0, 1.0]) * w
