"""Full-fidelity actuators wired into the simulation (issue 5): GE 3PM CMG, 16/6-jet RCS, wobble damper,
Ball Brothers bang-bang OCS, beside the simple ones (simplified CMG, proportional RCS, continuous OCS).

The component models live in :mod:`stariss_jax.control`; this module adapts them to the simulator:

* :class:`ActuatorState` is the single ``State.act`` field: every full actuator's state (always present, so the
  ``State`` structure does not depend on ``Config``; the states of unselected actuators have zero rates).
* :func:`station_actuation` (called by :func:`stariss_jax.sim.dynamics.evaluate` in place of the controller block)
  returns the torque and force on the station generalised speeds, the rates of ``State.acs`` and of the station
  actuators in ``State.act``, the device angular momentum (CMG rotors, wobble wheel) and extra output channels.
* :func:`array_drive` (in place of the OCS block) returns the four drive-axis torques and the OCS rates.
* The exact-form latches (gimbal stiction, jet on/off and minimum on-time, bang-bang switch and stick/slip) are
  changed only by :func:`stariss_jax.sim.discrete.discrete_update`, once per fixed RK4 step.

Selection (static, ``Config``): ``controller`` in ``simple_cmg | rcs_proportional | cmg3pm | jets16 | jets6 |
none``; ``ocs`` in ``continuous | bangbang | none``; ``wobble_damper`` (bool); ``cmg_desat`` in ``none | rcs16 |
rcs6`` (jets unload the 3PM CMG); ``actuator_sharpness``: ``None`` = exact forms (simulation), a float ``s`` =
smooth forms with every sharpness of the full actuators multiplied by ``s`` (gradients; see :func:`sharpened`).

Gains of the 3PM CMG law (line 1853): ``K_D = acs.k_attitude * I_kk`` and ``K_R = acs.k_rate * I_kk`` per station
axis (``I_kk`` = diagonal of ``station.inertia``), as for the simplified CMG and the proportional RCS, so that
``acs.k_attitude``/``acs.k_rate`` are the CMG law's gains; ``cmg3pm.k_attitude``/``cmg3pm.k_rate`` are overwritten.
"""

from __future__ import annotations

from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.control import cmg3pm as C
from stariss_jax.control import jets as J
from stariss_jax.control import ocs_bangbang as O
from stariss_jax.control import wobble as W
from stariss_jax.control.constants import param_defaults
from stariss_jax.control.ocs_continuous import ocs_continuous
from stariss_jax.control.rcs_proportional import rcs_proportional
from stariss_jax.control.simple_cmg import simple_cmg

IN = 0.0254  # m

#: controllers whose exact form has discrete latches (need the fixed-step RK4 with the discrete hook)
LATCHED_CONTROLLERS = ("cmg3pm", "jets16", "jets6")


class ActuatorState(eqx.Module):
    """States of the full actuators (``State.act``).

    Attributes:
        cmg: 3PM CMG gimbal angles/rates, torque-command integrator, stiction latches (:class:`CMG3PMState`).
        cmg_rate_prev: (2, 3) gimbal rates (inner gamma', outer alpha') at the last discrete update [rad/s]
            (the stick latch looks for a sign change between updates); discrete.
        jets: jet channel latches, minimum-on-time timers, impulse [N s], propellant [kg], angular impulse
            [N m s] of the active jet set (:class:`JetsState`, rcs16 or rcs6: both have 6 channels).
        wobble: wobble-damper gimbal angle/rate (:class:`WobbleState`).
        ocs: bang-bang OCS per drive axis, leaves (2, 2) (driver, roll/vane): generator voltage [V], switch and
            stick latches, rate at the last update (:class:`OCSBangBangState`).
    """

    cmg: C.CMG3PMState
    cmg_rate_prev: jax.Array
    jets: J.JetsState
    wobble: W.WobbleState
    ocs: O.OCSBangBangState


