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
from stariss_jax.multibody import mechanics as mb
from stariss_jax.multibody.kinematics import joint_dcms
from stariss_jax.multibody.mechanics import FlexStack, RigidStack, rigid_stack
from stariss_jax.multibody.system import System, phase1_system
from stariss_jax.control.guidance import array_errors, attitude_error, commanded_dcm
from stariss_jax.frames.rotations import dcm_from_quat, quat_derivative
from stariss_jax.fusion import small_dots_fused
from stariss_jax.orbit.circular import circular_orbit_state
from stariss_jax.orbit.constants import DEFAULT_EARTH
from stariss_jax.orbit.rtn import orbit_rtn, rtn_frame
from stariss_jax.orbit.sun import sun_vector_report
from stariss_jax.sim import actuators
from stariss_jax.sim.model import Config, Params, State


def orbit_elements(params: Params):
    """Brouwer mean elements (a [m], e, i, raan, argp, M0 [rad]) (6,) of ``params.orbit`` (M0 = u0 - argp)."""
    return _elements_of(params.orbit)


def _elements_of(o):
    a = DEFAULT_EARTH.radius + o.altitude
    return jnp.stack([a, o.eccentricity, o.inclination, o.raan, o.arg_perigee, o.u0 - o.arg_perigee])


@jax.jit
def _brouwer_frame(elements, t):
    """``(C_io, w_o)`` of :func:`stariss_jax.orbit.orbit_rtn` at one time: jitted so that its (large) jaxpr is
    traced once per program and reused by every caller with the same shapes (vector field, initial state,
    summary) instead of being re-traced at each call site; XLA inlines it, so the compiled code is unchanged."""
    _, _, C_io, w_o, _ = orbit_rtn(elements, t)
    return C_io, w_o


def orbit_frame(t, params: Params, config: Config):
    """RTN frame at time ``t``: ``(C_oi, w_oi_o)`` (ECI -> RTN, and the RTN rate in RTN axes [rad/s]).

    ``config.orbit_model`` = ``"circular"`` (Keplerian, 4.1.1.2; eccentricity and argument of perigee unused) or
    ``"brouwer"`` (Brouwer-Lyddane J2..J5 generator of 4.1.6, :func:`stariss_jax.orbit.orbit_rtn`).
    """
    return orbit_frame_of(t, params.orbit, config.orbit_model)


def orbit_frame_of(t, o, orbit_model: str):
    """:func:`orbit_frame` from the orbit parameters ``o`` (``params.orbit``) and ``config.orbit_model`` alone."""
    if orbit_model == "brouwer":
        C_io, w_o = _brouwer_frame(_elements_of(o), jnp.asarray(t, dtype=float))
        return C_io.T, w_o
    r_i, v_i = circular_orbit_state(t, DEFAULT_EARTH.radius + o.altitude, o.inclination, o.raan, o.u0, DEFAULT_EARTH.mu)
    C_io, w_o, _ = rtn_frame(r_i, v_i)
    return C_io.T, w_o


def array_geometry(theta, system):
    """Sun-facing normals ``Y_AJ`` (n_joints, 3) and the two drive axes of each joint (n_joints, 2, 3), station
    components, for joint angles ``theta`` (n_joints, 2) [rad] (4.1.5.4's array-error inputs)."""
    C = joint_dcms(theta, system)  # station -> driver J
    normals = C[:, 1, :]
    vane = jnp.einsum("jba,jb->ja", C, jnp.asarray(system.mirrors[:, :, 2]))
    roll = jnp.broadcast_to(jnp.array([1.0, 0.0, 0.0]), vane.shape)
    return normals, jnp.stack([roll, vane], axis=1)


