"""Simplified CMG of Fig 3-2 (3.1.1) as a simulation actuator: lead-lag compensator on the attitude error, gain
times the station inertia, torque limiter (:mod:`stariss_jax.control.simple_cmg`). State: the lagged attitude
error (3,) [rad], station axes."""

from __future__ import annotations

import jax.numpy as jnp

from stariss_jax.control.simple_cmg import simple_cmg
from stariss_jax.sim.actuators.protocol import Actuator, output


def _init(params, config):
    return jnp.zeros(3)


def _derivative(states, inp, params, config):
    torque, y_dot = simple_cmg(inp.phi_eps, states["simple_cmg"], jnp.diagonal(inp.station_inertia), params.acs,
                               config.limiter_sharpness)
    return output(y_dot, torque_s=torque)


ACTUATOR = Actuator("simple_cmg", ("controller", "simple_cmg"), _init, _derivative, param_groups=("acs",),
                    node="cmg", doc="simplified CMG (Fig 3-2): lead-lag on the attitude error, torque limiter")
