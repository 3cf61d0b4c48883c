"""Reaction control system: on/off jets with equivalent-error switching, deadband and minimum on-time (report 3.1.2).

Switching law (3.1.2 lines 312-324, both signs per ERRATA): per station axis
  ``E_C = K1 (K2 phi + rate_err) + k_cmd * torque_cmd``
with ``phi`` = commanded - actual attitude [rad] and ``rate_err`` = commanded - actual rate [rad/s] (so the report's
``K1 (K2 phi - omega)`` for a fixed command). Channel ``+axis`` fires when ``E_C > E_DB`` (``T = K 1(E_C - E_DB)``,
line 316), channel ``-axis`` when ``E_C < -E_DB`` (the mirrored branch). ``torque_cmd`` carries CMG desaturation
requests (:func:`stariss_jax.control.cmg3pm.cmg3pm_desat_torque`).

Jets: N jets with positions, unit directions and thrusts; ``channel_map[n, c] = 1`` when jet n fires for channel
c in (+roll, -roll, +pitch, -pitch, +yaw, -yaw). :func:`rcs16_params` builds the 16-jet arrangement of 3.1.2 / Fig
3-4 (4 modules of 4 jets, 10 lb, couples on the longest lever arm); :func:`rcs6_params` the six-thruster model
of Phase II (one jet per channel; it also produces a net force).

Exact form: channel latches ``on`` and minimum-on-time timers are discrete state updated once per fixed step by
:func:`jets_discrete_update` (turn-on and turn-off instants quantised to the step: each switching instant is late
by at most ``dt``, each pulse's impulse in error by at most ``F dt`` per jet; tested to converge O(dt)).
Smooth form: ``u = sigmoid(k (E - E_DB))`` per channel, no latch, no minimum on-time (hysteresis-free).
"""

from __future__ import annotations

from typing import NamedTuple

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from stariss_jax.control import smooth as sm
from stariss_jax.params_spec import param
from stariss_jax.control.constants import param_defaults, value

G0 = 9.80665  # m/s^2
LBF = 4.4482216152605  # N
IN = 0.0254  # m


def _f(x):
    return jnp.asarray(x, dtype=float)


#: defaults declared in data/control/constants.toml ([jets]); per-axis gains are one value for all three axes
_D = param_defaults("jets")
THRUST = value("jets", "thrust")  # N, 10 lb (line 282)
MODULE_RADIUS = value("jets", "module_radius")  # m, 400 in (assumption, Fig 3-4 missing)
MODULE_X = value("jets", "module_x")  # m, 273.2 in (Fig 2-4 centroid)


class JetsParams(eqx.Module):
    """Jet geometry and switching constants (SI).

    positions (N,3) m, station frame; directions (N,3) unit thrust directions; thrust (N,) N; channel_map (N,6)
    0/1; cg_s (3,) m point torques are taken about; k1 (3,) [-]; k2 (3,) 1/s; e_db (3,) rad/s equivalent-error
    deadband; k_cmd (3,) (rad/s)/(N m); min_on_time () s; isp () s; sharpness () s/rad (smooth switch, 1/[E]).
    """

    positions: jnp.ndarray = param("m", ("n_jets", 3), "jet positions, station frame", converter=_f)
    directions: jnp.ndarray = param("1", ("n_jets", 3), "unit thrust directions, station frame", converter=_f)
    thrust: jnp.ndarray = param("N", ("n_jets",), "jet thrusts", positive=True, converter=_f)
    channel_map: jnp.ndarray = param(
        "1", ("n_jets", 6), "1 where jet n fires for channel c (+roll, -roll, +pitch, -pitch, +yaw, -yaw); "
        "recomputed from a changed geometry unless given",
        converter=_f,
    )
    cg_s: jnp.ndarray = param(
        "m", (3,), "point the jet torques are taken about, station frame",
        converter=_f, default=(0.0, 0.0, 0.0),
    )
    k1: jnp.ndarray = param(
        "1", (3,), "switching-law gain K1 per station axis (3.1.2)",
        converter=_f, default=(_D["k1"],) * 3,
    )
    k2: jnp.ndarray = param(
        "1/s", (3,), "switching-law attitude gain K2 per station axis (3.1.2)",
        converter=_f, default=(_D["k2"],) * 3,
    )
    e_db: jnp.ndarray = param(
        "rad/s", (3,), "equivalent-error deadband E_DB per station axis",
        converter=_f, default=(_D["e_db"],) * 3,
    )
    k_cmd: jnp.ndarray = param(
        "rad/s/N/m", (3,), "weight of the torque command (CMG desaturation) in the equivalent error",
        converter=_f, default=(0.0, 0.0, 0.0),
    )
    min_on_time: jnp.ndarray = param("s", (), "minimum jet on-time", converter=_f, default=_D["min_on_time"])
    isp: jnp.ndarray = param("s", (), "specific impulse (propellant use)", positive=True, converter=_f, default=_D["isp"])
    sharpness: jnp.ndarray = param(
        "s/rad", (), "switch sharpness of the smooth form (1 / equivalent-error unit)", positive=True,
        converter=_f, default=2.0e4,
    )