def axis_inertia(params: Params, theta, arrays_rigid=None, system=None):
    """Inertia of driver + array about each driver axis through its hinge (2, 2) [kg m^2].

    ``arrays_rigid`` = ``(mass (2,), cg (2, 3), inertia (2, 3, 3))`` of the (undeformed) arrays; ``None`` takes
    them from a rigid ``params.arrays``. Evaluated for all joints at once.
    """
    d = params.drivers
    if arrays_rigid is None:
        a = params.arrays
        arrays_rigid = (a.mass, a.cg, a.inertia)
    a_mass, a_cg, a_inertia = arrays_rigid
    system = phase1_system(((False, False), (False, False)), "rigid") if system is None else system
    C_sJ = jnp.swapaxes(joint_dcms(theta, system), 1, 2)
    _, axes = array_geometry(theta, system)  # (J, 2, 3)
    rho_d = jnp.einsum("jab,jb->ja", C_sJ, d.cg)
    rho_a = jnp.einsum("jab,jb->ja", C_sJ, d.cg + d.root + a_cg)
    I = jnp.einsum("jab,jbc,jdc->jad", C_sJ, d.inertia + a_inertia, C_sJ)
    val = jnp.einsum("jka,jab,jkb->jk", axes, I, axes)
    arm_d = jnp.sum(jnp.cross(axes, rho_d[:, None, :]) ** 2, axis=-1)
    arm_a = jnp.sum(jnp.cross(axes, rho_a[:, None, :]) ** 2, axis=-1)
    return val + d.mass[:, None] * arm_d + a_mass[:, None] * arm_a


class Prepared(eqx.Module):
    """Quantities that depend on ``params`` only, computed once per simulation (outside the time loop).

    Attributes:
        system: the static topology (:class:`~stariss_jax.multibody.system.System`).
        rigid: the rigid-body stack (station, drivers, rigid arrays, fixed appendages) about their roots.
        flex: the flexible-appendage stack (``None`` for rigid arrays).
        integrals: modal integrals of flexible arrays (``None`` for rigid arrays).
        arrays_rigid: ``(mass, cg, inertia)`` of the undeformed arrays (see :func:`axis_inertia`).
        zoh: ``(Ad (2, 6, 2, 2), Bd (2, 6, 2))`` synthetic-mode ZOH coefficients over one step, or ``None``.
    """

    system: System = eqx.field(static=True)
    rigid: RigidStack
    flex: FlexStack | None
    integrals: flexible.ModalIntegrals | None
    arrays_rigid: tuple
    zoh: tuple | None


def system_of(params: Params, config: Config) -> System:
    """The static topology of ``params``/``config``: the report's Phase I layout with the case's fixed
    appendages (``params.fixed``) and array model."""
    n_modes = params.arrays.frequency.shape[-1] if config.array_model != "rigid" else 0
    return phase1_system(config.locks, config.array_model, n_modes, params.fixed.mass.shape[0])


def body_rows(params: Params, system: System, head=None, tail=None) -> RigidStack:
    """The rigid bodies in ``system.rigid_frames`` order, for Phase I and Phase II alike: ``head`` rows, each
    driver (root at its hinge), rigid arrays (root at ``r_J + l_J``), fixed appendages (root at their attachment),
    ``tail`` rows.

    ``head`` / ``tail``: ``(rho (k, 3), mass (k,), cg (k, 3), inertia (k, 3, 3))`` or ``None``. Phase I passes the
    rigid station as ``head`` (:func:`station_rows`: root at the reference point); Phase II passes no ``head``
    (its station is the modal body) and the node inertias as ``tail`` (rigid rows on their node frames,
    :func:`stariss_jax.sim.phase2.prepare`).
    """
    d, fx = params.drivers, params.fixed
    nJ = system.n_joints
    rho, mass, cg, inertia = ([], [], [], []) if head is None else ([x] for x in head)
    rho.append(jnp.zeros((nJ, 3)))
    mass.append(d.mass)
    cg.append(d.cg)
    inertia.append(d.inertia)
    if system.appendage_model == "rigid":
        a = params.arrays
        rho.append(d.cg + d.root)
        mass.append(a.mass)
        cg.append(a.cg)
        inertia.append(a.inertia)
    rho.append(fx.root)
    mass.append(fx.mass)
    cg.append(fx.cg)
    inertia.append(fx.inertia)
    if tail is not None:
        for lst, x in zip((rho, mass, cg, inertia), tail):
            lst.append(x)
    return rigid_stack(jnp.concatenate(rho), jnp.concatenate(mass), jnp.concatenate(cg), jnp.concatenate(inertia))


def station_rows(params: Params):
    """The rigid station as one :func:`body_rows` row: root at the reference point, its mass, CG and inertia."""
    st = params.station
    return jnp.zeros((1, 3)), st.mass[None], st.cg[None], st.inertia[None]