def initial_actuator_state() -> ActuatorState:
    """Nominal start: gimbals at zero (net CMG momentum 0, line 1716), jets off, wobble wheel along -Z
    (alpha = -90 deg), drives stuck at rest with the generator off."""
    z22 = jnp.zeros((2, 2))
    ocs = O.OCSBangBangState(z22, z22, jnp.ones((2, 2)), z22)
    return ActuatorState(C.cmg3pm_initial_state(), jnp.zeros((2, 3)), J.jets_initial_state(),
                         W.wobble_initial_state(-np.pi / 2), ocs)


# ------------------------------------------------------------------------------------------------ defaults
# Report values and documented assumptions come from data/control/constants.toml (stariss_jax.control.constants)
# through the control modules' Params defaults; the one simulator-only default is the jets' desaturation weight.
_K_CMD = (param_defaults("sim_actuators")["k_cmd"],) * 3  # (rad/s)/(N m) per axis


def default_cmg3pm() -> C.CMG3PMParams:
    return C.CMG3PMParams()


def default_rcs16() -> J.JetsParams:
    """Fig 3-4 16-jet RCS about the station reference point: four modules at radius 400 in in the station's Y-Z
    plane through the reference point (the sim's torques are about the reference point; see data/cases/README.md)."""
    return J.rcs16_params(radius=J.MODULE_RADIUS, x_modules=0.0, cg_s=(0.0, 0.0, 0.0), k_cmd=_K_CMD)


def default_rcs6() -> J.JetsParams:
    """Six-thruster model of 3.1.2 (line 308) at the same module positions (one jet per channel)."""
    return J.rcs6_params(cg_s=(0.0, 0.0, 0.0), k_cmd=_K_CMD)


def default_wobble() -> W.WobbleParams:
    return W.WobbleParams()


def default_ocs_bb() -> O.OCSBangBangParams:
    return O.OCSBangBangParams()


def channel_map_for(positions, directions, thrust, cg_s, pairs: bool):
    """Channel map (N, 6) of a jet geometry (longest-lever couples when ``pairs``, else one jet per channel)."""
    return J._select_channels(np.asarray(positions, float), np.asarray(directions, float),
                              np.asarray(thrust, float), np.asarray(cg_s, float), pairs=pairs)


# ------------------------------------------------------------------------------------------------ smooth forms
def _scale(mod, **factors):
    names = list(factors)
    return eqx.tree_at(lambda m: [getattr(m, k) for k in names], mod, [getattr(mod, k) * f for k, f in factors.items()])


def sharpened(params, config):
    """``(p_cmg, p_jets16, p_jets6, p_wobble, p_ocs)`` with every sharpness multiplied by
    ``config.actuator_sharpness`` (and the CMG Stribeck velocity divided by it); unchanged in the exact form."""
    s = config.actuator_sharpness
    groups = (params.cmg3pm, params.rcs16, params.rcs6, params.wobble, params.ocs_bb)
    if s is None:
        return groups
    return (
        _scale(params.cmg3pm, sharpness_fric=s, sharpness_rate=s, v_stribeck=1.0 / s),
        _scale(params.rcs16, sharpness=s),
        _scale(params.rcs6, sharpness=s),
        _scale(params.wobble, sharpness_rate=s),
        _scale(params.ocs_bb, sharpness_err=s, sharpness_fric=s),
    )


def cmg_params(params, config) -> C.CMG3PMParams:
    """3PM CMG parameters with ``K_D = acs.k_attitude I_kk``, ``K_R = acs.k_rate I_kk`` (and sharpness)."""
    inertia_diag = jnp.diagonal(params.station.inertia)
    p = sharpened(params, config)[0]
    return eqx.tree_at(lambda m: (m.k_attitude, m.k_rate), p,
                       (params.acs.k_attitude * inertia_diag, params.acs.k_rate * inertia_diag))


def jets_params(params, config, which: str) -> J.JetsParams:
    _, p16, p6, _, _ = sharpened(params, config)
    return p16 if which in ("jets16", "rcs16") else p6


def cmg_inputs(state, phi_eps, rate_err):
    """CMG inputs: ``phi_eps`` = commanded - actual, ``rate_err`` = actual - commanded (the sim's sign), so the
    CMG's commanded - actual rate is ``-rate_err``."""
    return C.CMG3PMInputs(state.w_s, phi_eps, -rate_err)