class JetsState(eqx.Module):
    """on (6,) channel latches {0,1} and timer (6,) s remaining minimum on-time: discrete (derivative 0);
    impulse () N s total linear impulse of all jets; propellant () kg used; angular_impulse_s (3,) N m s."""

    on: jnp.ndarray
    timer: jnp.ndarray
    impulse: jnp.ndarray
    propellant: jnp.ndarray
    angular_impulse_s: jnp.ndarray


def jets_initial_state() -> JetsState:
    z6 = jnp.zeros(6)
    return JetsState(z6, z6, jnp.zeros(()), jnp.zeros(()), jnp.zeros(3))


class JetsInputs(NamedTuple):
    """phi_s (3,) rad commanded - actual attitude; rate_err_s (3,) rad/s commanded - actual rate; torque_cmd_s
    (3,) N m optional torque request (CMG desaturation), weighted by ``k_cmd``."""

    phi_s: jnp.ndarray
    rate_err_s: jnp.ndarray
    torque_cmd_s: jnp.ndarray | float = 0.0


def equivalent_error(p: JetsParams, inputs: JetsInputs):
    """``E_C`` (3,) rad/s of 3.1.2 line 324 (both signs)."""
    return p.k1 * (p.k2 * inputs.phi_s + inputs.rate_err_s) + p.k_cmd * inputs.torque_cmd_s


def _channel_demand(e, p, smooth):
    ks = dict(smooth=smooth, sharpness=p.sharpness)
    pos = sm.step(e - p.e_db, **ks)
    neg = sm.step(-e - p.e_db, **ks)
    return jnp.stack([pos, neg], -1).reshape(6)


def jets_derivative(t, state: JetsState, p: JetsParams, inputs: JetsInputs, smooth: bool = False):
    """State derivative and outputs of the jets.

    Returns (state_dot, outputs): ``torque_on_station_s`` (3,) N m about ``cg_s``, ``force_on_station_s`` (3,) N,
    ``firing`` (N,) jet activity in [0,1], ``channels`` (6,), ``mass_flow`` () kg/s, ``equivalent_error`` (3,).
    """
    del t
    e = equivalent_error(p, inputs)
    u = _channel_demand(e, p, True) if smooth else state.on
    a = p.channel_map @ u
    f = (a * p.thrust)[:, None] * p.directions
    torque = jnp.sum(jnp.cross(p.positions - p.cg_s[None, :], f), 0)
    force = jnp.sum(f, 0)
    thrust_total = jnp.sum(a * p.thrust)
    mdot = thrust_total / (p.isp * G0)
    z6 = jnp.zeros(6)
    dstate = JetsState(z6, z6, thrust_total, mdot, torque)
    return dstate, dict(torque_on_station_s=torque, force_on_station_s=force, firing=a, channels=u,
                        mass_flow=mdot, equivalent_error=e)


def jets_discrete_update(state: JetsState, p: JetsParams, inputs: JetsInputs, dt):
    """Exact switching logic, once per fixed step ``dt`` [s] after the step (inputs at the step end).

    A channel turns on when its error leaves the deadband and then stays on for at least ``min_on_time``
    (rounded up to whole steps) and as long as the error is outside the deadband.
    """
    want = _channel_demand(equivalent_error(p, inputs), p, False)
    timer = jnp.maximum(state.timer - dt, 0.0)
    turn_on = (state.on < 0.5) & (want > 0.5)
    stay = (state.on > 0.5) & ((want > 0.5) | (timer > 1e-9 * dt))
    on = jnp.where(turn_on | stay, 1.0, 0.0)
    timer = jnp.where(turn_on, p.min_on_time, jnp.where(on > 0.5, timer, 0.0))
    return eqx.tree_at(lambda s: (s.on, s.timer), state, (on, timer))


# ----------------------------------------------------------------------------------------------------------------
# geometry builders (NumPy, run once at set-up)

