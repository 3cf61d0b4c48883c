"""The vector field of the Phase I system (rigid station, two 2-DOF drivers, rigid or flexible arrays) and its outputs.

``derivative(t, state, params, config)`` is the pure function that every integrator calls;
``diagnostics(t, state, params, config)`` evaluates the same model and returns the output channels (loads,
constraint torques, errors, energy, momentum) at one instant. Both share :func:`evaluate`.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.bodies import flexible, rigid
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


def axis_inertia(params: Params, theta, arrays_rigid=None):
    """Inertia of driver + array about each driver axis through its hinge (2, 2) [kg m^2].

    ``arrays_rigid`` = ``(mass (2,), cg (2, 3), inertia (2, 3, 3))`` of the (undeformed) arrays; ``None`` takes
    them from a rigid ``params.arrays``.
    """
    d = params.drivers
    if arrays_rigid is None:
        a = params.arrays
        arrays_rigid = (a.mass, a.cg, a.inertia)
    a_mass, a_cg, a_inertia = arrays_rigid
    out = []
    for J in range(2):
        C_sJ = rigid.driver_dcm(theta[J], J).T
        axes = rigid.driver_axes_s(theta[J], J)
        rho_d = C_sJ @ d.cg[J]
        rho_a = C_sJ @ (d.cg[J] + d.root[J] + a_cg[J])
        I_d = C_sJ @ d.inertia[J] @ C_sJ.T
        I_a = C_sJ @ a_inertia[J] @ C_sJ.T
        row = []
        for k in range(2):
            ax = axes[k]
            val = ax @ (I_d + I_a) @ ax
            val = val + d.mass[J] * jnp.sum(jnp.cross(ax, rho_d) ** 2) + a_mass[J] * jnp.sum(jnp.cross(ax, rho_a) ** 2)
            row.append(val)
        out.append(jnp.stack(row))
    return jnp.stack(out)


class Prepared(eqx.Module):
    """Quantities that depend on ``params`` only, computed once per simulation (outside the time loop).

    Attributes:
        integrals: modal integrals of flexible arrays (``None`` for rigid arrays).
        arrays_rigid: ``(mass, cg, inertia)`` of the undeformed arrays (see :func:`axis_inertia`).
        zoh: ``(Ad (2, 6, 2, 2), Bd (2, 6, 2))`` synthetic-mode ZOH coefficients over one step, or ``None``.
    """

    integrals: flexible.ModalIntegrals | None
    arrays_rigid: tuple
    zoh: tuple | None


def prepare(params: Params, config: Config) -> Prepared:
    """Precompute the parameter-only quantities of :class:`Prepared` (differentiable in ``params``)."""
    if config.array_model == "rigid":
        a = params.arrays
        return Prepared(integrals=None, arrays_rigid=(a.mass, a.cg, a.inertia), zoh=None)
    integ = flexible.modal_integrals(params.arrays)
    zoh = None
    if config.array_model == "synthetic":
        zoh = flexible.zoh_coefficients(params.arrays.synthetic_frequency, params.arrays.synthetic_damping, config.dt)
    return Prepared(integrals=integ, arrays_rigid=flexible.rigid_equivalent(params.arrays), zoh=zoh)


def _ghost_arrays() -> rigid.RigidArrayParams:
    """Massless rigid arrays with their CG at the root: the rigid core then yields the root-point kinematics."""
    return rigid.RigidArrayParams(mass=jnp.zeros(2), inertia=jnp.zeros((2, 3, 3)), cg=jnp.zeros((2, 3)))


def free_indices(config: Config) -> tuple[np.ndarray, np.ndarray]:
    """Static indices of free and locked generalised speeds of the rigid core (10 speeds)."""
    locked = np.array([6 + k for k, flag in enumerate(config.locked_flat) if flag], dtype=int)
    free = np.array([i for i in range(rigid.N_RIGID) if i not in set(locked.tolist())], dtype=int)
    return free, locked


def evaluate(t, state: State, params: Params, config: Config, frame=None, prep: Prepared | None = None):
    """Evaluate the model at one instant. Returns ``(state_dot, channels)``.

    ``frame`` = ``orbit_frame(t, params, config)`` when the caller has precomputed it (RK4 grid), else None;
    ``prep`` = ``prepare(params, config)`` when precomputed (once per simulation), else None.
    """
    if prep is None:
        prep = prepare(params, config)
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
    ad = actuators.array_drive(
        t, state, params, config, arr_err, th_dot, lambda: axis_inertia(params, theta, prep.arrays_rigid)
    )
    e_dot, r_dot, t_dot, drive = ad.ocs_err_dot, ad.ocs_rate_dot, ad.ocs_torque_dot, ad.drive

    drive = jnp.where(jnp.asarray(np.array(config.locks, dtype=bool)), 0.0, drive)  # a locked axis carries its lock
    nu = jnp.concatenate([state.v_s, state.w_s, state.u.reshape(-1)])
    q_app = jnp.concatenate([st_act.force_s, torque_s, drive.reshape(-1)])  # actuators: jet force on v_s
    mech = mechanics(state, params, config, prep, nu, q_app)

    state_dot = State(
        r_i=C_is @ state.v_s,
        q_is=quat_derivative(state.q_is, state.w_s),
        v_s=mech["nu_dot"][0:3],
        w_s=mech["nu_dot"][3:6],
        theta=th_dot,
        u=mech["nu_dot"][6:10].reshape(2, 2),
        acs=acs_dot,
        ocs_err=e_dot,
        ocs_rate=r_dot,
        ocs_torque=t_dot,
        eta=state.eta_dot,
        eta_dot=mech["eta_ddot"],
        syn=mech["syn_rate"],
        syn_dot=mech["syn_ddot"],
        act=actuators.merge_rates(st_act, ad),
    )
    # The translational kinematics: r_i' is the ECI velocity of the reference point relative to the orbiting
    # origin; v_s holds its station components, so r_i' = C_is v_s (the origin moves uniformly in zero G).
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
        "root_force": mech["root_force"],
        "root_moment": mech["root_moment"],
        "constraint_torque": mech["constraint_torque"],
        # actuators: + device momentum (CMG rotors and gimbals, wobble wheel), so that the total is conserved
        "angular_momentum": C_is @ (mech["momentum_s"] + st_act.momentum_s),
        "energy": mech["energy"],
        **st_act.channels,
        **ad.channels,
    }
    if config.array_model != "rigid":
        channels["modal_coordinate"] = state.eta
        channels["base_acceleration"] = mech["base_acceleration"]
    return state_dot, channels


def _solve_locked(M, rhs, config: Config):
    """Solve ``M nu' = rhs + lambda`` with the locked rigid speeds held at zero acceleration.

    Returns ``(nu_dot, lambda (2, 2))``: generalised accelerations (all speeds) and the constraint torques on the
    four driver axes (array side; zero where an axis is free), 4.1.3.3.
    """
    n = M.shape[0]
    free_r, locked = free_indices(config)
    free = np.concatenate([free_r, np.arange(rigid.N_RIGID, n)])
    nu_dot_free = cholesky_solve(M[np.ix_(free, free)], rhs[free])
    nu_dot = jnp.zeros(n).at[free].set(nu_dot_free)
    lam = jnp.zeros(4)
    if locked.size:
        lam = lam.at[locked - 6].set(M[locked] @ nu_dot - rhs[locked])
    return nu_dot, lam.reshape(2, 2)


def _flex_core_mass(dyn: rigid.RigidDynamics, maps, terms, integ, arr, config: Config):
    """Rigid-speed mass matrix with the flexible arrays' contribution, and the rigid-modal coupling blocks.

    Hybrid: ``M_rr = M_core + sum_J T_J^T I6_J(eta) T_J`` and ``M_re,J = T_J^T [P; H(eta)]`` (2, 10, N).
    Synthetic: ``M_rr = M_core + sum_J T_J^T (f R_J) T_J`` (the allocated residual inertia) and no coupling
    block (``None``): the arrays act on the drivers through forces.
    """
    M = dyn.M
    if config.array_model == "hybrid":
        blocks = []
        for (T, _, _), tm in zip(maps, terms):
            M = M + T.T @ tm.inertia6 @ T
            blocks.append(T.T @ tm.coupling)
        return M, jnp.stack(blocks)
    alloc, _ = synthetic_split(integ, arr.synthetic_allocation)
    for J, (T, _, _) in enumerate(maps):
        M = M + T.T @ alloc[J] @ T
    return M, None


def generalised_mass(state: State, params: Params, config: Config, prep: Prepared | None = None):
    """Generalised mass matrix and speeds ``(M, speeds)`` of the mechanical system at ``state``.

    Rigid arrays: the 10 x 10 rigid-core matrix and ``(v_s, w_s, u)``. Hybrid flexible arrays: the full
    ``(10 + 2N)`` matrix ``[[M_rr, M_re], [M_re^T, M_ee]]`` and the speeds with ``eta'`` appended. Synthetic: the
    core (station + drivers) and the modal masses, uncoupled (the arrays act through forces). ``M speeds`` are
    the generalised momenta (used by momentum-conserving impulsive updates, :mod:`stariss_jax.sim.discrete`).
    """
    prep = prepare(params, config) if prep is None else prep
    nu = jnp.concatenate([state.v_s, state.w_s, state.u.reshape(-1)])
    if config.array_model == "rigid":
        return rigid.rigid_dynamics(params.station, params.drivers, params.arrays, state.theta, nu).M, nu
    integ = prep.integrals
    dyn = rigid.rigid_dynamics(params.station, params.drivers, _ghost_arrays(), state.theta, nu)
    maps = [_base_maps(dyn, state.theta, J) for J in range(2)]
    terms = [
        flexible.appendage_terms(integ, J, state.eta[J], state.eta_dot[J], dyn.Om_b[3 + J], params.arrays.stiffness_scale)
        for J in range(2)
    ]
    M, Mre = _flex_core_mass(dyn, maps, terms, integ, params.arrays, config)
    N = state.eta.shape[1]
    Mre = jnp.zeros((rigid.N_RIGID, 2 * N)) if Mre is None else jnp.concatenate(list(Mre), axis=1)
    Mee = jax.scipy.linalg.block_diag(integ.modal_mass[0], integ.modal_mass[1])
    return jnp.block([[M, Mre], [Mre.T, Mee]]), jnp.concatenate([nu, state.eta_dot.reshape(-1)])


def synthetic_split(integ: flexible.ModalIntegrals, allocation):
    """Split each array's residual rigid inertia ``R = Delta_ideal^T Delta_ideal - Delta'^T Delta'`` (6, 6) into
    the part ``allocation R`` carried rigidly by the driver and the part ``(1 - allocation) R`` completed by the
    synthetic modes, whose rows are then ``sqrt(1 - allocation) Delta''``.

    The report advises this allocation (4.1.4.3, line 1537: "the allocation of some of the mass and inertia to the
    rigid body driver is advisable"): with light drivers the synthetic modes (and the cantilever modes, which also
    act on the driver through forces only) otherwise couple at ``sigma sqrt(1 + I_array / I_driver)``.
    Returns ``(allocated (2, 6, 6), synthetic rows (2, 6, 6))``.
    """
    full = integ.synthetic
    allocated = allocation * jnp.einsum("jki,jkl->jil", full, full)
    return allocated, jnp.sqrt(1.0 - allocation) * full


def _solve_hybrid(M_rr, M_re, Mee_inv, rhs_r, rhs_e, config: Config):
    """Solve the hybrid-coordinate system ``[[M_rr, M_re], [M_re^T, M_ee]] (nu', eta'') = (rhs_r, rhs_e) + lambda``.

    The modal block is block diagonal and constant (``Mee_inv`` (2, N, N) precomputed), so the solve eliminates
    the modal accelerations (Schur complement on the free rigid speeds: one 10x10 Cholesky instead of a
    (10 + 2N)-square one): ``(M_rr - sum_J M_re,J Mee_J^-1 M_re,J^T) nu' = rhs_r - sum_J M_re,J Mee_J^-1 rhs_e,J``
    and ``eta''_J = Mee_J^-1 (rhs_e,J - M_re,J^T nu')``. Locked rigid speeds (4.1.3.3) are held at zero
    acceleration; ``lambda`` (2, 2) are their constraint torques.

    Args: M_rr (10, 10); M_re (2, 10, N); rhs_r (10,); rhs_e (2, N).
    Returns: ``(nu_dot (10,), eta_ddot (2, N), lambda (2, 2))``.
    """
    G = jnp.einsum("jrn,jnm->jrm", M_re, Mee_inv)  # M_re Mee^-1  (2, 10, N)
    S = M_rr - jnp.einsum("jrn,jsn->rs", G, M_re)
    b = rhs_r - jnp.einsum("jrn,jn->r", G, rhs_e)
    nu_dot, lam = _solve_locked(S, b, config)
    # constraint torques come from the full (unreduced) equations of the locked rows
    eta_ddot = jnp.einsum("jnm,jm->jn", Mee_inv, rhs_e - jnp.einsum("jrn,r->jn", M_re, nu_dot))
    free_r, locked = free_indices(config)
    if locked.size:
        full = M_rr @ nu_dot + jnp.einsum("jrn,jn->r", M_re, eta_ddot) - rhs_r
        lam = jnp.zeros(4).at[locked - 6].set(full[locked]).reshape(2, 2)
    return nu_dot, eta_ddot, lam


def _base_maps(dyn: rigid.RigidDynamics, theta, J: int):
    """Driver-frame base map of array ``J``: ``T`` (6, 10) with ``(a_root, alpha) = T nu' + a_b0``, and ``a_b0`` (6,).

    Body ``3 + J`` of the rigid core is the array root point (massless ghost array), so its CG Jacobian is the
    root's; the angular rows are the driver's (driver components).
    """
    b = 3 + J
    C_Js = rigid.driver_dcm(theta[J], J)
    T = jnp.concatenate([C_Js @ dyn.J_V[b], dyn.J_Om[b]], axis=0)
    a_b0 = jnp.concatenate([C_Js @ dyn.a0_s[b], dyn.alpha0_b[b]])
    return T, a_b0, C_Js


def mechanics(state: State, params: Params, config: Config, prep: Prepared, nu, q_app) -> dict:
    """Accelerations, root loads, momentum and energy of the mechanical system for the configured array model.

    Args:
        state: the state (attitude, driver angles, modal coordinates and all rates).
        prep: :func:`prepare` of ``params``.
        nu: rigid generalised speeds (10,) (``(v_s, w_s, u)``, see :mod:`stariss_jax.bodies.rigid`).
        q_app: applied generalised forces on the rigid speeds (10,): force on the station reference point and
            torque on the station [N, N m] (station axes), then the four driver-axis torques [N m] (array side).

    Returns:
        dict with ``nu_dot`` (10,), ``eta_ddot`` (2, N), ``syn_rate``/``syn_ddot`` (2, 6 or 0), ``root_force`` and
        ``root_moment`` (2, 3) (exerted by the driver on the array at its root, driver axes, moment about the
        root) [N, N m], ``constraint_torque`` (2, 2) [N m], ``momentum_s`` (3,) (about the system mass centre,
        station axes) [N m s] and ``energy`` (kinetic + strain) [J]; flexible arrays add ``base_acceleration``
        (2, 6): inertial acceleration of each root and angular acceleration of its driver, driver axes
        [m/s^2, rad/s^2].
    """
    theta = state.theta
    if config.array_model == "rigid":
        dyn = rigid.rigid_dynamics(params.station, params.drivers, params.arrays, theta, nu)
        rhs = q_app - dyn.q_bias
        nu_dot, lam = _solve_locked(dyn.M, rhs, config)
        a = params.arrays
        root_force, root_moment = [], []
        for J in range(2):
            b = 3 + J
            acc_s = dyn.J_V[b] @ nu_dot + dyn.a0_s[b]
            alpha_b = dyn.J_Om[b] @ nu_dot + dyn.alpha0_b[b]
            F = a.mass[J] * (rigid.driver_dcm(theta[J], J) @ acc_s)
            Om = dyn.Om_b[b]
            Mo = a.inertia[J] @ alpha_b + jnp.cross(Om, a.inertia[J] @ Om) + jnp.cross(a.cg[J], F)
            root_force.append(F)
            root_moment.append(Mo)
        bodies = rigid.body_set(params.station, params.drivers, params.arrays)
        H_s = rigid.angular_momentum_s(bodies, dyn, theta)
        empty = jnp.zeros((2, 0))
        return dict(
            nu_dot=nu_dot, eta_ddot=empty, syn_rate=empty, syn_ddot=empty, root_force=jnp.stack(root_force),
            root_moment=jnp.stack(root_moment), constraint_torque=lam, momentum_s=H_s,
            energy=rigid.kinetic_energy(dyn, nu),
        )

    integ = prep.integrals
    arr = params.arrays
    s = arr.stiffness_scale
    dyn = rigid.rigid_dynamics(params.station, params.drivers, _ghost_arrays(), theta, nu)
    maps = [_base_maps(dyn, theta, J) for J in range(2)]
    terms = [
        flexible.appendage_terms(integ, J, state.eta[J], state.eta_dot[J], dyn.Om_b[3 + J], s) for J in range(2)
    ]
    N = state.eta.shape[1]
    bodies = rigid.body_set(params.station, params.drivers, _ghost_arrays())
    H_s = rigid.angular_momentum_s(bodies, dyn, theta)  # station + drivers, about their own mass centre
    M, Mre = _flex_core_mass(dyn, maps, terms, integ, arr, config)  # Mre (2, 10, N) for hybrid
    if config.array_model == "hybrid":
        rhs_r = q_app - dyn.q_bias
        rhs_e = []
        for (T, a_b0, _), tm in zip(maps, terms):
            rhs_r = rhs_r - T.T @ (tm.inertia6 @ a_b0 + tm.bias6)
            rhs_e.append(-(tm.coupling.T @ a_b0 + tm.bias_modal + tm.elastic))
        nu_dot, eta_ddot, lam = _solve_hybrid(M, Mre, integ.modal_mass_inv, rhs_r, jnp.stack(rhs_e), config)
        loads, base = [], []
        for J in range(2):
            T, a_b0, _ = maps[J]
            tm = terms[J]
            a_b = T @ nu_dot + a_b0
            base.append(a_b)
            loads.append(tm.inertia6 @ a_b + tm.coupling @ eta_ddot[J] + tm.bias6)
        loads = jnp.stack(loads)
        syn_rate = syn_ddot = jnp.zeros((2, 0))
        energy = (
            0.5 * nu @ M @ nu
            + jnp.einsum("r,jri,ji->", nu, Mre, state.eta_dot)
            + 0.5 * jnp.einsum("ji,jik,jk->", state.eta_dot, integ.modal_mass, state.eta_dot)
            + flexible.elastic_energy(integ, state.eta, s)
        )
    else:  # synthetic modes (4.1.4.2): the arrays act on the drivers through their modal forces only
        syn_elastic = arr.synthetic_frequency**2 * state.syn + 2.0 * arr.synthetic_damping * arr.synthetic_frequency * state.syn_dot
        alloc, syn_rows = synthetic_split(integ, arr.synthetic_allocation)  # allocation: 4.1.4.3, line 1537
        rhs_r = q_app - dyn.q_bias
        on_driver = []
        for J in range(2):
            T, a_b0, _ = maps[J]
            f = integ.delta[J].T @ terms[J].elastic + syn_rows[J].T @ syn_elastic[J]
            rhs_r = rhs_r + T.T @ (f - alloc[J] @ a_b0)
            on_driver.append(f)
        nu_dot, lam = _solve_locked(M, rhs_r, config)
        eta_dd, syn_dd, base, loads = [], [], [], []
        for J in range(2):
            T, a_b0, _ = maps[J]
            tm = terms[J]
            a_b = T @ nu_dot + a_b0
            base.append(a_b)
            loads.append(alloc[J] @ a_b - on_driver[J])  # by the driver on the array (allocated part included)
            eta_dd.append(integ.modal_mass_inv[J] @ -(tm.coupling.T @ a_b + tm.bias_modal + tm.elastic))
            syn_dd.append(-(syn_rows[J] @ a_b) - syn_elastic[J])
        loads = jnp.stack(loads)
        eta_ddot = jnp.stack(eta_dd)
        if config.synthetic_integration == "continuous":
            syn_rate, syn_ddot = state.syn_dot, jnp.stack(syn_dd)
        else:  # advanced by the discrete update once per step (stariss_jax.sim.discrete)
            syn_rate = syn_ddot = jnp.zeros_like(state.syn)
        energy = (
            0.5 * nu @ M @ nu
            + 0.5 * jnp.einsum("ji,jik,jk->", state.eta_dot, integ.modal_mass, state.eta_dot)
            + flexible.elastic_energy(integ, state.eta, s)
            + 0.5 * jnp.sum(state.syn_dot**2 + arr.synthetic_frequency**2 * state.syn**2)
        )
    # angular momentum of the whole system about its mass centre, station components
    m_core = jnp.sum(bodies.mass)
    p_core = jnp.einsum("b,bi->i", bodies.mass, dyn.p_s) / m_core
    v_core = jnp.einsum("b,bi->i", bodies.mass, dyn.V_s) / m_core
    masses, pos, vel = [m_core], [p_core], [v_core]
    spins = []
    for J in range(2):
        _, _, C_Js = maps[J]
        C_sJ = C_Js.T
        tm = terms[J]
        m = integ.mass[J]
        V_root = C_Js @ dyn.V_s[3 + J]
        Om = dyn.Om_b[3 + J]
        L = m * V_root + jnp.cross(Om, tm.first) + integ.first[J][:, 1:] @ state.eta_dot[J]
        H_root = jnp.cross(tm.first, V_root) + tm.inertia @ Om + tm.modal_momentum
        c = tm.first / m
        masses.append(m)
        pos.append(dyn.p_s[3 + J] + C_sJ @ c)
        vel.append(C_sJ @ (L / m))
        spins.append(C_sJ @ (H_root - jnp.cross(c, L)))
    masses = jnp.stack(masses)
    pos, vel = jnp.stack(pos), jnp.stack(vel)
    p_cm = jnp.einsum("b,bi->i", masses, pos) / jnp.sum(masses)
    v_cm = jnp.einsum("b,bi->i", masses, vel) / jnp.sum(masses)
    H_s = H_s + jnp.sum(masses[:, None] * jnp.cross(pos - p_cm[None, :], vel - v_cm[None, :]), axis=0) + spins[0] + spins[1]
    return dict(
        nu_dot=nu_dot, eta_ddot=eta_ddot, syn_rate=syn_rate, syn_ddot=syn_ddot, root_force=loads[:, :3],
        root_moment=loads[:, 3:], constraint_torque=lam, momentum_s=H_s, energy=energy,
        base_acceleration=jnp.stack(base),
    )


def derivative(t, state: State, params: Params, config: Config, frame=None, prep=None) -> State:
    """Time derivative of ``state`` (a ``State`` pytree of rates); ``frame``, ``prep`` as in :func:`evaluate`."""
    return evaluate(t, state, params, config, frame, prep)[0]


def diagnostics(t, state: State, params: Params, config: Config, prep=None) -> dict:
    """Output channels at one instant (see :func:`evaluate`)."""
    return evaluate(t, state, params, config, None, prep)[1]
