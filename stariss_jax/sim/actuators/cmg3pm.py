"""GE three-parallel-mount CMG (4.1.5.3.1) as a simulation actuator (:mod:`stariss_jax.control.cmg3pm`).

State (:class:`CMGSlot`): the gimbal angles and rates, torque-command integrator and stiction latches, plus the
gimbal rates at the last discrete update (the stick latch looks for a sign change between updates). Gains of the
CMG law (line 1853): ``K_D = acs.k_attitude I_kk``, ``K_R = acs.k_rate I_kk`` per station axis
(:func:`stariss_jax.sim.actuators.common.cmg_params`). In the exact form the stiction latches change once per
fixed step (:func:`_discrete`); the momentum a latching gimbal loses goes into the station.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from stariss_jax.control import cmg3pm as C
from stariss_jax.sim.actuators.common import cmg_inputs, cmg_params, smooth
from stariss_jax.sim.actuators.protocol import Actuator, output, with_act


class CMGSlot(eqx.Module):
    """``State.act["cmg3pm"]``.

    Attributes:
        cmg: gimbal angles/rates, torque-command integrator, stiction latches (:class:`CMG3PMState`).
        rate_prev: (2, 3) gimbal rates (inner gamma', outer alpha') at the last discrete update [rad/s]; discrete.
    """

    cmg: C.CMG3PMState
    rate_prev: jax.Array


def _init(params, config):
    """Gimbals at zero (net CMG momentum 0, line 1716)."""
    return CMGSlot(C.cmg3pm_initial_state(), jnp.zeros((2, 3)))


def _derivative(states, inp, params, config):
    slot = states["cmg3pm"]
    p = cmg_params(params, config)
    d_cmg, out = C.cmg3pm_derivative(inp.t, slot.cmg, p, cmg_inputs(inp.w_s, inp.phi_eps, inp.rate_err),
                                     smooth(config))
    ch = dict(cmg_momentum=out["momentum_s"], cmg_saturation=out["saturation"], cmg_singularity=out["singularity"],
              cmg_gimbal_inner=slot.cmg.gamma, cmg_gimbal_outer=slot.cmg.alpha,
              cmg_torque_demand=out["torque_demand_s"],
              cmg_stuck=jnp.sum(slot.cmg.stuck_inner) + jnp.sum(slot.cmg.stuck_outer))
    return output(CMGSlot(d_cmg, jnp.zeros((2, 3))), torque_s=out["torque_on_station_s"],
                  momentum_s=out["momentum_s"], channels=ch)


def _discrete(t, state, params, config, env):
    """Gimbal stiction latches (:func:`stariss_jax.control.cmg3pm.cmg3pm_discrete_update`)."""
    phi, rate_err = env.station_errors(state)
    p = cmg_params(params, config)
    slot = state.act["cmg3pm"]
    old = eqx.tree_at(lambda s: (s.gamma_dot, s.alpha_dot), slot.cmg, (slot.rate_prev[0], slot.rate_prev[1]))
    new, imp = C.cmg3pm_discrete_update(old, slot.cmg, p, cmg_inputs(state.w_s, phi, rate_err), config.dt)
    state = with_act(state, "cmg3pm", CMGSlot(new, jnp.stack([new.gamma_dot, new.alpha_dot])))
    return env.lock_drive_rates(state, imp)


def _exact(config) -> bool:
    return config.actuator_sharpness is None


ACTUATOR = Actuator("cmg3pm", ("controller", "cmg3pm"), _init, _derivative, param_groups=("cmg3pm",),
                    discrete=_discrete, latched=_exact, node="cmg",
                    doc="GE three-parallel-mount CMG (4.1.5.3.1) with gimbal stiction")
