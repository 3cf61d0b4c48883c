"""On/off reaction jets (3.1.2) as simulation actuators (:mod:`stariss_jax.control.jets`): the 16-jet RCS of
Fig 3-4 and the six-thruster model as attitude controllers, and either set unloading the 3PM CMG (desaturation
above ``cmg3pm.desat_band``). State: the jet set's :class:`JetsState` (channel latches, minimum-on-time timers,
impulse, propellant, angular impulse). In the exact form the latches change once per fixed step."""

from __future__ import annotations

import jax.numpy as jnp

from stariss_jax.control import cmg3pm as C
from stariss_jax.control import jets as J
from stariss_jax.sim.actuators.common import cmg_params, jet_channels, jets_params, smooth
from stariss_jax.sim.actuators.protocol import Actuator, output, with_act


def _init(params, config):
    return J.jets_initial_state()


def _exact(config) -> bool:
    return config.actuator_sharpness is None


def _attitude(which: str) -> Actuator:
    def derivative(states, inp, params, config):
        pj = jets_params(params, config, which)
        d, jo = J.jets_derivative(inp.t, states[which], pj, J.JetsInputs(inp.phi_eps, -inp.rate_err), smooth(config))
        return output(d, jo["force_on_station_s"], jo["torque_on_station_s"], channels=jet_channels(states[which], jo))

    def discrete(t, state, params, config, env):
        phi, rate_err = env.station_errors(state)
        js = J.jets_discrete_update(state.act[which], jets_params(params, config, which), J.JetsInputs(phi, -rate_err),
                                    config.dt)
        return with_act(state, which, js)

    group = {"jets16": "rcs16", "jets6": "rcs6"}[which]
    return Actuator(which, ("controller", which), _init, derivative, param_groups=(group,), discrete=discrete,
                    latched=_exact, node="rcs", doc=f"{which[4:]}-jet reaction control (3.1.2) as attitude control")


def _desat(which: str) -> Actuator:
    name = f"cmg_desat_{which}"

    def derivative(states, inp, params, config):
        sm = smooth(config)
        p = cmg_params(params, config)
        sharp = 10.0 / p.h * (1.0 if config.actuator_sharpness is None else config.actuator_sharpness)
        t_req = C.cmg3pm_desat_torque(C.cmg3pm_momentum_s(states["cmg3pm"].cmg, p), p, smooth=sm, sharpness=sharp)
        z3 = jnp.zeros(3)
        d, jo = J.jets_derivative(inp.t, states[name], jets_params(params, config, which), J.JetsInputs(z3, z3, t_req),
                                  sm)
        ch = jet_channels(states[name], jo)
        ch["desat_request"] = t_req
        return output(d, jo["force_on_station_s"], jo["torque_on_station_s"], channels=ch)

    def discrete(t, state, params, config, env):
        p = cmg_params(params, config)
        t_req = C.cmg3pm_desat_torque(C.cmg3pm_momentum_s(state.act["cmg3pm"].cmg, p), p)
        inputs = J.JetsInputs(jnp.zeros(3), jnp.zeros(3), t_req)
        return with_act(state, name, J.jets_discrete_update(state.act[name], jets_params(params, config, which),
                                                            inputs, config.dt))

    return Actuator(name, ("cmg_desat", which), _init, derivative, param_groups=(which,),
                    requires=("controller", "cmg3pm"), discrete=discrete, latched=_exact, node="rcs",
                    doc=f"{which} jets unloading the 3PM CMG momentum")


JETS16 = _attitude("jets16")
JETS6 = _attitude("jets6")
DESAT_RCS16 = _desat("rcs16")
DESAT_RCS6 = _desat("rcs6")
