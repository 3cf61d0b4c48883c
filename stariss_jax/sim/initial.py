"""Initial state from ``Params.initial`` (report 4.1.2.2: direction-cosine initialisation)."""

from __future__ import annotations

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.frames.rotations import dcm_station_from_rtn, quat_from_dcm
from stariss_jax.orbit.sun import sun_vector_report
from stariss_jax.sim.actuators import initial_actuator_state
from stariss_jax.sim.dynamics import orbit_frame
from stariss_jax.sim.model import Config, Params, State


def sun_pointing_angles(sun_s):
    """Driver angles (phi, psi) [rad] that put ``Y_A = sun_s`` (station axes), for both drivers.

    With ``C_Js = D_J R3(psi) R1(phi)``, ``Y_A`` in station axes is ``(-sin psi, cos psi cos phi,
    cos psi sin phi)`` for both drivers, so ``psi = asin(-S_x)`` and ``phi = atan2(S_z, S_y)``.
    """
    psi = jnp.arcsin(jnp.clip(-sun_s[0], -1.0, 1.0))
    phi = jnp.arctan2(sun_s[2], sun_s[1])
    return jnp.array([phi, psi])


def initial_state(params: Params, config: Config, frame=None) -> State:
    """Build the state at t = 0. Locked driver axes start at rest (their rates are forced to zero). ``frame`` =
    ``orbit_frame(0, params, config)`` when the caller has it (:func:`stariss_jax.sim.simulate.simulate` reads it
    from the orbit frames of its RK4 grid), else None (evaluated here).

    Called with concrete (not traced) inputs, as the command line and the studies do before compiling a run, it
    runs as one compiled program (:data:`_initial_state_compiled`, keyed on the static half of ``config``)
    instead of some 140 one-operation programs that JAX would compile one by one (each a few tens of ms on the
    CPU: a large part of a cold run's start-up). Inside ``jit``/``vmap``/``grad`` it is traced as usual.
    """
    if frame is None and _concrete(params, config):
        static, traced = config.split()
        return _initial_state_compiled(params, traced, static)
    return _initial_state(params, config, frame)


def _concrete(params, config) -> bool:
    leaves = jax.tree_util.tree_leaves(params) + [getattr(config, f.name) for f in dataclasses.fields(config)]
    return not any(isinstance(x, jax.core.Tracer) for x in leaves)


def _initial_state_compiled_impl(params, traced, static):
    return _initial_state(params, static.merge(traced))


_initial_state_compiled = jax.jit(_initial_state_compiled_impl, static_argnums=2)


def _initial_state(params: Params, config: Config, frame=None) -> State:
    ini = params.initial
    C_oi, w_oi_o = orbit_frame(0.0, params, config) if frame is None else frame
    C_so = dcm_station_from_rtn(ini.attitude[0], ini.attitude[1], ini.attitude[2])
    C_si = C_so @ C_oi
    q_is = quat_from_dcm(C_si.T)
    w_s = C_so @ w_oi_o + ini.rate_offset
    if config.drivers_start_on_sun:
        ang = sun_pointing_angles(C_si @ sun_vector_report(params.sun.gamma, params.sun.delta))
        theta = jnp.stack([ang, ang])
    else:
        theta = ini.driver_angles
    locked = np.array(config.locks, dtype=bool)
    rates = jnp.where(jnp.asarray(locked), 0.0, ini.driver_rates)
    u = rates
    n_modes = 0 if config.array_model == "rigid" else params.arrays.frequency.shape[1]
    n_syn = 6 if config.array_model == "synthetic" else 0
    return State(
        r_i=jnp.zeros(3),
        q_is=q_is,
        v_s=jnp.zeros(3),
        w_s=w_s,
        theta=theta,
        u=u,
        eta=jnp.zeros((2, n_modes)),
        eta_dot=jnp.zeros((2, n_modes)),
        syn=jnp.zeros((2, n_syn)),
        syn_dot=jnp.zeros((2, n_syn)),
        act=initial_actuator_state(params, config),
    )