# ------------------------------------------------------------------------------------------------ vector field
class StationActuation(NamedTuple):
    """torque_s, force_s (3,) [N m, N] on the station generalised speeds (moment about the reference point);
    acs_dot (3,) rate of ``State.acs``; act_dot (``ActuatorState``) rates (OCS part zero); momentum_s (3,) [N m s]
    device angular momentum in station axes (CMG rotors + gimbals, wobble wheel); channels (dict)."""

    torque_s: jax.Array
    force_s: jax.Array
    acs_dot: jax.Array
    act_dot: ActuatorState
    momentum_s: jax.Array
    channels: dict


def _zero_like(tree):
    return jax.tree_util.tree_map(jnp.zeros_like, tree)


def station_actuation(t, state, params, config, phi_eps, rate_err) -> StationActuation:
    """Station attitude actuators selected by ``config.controller`` (+ ``cmg_desat``, ``wobble_damper``).

    Args:
        t: time [s]; state: ``State``; params, config: the case.
        phi_eps: attitude error commanded - actual (3,) [rad], station axes (4.1.5.3.1, line 1860).
        rate_err: station rate minus the commanded frame's rate (3,) [rad/s], station axes.
    """
    act = state.act
    smooth = config.actuator_sharpness is not None
    inertia_diag = jnp.diagonal(params.station.inertia)
    z3 = jnp.zeros(3)
    torque, force, acs_dot, momentum = z3, z3, z3, z3
    d_cmg, d_jets, d_wob = _zero_like(act.cmg), _zero_like(act.jets), _zero_like(act.wobble)
    ch = {}
    ctrl = config.controller
    if ctrl == "simple_cmg":
        torque, acs_dot = simple_cmg(phi_eps, state.acs, inertia_diag, params.acs, config.limiter_sharpness)
    elif ctrl == "rcs_proportional":
        torque = rcs_proportional(phi_eps, rate_err, inertia_diag, params.acs)
    elif ctrl == "cmg3pm":
        p = cmg_params(params, config)
        d_cmg, out = C.cmg3pm_derivative(t, act.cmg, p, cmg_inputs(state, phi_eps, rate_err), smooth)
        torque, momentum = out["torque_on_station_s"], out["momentum_s"]
        ch.update(cmg_momentum=out["momentum_s"], cmg_saturation=out["saturation"],
                  cmg_singularity=out["singularity"], cmg_gimbal_inner=act.cmg.gamma, cmg_gimbal_outer=act.cmg.alpha,
                  cmg_torque_demand=out["torque_demand_s"],
                  cmg_stuck=jnp.sum(act.cmg.stuck_inner) + jnp.sum(act.cmg.stuck_outer))
        if config.cmg_desat != "none":
            pj = jets_params(params, config, config.cmg_desat)
            t_req = C.cmg3pm_desat_torque(out["momentum_s"], p, smooth=smooth,
                                          sharpness=10.0 / p.h * (1.0 if config.actuator_sharpness is None else config.actuator_sharpness))
            d_jets, jo = J.jets_derivative(t, act.jets, pj, J.JetsInputs(z3, z3, t_req), smooth)
            torque, force = torque + jo["torque_on_station_s"], jo["force_on_station_s"]
            ch.update(_jet_channels(act.jets, jo), desat_request=t_req)
    elif ctrl in ("jets16", "jets6"):
        pj = jets_params(params, config, ctrl)
        d_jets, jo = J.jets_derivative(t, act.jets, pj, J.JetsInputs(phi_eps, -rate_err), smooth)
        torque, force = jo["torque_on_station_s"], jo["force_on_station_s"]
        ch.update(_jet_channels(act.jets, jo))
    elif ctrl != "none":  # pragma: no cover - Config is validated at load
        raise ValueError(f"config.controller: unknown controller {ctrl!r}")
    if config.wobble_damper:
        pw = sharpened(params, config)[3]
        d_wob, wo = W.wobble_derivative(t, act.wobble, pw, W.WobbleInputs(state.w_s, params.station.inertia), smooth)
        torque, momentum = torque + wo["torque_on_station_s"], momentum + wo["momentum_s"]
        ch.update(wobble_momentum=wo["momentum_s"], wobble_angle=act.wobble.alpha)
    act_dot = ActuatorState(d_cmg, jnp.zeros((2, 3)), d_jets, d_wob, _zero_like(act.ocs))
    ch["actuator_momentum"] = momentum
    return StationActuation(torque, force, acs_dot, act_dot, momentum, ch)


