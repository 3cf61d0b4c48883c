"""Rigid station plus two 2-DOF array drivers and the rigid arrays they carry (report 4.1.3).

Formulation (ours, not the report's matrix form; the NumPy reference in :mod:`stariss_jax.reference.phase1`
uses the report's A1..A16 form, which makes the comparison a test):

* Generalised speeds ``nu = (v_s, w_s, u_1, u_2)`` (10,): inertial velocity of the station reference point
  and station angular velocity, both in station components [m/s, rad/s]; for each driver ``J`` the
  array-side axis rates ``u_J = (phi_J', psi_J')``. The roll-parallel gear is the report's ideal (massless)
  transformer referred to the station side (4.1.3.2): the report's speed ``w_hat_J1 = K_G phi_J'`` and
  motor-side torque ``T / K_G`` are outputs; a massless ideal gear changes no dynamics, and using the
  array-side rate keeps the mass matrix free of the ``1/K_G^2`` scaling (condition number ~K_G^2 = 4.6e7 for
  K_G = 6800) that the report's form carries.
* Each body's CG velocity (station components) and angular velocity (own-frame components) are linear in
  ``nu``; Kane's equations give ``M(theta) nu' = Q_applied - Q_bias(theta, nu)`` with
  ``M = sum m J_v^T J_v + J_w^T I J_w``. The partial velocities and velocity-product terms are written out
  (:func:`rigid_dynamics`); :func:`rigid_dynamics_autodiff` obtains them by ``jax.jacfwd`` / ``jax.jvp`` of the
  body kinematics instead, and a test holds the two equal to round-off.
* Driver frames (4.1.1.5): ``C_Js = D_J R3(psi_J) R1(phi_J)`` maps station to driver components, with
  ``D_1 = I`` and ``D_2 = diag(-1, 1, -1)`` (driver 2 mirrors driver 1). The roll-parallel axis is ``+X_s``
  for both drivers; the vane rotation is about ``D_J e_z`` in driver components, i.e. about ``+Z_A1`` for
  driver 1 and ``-Z_A2`` (the same station direction at equal angles) for driver 2, so equal angles give
  parallel sun-facing normals ``Y_A1 = Y_A2``. The third axis (normal to both) is always constrained: the
  drivers simply have no generalised coordinate about it.
* Bodies, in order: station, driver 1, driver 2, array 1, array 2. A rigid array is fixed to its driver at the
  root point ``l_J`` (from the driver CG, driver frame, report's ``l_J`` of 4.1.3.2); flexible arrays
  (:mod:`stariss_jax.bodies`, issue 3) add their own generalised coordinates after ``nu``.

Gravity and gravity gradient are not modelled (the report's zero-G formulation): the station's orbital motion
enters only through guidance.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.frames.rotations import rot1, rot3, skew
from stariss_jax.params_spec import param

#: Mirror matrices D_J of the report (4.1.1.5, line 617): driver 2 = diag(-1, 1, -1) driver 1.
MIRROR = np.stack([np.eye(3), np.diag([-1.0, 1.0, -1.0])])
N_RIGID = 10  # generalised speeds of the rigid core


class StationParams(eqx.Module):
    """Rigid station (body 0).

    Attributes:
        mass: station mass [kg], shape ().
        inertia: inertia about the station CG, station frame [kg m^2], (3, 3).
        cg: station CG from the station reference point, station frame [m], (3,).
    """

    mass: jax.Array = param("kg", (), "station mass", positive=True)
    inertia: jax.Array = param("kg*m^2", (3, 3), "station inertia about its CG, station frame", inertia=True)
    cg: jax.Array = param("m", (3,), "station CG from the station reference point, station frame")


class DriverParams(eqx.Module):
    """The two rigid array drivers (stacked along a leading axis of length 2).

    Attributes:
        mass: driver masses [kg], (2,).
        inertia: inertia about each driver CG, driver frame [kg m^2], (2, 3, 3).
        hinge: hinge point from the station reference point, station frame [m] (report's h_J), (2, 3).
        cg: driver CG from its hinge point, driver frame [m] (report's r_J), (2, 3).
        root: array root (appendage connection) from the driver CG, driver frame [m] (report's l_J), (2, 3).
        gear_ratio: roll-parallel gear ratio K_G [-] (station-side rate / array-side rate), (2,).
    """

    mass: jax.Array = param("kg", (2,), "driver masses", positive=True)
    inertia: jax.Array = param("kg*m^2", (2, 3, 3), "driver inertias about their CGs, driver frames", inertia=True)
    hinge: jax.Array = param("m", (2, 3), "hinge points h_J from the station reference point, station frame")
    cg: jax.Array = param("m", (2, 3), "driver CGs r_J from their hinge points, driver frames")
    root: jax.Array = param("m", (2, 3), "array roots l_J from the driver CGs, driver frames")
    gear_ratio: jax.Array = param("1", (2,), "roll-parallel gear ratios K_G (station-side / array-side rate)",
                                  positive=True)


class RigidArrayParams(eqx.Module):
    """Rigid solar arrays fixed to the drivers (issue 2; the flexible model replaces them).

    Attributes:
        mass: array masses [kg], (2,).
        inertia: inertia about each array CG, driver frame [kg m^2], (2, 3, 3).
        cg: array CG from its root point, driver frame [m], (2, 3).
    """

    mass: jax.Array = param("kg", (2,), "rigid array masses", positive=True)
    inertia: jax.Array = param("kg*m^2", (2, 3, 3), "rigid array inertias about their CGs, driver frames",
                               inertia=True)
    cg: jax.Array = param("m", (2, 3), "rigid array CGs from their root points, driver frames")


def driver_dcm(theta_J, J: int):
    """``C_Js`` (station -> driver J components) for driver angles ``theta_J = (phi_J, psi_J)`` [rad]."""
    return jnp.asarray(MIRROR[J]) @ rot3(theta_J[1]) @ rot1(theta_J[0])


def driver_axes_s(theta_J, J: int):
    """Unit axes of driver J's two rotations in station components, (2, 3): roll-parallel, vane."""
    C_sJ = driver_dcm(theta_J, J).T
    vane = C_sJ @ (jnp.asarray(MIRROR[J]) @ jnp.array([0.0, 0.0, 1.0]))
    return jnp.stack([jnp.array([1.0, 0.0, 0.0]), vane])


def theta_rates(u):
    """Driver angle rates ``theta'`` (2, 2) [rad/s] from the generalised driver speeds ``u`` (2, 2)."""
    return u


def split_speeds(nu):
    """Split the rigid generalised speeds (10,) into ``(v_s, w_s, u)`` with ``u`` of shape (2, 2)."""
    return nu[0:3], nu[3:6], nu[6:10].reshape(2, 2)


class BodySet(eqx.Module):
    """Mass properties of the five rigid bodies, in the order station, driver 1, driver 2, array 1, array 2.

    Attributes:
        mass: (5,) [kg]; inertia: (5, 3, 3) about each CG in the body's own frame [kg m^2].
    """

    mass: jax.Array
    inertia: jax.Array


def body_set(station: StationParams, drivers: DriverParams, arrays: RigidArrayParams) -> BodySet:
    mass = jnp.concatenate([station.mass[None], drivers.mass, arrays.mass])
    inertia = jnp.concatenate([station.inertia[None], drivers.inertia, arrays.inertia])
    return BodySet(mass=mass, inertia=inertia)


def body_kinematics(station: StationParams, drivers: DriverParams, arrays: RigidArrayParams, theta, nu):
    """CG positions, CG velocities and angular velocities of the five bodies.

    Args:
        theta: driver angles (2, 2) [rad], ``theta[J] = (phi_J, psi_J)``.
        nu: generalised speeds (10,) (see module docstring).

    Returns:
        ``(p_s, V_s, Om_b)``: CG positions from the reference point (5, 3) [m] and CG inertial velocities (5, 3)
        [m/s], both in station components; angular velocities (5, 3) [rad/s] in each body's own frame (station
        frame for the station, driver frame for drivers and arrays).
    """
    v, w, u = split_speeds(nu)
    th_dot = theta_rates(u)
    p_list, V_list, Om_list = [station.cg], [v + jnp.cross(w, station.cg)], [w]
    pd, Vd, Omd, pa, Va = [], [], [], [], []
    for J in range(2):
        C_Js = driver_dcm(theta[J], J)
        C_sJ = C_Js.T
        D = jnp.asarray(MIRROR[J])
        # relative angular velocity of driver J, driver components
        w_rel = th_dot[J, 0] * (C_Js @ jnp.array([1.0, 0.0, 0.0])) + th_dot[J, 1] * (D @ jnp.array([0.0, 0.0, 1.0]))
        Om = C_Js @ w + w_rel
        for rho_J, plist, Vlist in (
            (drivers.cg[J], pd, Vd),
            (drivers.cg[J] + drivers.root[J] + arrays.cg[J], pa, Va),
        ):
            p = drivers.hinge[J] + C_sJ @ rho_J
            V = v + jnp.cross(w, p) + C_sJ @ jnp.cross(w_rel, rho_J)
            plist.append(p)
            Vlist.append(V)
        Omd.append(Om)
    p_s = jnp.stack(p_list + pd + pa)
    V_s = jnp.stack(V_list + Vd + Va)
    Om_b = jnp.stack(Om_list + Omd + Omd)
    return p_s, V_s, Om_b


class RigidDynamics(eqx.Module):
    """Mass matrix, velocity-product terms and accelerations of the rigid core at one instant.

    Attributes:
        M: generalised mass matrix (10, 10).
        q_bias: velocity-product generalised forces (10,) (move to the right-hand side with a minus sign).
        J_V: CG-velocity Jacobians (5, 3, 10); J_Om: angular-velocity Jacobians (5, 3, 10).
        a0_s: CG accelerations at zero ``nu'`` (5, 3), station components; alpha0_b: angular accelerations at
            zero ``nu'`` (5, 3), body components.
        p_s, V_s, Om_b: as returned by :func:`body_kinematics`.
    """

    M: jax.Array
    q_bias: jax.Array
    J_V: jax.Array
    J_Om: jax.Array
    a0_s: jax.Array
    alpha0_b: jax.Array
    p_s: jax.Array
    V_s: jax.Array
    Om_b: jax.Array


def rigid_dynamics(station, drivers, arrays, theta, nu) -> RigidDynamics:
    """Assemble Kane's equations of the rigid core with hand-derived partial velocities (see module docstring).

    Partial velocities (columns ``v``, ``w``, ``u_J0``, ``u_J1``) of a point at ``rho`` (driver frame) on driver
    ``J``, ``p = h_J + C_sJ rho`` from the reference point: ``[E, -p~, C_sJ (a_0 x rho), C_sJ (a_1 x rho)]`` with
    the roll-parallel axis ``a_0 = C_Js e_x`` and the vane axis ``a_1 = D_J e_z`` in driver components; partial
    angular velocities of the driver ``[0, C_Js, a_0, a_1]``. Accelerations at zero ``nu'`` (station-frame
    derivative plus transport ``w x V``): ``a0 = w x (C_sJ (w_r x rho)) + C_sJ (w_r x (w_r x rho) + w_r' x rho)
    + w x V`` with ``w_r = u_J0 a_0 + u_J1 a_1`` and ``w_r' = -u_J0 u_J1 (a_1 x a_0)`` (``a_0`` turns with the
    vane rotation); ``alpha0 = -w_r x (C_Js w) + w_r'``. :func:`rigid_dynamics_autodiff` derives the same terms
    by ``jacfwd``/``jvp`` of :func:`body_kinematics` (tested equal to round-off).
    """
    bodies = body_set(station, drivers, arrays)
    v, w, u = split_speeds(nu)
    E = jnp.eye(3)
    Z3 = jnp.zeros((3, 3))
    z32 = jnp.zeros((3, 2))
    p0 = station.cg
    V0 = v + jnp.cross(w, p0)
    p_l, V_l, Om_l, JV_l, JO_l, a_l, al_l = [p0], [V0], [w], [], [], [jnp.cross(w, V0)], [jnp.zeros(3)]
    JV_l.append(jnp.concatenate([E, -skew(p0), z32, z32], axis=1))
    JO_l.append(jnp.concatenate([Z3, E, z32, z32], axis=1))
    pts, drv = [], []
    for J in range(2):
        C_Js = driver_dcm(theta[J], J)
        C_sJ = C_Js.T
        a0 = C_Js[:, 0]
        a1 = jnp.asarray(MIRROR[J])[:, 2]
        w_r = u[J, 0] * a0 + u[J, 1] * a1
        w_r_dot = -u[J, 0] * u[J, 1] * jnp.cross(a1, a0)
        Cw = C_Js @ w
        Om = Cw + w_r
        alpha0 = -jnp.cross(w_r, Cw) + w_r_dot
        ax = jnp.stack([a0, a1], axis=1)  # (3, 2)
        u_cols = [z32, z32]
        u_cols[J] = ax
        JO = jnp.concatenate([Z3, C_Js] + u_cols, axis=1)
        drv.append((Om, JO, alpha0))
        for rho in (drivers.cg[J], drivers.cg[J] + drivers.root[J] + arrays.cg[J]):
            p = drivers.hinge[J] + C_sJ @ rho
            rel = C_sJ @ jnp.cross(w_r, rho)
            V = v + jnp.cross(w, p) + rel
            acc = jnp.cross(w, rel) + C_sJ @ (jnp.cross(w_r, jnp.cross(w_r, rho)) + jnp.cross(w_r_dot, rho))
            acc = acc + jnp.cross(w, V)
            cols = [z32, z32]
            cols[J] = C_sJ @ jnp.stack([jnp.cross(a0, rho), jnp.cross(a1, rho)], axis=1)
            JV = jnp.concatenate([E, -skew(p)] + cols, axis=1)
            pts.append((p, V, JV, acc))
    order = [pts[0], pts[2], pts[1], pts[3]]  # driver 1, driver 2, array 1, array 2
    for k, (p, V, JV, acc) in enumerate(order):
        Om, JO, alpha0 = drv[k % 2]
        p_l.append(p)
        V_l.append(V)
        Om_l.append(Om)
        JV_l.append(JV)
        JO_l.append(JO)
        a_l.append(acc)
        al_l.append(alpha0)
    p_s, V_s, Om_b = jnp.stack(p_l), jnp.stack(V_l), jnp.stack(Om_l)
    J_V, J_Om, a0_s, alpha0_b = jnp.stack(JV_l), jnp.stack(JO_l), jnp.stack(a_l), jnp.stack(al_l)
    return _kane_sums(bodies, p_s, V_s, Om_b, J_V, J_Om, a0_s, alpha0_b)


def _kane_sums(bodies, p_s, V_s, Om_b, J_V, J_Om, a0_s, alpha0_b) -> RigidDynamics:
    """Mass matrix and velocity-product forces from the bodies' partial velocities and bias accelerations."""
    m = bodies.mass
    I = bodies.inertia
    M = jnp.einsum("b,bin,bim->nm", m, J_V, J_V) + jnp.einsum("bin,bij,bjm->nm", J_Om, I, J_Om)
    IOm = jnp.einsum("bij,bj->bi", I, Om_b)
    q_bias = jnp.einsum("bin,b,bi->n", J_V, m, a0_s) + jnp.einsum(
        "bin,bi->n", J_Om, jnp.einsum("bij,bj->bi", I, alpha0_b) + jnp.cross(Om_b, IOm)
    )
    return RigidDynamics(M=M, q_bias=q_bias, J_V=J_V, J_Om=J_Om, a0_s=a0_s, alpha0_b=alpha0_b, p_s=p_s, V_s=V_s, Om_b=Om_b)


def rigid_dynamics_autodiff(station, drivers, arrays, theta, nu) -> RigidDynamics:
    """The same assembly with the Jacobians by ``jax.jacfwd`` and the velocity-product terms by ``jax.jvp`` of
    :func:`body_kinematics` (the issue-2 implementation; kept as an independent check of the hand derivation)."""
    bodies = body_set(station, drivers, arrays)
    _, w, u = split_speeds(nu)

    def kin(th, n):
        return body_kinematics(station, drivers, arrays, th, n)

    p_s, V_s, Om_b = kin(theta, nu)
    J_V, J_Om = jax.jacfwd(lambda n: kin(theta, n)[1:])(nu)
    th_dot = theta_rates(u)
    _, (_, dV, dOm) = jax.jvp(lambda th: kin(th, nu), (theta,), (th_dot,))
    a0_s = dV + jnp.cross(w, V_s)  # transport theorem: station-frame components of inertial acceleration
    return _kane_sums(bodies, p_s, V_s, Om_b, J_V, J_Om, a0_s, dOm)


def kinetic_energy(dyn: RigidDynamics, nu):
    """Kinetic energy ``0.5 nu^T M nu`` [J]."""
    return 0.5 * nu @ dyn.M @ nu


def angular_momentum_s(bodies: BodySet, dyn: RigidDynamics, theta):
    """Angular momentum of the five bodies about their common mass centre, station components [N m s], (3,)."""
    m = bodies.mass
    p_cm = jnp.einsum("b,bi->i", m, dyn.p_s) / jnp.sum(m)
    v_cm = jnp.einsum("b,bi->i", m, dyn.V_s) / jnp.sum(m)
    H_s = jnp.sum(m[:, None] * jnp.cross(dyn.p_s - p_cm[None, :], dyn.V_s - v_cm[None, :]), axis=0)
    # spin parts: station (station frame), drivers and arrays (driver frames)
    C_sb = [jnp.eye(3), driver_dcm(theta[0], 0).T, driver_dcm(theta[1], 1).T, driver_dcm(theta[0], 0).T, driver_dcm(theta[1], 1).T]
    for b in range(5):
        H_s = H_s + C_sb[b] @ (bodies.inertia[b] @ dyn.Om_b[b])
    return H_s


def angular_momentum_i(bodies: BodySet, dyn: RigidDynamics, C_is, theta):
    """Total angular momentum about the system mass centre, inertial components [N m s], (3,).

    ``C_is`` (3, 3) maps station to inertial components; ``theta`` gives the driver frames.
    """
    return C_is @ angular_momentum_s(bodies, dyn, theta)
