"""Discrete updates applied once per fixed RK4 step, before the stages (hook of
:func:`stariss_jax.integrate.rk4.rk4_solve`).

:func:`discrete_update` composes the per-subsystem updates of :data:`UPDATES` in order; each is
``update(t, state, params, config, frame, prep) -> state`` and returns ``state`` unchanged when its subsystem is not
selected: first the ``discrete`` update of every selected actuator with latches (the actuator protocol,
:mod:`stariss_jax.sim.actuators.protocol`; each gets an :class:`Env`), then the synthetic-mode advance of the
flexible arrays (:mod:`stariss_jax.sim.synthetic`). Only exact forms
have latches: with ``config.actuator_sharpness`` set, :func:`has_updates` is False and no hook is installed.

Event handling (bounded, not located; see docs/control.md): a latch changes only at a step start, so every
switching instant is late by less than one step ``dt``; between updates the vector field is smooth and RK4 keeps
its order. Where a latch removes a rate (a gimbal or a drive that sticks), the removed momentum is handed to the
rest of the system by an impulsive, momentum-conserving projection (:func:`lock_drive_rates`), so total angular
momentum stays a first integral.
"""

from __future__ import annotations

from typing import Callable, NamedTuple

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from stariss_jax.bodies import rigid
from stariss_jax.control.guidance import array_errors
from stariss_jax.frames.rotations import dcm_from_quat
from stariss_jax.linalg import cholesky_solve
from stariss_jax.orbit.sun import sun_vector_report
from stariss_jax.sim import actuators as A
from stariss_jax.sim.dynamics import array_geometry, axis_inertia, generalised_mass, prepare, station_errors
from stariss_jax.sim.synthetic import synthetic_update


def lock_drive_rates(state, params, config, lock_mask, impulse_s=None, prep=None):
    """Impulsive update of the speeds: drive axes in ``lock_mask`` (2, 2) (and the statically locked ones) get
    zero rate; the generalised momenta ``M nu`` of the other speeds (rigid and, for flexible arrays, modal) are
    kept, plus ``impulse_s`` (3,) [N m s] on the station rotation speeds. Total linear and angular momentum are
    conserved (the removed drive momentum goes into the station, the other drives and the array modes, as
    through a rigid lock)."""
    M, speeds = generalised_mass(state, params, config, prep)
    n = speeds.size
    static = np.array(config.locks, dtype=bool).reshape(-1)
    mask = jnp.concatenate(
        [jnp.zeros(6, bool), (lock_mask > 0.5).reshape(-1) | jnp.asarray(static), jnp.zeros(n - 10, bool)]
    )
    p = M @ speeds
    if impulse_s is not None:
        p = p.at[3:6].add(impulse_s)
    b = jnp.where(mask, 0.0, p)
    Mm = jnp.where(mask[:, None] | mask[None, :], jnp.eye(n), M)
    new = jnp.linalg.solve(Mm, b) if n > 10 else cholesky_solve(Mm, b)
    state = eqx.tree_at(lambda s: (s.v_s, s.w_s, s.u), state, (new[0:3], new[3:6], new[6:10].reshape(2, 2)))
    if n > 10:
        state = eqx.tree_at(lambda s: s.eta_dot, state, new[10:].reshape(state.eta_dot.shape))
    return state


class Env(NamedTuple):
    """What an actuator's discrete update may ask of the station model (see
    :mod:`stariss_jax.sim.actuators.protocol`).

    Attributes:
        station_errors: ``state -> (phi_eps (3,) [rad], rate_err (3,) [rad/s])`` as in ``evaluate``.
        array_inputs: ``state -> (sun-tracking errors, array-side axis rates, axis inertias)``, each (2, 2).
        lock_drive_rates: ``(state, impulse_s (3,) | None) -> state``: the momentum-conserving impulsive update
            that zeroes the rates of every drive axis held stuck (statically locked or by an actuator) and adds
            ``impulse_s`` [N m s] on the station rotation speeds.
    """

    station_errors: Callable
    array_inputs: Callable
    lock_drive_rates: Callable


def make_env(t, params, config, frame, prep) -> Env:
    """The :class:`Env` of the Phase I station model at time ``t``."""

    def errors(state):
        _, phi, rate_err = station_errors(t, state.q_is, state.w_s, params, config, frame)
        return phi, rate_err

    def array_inputs(state):
        C_si = dcm_from_quat(state.q_is).T
        sun_s = C_si @ sun_vector_report(params.sun.gamma, params.sun.delta)
        p = prep or prepare(params, config)
        normals, axes = array_geometry(state.theta, p.system)
        inertia = axis_inertia(params, state.theta, p.arrays_rigid, p.system)
        return array_errors(sun_s, normals, axes), rigid.theta_rates(state.u), inertia

    def lock(state, impulse_s):
        return lock_drive_rates(state, params, config, A.drive_locks(state.act, config), impulse_s, prep)

    return Env(errors, array_inputs, lock)


def actuator_updates(t, state, params, config, frame, prep=None):
    """The discrete updates of the selected actuators with latches (exact forms), in registry order."""
    updates = A.discrete_updates(config)
    if not updates:
        return state
    env = make_env(t, params, config, frame, prep)
    for a in updates:
        state = a.discrete(t, state, params, config, env)
    return state


#: The per-subsystem updates, applied in this order (each a no-op when its subsystem is not selected).
UPDATES = [actuator_updates, synthetic_update]


def has_updates(config) -> bool:
    """True when the case needs the discrete hook (exact-form latches of the full actuators, or synthetic modes
    advanced by their difference equation)."""
    return A.needs_discrete(config) or synthetic_discrete(config)


def synthetic_discrete(config) -> bool:
    """True when the synthetic modes are advanced once per step (``zoh`` or ``steady_state``)."""
    return config.array_model == "synthetic" and config.synthetic_integration != "continuous"


def discrete_update(t, state, params, config, frame=None, prep=None):
    """Apply every update of :data:`UPDATES` in order at the start of a step at time ``t`` [s].

    ``frame`` = ``orbit_frame(t, params, config)`` when precomputed (the RK4 grid), else None; ``prep`` =
    :func:`stariss_jax.sim.dynamics.prepare` of ``params`` when precomputed (once per simulation), else None.
    """
    for update in UPDATES:
        state = update(t, state, params, config, frame, prep)
    return state

