"""Continuous array orientation control (OCS) of 3.2.1 and 4.1.5.4, as first-order lags in continuous time.

Per driver axis (roll-parallel and vane, both drivers):

    e_hat'   = (e - e_hat) / tau_error          (filtered sun-tracking error, 4.1.5.2)
    r_hat'   = (r - r_hat) / tau_rate           (filtered array-side axis rate)
    T_c      = I_axis (k_angle e_hat - k_rate r_hat)
    T_hat'   = (T_c - T_hat) / tau_torque       (motor lag, "third first-order filter")

``T_hat`` is the torque applied to the driver about the axis (array side) [N m]; for the roll-parallel axis the
motor delivers ``T_hat / K_G`` on the station side of the ideal gear. The report's difference equations
(``a = exp(-dt/tau)``, errata of lines 1900-1949) are the zero-order-hold discretisation of these lags. The
report scales the gains by the driver inertia (``I_J(R0)``, the RSS of two inertia entries divided by K_G); we
use the exact inertia of driver plus array about the axis at the hinge, recomputed as the vane angle moves,
which makes ``k_angle`` = omega^2 and ``k_rate`` = 2 zeta omega of the rigid loop. The report prints
``+ K_theta_dot w``; we write the damping term with its stabilising sign.
"""

from __future__ import annotations

import equinox as eqx
import jax

from stariss_jax.params_spec import param


class OcsParams(eqx.Module):
    """Continuous OCS parameters (all drivers and axes share them).

    Attributes:
        k_angle: angle gain [1/s^2]; k_rate: rate gain [1/s];
        tau_error, tau_rate, tau_torque: filter time constants [s].
    """

    k_angle: jax.Array = param("1/s^2", (), "angle gain of the continuous OCS (omega^2 of the rigid loop, 4.1.5.4)")
    k_rate: jax.Array = param("1/s", (), "rate gain of the continuous OCS (2 zeta omega)")
    tau_error: jax.Array = param("s", (), "sun-tracking error filter time constant", positive=True)
    tau_rate: jax.Array = param("s", (), "axis-rate filter time constant", positive=True)
    tau_torque: jax.Array = param("s", (), "drive motor lag time constant (3.2.1)", positive=True)


def ocs_continuous(err, rate, e_hat, r_hat, t_hat, inertia_axis, p: OcsParams):
    """State rates of the three lags and the applied axis torques.

    Args:
        err: sun-tracking errors (2, 2) [rad]; rate: array-side axis rates (2, 2) [rad/s];
        e_hat, r_hat, t_hat: filter states (2, 2); inertia_axis: inertia about each axis (2, 2) [kg m^2].

    Returns:
        ``(e_hat_dot, r_hat_dot, t_hat_dot, torque)`` each (2, 2); ``torque = t_hat`` [N m], array side.
    """
    e_hat_dot = (err - e_hat) / p.tau_error
    r_hat_dot = (rate - r_hat) / p.tau_rate
    t_cmd = inertia_axis * (p.k_angle * e_hat - p.k_rate * r_hat)
    t_hat_dot = (t_cmd - t_hat) / p.tau_torque
    return e_hat_dot, r_hat_dot, t_hat_dot, t_hat
