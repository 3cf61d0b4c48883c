"""Zonal gravity field J2..J5 in JAX: potential and acceleration in ECI (the field of section 4.1.6's theory).

``U = -(mu/r) [1 - sum_{n=2..5} J_n (R/r)^n P_n(z/r)]``; the acceleration is ``-grad U``.  A NumPy twin lives in
``stariss_jax.reference.orbit_zonal`` (written independently, used by the tests).
"""

from __future__ import annotations

import jax.numpy as jnp

from stariss_jax.orbit.constants import DEFAULT_EARTH, EarthConstants


def _legendre(s):
    """(P2..P5)(s) as a tuple."""
    s2 = s * s
    return (0.5 * (3.0 * s2 - 1.0), 0.5 * s * (5.0 * s2 - 3.0), (35.0 * s2 * s2 - 30.0 * s2 + 3.0) / 8.0,
            s * (63.0 * s2 * s2 - 70.0 * s2 + 15.0) / 8.0)


def zonal_potential(r_i, earth: EarthConstants = DEFAULT_EARTH):
    """Gravitational potential energy per unit mass U [m^2/s^2] (``-mu/r`` for a point mass).

    Args:
        r_i: ECI position [m], shape ``(..., 3)``.
        earth: central-body constants.

    Returns:
        U, shape ``(...)``.
    """
    r = jnp.linalg.norm(r_i, axis=-1)
    s = r_i[..., 2] / r
    rr = earth.radius / r
    P2, P3, P4, P5 = _legendre(s)
    tot = 1.0 - (earth.j2 * rr**2 * P2 + earth.j3 * rr**3 * P3 + earth.j4 * rr**4 * P4 + earth.j5 * rr**5 * P5)
    return -earth.mu / r * tot


def zonal_acceleration(r_i, earth: EarthConstants = DEFAULT_EARTH):
    """Gravitational acceleration ``-grad U`` [m/s^2] of the J2..J5 field at ECI position ``r_i`` [m] ``(..., 3)``."""
    import jax

    r_i = jnp.asarray(r_i, dtype=jnp.float64)
    flat = r_i.reshape(-1, 3)
    acc = jax.vmap(jax.grad(lambda x: -zonal_potential(x, earth)))(flat)
    return acc.reshape(r_i.shape)


def zonal_jerk(r_i, v_i, earth: EarthConstants = DEFAULT_EARTH):
    """Time derivative of :func:`zonal_acceleration` along a motion with velocity ``v_i`` [m/s]: ``(da/dr) v``
    [m/s^3] (a Hessian-vector product of the potential), shape ``(..., 3)``."""
    import jax

    r_i = jnp.asarray(r_i, dtype=jnp.float64)
    v_i = jnp.asarray(v_i, dtype=jnp.float64)
    return jax.jvp(lambda x: zonal_acceleration(x, earth), (r_i,), (v_i,))[1]
