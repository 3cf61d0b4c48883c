"""Wobble damper for spinning stations: a 1-DOF CMG with its gimbal on the spin axis (report 3.1.1, Fig 3-3).

Spin axis = station X (line 266). Gimbal angle alpha about X; wheel momentum ``h_s = h (0, cos a, sin a)`` normal
to the spin axis. The gimbal is servoed so that ``h`` lags the transverse rate ``w_T = (0, w_y, w_z)`` by 90 deg,
i.e. ``h`` along ``-sign(w_x) (x x w_T)/|w_T|``; then the report's torques (lines 270-276)
  ``T_c = -(w_s + alpha') x h``  (``w_s = w_x x``: opposes ``w_T``)   and   ``T_s = -w_T x h``  (along the spin)
are the gyroscopic torque ``-(w + alpha' x) x h`` on the station. With the gimbal relative momentum ``J alpha' x``
the full torque on the station is ``-(dH/dt|_s + w x H)``, ``H = h_s + J alpha' x``, so ``I w + H`` is conserved.

Steering (designed; the report gives only the 90-deg lag): ``alpha'_cmd = k_lag sin(alpha_d - alpha) |w_T| /
sqrt(|w_T|^2 + eps^2)`` limited to ``rate_max``, written without atan2 so it is smooth at ``w_T = 0``. A wheel of
fixed ``h`` normal to the spin makes the damped end state a *tilted* spin with ``w_T = -h_T/(I_T - I_x)`` per
transverse axis; when the station inertia is given, ``w_T`` is measured from that equilibrium (otherwise the
damper keeps torquing at the tilt and limit-cycles: shown in the tests); motor
``T_M = k_motor (alpha'_cmd - alpha')``; gimbal ``J alpha'' = T_M - (w x h_s)_x``.
"""

from __future__ import annotations

from typing import NamedTuple

import equinox as eqx
import jax.numpy as jnp

from stariss_jax.control import smooth as sm
from stariss_jax.params_spec import param
from stariss_jax.control.constants import param_defaults

FT_LB = 1.3558179483314004


def _f(x):
    return jnp.asarray(x, dtype=float)


#: defaults declared in data/control/constants.toml ([wobble])
_D = param_defaults("wobble")


class WobbleParams(eqx.Module):
    """h () N m s; j_gimbal () kg m^2; k_motor () N m s/rad; k_lag () 1/s; rate_max () rad/s; eps_rate () rad/s;
    sharpness_rate () s/rad (smooth rate limiter). Values not in the report: assumptions (data/control)."""

    h: jnp.ndarray = param(
        "N*m*s", (), "wobble-damper wheel momentum", positive=True,
        converter=_f, default=_D["h"],
    )
    j_gimbal: jnp.ndarray = param(
        "kg*m^2", (), "gimbal inertia about the spin axis", positive=True,
        converter=_f, default=_D["j_gimbal"],
    )
    k_motor: jnp.ndarray = param(
        "N*m*s/rad", (), "gimbal motor rate gain", positive=True,
        converter=_f, default=_D["k_motor"],
    )
    k_lag: jnp.ndarray = param("1/s", (), "steering gain toward the 90-deg lag", converter=_f, default=_D["k_lag"])
    rate_max: jnp.ndarray = param("rad/s", (), "gimbal-rate command limit", positive=True, converter=_f, default=_D["rate_max"])
    eps_rate: jnp.ndarray = param(
        "rad/s", (), "transverse-rate regularisation of the steering law", positive=True,
        converter=_f, default=1e-4,
    )
    sharpness_rate: jnp.ndarray = param(
        "s/rad", (), "rate-limiter sharpness of the smooth form", positive=True,
        converter=_f, default=100.0,
    )


class WobbleState(eqx.Module):
    """alpha () rad gimbal angle about station X (0: h along +Y); alpha_dot () rad/s relative to the station."""

    alpha: jnp.ndarray
    alpha_dot: jnp.ndarray


def wobble_initial_state(alpha=0.0) -> WobbleState:
    return WobbleState(jnp.asarray(alpha, float), jnp.zeros(()))


class WobbleInputs(NamedTuple):
    """w_s (3,) rad/s station inertial rate, station frame (X = spin axis); inertia_s (3,3) kg m^2 station inertia
    (optional: used to reference the nutation to the tilted-spin equilibrium of the wheel, see module doc)."""

    w_s: jnp.ndarray
    inertia_s: jnp.ndarray | None = None


def wobble_momentum_s(state: WobbleState, p: WobbleParams):
    """Device momentum (wheel + gimbal relative rate) (3,) N m s, station frame."""
    return jnp.array([p.j_gimbal * state.alpha_dot, p.h * jnp.cos(state.alpha), p.h * jnp.sin(state.alpha)])


def wobble_derivative(t, state: WobbleState, p: WobbleParams, inputs: WobbleInputs, smooth: bool = False):
    """Returns (state_dot, outputs): ``torque_on_station_s`` (3,) N m, ``momentum_s`` (3,) N m s, ``t_c_s`` and
    ``t_s_s`` (3,) N m (the report's two torque components), ``motor_torque`` () N m."""
    del t
    w = inputs.w_s
    ca, sa = jnp.cos(state.alpha), jnp.sin(state.alpha)
    hw = p.h * jnp.array([0.0, ca, sa])
    w_t = jnp.array([0.0, w[1], w[2]])
    spin_sign = jnp.where(w[0] >= 0.0, 1.0, -1.0)
    if inputs.inertia_s is not None:  # nutation about the tilted-spin equilibrium w_T = -h_T / (I_T - I_x)
        di = jnp.diag(inputs.inertia_s)
        wy = w[1] + hw[1] / (di[1] - di[0])
        wz = w[2] + hw[2] / (di[2] - di[0])
    else:
        wy, wz = w[1], w[2]
    sin_err = -spin_sign * (ca * wy + sa * wz)  # |w_T| sin(alpha_d - alpha)
    cmd = p.k_lag * sin_err / jnp.sqrt(wy**2 + wz**2 + p.eps_rate**2)
    cmd = sm.saturation(cmd, p.rate_max, smooth=smooth, sharpness=p.sharpness_rate)
    t_m = p.k_motor * (cmd - state.alpha_dot)
    add = (t_m - jnp.cross(w, hw)[0]) / p.j_gimbal
    ex = jnp.array([1.0, 0.0, 0.0])
    h_tot = hw + p.j_gimbal * state.alpha_dot * ex
    hdot = state.alpha_dot * jnp.cross(ex, hw) + p.j_gimbal * add * ex
    torque = -(hdot + jnp.cross(w, h_tot))
    t_c = -jnp.cross(w[0] * ex + state.alpha_dot * ex, hw)
    t_s = -jnp.cross(w_t, hw)
    return WobbleState(state.alpha_dot, add), dict(torque_on_station_s=torque, momentum_s=h_tot, t_c_s=t_c,
                                                   t_s_s=t_s, motor_torque=t_m)
