"""The actuator protocol: what every actuator of the simulation provides, and the inputs it is given.

An actuator is one :class:`Actuator` record, declared in its own module of :mod:`stariss_jax.sim.actuators` and
listed once in its registry (``REGISTRY`` in ``stariss_jax/sim/actuators/__init__.py``). The record says

* which configuration selects it (``option``: a ``Config`` field and the value that switches it on, plus an
  optional ``requires`` on another field), and the ``Params`` groups whose time constants and rate gains set
  its own dynamics (``param_groups``, read by the step-size check of :mod:`stariss_jax.sim.stability`; the 3PM CMG
  reads ``acs`` for its gains but not its lag, so it declares ``cmg3pm`` only);
* ``init(params, config) -> state``: its own state, a pytree stored as ``State.act[name]``, or ``None`` when it
  has none. Actuators that are not selected have no state at all: nothing of theirs is integrated or copied;
* ``derivative(states, inputs, params, config) -> Output``: the rate of its state, the wrench it applies to the
  station, the torques it applies about the drive axes, the angular momentum it stores and its output channels;
* ``discrete(t, state, params, config, env) -> state`` (optional): the update of its latches once per fixed RK4
  step (exact forms only), with ``latched(config)`` saying when that is needed;
* ``drive_locks(act_state) -> (2, 2)`` (optional): the drive axes it holds stuck, so that any impulsive update
  keeps them stuck.

The wrench is applied at a station node: ``node`` names the ``Config`` field that holds the node (``None``: the
station reference point, Phase I). ``Output.torque_s`` is the moment about the station reference point and
``Output.force_s`` the force, station axes, as in report 4.1.5.3; a station model with nodes (Phase II) maps the
wrench onto its generalised speeds through the node's shapes.
"""

from __future__ import annotations

import dataclasses
from typing import Any, Callable, NamedTuple

import jax
import jax.numpy as jnp


class Inputs(NamedTuple):
    """What the actuators sense at one instant (built once per evaluation by the station model).

    Attributes:
        t: time [s].
        w_s: sensed station angular velocity (3,) [rad/s], station axes.
        phi_eps: attitude error, commanded - actual (3,) [rad], station axes (4.1.5.3.1, line 1860).
        rate_err: sensed station rate minus the commanded frame's rate (3,) [rad/s], station axes.
        station_inertia: station inertia about the reference point (3, 3) [kg m^2], station axes (the gains of the
            attitude laws are scaled by its diagonal).
        arr_err: array sun-tracking errors (2, 2) [rad] (commanded - actual), (driver, roll/vane).
        th_dot: array-side drive-axis rates (2, 2) [rad/s].
        axis_inertia: ``() -> (2, 2)`` driver + array inertia about each drive axis [kg m^2] (evaluated only by
            the actuators that need it).
    """

    t: Any
    w_s: jax.Array
    phi_eps: jax.Array
    rate_err: jax.Array
    station_inertia: jax.Array
    arr_err: jax.Array
    th_dot: jax.Array
    axis_inertia: Callable[[], jax.Array]


class Output(NamedTuple):
    """What one actuator returns at one instant.

    Attributes:
        state_dot: rate of its state (the pytree of ``init``; ``None`` when it has no state).
        force_s: force on the station (3,) [N], station axes.
        torque_s: moment on the station about its reference point (3,) [N m], station axes.
        joint_torque: torques about the four drive axes (2, 2) [N m], array side (on the driver; minus on the
            station side).
        momentum_s: angular momentum stored in the device relative to the station (3,) [N m s], station axes.
        channels: output channels (dict of arrays).
    """

    state_dot: Any
    force_s: jax.Array
    torque_s: jax.Array
    joint_torque: jax.Array
    momentum_s: jax.Array
    channels: dict


def output(state_dot=None, force_s=None, torque_s=None, joint_torque=None, momentum_s=None, channels=None) -> Output:
    """An :class:`Output` with zeros for the wrench, drive torques and momentum it does not set."""
    z3 = jnp.zeros(3)
    return Output(state_dot, z3 if force_s is None else force_s, z3 if torque_s is None else torque_s,
                  jnp.zeros((2, 2)) if joint_torque is None else joint_torque, z3 if momentum_s is None else momentum_s,
                  {} if channels is None else channels)


def _never(config) -> bool:
    return False


@dataclasses.dataclass(frozen=True)
class Actuator:
    """One actuator of the simulation (see the module docstring for each member).

    Attributes:
        name: registry key, also the key of its state in ``State.act``.
        option: ``(config field, value)`` that selects it, e.g. ``("controller", "cmg3pm")``.
        init: ``(params, config) -> state pytree | None``.
        derivative: ``(states: dict, inputs: Inputs, params, config) -> Output``; ``states`` holds the states of
            every selected actuator (an actuator may read another's, e.g. CMG desaturation reads the CMG).
        param_groups: the ``Params`` groups whose time constants and rate gains set its dynamics.
        requires: ``(config field, value)`` that must also hold, or ``None``.
        discrete: ``(t, state, params, config, env) -> state`` or ``None``.
        latched: ``config -> bool``: True when ``discrete`` must run (exact forms).
        drive_locks: ``act_state -> (2, 2)`` drive axes held stuck, or ``None``.
        node: name of the ``Config`` field giving the station node its wrench acts at (``None``: the reference
            point).
        doc: one line for ``stariss-jax`` listings and the docs.
    """

    name: str
    option: tuple[str, Any]
    init: Callable
    derivative: Callable[..., Output]
    param_groups: tuple[str, ...] = ()
    requires: tuple[str, Any] | None = None
    discrete: Callable | None = None
    latched: Callable[[Any], bool] = _never
    drive_locks: Callable | None = None
    node: str | None = None
    doc: str = ""

    def selected(self, config) -> bool:
        field, value = self.option
        if getattr(config, field) != value:
            return False
        if self.requires is not None:
            rf, rv = self.requires
            return getattr(config, rf) == rv
        return True


def with_act(state, name: str, value):
    """``state`` with ``State.act[name]`` replaced by ``value``."""
    import equinox as eqx

    return eqx.tree_at(lambda s: s.act, state, {**state.act, name: value})