def _jet_channels(js, jo):
    return dict(jet_firing=jo["firing"], jet_channels=jo["channels"], jet_force=jo["force_on_station_s"],
                jet_impulse=js.impulse, propellant=js.propellant, jet_angular_impulse=js.angular_impulse_s)


class ArrayDrive(NamedTuple):
    """drive (2, 2) [N m] array-side torque about each drive axis (on the driver; minus on the station);
    ocs_err_dot, ocs_rate_dot, ocs_torque_dot (2, 2) continuous-OCS filter rates; ocs_bb_dot (OCSBangBangState,
    leaves (2, 2)) bang-bang rates; channels (dict)."""

    drive: jax.Array
    ocs_err_dot: jax.Array
    ocs_rate_dot: jax.Array
    ocs_torque_dot: jax.Array
    ocs_bb_dot: O.OCSBangBangState
    channels: dict


def vmap_axes(fn, *trees):
    """Apply a single-axis function to (2, 2)-leaved pytrees (flattened to 4 axes and back)."""
    flat = [jax.tree_util.tree_map(lambda a: a.reshape(4), tr) for tr in trees]
    out = jax.vmap(fn)(*flat)
    return jax.tree_util.tree_map(lambda a: a.reshape((2, 2) + a.shape[1:]), out)


def array_drive(t, state, params, config, arr_err, th_dot, inertia_axis_fn) -> ArrayDrive:
    """Array drive torques selected by ``config.ocs``.

    Args:
        arr_err: sun-tracking errors (2, 2) [rad] (commanded - actual); th_dot: array-side axis rates (2, 2)
            [rad/s]; inertia_axis_fn: ``() -> (2, 2)`` driver + array inertia about each axis [kg m^2] (called
            only by the continuous OCS).
    """
    z22 = jnp.zeros((2, 2))
    bb_dot = _zero_like(state.act.ocs)
    ch = {}
    if config.ocs == "continuous":
        e_dot, r_dot, t_dot, drive = ocs_continuous(arr_err, th_dot, state.ocs_err, state.ocs_rate,
                                                    state.ocs_torque, inertia_axis_fn(), params.ocs)
        return ArrayDrive(drive, e_dot, r_dot, t_dot, bb_dot, ch)
    if config.ocs == "bangbang":
        p = sharpened(params, config)[4]
        smooth = config.actuator_sharpness is not None

        def one(s, e, w):
            return O.ocs_bb_derivative(t, s, p, O.OCSInputs(e, w), smooth)

        bb_dot, out = vmap_axes(one, state.act.ocs, arr_err, th_dot)
        ch.update(ocs_switch=out["switch"], ocs_stuck=state.act.ocs.stuck, ocs_voltage=state.act.ocs.v_gen,
                  ocs_motor_torque=out["motor_torque"])
        return ArrayDrive(out["drive_torque"], z22, z22, z22, bb_dot, ch)
    return ArrayDrive(z22, z22, z22, z22, bb_dot, ch)


def merge_rates(station: StationActuation, drive: ArrayDrive) -> ActuatorState:
    """``State.act`` rate from the station actuators and the bang-bang drive."""
    return eqx.tree_at(lambda a: a.ocs, station.act_dot, drive.ocs_bb_dot)


def needs_discrete(config) -> bool:
    """True when the case has exact-form latches that only :func:`stariss_jax.sim.discrete.discrete_update`
    keeps (then only the fixed-step RK4 can integrate it)."""
    if config.actuator_sharpness is not None:
        return False
    return config.controller in LATCHED_CONTROLLERS or config.ocs == "bangbang" or (
        config.controller == "cmg3pm" and config.cmg_desat != "none")
