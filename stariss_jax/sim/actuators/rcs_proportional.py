"""Perfect proportional reaction control (4.1.5.3.2, line 1890) as a simulation actuator
(:mod:`stariss_jax.control.rcs_proportional`). No state."""

from __future__ import annotations

import jax.numpy as jnp

from stariss_jax.control.rcs_proportional import rcs_proportional
from stariss_jax.sim.actuators.protocol import Actuator, output


def _init(params, config):
    return None


def _derivative(states, inp, params, config):
    return output(torque_s=rcs_proportional(inp.phi_eps, inp.rate_err, jnp.diagonal(inp.station_inertia), params.acs))


ACTUATOR = Actuator("rcs_proportional", ("controller", "rcs_proportional"), _init, _derivative,
                    param_groups=("acs",), node="rcs", doc="proportional reaction control (4.1.5.3.2)")
