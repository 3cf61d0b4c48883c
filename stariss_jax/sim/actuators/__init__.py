"""The simulation's actuators, each one module and one entry of :data:`REGISTRY` (the protocol is in
:mod:`stariss_jax.sim.actuators.protocol`).

Station attitude control (``Config.controller``): simplified CMG (Fig 3-2), proportional RCS (4.1.5.3.2), GE 3PM
CMG (4.1.5.3.1), 16-jet and six-thruster RCS (3.1.2); CMG desaturation by either jet set (``Config.cmg_desat``);
the wobble damper (``Config.wobble_damper``, Fig 3-3); the array drives (``Config.ocs``): continuous OCS
(4.1.5.4) and the Ball Brothers bang-bang drive (3.2.2). The component models live in
:mod:`stariss_jax.control`; the modules here adapt them to the simulator.

* ``State.act`` is a dict holding the state of every *selected* actuator that has one, keyed by its name; the
  others are absent, so nothing of theirs is integrated.
* :func:`actuation` evaluates every selected actuator and sums their wrenches, drive torques and momenta.
* Exact-form latches (gimbal stiction, jet on/off and minimum on-time, bang-bang switch and stick/slip) change only
  in the actuators' ``discrete`` updates, once per fixed RK4 step (:mod:`stariss_jax.sim.discrete`).

Selection is static (``Config``); ``actuator_sharpness``: ``None`` = exact forms (simulation), a float ``s`` =
smooth forms with every sharpness of the full actuators multiplied by ``s`` (gradients; see
:func:`~stariss_jax.sim.actuators.common.sharpened`).

Adding an actuator: write its module (an :class:`Actuator` record) and add it to :data:`REGISTRY`. Its ``option``
extends the accepted values of the ``Config`` field it names.
"""

from __future__ import annotations

from typing import NamedTuple

import jax
import jax.numpy as jnp

from stariss_jax.sim.actuators import cmg3pm, jets, ocs_bangbang, ocs_continuous, rcs_proportional, simple_cmg, wobble
from stariss_jax.sim.actuators.common import (  # noqa: F401  (re-exported for the case loader)
    channel_map_for,
    default_cmg3pm,
    default_ocs_bb,
    default_rcs6,
    default_rcs16,
    default_wobble,
)
from stariss_jax.sim.actuators.protocol import Actuator, Inputs

#: Every actuator, in evaluation (and summation) order.
REGISTRY: tuple[Actuator, ...] = (
    simple_cmg.ACTUATOR,
    rcs_proportional.ACTUATOR,
    cmg3pm.ACTUATOR,
    jets.DESAT_RCS16,
    jets.DESAT_RCS6,
    jets.JETS16,
    jets.JETS6,
    wobble.ACTUATOR,
    ocs_continuous.ACTUATOR,
    ocs_bangbang.ACTUATOR,
)

_BY_NAME = {a.name: a for a in REGISTRY}
assert len(_BY_NAME) == len(REGISTRY), "actuator names must be unique"


def selected(config) -> tuple[Actuator, ...]:
    """The actuators ``config`` selects, in registry order."""
    return tuple(a for a in REGISTRY if a.selected(config))


def choices(field: str) -> tuple:
    """Values of the ``Config`` field ``field`` that select an actuator (for the case loader's validation)."""
    return tuple(dict.fromkeys(a.option[1] for a in REGISTRY if a.option[0] == field))


def param_groups(config) -> set[str]:
    """``Params`` groups whose time constants and rate gains set the selected actuators' dynamics."""
    return {g for a in selected(config) for g in a.param_groups}


def initial_actuator_state(params, config) -> dict:
    """``State.act`` at t = 0: the initial state of every selected actuator that has one."""
    out = {}
    for a in selected(config):
        s = a.init(params, config)
        if s is not None:
            out[a.name] = s
    return out


class Actuation(NamedTuple):
    """Sum over the selected actuators at one instant.

    Attributes:
        act_dot: rate of ``State.act`` (dict like it).
        force_s: force on the station (3,) [N]; torque_s: moment about the reference point (3,) [N m], station
            axes; joint_torque: drive-axis torques (2, 2) [N m], array side; momentum_s: device angular momentum
            (3,) [N m s], station axes; channels: every actuator's channels plus ``actuator_momentum``.
        outputs: each actuator's own :class:`Output`, by name (a station model with nodes places each wrench at
            its actuator's node).
    """

    act_dot: dict
    force_s: jax.Array
    torque_s: jax.Array
    joint_torque: jax.Array
    momentum_s: jax.Array
    channels: dict
    outputs: dict


def actuation(states: dict, inputs: Inputs, params, config) -> Actuation:
    """Evaluate every selected actuator (``states`` = ``State.act``) and sum their effects."""
    z3 = jnp.zeros(3)
    force, torque, joint, momentum = z3, z3, jnp.zeros((2, 2)), z3
    act_dot, channels, outputs = {}, {}, {}
    for a in selected(config):
        out = a.derivative(states, inputs, params, config)
        outputs[a.name] = out
        if a.name in states:
            act_dot[a.name] = out.state_dot
        force, torque, joint, momentum = (force + out.force_s, torque + out.torque_s, joint + out.joint_torque,
                                          momentum + out.momentum_s)
        channels.update(out.channels)
    channels["actuator_momentum"] = momentum
    return Actuation(act_dot, force, torque, joint, momentum, channels, outputs)


def needs_discrete(config) -> bool:
    """True when the case has exact-form latches that only the actuators' discrete updates keep (then only the
    fixed-step RK4 can integrate it)."""
    return any(a.discrete is not None and a.latched(config) for a in selected(config))


def discrete_updates(config) -> tuple[Actuator, ...]:
    """The selected actuators whose discrete update must run, in registry order."""
    return tuple(a for a in selected(config) if a.discrete is not None and a.latched(config))


def drive_locks(act: dict, config):
    """Drive axes (2, 2) held stuck by the selected actuators (1 = stuck), from ``State.act``."""
    mask = jnp.zeros((2, 2))
    for a in selected(config):
        if a.drive_locks is not None:
            mask = jnp.maximum(mask, a.drive_locks(act[a.name]))
    return mask