def _select_channels(pos, dirs, thrust, cg, pairs: bool):
    tau = np.cross(pos - cg, dirs * thrust[:, None])
    fmap = np.zeros((len(pos), 6))
    for axis in range(3):
        other = [k for k in range(3) if k != axis]
        for si, sgn in enumerate((1.0, -1.0)):
            ok = (sgn * tau[:, axis] > 0) & np.all(np.abs(tau[:, other]) <= 1e-9 * np.abs(tau[:, axis:axis + 1]), 1)
            cand = np.flatnonzero(ok)
            if not pairs:
                if len(cand) == 0:
                    raise ValueError(f"no jet for channel {axis},{sgn}")
                fmap[cand[np.argmax(sgn * tau[cand, axis])], 2 * axis + si] = 1.0
                continue
            best, best_t = None, 0.0
            for a in cand:  # couple: two jets with cancelling forces, longest lever (largest torque)
                for b in cand:
                    f_sum = dirs[a] * thrust[a] + dirs[b] * thrust[b]
                    if b > a and np.linalg.norm(f_sum) < 1e-9 * thrust[a]:
                        tq = sgn * (tau[a, axis] + tau[b, axis])
                        if tq > best_t * (1 + 1e-12):
                            best, best_t = (a, b), tq
            if best is None:
                raise ValueError(f"no couple for channel {axis},{sgn}")
            fmap[list(best), 2 * axis + si] = 1.0
    return fmap


def rcs16_params(radius=MODULE_RADIUS, x_modules=MODULE_X, thrust=THRUST, cg_s=(MODULE_X, 0.0, 0.0),
                 **kwargs) -> JetsParams:
    """16-jet RCS of 3.1.2 / Fig 3-4 (figure missing; geometry assumed, see data/control/constants.toml).

    Four modules at ``(x_modules, +-radius, 0)`` and ``(x_modules, 0, +-radius)`` on the station periphery, each with
    four 10-lb (line 282) jets: +-tangential (roll) and +-axial (pitch from the +-Z modules, yaw from the +-Y
    modules). Each channel fires the force-free couple with the longest lever arm (line 286).
    """
    pos, dirs = [], []
    for m in [(0, radius, 0), (0, -radius, 0), (0, 0, radius), (0, 0, -radius)]:
        r = np.array([x_modules, m[1], m[2]])
        tang = np.cross([1.0, 0, 0], r - np.array([x_modules, 0, 0]))
        tang /= np.linalg.norm(tang)
        for d in (tang, -tang, np.array([1.0, 0, 0]), np.array([-1.0, 0, 0])):
            pos.append(r)
            dirs.append(d)
    pos, dirs = np.array(pos), np.array(dirs)
    th = np.full(16, float(thrust))
    fmap = _select_channels(pos, dirs, th, np.asarray(cg_s, float), pairs=True)
    return JetsParams(pos, dirs, th, fmap, cg_s=cg_s, **kwargs)


def rcs6_params(positions=None, directions=None, thrust=THRUST, cg_s=(MODULE_X, 0.0, 0.0),
                **kwargs) -> JetsParams:
    """Six-thruster model of 3.1.2 (Phase II, line 308): one jet per channel, locations/directions/thrusts inputs.

    Default: one jet per channel at the Fig 3-4 module positions (radius 400 in about the CG)."""
    x, r = cg_s[0], MODULE_RADIUS
    if positions is None:
        positions = np.array([[x, r, 0], [x, r, 0], [x, 0, r], [x, 0, r], [x, -r, 0], [x, -r, 0]])
        directions = np.array([[0, 0, 1.0], [0, 0, -1.0], [1.0, 0, 0], [-1.0, 0, 0], [1.0, 0, 0], [-1.0, 0, 0]])
    positions, directions = np.asarray(positions, float), np.asarray(directions, float)
    th = np.broadcast_to(np.asarray(thrust, float), (len(positions),)).copy()
    fmap = _select_channels(positions, directions, th, np.asarray(cg_s, float), pairs=False)
    return JetsParams(positions, directions, th, fmap, cg_s=cg_s, **kwargs)


def limit_cycle_closed_form(torque, inertia, k1, k2, e_db, on_time, rate_a):
    """Phase-plane closed form of the minimum-impulse limit cycle of one axis (no disturbance).

    A drift rate ``rate_a`` (0 < rate_a < T dt_on / I) reaching the switching line ``K2 th + w = E_DB/K1`` fires
    one pulse of ``on_time`` (valid when ``K2 rate_a < T/I``: the error re-enters at once), giving rate
    ``-rate_b = rate_a - T on_time / I``, and so on. Returns dict with ``period`` [s], ``theta_max`` and
    ``theta_min`` [rad] (extremes of the actual angle), ``rate_a``, ``rate_b`` [rad/s].
    """
    acc = torque / inertia
    rate_b = acc * on_time - rate_a
    th_r = (e_db / k1 - rate_a) / k2
    th_l = (-e_db / k1 + rate_b) / k2
    th_r_end = th_r + rate_a * on_time - 0.5 * acc * on_time**2
    th_l_end = th_l - rate_b * on_time + 0.5 * acc * on_time**2
    t1 = (th_r_end - th_l) / rate_b
    t2 = (th_r - th_l_end) / rate_a
    return dict(period=2 * on_time + t1 + t2, theta_max=th_r + rate_a**2 / (2 * acc),
                theta_min=th_l - rate_b**2 / (2 * acc), rate_a=rate_a, rate_b=rate_b)