def prepare(params: Params, config: Config) -> Prepared:
    """Precompute the parameter-only quantities of :class:`Prepared` (differentiable in ``params``)."""
    system = system_of(params, config)
    rig = body_rows(params, system, head=station_rows(params))
    if config.array_model == "rigid":
        a = params.arrays
        return Prepared(system=system, rigid=rig, flex=None, integrals=None, arrays_rigid=(a.mass, a.cg, a.inertia),
                        zoh=None)
    arr = params.arrays
    integ = flexible.modal_integrals(arr)
    zoh = None
    if config.array_model == "synthetic":
        zoh = flexible.zoh_coefficients(arr.synthetic_frequency, arr.synthetic_damping, config.dt)
    allocated, syn_rows = synthetic_split(integ, arr.synthetic_allocation)  # allocation: 4.1.4.3, line 1537
    d = params.drivers
    flex = FlexStack(rho=d.cg + d.root, integrals=integ, stiffness_scale=arr.stiffness_scale,
                     synthetic_frequency=arr.synthetic_frequency, synthetic_damping=arr.synthetic_damping,
                     allocated=allocated, syn_rows=syn_rows)
    return Prepared(system=system, rigid=rig, flex=flex, integrals=integ, arrays_rigid=flexible.rigid_equivalent(arr),
                    zoh=zoh)


def station_errors(t, q_is, w_s, params: Params, config: Config, frame=None):
    """Guidance errors of the station frame (4.1.5.3.1, line 1860): ``(C_is, phi_eps, rate_err)``.

    Args: t [s]; q_is (4,) station -> ECI quaternion; w_s (3,) station rate [rad/s], station axes; ``frame`` =
    ``orbit_frame(t, params, config)`` when precomputed, else None.
    Returns: ``C_is`` (3, 3) station -> ECI; ``phi_eps`` (3,) attitude error commanded - actual [rad] and
    ``rate_err`` (3,) station rate minus the commanded frame's rate [rad/s], both station axes.
    """
    C_is = dcm_from_quat(q_is)
    C_si = C_is.T
    C_oi, w_oi_o = orbit_frame(t, params, config) if frame is None else frame
    g = params.guidance
    phi_eps = attitude_error(C_si, commanded_dcm(g.alpha_c, g.beta_c, g.gamma_c, C_oi))
    return C_is, phi_eps, w_s - C_si @ (C_oi.T @ w_oi_o)


def evaluate(t, state: State, params: Params, config: Config, frame=None, prep: Prepared | None = None):
    """Evaluate the model at one instant. Returns ``(state_dot, channels)``.

    ``frame`` = ``orbit_frame(t, params, config)`` when the caller has precomputed it (RK4 grid), else None;
    ``prep`` = ``prepare(params, config)`` when precomputed (once per simulation), else None.
    """
    if prep is None:
        prep = prepare(params, config)
    C_is, phi_eps, rate_err = station_errors(t, state.q_is, state.w_s, params, config, frame)
    C_si = C_is.T

    theta = state.theta
    gear = params.drivers.gear_ratio
    th_dot = rigid.theta_rates(state.u)
    sun_s = C_si @ sun_vector_report(params.sun.gamma, params.sun.delta)
    normals, axes = array_geometry(theta, prep.system)
    arr_err = array_errors(sun_s, normals, axes)
    # every selected actuator (config.controller, cmg_desat, wobble_damper, ocs): stariss_jax/sim/actuators/
    inputs = actuators.Inputs(t, state.w_s, phi_eps, rate_err, params.station.inertia, arr_err, th_dot,
                              lambda: axis_inertia(params, theta, prep.arrays_rigid, prep.system))
    act = actuators.actuation(state.act, inputs, params, config)
    torque_s, drive = act.torque_s, act.joint_torque

    drive = jnp.where(jnp.asarray(np.array(config.locks, dtype=bool)), 0.0, drive)  # a locked axis carries its lock
    nu = jnp.concatenate([state.v_s, state.w_s, state.u.reshape(-1)])
    q_app = jnp.concatenate([act.force_s, torque_s, drive.reshape(-1)])  # actuators: jet force on v_s
    mech = mechanics(state, params, config, prep, nu, q_app)

    state_dot = State(
        r_i=C_is @ state.v_s,
        q_is=quat_derivative(state.q_is, state.w_s),
        v_s=mech["nu_dot"][0:3],
        w_s=mech["nu_dot"][3:6],
        theta=th_dot,
        u=mech["nu_dot"][6:10].reshape(2, 2),
        eta=state.eta_dot,
        eta_dot=mech["eta_ddot"],
        syn=mech["syn_rate"],
        syn_dot=mech["syn_ddot"],
        act=act.act_dot,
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
        "angular_momentum": C_is @ (mech["momentum_s"] + act.momentum_s),
        "energy": mech["energy"],
        **act.channels,
    }
    if config.array_model != "rigid":
        channels["modal_coordinate"] = state.eta
        channels["base_acceleration"] = mech["base_acceleration"]
    if "fixed_root_force" in mech:
        channels["fixed_root_force"] = mech["fixed_root_force"]
        channels["fixed_root_moment"] = mech["fixed_root_moment"]
    return state_dot, channels


