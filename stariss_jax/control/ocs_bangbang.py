"""Ball Brothers nonlinear (bang-bang) array orientation drive with Coulomb stick/slip (report 3.2.2, Fig 3-8).

Fig 3-8 is missing; the block order below is reconstructed from the text (lines 386-405, note 477):
  * error switch with deadband and latch: the motor is commanded on (``u = sign(e)``) when ``|e| > deadband`` and
    stays on until the array reaches the null (``e u <= 0``), then off (line 388);
  * bus-voltage generator: first-order lag, ``tau_g V' = -V + A G u`` (time constant, amplification A, scaling G);
  * motor + gear at the output shaft: ``T_m = K_G k_motor (V - K_B K_G rate)`` (motor gain ``K_T N / R``,
    back EMF ``K_B``, gear ratio ``K_G``);
  * Coulomb friction ``T_c`` = 1250 ft-lb at the output shaft with stick/slip (note 1, line 477): zero torque while
    stuck and ``|T_m| <= T_c``; ``T_m - T_c sign(rate)`` while slipping (physical sign; the note's
    "coulomb torque minus motor torque" wording is read as friction opposing motion).
The defaults other than 1250 ft-lb are not in the text (figure values lost): they are documented assumptions in
data/control/constants.toml (T-2170 motor and 6800:1 gear of 3.2.1, 28 V bus, 5 deg threshold of line 5047).

Exact form: latches ``u`` and ``stuck`` are discrete state updated once per fixed step by
:func:`ocs_bb_discrete_update`. While ``stuck`` the drive joint is locked: the output ``locked`` = 1 tells the
vector field to hold the drive rate at zero (torque through the lock is a constraint torque). Switching instants
are located to within one step. Smooth form: ``u = relay_smooth(e, deadband/2)`` (hysteresis-free relay at the
mean of the on/off thresholds) and friction ``-T_c tanh(k rate)``.
"""

from __future__ import annotations

from typing import NamedTuple

import equinox as eqx
import jax.numpy as jnp

from stariss_jax.control import smooth as sm
from stariss_jax.params_spec import param
from stariss_jax.control.constants import param_defaults

FT_LB = 1.3558179483314004
OZ_IN = 0.00706155181422  # N m per oz-in


def _f(x):
    return jnp.asarray(x, dtype=float)


#: defaults declared in data/control/constants.toml ([ocs_bangbang])
_D = param_defaults("ocs_bangbang")


class OCSBangBangParams(eqx.Module):
    """deadband () rad; tau_gen () s; amp_a () V (A, per unit switch); scale_g () [-] (G); motor_gain () N m/V at
    the motor shaft (K_T N / R); back_emf () V s/rad (K_B); gear_ratio () [-] (K_G); coulomb () N m at the output
    shaft; sharpness_err () 1/rad and sharpness_fric () s/rad of the smooth forms."""

    deadband: jnp.ndarray = param(
        "rad", (), "error threshold that switches the drive on (3.2.2)",
        converter=_f, default=_D["deadband"],
    )
    tau_gen: jnp.ndarray = param(
        "s", (), "bus-voltage generator time constant", positive=True,
        converter=_f, default=_D["tau_gen"],
    )
    amp_a: jnp.ndarray = param("V", (), "generator amplification A per unit switch", converter=_f, default=_D["amp_a"])
    scale_g: jnp.ndarray = param("1", (), "generator scaling G", converter=_f, default=_D["scale_g"])
    motor_gain: jnp.ndarray = param(
        "N*m/V", (), "motor gain K_T N / R at the motor shaft", positive=True,
        converter=_f, default=_D["motor_gain"],
    )
    back_emf: jnp.ndarray = param("V*s/rad", (), "back-EMF constant K_B", converter=_f, default=_D["back_emf"])
    gear_ratio: jnp.ndarray = param("1", (), "drive gear ratio K_G", positive=True, converter=_f, default=_D["gear_ratio"])
    coulomb: jnp.ndarray = param(
        "N*m", (), "Coulomb friction at the output shaft (note 1, line 477)",
        converter=_f, default=_D["coulomb"],
    )
    sharpness_err: jnp.ndarray = param(
        "1/rad", (), "relay sharpness of the smooth form", positive=True,
        converter=_f, default=2000.0,
    )
    sharpness_fric: jnp.ndarray = param(
        "s/rad", (), "friction sign sharpness of the smooth form", positive=True,
        converter=_f, default=1.0e4,
    )


