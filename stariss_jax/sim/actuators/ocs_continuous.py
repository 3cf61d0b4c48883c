"""Continuous array orientation control (3.2.1, 4.1.5.4) as a simulation actuator
(:mod:`stariss_jax.control.ocs_continuous`). State (:class:`OCSFilterState`): the three first-order lags per drive
axis. It applies torques about the drive axes only (no wrench on the station: a drive torque is internal)."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from stariss_jax.control.ocs_continuous import ocs_continuous
from stariss_jax.sim.actuators.protocol import Actuator, output


class OCSFilterState(eqx.Module):
    """``State.act["ocs_continuous"]``: filtered sun-tracking error [rad], filtered axis rate [rad/s] and lagged
    motor torque [N m] per drive axis, each (2, 2) (driver, roll/vane)."""

    err: jax.Array
    rate: jax.Array
    torque: jax.Array


def _init(params, config):
    z = jnp.zeros((2, 2))
    return OCSFilterState(z, z, z)


def _derivative(states, inp, params, config):
    s = states["ocs_continuous"]
    e_dot, r_dot, t_dot, drive = ocs_continuous(inp.arr_err, inp.th_dot, s.err, s.rate, s.torque, inp.axis_inertia(),
                                                params.ocs)
    return output(OCSFilterState(e_dot, r_dot, t_dot), joint_torque=drive)


ACTUATOR = Actuator("ocs_continuous", ("ocs", "continuous"), _init, _derivative, param_groups=("ocs",),
                    doc="continuous OCS (4.1.5.4): filtered error and rate, lagged motor torque")
