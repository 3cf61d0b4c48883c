"""Defaults and parameter helpers shared by the actuator modules (report values and documented assumptions come
from data/control/constants.toml through the control modules' Params defaults; see data/cases/README.md)."""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.control import cmg3pm as C
from stariss_jax.control import jets as J
from stariss_jax.control import ocs_bangbang as O
from stariss_jax.control import wobble as W
from stariss_jax.control.constants import param_defaults

IN = 0.0254  # m

# the one simulator-only default is the jets' desaturation weight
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


def smooth(config) -> bool:
    """True for the smooth forms (``config.actuator_sharpness`` set)."""
    return config.actuator_sharpness is not None


def cmg_params(params, config) -> C.CMG3PMParams:
    """3PM CMG parameters with ``K_D = acs.k_attitude I_kk``, ``K_R = acs.k_rate I_kk`` (and sharpness)."""
    inertia_diag = jnp.diagonal(params.station.inertia)
    p = sharpened(params, config)[0]
    return eqx.tree_at(lambda m: (m.k_attitude, m.k_rate), p,
                       (params.acs.k_attitude * inertia_diag, params.acs.k_rate * inertia_diag))


def jets_params(params, config, which: str) -> J.JetsParams:
    _, p16, p6, _, _ = sharpened(params, config)
    return p16 if which in ("jets16", "rcs16") else p6


def cmg_inputs(w_s, phi_eps, rate_err):
    """CMG inputs: ``phi_eps`` = commanded - actual, ``rate_err`` = actual - commanded (the sim's sign), so the
    CMG's commanded - actual rate is ``-rate_err``."""
    return C.CMG3PMInputs(w_s, phi_eps, -rate_err)


def vmap_axes(fn, *trees):
    """Apply a single-axis function to (2, 2)-leaved pytrees (flattened to 4 axes and back)."""
    flat = [jax.tree_util.tree_map(lambda a: a.reshape(4), tr) for tr in trees]
    out = jax.vmap(fn)(*flat)
    return jax.tree_util.tree_map(lambda a: a.reshape((2, 2) + a.shape[1:]), out)


def jet_channels(js, jo):
    """Output channels of a jet set: state ``js`` (:class:`JetsState`) and outputs ``jo`` of ``jets_derivative``."""
    return dict(jet_firing=jo["firing"], jet_channels=jo["channels"], jet_force=jo["force_on_station_s"],
                jet_impulse=js.impulse, propellant=js.propellant, jet_angular_impulse=js.angular_impulse_s)
