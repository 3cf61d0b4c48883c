"""Wobble damper (Fig 3-3, lines 266-276) as a simulation actuator (:mod:`stariss_jax.control.wobble`).
State: the wheel's gimbal angle and rate (:class:`WobbleState`), the wheel starting along -Z (alpha = -90 deg)."""

from __future__ import annotations

import numpy as np

from stariss_jax.control import wobble as W
from stariss_jax.sim.actuators.common import sharpened, smooth
from stariss_jax.sim.actuators.protocol import Actuator, output


def _init(params, config):
    return W.wobble_initial_state(-np.pi / 2)


def _derivative(states, inp, params, config):
    pw = sharpened(params, config)[3]
    st = states["wobble_damper"]
    d, wo = W.wobble_derivative(inp.t, st, pw, W.WobbleInputs(inp.w_s, inp.station_inertia), smooth(config))
    return output(d, torque_s=wo["torque_on_station_s"], momentum_s=wo["momentum_s"],
                  channels=dict(wobble_momentum=wo["momentum_s"], wobble_angle=st.alpha))


ACTUATOR = Actuator("wobble_damper", ("wobble_damper", True), _init, _derivative, param_groups=("wobble",),
                    node="wobble", doc="wobble damper (Fig 3-3): gimballed momentum wheel with rate damping")
