"""Guidance of 4.1.5.1-4.1.5.2: commanded station attitude, attitude errors, sun-tracking array errors.

The sun vector of 4.1.5.2 is :func:`stariss_jax.orbit.sun.sun_vector_report`.
"""

from __future__ import annotations

import jax.numpy as jnp

from stariss_jax.frames.rotations import dcm_station_from_rtn


def commanded_dcm(alpha_c, beta_c, gamma_c, C_oi):
    """``C_ci`` (ECI -> commanded station frame) = ``C_Ac C_s`` (4.1.5.1, line 1552). Angles [rad]."""
    return dcm_station_from_rtn(alpha_c, beta_c, gamma_c) @ C_oi


def attitude_error(C_si, C_ci):
    """Station attitude errors (roll, pitch, yaw) [rad] by the report's cross-product law (4.1.5.3.1, line 1860).

    ``E1 = R0 x R0c`` (roll axes) gives pitch; ``E2 = P x Pc`` (pitch axes) gives roll and yaw; both resolved in
    station axes. For small errors this is the rotation vector taking the actual frame to the commanded one,
    so a positive error asks for a positive torque.

    Args:
        C_si: ECI -> station (3, 3); C_ci: ECI -> commanded (3, 3).
    """
    E1 = jnp.cross(C_si[0], C_ci[0])
    E2 = jnp.cross(C_si[1], C_ci[1])
    e1_s = C_si @ E1
    e2_s = C_si @ E2
    return jnp.array([e2_s[0], e1_s[1], e2_s[2]])


def array_errors(sun_s, normals_s, axes_s):
    """Sun-tracking errors of the drivers by the cross-product law (4.1.5.2, line 1583).

    Args:
        sun_s: sun unit vector, station components (3,).
        normals_s: array normals ``Y_AJ`` in station components (2, 3).
        axes_s: positive rotation axes of each driver's two DOF in station components (2, 2, 3)
            (roll-parallel ``+X_s``; vane axis, see :func:`stariss_jax.bodies.rigid.driver_axes_s`).

    Returns:
        (2, 2) [rad]: component of ``E_J = Y_AJ x S`` along each rotation axis. The report writes
        ``phi_AE2 = -E2(1)``; with driver 2's roll rate defined about ``+X_s`` (as the report's own ``C_2*``
        does) the consistent sign is ``+``, which the closed-loop tracking test confirms.
    """
    E = jnp.cross(normals_s, sun_s[None, :])
    return jnp.einsum("jai,ji->ja", axes_s, E)
