"""The vector field of the Phase I system (rigid station, two 2-DOF drivers, rigid arrays) and its outputs.

``derivative(t, state, params, config)`` is the pure function that every integrator calls;
``diagnostics(t, state, params, config)`` evaluates the same model and returns the output channels (loads,
constraint torques, errors, energy, momentum) at one instant. Both share :func:`evaluate`.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.bodies import rigid
from stariss_jax.control.guidance import array_errors, attitude_error, commanded_dcm
from stariss_jax.frames.rotations import dcm_from_quat, quat_derivative
from stariss_jax.linalg import cholesky_solve
from stariss_jax.orbit.circular import circular_orbit_state
from stariss_jax.orbit.constants import DEFAULT_EARTH
from stariss_jax.orbit.rtn import orbit_rtn, rtn_frame
from stariss_jax.orbit.sun import sun_vector_report
from stariss_jax.sim import actuators
from stariss_jax.sim.model import Config, Params, State


def orbit_elements(params: Params):
    """Brouwer mean elements (a [m], e, i, raan, argp, M0 [rad]) (6,) of ``params.orbit`` (M0 = u0 - argp)."""
    o = params.orbit
    a = DEFAULT_EARTH.radius + o.altitude
    return jnp.stack([a, o.eccentricity, o.inclination, o.raan, o.arg_perigee, o.u0 - o.arg_perigee])


def orbit_frame(t, params: Params, config: Config):
    """RTN frame at time ``t``: ``(C_oi, w_oi_o)`` (ECI -> RTN, and the RTN rate in RTN axes [rad/s]).

    ``config.orbit_model`` = ``"circular"`` (Keplerian, 4.1.1.2; eccentricity and argument of perigee unused) or
    ``"brouwer"`` (Brouwer-Lyddane J2..J5 generator of 4.1.6, :func:`stariss_jax.orbit.orbit_rtn`).
    """
    if config.orbit_model == "brouwer":
        _, _, C_io, w_o, _ = orbit_rtn(orbit_elements(params), t)
        return C_io.T, w_o
    o = params.orbit
    r_i, v_i = circular_orbit_state(t, DEFAULT_EARTH.radius + o.altitude, o.inclination, o.raan, o.u0, DEFAULT_EARTH.mu)
    C_io, w_o, _ = rtn_frame(r_i, v_i)
    return C_io.T, w_o


def axis_inertia(params: Params, theta):
    """Inertia of driver + array about each driver axis through its hinge (2, 2) [kg m^2]."""
    d, a = params.drivers, params.arrays
    out = []
    for J in range(2):
        C_sJ = rigid.driver_dcm(theta[J], J).T
        axes = rigid.driver_axes_s(theta[J], J)
        rho_d = C_sJ @ d.cg[J]
        rho_a = C_sJ @ (d.cg[J] + d.root[J] + a.cg[J])
        I_d = C_sJ @ d.inertia[J] @ C_sJ.T
        I_a = C_sJ @ a.inertia[J] @ C_sJ.T
        row = []
        for k in range(2):
            ax = axes[k]
            val = ax @ (I_d + I_a) @ ax
            val = val + d.mass[J] * jnp.sum(jnp.cross(ax, rho_d) ** 2) + a.mass[J] * jnp.sum(jnp.cross(ax, rho_a) ** 2)
            row.append(val)
        out.append(jnp.stack(row))
    return jnp.stack(out)


def free_indices(config: Config) -> tuple[np.ndarray, np.ndarray]:
    """Static indices of free and locked generalised speeds of the rigid core (10 speeds)."""
    locked = np.array([6 + k for k, flag in enumerate(config.locked_flat) if flag], dtype=int)
    free = np.array([i for i in range(rigid.N_RIGID) if i not in set(locked.tolist())], dtype=int)
    return free, locked


def evaluate(t, state: State, params: Params, config: Config, frame=None):
    """Evaluate the model at one instant. Returns ``(state_dot, channels)``.

    ``frame`` = ``orbit_frame(t, params, config)`` when the caller has precomputed it (RK4 grid), else None.
    """
    C_is = dcm_from_quat(state.q_is)
    C_si = C_is.T
    C_oi, w_oi_o = orbit_frame(t, params, config) if frame is None else frame
    g = params.guidance
    C_ci = commanded_dcm(g.alpha_c, g.beta_c, g.gamma_c, C_oi)
    phi_eps = attitude_error(C_si, C_ci)
    w_ref_s = C_si @ (C_oi.T @ w_oi_o)
    rate_err = state.w_s - w_ref_s

    # station actuators (config.controller, cmg_desat, wobble_damper): stariss_jax/sim/actuators.py
    st_act = actuators.station_actuation(t, state, params, config, phi_eps, rate_err)
    torque_s, acs_dot = st_act.torque_s, st_act.acs_dot

    theta = state.theta
    gear = params.drivers.gear_ratio
    th_dot = rigid.theta_rates(state.u)
    sun_s = C_si @ sun_vector_report(params.sun.gamma, params.sun.delta)
    normals = jnp.stack([rigid.driver_dcm(theta[J], J).T[:, 1] for J in range(2)])
    axes = jnp.stack([rigid.driver_axes_s(theta[J], J) for J in range(2)])
    arr_err = array_errors(sun_s, normals, axes)
    # array drives (config.ocs): stariss_jax/sim/actuators.py
    ad = actuators.array_drive(t, state, params, config, arr_err, th_dot, lambda: axis_inertia(params, theta))
    e_dot, r_dot, t_dot, drive = ad.ocs_err_dot, ad.ocs_rate_dot, ad.ocs_torque_dot, ad.drive

    drive = jnp.where(jnp.asarray(np.array(config.locks, dtype=bool)), 0.0, drive)  # a locked axis carries its lock
    nu = jnp.concatenate([state.v_s, state.w_s, state.u.reshape(-1)])
    dyn = rigid.rigid_dynamics(params.station, params.drivers, params.arrays, theta, nu)
    q_app = jnp.concatenate([st_act.force_s, torque_s, drive.reshape(-1)])  # actuators: jet force on v_s
    rhs = q_app - dyn.q_bias
    free, locked = free_indices(config)
    nu_dot_free = cholesky_solve(dyn.M[np.ix_(free, free)], rhs[free])
    nu_dot = jnp.zeros(rigid.N_RIGID).at[free].set(nu_dot_free)
    # generalised constraint forces on the locked speeds (4.1.3.3): M nu' = rhs + lambda
    lam = jnp.zeros(4)
    if locked.size:
        lam_locked = dyn.M[locked] @ nu_dot - rhs[locked]
        lam = lam.at[locked - 6].set(lam_locked)
    lam = lam.reshape(2, 2)
    constraint_torque = lam  # array-side axis torques [N m] (motor side: divide the roll column by K_G)

    state_dot = State(
        r_i=C_is @ state.v_s,
        q_is=quat_derivative(state.q_is, state.w_s),
        v_s=nu_dot[0:3],
        w_s=nu_dot[3:6],
        theta=th_dot,
        u=nu_dot[6:10].reshape(2, 2),
        acs=acs_dot,
        ocs_err=e_dot,
        ocs_rate=r_dot,
        ocs_torque=t_dot,
        act=actuators.merge_rates(st_act, ad),
    )
    # The translational kinematics: r_i' is the ECI velocity of the reference point relative to the orbiting
    # origin; v_s holds its station components, so r_i' = C_is v_s (the origin moves uniformly in zero G).

    # interaction loads at the array roots: force and moment exerted by the driver on the array, driver axes
    a = params.arrays
    root_force, root_moment = [], []
    for J in range(2):
        b = 3 + J
        acc_s = dyn.J_V[b] @ nu_dot + dyn.a0_s[b]
        alpha_b = dyn.J_Om[b] @ nu_dot + dyn.alpha0_b[b]
        C_Js = rigid.driver_dcm(theta[J], J)
        F = a.mass[J] * (C_Js @ acc_s)
        Om = dyn.Om_b[b]
        Mo = a.inertia[J] @ alpha_b + jnp.cross(Om, a.inertia[J] @ Om) + jnp.cross(a.cg[J], F)
        root_force.append(F)
        root_moment.append(Mo)
    bodies = rigid.body_set(params.station, params.drivers, params.arrays)
    channels = {
        "station_rate": state.w_s,
        "attitude_error": phi_eps,
        "rate_error": rate_err,
        "driver_angle": theta,
        "driver_rate": th_dot,
        "array_error": arr_err,
        "drive_torque": drive,
        "motor_torque": jnp.stack([drive[:, 0] / gear, drive[:, 1]], axis=1),
        "station_side_rate": jnp.stack([th_dot[:, 0] * gear, th_dot[:, 1]], axis=1),
        "control_torque": torque_s,
        "root_force": jnp.stack(root_force),
        "root_moment": jnp.stack(root_moment),
        "constraint_torque": constraint_torque,
        # actuators: + device momentum (CMG rotors and gimbals, wobble wheel), so that the total is conserved
        "angular_momentum": rigid.angular_momentum_i(bodies, dyn, C_is, theta) + C_is @ st_act.momentum_s,
        "energy": rigid.kinetic_energy(dyn, nu),
        **st_act.channels,
        **ad.channels,
    }
    return state_dot, channels


def derivative(t, state: State, params: Params, config: Config, frame=None) -> State:
    """Time derivative of ``state`` (a ``State`` pytree of rates); ``frame`` as in :func:`evaluate`."""
    return evaluate(t, state, params, config, frame)[0]


def diagnostics(t, state: State, params: Params, config: Config) -> dict:
    """Output channels at one instant (see :func:`evaluate`)."""
    return evaluate(t, state, params, config)[1]