class OCSBangBangState(eqx.Module):
    """v_gen () V generator voltage (continuous); u () switch latch in {-1,0,1}, stuck () latch {0,1},
    rate_prev () rad/s drive rate at the last update: discrete (derivative 0)."""

    v_gen: jnp.ndarray
    u: jnp.ndarray
    stuck: jnp.ndarray
    rate_prev: jnp.ndarray


def ocs_bb_initial_state(stuck: float = 1.0) -> OCSBangBangState:
    z = jnp.zeros(())
    return OCSBangBangState(z, z, jnp.asarray(stuck, float), z)


class OCSInputs(NamedTuple):
    """angle_err () rad commanded - actual drive angle; rate () rad/s drive rate relative to the station;
    inertia () kg m^2 driver + array inertia about the drive axis (used only by the stick latch's Karnopp window)."""

    angle_err: jnp.ndarray
    rate: jnp.ndarray
    inertia: jnp.ndarray | float = 1.0


def motor_torque(state, p, rate):
    """Output-shaft motor torque ``K_G k_m (V - K_B K_G rate)`` [N m]."""
    return p.gear_ratio * p.motor_gain * (state.v_gen - p.back_emf * p.gear_ratio * rate)


def running_rate(p, u=1.0):
    """Steady slipping rate with the generator at ``A G u``: ``(V - T_c/(K_G k_m)) / (K_B K_G)`` [rad/s]."""
    v = p.amp_a * p.scale_g * u
    return (v - jnp.sign(u) * p.coulomb / (p.gear_ratio * p.motor_gain)) / (p.back_emf * p.gear_ratio)


def ocs_bb_derivative(t, state: OCSBangBangState, p: OCSBangBangParams, inputs: OCSInputs, smooth: bool = False):
    """Returns (state_dot, outputs): ``drive_torque`` () N m on the driver (minus on the station) about the drive
    axis; ``locked`` () 1 while stuck (exact form); ``motor_torque`` () N m; ``switch`` () u."""
    del t
    if smooth:
        u = sm.relay(inputs.angle_err, 0.5 * p.deadband, smooth=True, sharpness=p.sharpness_err)
    else:
        u = state.u
    tm = motor_torque(state, p, inputs.rate)
    if smooth:
        torque = tm - p.coulomb * jnp.tanh(p.sharpness_fric * inputs.rate)
        locked = jnp.zeros(())
    else:
        torque = sm.friction_torque(inputs.rate, tm, p.coulomb, p.coulomb, state.stuck)
        locked = jnp.where((state.stuck > 0.5) & (jnp.abs(tm) <= p.coulomb), 1.0, 0.0)
    v_dot = (p.amp_a * p.scale_g * u - state.v_gen) / p.tau_gen
    z = jnp.zeros(())
    return OCSBangBangState(v_dot, z, z, z), dict(drive_torque=torque, locked=locked, motor_torque=tm, switch=u)


def ocs_bb_discrete_update(state: OCSBangBangState, p: OCSBangBangParams, inputs: OCSInputs, dt):
    """Exact latches after each fixed step (inputs at the step end).

    Switch: off -> ``sign(e)`` when ``|e| > deadband``; on -> off when the error reaches the null (``e u <= 0``).
    Stick/slip: a slipping drive whose rate crossed zero sticks if ``|T_m| <= T_c``; a stuck drive breaks away when
    ``|T_m| > T_c``. When ``stuck`` turns on, the caller zeroes the drive rate (``locked`` output). ``dt`` [s] is
    the fixed step (Karnopp window ``dt T_c / inertia``, see :func:`stariss_jax.control.smooth.stick_latch`).
    """
    e = inputs.angle_err
    u_on = jnp.where(jnp.abs(e) > p.deadband, jnp.sign(e), 0.0)
    u = jnp.where(jnp.abs(state.u) < 0.5, u_on, jnp.where(e * state.u <= 0.0, 0.0, state.u))
    tm = motor_torque(state, p, inputs.rate)
    stuck = sm.stick_latch(state.stuck, state.rate_prev, inputs.rate, tm, p.coulomb,
                           v_window=dt * p.coulomb / inputs.inertia)
    return OCSBangBangState(state.v_gen, u, stuck, jnp.where(stuck > 0.5, 0.0, inputs.rate))


def limit_cycle_closed_form(deadband, command_rate, run_rate):
    """Square-wave rate-generator limit cycle (3.2.2 line 388): stuck while the error grows at the command rate from
    0 to the deadband, then running at ``run_rate`` back to the null. Returns (period [s], on-time [s])."""
    t_off = deadband / command_rate
    t_on = deadband / (run_rate - command_rate)
    return t_off + t_on, t_on
