"""Ball Brothers bang-bang array drive (3.2.2) as a simulation actuator (:mod:`stariss_jax.control.ocs_bangbang`).

State: per drive axis (leaves (2, 2): driver, roll/vane) the generator voltage [V], the switch and stick latches
and the rate at the last update (:class:`OCSBangBangState`); the drives start stuck at rest with the generator
off. In the exact form the latches change once per fixed step; the rate of a drive that sticks is removed by the
momentum-conserving impulsive update, and every later impulsive update keeps it stuck (``drive_locks``).
"""

from __future__ import annotations

import jax.numpy as jnp

from stariss_jax.control import ocs_bangbang as O
from stariss_jax.sim.actuators.common import sharpened, smooth, vmap_axes
from stariss_jax.sim.actuators.protocol import Actuator, output, with_act


def _init(params, config):
    z22 = jnp.zeros((2, 2))
    return O.OCSBangBangState(z22, z22, jnp.ones((2, 2)), z22)


def _derivative(states, inp, params, config):
    p = sharpened(params, config)[4]
    sm = smooth(config)
    st = states["ocs_bangbang"]

    def one(s, e, w):
        return O.ocs_bb_derivative(inp.t, s, p, O.OCSInputs(e, w), sm)

    d, out = vmap_axes(one, st, inp.arr_err, inp.th_dot)
    ch = dict(ocs_switch=out["switch"], ocs_stuck=st.stuck, ocs_voltage=st.v_gen, ocs_motor_torque=out["motor_torque"])
    return output(d, joint_torque=out["drive_torque"], channels=ch)


def _discrete(t, state, params, config, env):
    """Bang-bang switch and stick/slip latches per drive axis (:func:`ocs_bb_discrete_update`)."""
    err, rate, inertia = env.array_inputs(state)
    p = params.ocs_bb

    def one(s, e, w, i):
        return O.ocs_bb_discrete_update(s, p, O.OCSInputs(e, w, i), config.dt)

    state = with_act(state, "ocs_bangbang", vmap_axes(one, state.act["ocs_bangbang"], err, rate, inertia))
    return env.lock_drive_rates(state, None)


def _exact(config) -> bool:
    return config.actuator_sharpness is None


ACTUATOR = Actuator("ocs_bangbang", ("ocs", "bangbang"), _init, _derivative, param_groups=("ocs_bb",),
                    discrete=_discrete, latched=_exact, drive_locks=lambda s: s.stuck,
                    doc="Ball Brothers bang-bang drive (3.2.2) with stick/slip")
