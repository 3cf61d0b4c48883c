"""Simplified CMG of Fig 3-2 (section 3.1.1): lead-lag compensator, gain times station inertia, torque limiter.

The figure is missing; the text (lines 260-262) names its three parts. We realise it per station axis as

    T_k = sat_L( I_kk * C(s) * phi_eps_k ),   C(s) = (k_attitude + k_rate s) / (1 + tau_lag s)

i.e. a lead-lag with zero at ``k_attitude / k_rate`` and pole at ``1 / tau_lag``, driven by the attitude error
alone (the "commanded position angle" and "actual angle" of the text). The state is the lagged error
``y``: ``y' = (phi_eps - y) / tau_lag`` and ``C(s) phi_eps = k_attitude y + k_rate y'``. On a rigid
double integrator ``I theta'' = T`` with ``tau_lag -> 0`` the loop has ``omega_n^2 = k_attitude`` and
``2 zeta omega_n = k_rate``.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from stariss_jax.control.smooth import saturation
from stariss_jax.params_spec import param


class AcsParams(eqx.Module):
    """Station attitude-control parameters (shared by the simplified CMG and the proportional RCS).

    Attributes:
        k_attitude: attitude gain [1/s^2] (torque = I * k * error).
        k_rate: rate gain [1/s].
        tau_lag: lag time constant of the lead-lag compensator [s] (simplified CMG only).
        torque_limit: output torque limit per station axis [N m] (simplified CMG only).
    """

    k_attitude: jax.Array = param("1/s^2", (), "attitude gain: torque = I_kk k_attitude error (omega_n^2 of the "
                                  "rigid loop)")
    k_rate: jax.Array = param("1/s", (), "rate gain (2 zeta omega_n of the rigid loop)")
    tau_lag: jax.Array = param("s", (), "lag time constant of the lead-lag compensator (simplified CMG, Fig 3-2)",
                               positive=True)
    torque_limit: jax.Array = param("N*m", (), "output torque limit per station axis (simplified CMG)", positive=True)


def simple_cmg(phi_eps, y, inertia_diag, p: AcsParams, sharpness=None):
    """Torque on the station and the compensator state rate.

    Args:
        phi_eps: attitude error (3,) [rad], station axes.
        y: lagged error state (3,) [rad].
        inertia_diag: station inertia diagonal (3,) [kg m^2].
        sharpness: ``None`` for the exact limiter; a float k for the smooth form, which departs from the exact
            clip by at most ``log(2) / k`` of the limit (see :func:`stariss_jax.control.smooth.saturation`).

    Returns:
        ``(torque_s (3,) [N m], y_dot (3,) [rad/s])``.
    """
    y_dot = (phi_eps - y) / p.tau_lag
    t_unsat = inertia_diag * (p.k_attitude * y + p.k_rate * y_dot)
    if sharpness is None:
        return saturation(t_unsat, p.torque_limit), y_dot
    # smooth form with a dimensionless sharpness relative to the limit (control.smooth, softplus-based)
    return p.torque_limit * saturation(t_unsat / p.torque_limit, 1.0, smooth=True, sharpness=sharpness), y_dot