def generalised_mass(state: State, params: Params, config: Config, prep: Prepared | None = None):
    """Generalised mass matrix and speeds ``(M, speeds)`` of the mechanical system at ``state``.

    Rigid arrays: the 10 x 10 rigid-core matrix and ``(v_s, w_s, u)``. Hybrid flexible arrays: the full
    ``(10 + 2N)`` matrix ``[[M_rr, M_re], [M_re^T, M_ee]]`` and the speeds with ``eta'`` appended. Synthetic: the
    core (station + drivers) and the modal masses, uncoupled (the arrays act through forces). ``M speeds`` are
    the generalised momenta (used by momentum-conserving impulsive updates, :mod:`stariss_jax.sim.discrete`).
    """
    prep = prepare(params, config) if prep is None else prep
    nu = jnp.concatenate([state.v_s, state.w_s, state.u.reshape(-1)])
    M = mb.generalised_mass(prep.system, params.drivers.hinge, prep.rigid, prep.flex, state.theta, state.eta)
    if config.array_model == "rigid":
        return M, nu
    return M, jnp.concatenate([nu, state.eta_dot.reshape(-1)])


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


def mechanics(state: State, params: Params, config: Config, prep: Prepared, nu, q_app) -> dict:
    """Accelerations, root loads, momentum and energy of the mechanical system for the configured array model
    (the multibody core, :func:`stariss_jax.multibody.mechanics.mechanics`, on the Phase I topology).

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
        [m/s^2, rad/s^2]; fixed appendages add ``fixed_root_force``/``fixed_root_moment`` (n_fixed, 3): the
        loads exerted by the station on each at its attachment point, station axes.
    """
    system = prep.system
    out = mb.mechanics(system, params.drivers.hinge, prep.rigid, prep.flex, state.theta, nu, state.eta,
                       state.eta_dot, state.syn, state.syn_dot, q_app,
                       synthetic_continuous=config.synthetic_integration == "continuous")
    loads = out.pop("loads")
    rigid_loads = out.pop("rigid_loads")
    out["root_force"], out["root_moment"] = loads[:, :3], loads[:, 3:]
    if config.array_model == "rigid":
        empty = jnp.zeros((2, 0))
        out.update(eta_ddot=empty, syn_rate=empty, syn_ddot=empty)
    fixed = [i for i, k in enumerate(system.rigid_kinds) if k == "fixed"]
    if fixed:
        out["fixed_root_force"], out["fixed_root_moment"] = rigid_loads[fixed, :3], rigid_loads[fixed, 3:]
    return out


def derivative(t, state: State, params: Params, config: Config, frame=None, prep=None) -> State:
    """Time derivative of ``state`` (a ``State`` pytree of rates); ``frame``, ``prep`` as in :func:`evaluate`.

    Traced with its small matrix products rewritten as fusible multiply-sums (:mod:`stariss_jax.fusion`: about 25
    fewer CPU kernels per evaluation, same values to round-off)."""
    if prep is None:
        prep = prepare(params, config)

    def field(t_, state_, frame_, params_, prep_):
        return evaluate(t_, state_, params_, config, frame_, prep_)[0]

    return small_dots_fused(field)(t, state, frame, params, prep)


def diagnostics(t, state: State, params: Params, config: Config, prep=None, frame=None) -> dict:
    """Output channels at one instant (see :func:`evaluate`; ``frame`` = ``orbit_frame(t, params, config)`` when
    the caller has it, else None)."""
    return evaluate(t, state, params, config, frame, prep)[1]
