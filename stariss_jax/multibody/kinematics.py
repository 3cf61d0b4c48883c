"""Kinematics of the frames (station and joints) and of the points that carry bodies, vectorised over both.

Every quantity here is linear in the generalised speeds ``nu`` (:mod:`stariss_jax.multibody.system`); we keep the
partial velocities (Jacobians) and the accelerations at zero ``nu'`` ("bias" accelerations), from which Kane's
equations follow (:mod:`stariss_jax.multibody.kane`). Report section 4.1.3 (rigid core) and 4.1.1.5 (frames).

Frames (stacked, frame 0 the station, frame ``1 + J`` joint J's driver)
----------------------------------------------------------------------
* ``C`` (F, 3, 3): station -> frame components. Drivers: ``C_Js = D_J R3(psi_J) R1(phi_J)``.
* ``Om`` (F, 3): inertial angular velocity, own components; ``JO`` (F, 3, n) its partials; ``alpha0`` (F, 3)
  the angular acceleration at zero ``nu'``. For a driver, the relative rate is ``w_r = u_J0 a_0 + u_J1 a_1`` with
  the roll axis ``a_0 = C_Js e_x`` and the vane axis ``a_1 = D_J e_z`` (driver components); ``a_0`` turns with the
  vane angle, so ``w_r' = -u_J0 u_J1 (a_1 x a_0)`` at zero ``u'``, and ``alpha0 = -w_r x (C_Js w) + w_r'``.
* ``origin`` (F, 3): the frame's origin (station reference point, hinge ``h_J``) from the reference point,
  station components; ``JVo`` (F, 3, n) the partials of its inertial velocity (station components), ``ao`` (F, 3)
  its acceleration at zero ``nu'`` (station components, transport term ``w x V`` included), ``Vo`` (F, 3) its
  velocity.

Points (stacked, one per body root)
----------------------------------
A point fixed in frame ``f`` at ``rho`` (frame components, from the frame origin) has, in frame components,
velocity ``C Vo + Om x rho``, partials ``T_v = C JVo - rho~ JO`` and bias acceleration
``C ao + alpha0 x rho + Om x (Om x rho)``. :func:`point_maps` returns the 6-row maps ``T = [T_v; JO]`` with
``(a_root, alpha) = T nu' + a0``: the base motion every body on that point needs.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.frames.rotations import skew
from stariss_jax.multibody.system import System


def joint_dcms(theta, system: System):
    """``C_Js = D_J R3(psi_J) R1(phi_J)`` (n_joints, 3, 3) for joint angles ``theta`` (n_joints, 2) [rad].

    Written out elementwise (one fused expression for all joints): with ``c1, s1`` of ``phi`` and ``c3, s3`` of
    ``psi``, ``R3 R1 = [[c3, s3 c1, s3 s1], [-s3, c3 c1, c3 s1], [0, -s1, c1]]``; ``D_J`` is diagonal.
    """
    c1, s1 = jnp.cos(theta[:, 0]), jnp.sin(theta[:, 0])
    c3, s3 = jnp.cos(theta[:, 1]), jnp.sin(theta[:, 1])
    z = jnp.zeros_like(c1)
    R = jnp.stack(
        [
            jnp.stack([c3, s3 * c1, s3 * s1], -1),
            jnp.stack([-s3, c3 * c1, c3 * s1], -1),
            jnp.stack([z, -s1, c1], -1),
        ],
        -2,
    )
    d = jnp.asarray(np.array(system.joint_mirror, dtype=float).reshape(-1, 3))  # (n_joints, 3); 0 joints: (0, 3)
    return d[:, :, None] * R


class Frames(eqx.Module):
    """Kinematics of all frames at one instant (see the module docstring for each field; F = 1 + n_joints)."""

    C: jax.Array
    Om: jax.Array
    JO: jax.Array
    alpha0: jax.Array
    origin: jax.Array
    Vo: jax.Array
    JVo: jax.Array
    ao: jax.Array


def frames(system: System, hinge, theta, nu) -> Frames:
    """Frame kinematics of the station and every joint's driver.

    Args:
        system: static topology; hinge: joint hinge points ``h_J`` from the reference point, station frame
            (n_joints, 3) [m]; theta: joint angles (n_joints, 2) [rad]; nu: rigid speeds (6 + 2 n_joints,).
    """
    nJ = system.n_joints
    n = system.n_rigid_speeds
    v, w = nu[0:3], nu[3:6]
    u = nu[6:].reshape(nJ, 2)
    E = jnp.eye(3)
    C_J = joint_dcms(theta, system)  # (nJ, 3, 3)
    a0 = C_J[:, :, 0]  # roll axis, driver components
    a1 = jnp.asarray(system.mirrors[:, :, 2])  # vane axis D_J e_z
    w_r = u[:, 0:1] * a0 + u[:, 1:2] * a1
    w_r_dot = -(u[:, 0] * u[:, 1])[:, None] * jnp.cross(a1, a0)
    Cw = jnp.einsum("jab,b->ja", C_J, w)
    Om_J = Cw + w_r
    alpha_J = -jnp.cross(w_r, Cw) + w_r_dot
    # partial angular velocities: [0, C_Js, (a0, a1) in the joint's own two columns]
    sel = np.zeros((nJ, 2, 2 * nJ))
    for J in range(nJ):
        sel[J, :, 2 * J:2 * J + 2] = np.eye(2)
    ax = jnp.stack([a0, a1], -1)  # (nJ, 3, 2)
    JO_u = jnp.einsum("jak,jkm->jam", ax, jnp.asarray(sel))
    JO_J = jnp.concatenate([jnp.zeros((nJ, 3, 3)), C_J, JO_u], axis=2)
    JO_0 = jnp.concatenate([jnp.zeros((3, 3)), E, jnp.zeros((3, 2 * nJ))], axis=1)
    # origins: reference point and hinges, fixed on the station
    V_h = v[None, :] + jnp.cross(w[None, :], hinge)
    JV_h = jnp.concatenate([jnp.broadcast_to(E, (nJ, 3, 3)), -skew(hinge), jnp.zeros((nJ, 3, 2 * nJ))], 2)
    JV_0 = jnp.concatenate([E, jnp.zeros((3, n - 3))], axis=1)
    return Frames(
        C=jnp.concatenate([E[None], C_J]),
        Om=jnp.concatenate([w[None], Om_J]),
        JO=jnp.concatenate([JO_0[None], JO_J]),
        alpha0=jnp.concatenate([jnp.zeros((1, 3)), alpha_J]),
        origin=jnp.concatenate([jnp.zeros((1, 3)), hinge]),
        Vo=jnp.concatenate([v[None], V_h]),
        JVo=jnp.concatenate([JV_0[None], JV_h]),
        ao=jnp.concatenate([jnp.cross(w, v)[None], jnp.cross(w[None, :], V_h)]),
    )


class PointMaps(eqx.Module):
    """Base motion of a stack of points (body roots), frame components of each point's carrying frame.

    Attributes:
        T: (P, 6, n): ``(a_root, alpha) = T nu' + a0``; a0: (P, 6); C: (P, 3, 3) station -> frame;
        Om: (P, 3) frame angular velocity; V: (P, 3) inertial velocity of the point (frame components);
        position: (P, 3) the point from the reference point, station components [m].
    """

    T: jax.Array
    a0: jax.Array
    C: jax.Array
    Om: jax.Array
    V: jax.Array
    position: jax.Array


def point_maps(fr: Frames, frame_index: np.ndarray, rho) -> PointMaps:
    """Base maps of points ``rho`` (P, 3) (frame components, from the frame origin) on frames ``frame_index``
    (P,) (static ints); see the module docstring."""
    idx = np.asarray(frame_index, dtype=int)
    C, Om, JO, al = fr.C[idx], fr.Om[idx], fr.JO[idx], fr.alpha0[idx]
    Tv = jnp.einsum("pab,pbn->pan", C, fr.JVo[idx]) - jnp.einsum("pab,pbn->pan", skew(rho), JO)
    a_lin = jnp.einsum("pab,pb->pa", C, fr.ao[idx]) + jnp.cross(al, rho) + jnp.cross(Om, jnp.cross(Om, rho))
    V = jnp.einsum("pab,pb->pa", C, fr.Vo[idx]) + jnp.cross(Om, rho)
    pos = fr.origin[idx] + jnp.einsum("pba,pb->pa", C, rho)
    return PointMaps(T=jnp.concatenate([Tv, JO], axis=1), a0=jnp.concatenate([a_lin, al], axis=1), C=C, Om=Om,
                     V=V, position=pos)
