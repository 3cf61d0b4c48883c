"""Circular Keplerian reference orbit (report 4.1.1.2), the simplest model behind the orbit interface.

The simulation asks the orbit for the RTN frame at time ``t`` (:func:`stariss_jax.sim.dynamics.orbit_frame`);
``Config.orbit_model`` selects this circular orbit or the Brouwer-Lyddane generator (:mod:`stariss_jax.orbit`).
"""

from __future__ import annotations

from stariss_jax.frames.rotations import rot1, rot3


def circular_orbit_state(t, radius, inclination, raan, u0, mu):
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
    import jax.numpy as jnp

    n = jnp.sqrt(mu / radius**3)
    u = u0 + n * t
    C_oi = rot3(u) @ rot1(inclination) @ rot3(raan)  # report 4.1.1.2, line 545 (ECI -> RTN)
    return radius * C_oi[0], radius * n * C_oi[1]
