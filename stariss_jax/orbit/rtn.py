"""Local-level RTN frame of the report (section 4.1.2 A, lines ~691-705) and its angular velocity.

Convention (stated once, tested in ``tests/test_orbit_rtn.py``)::

    R = r/|r|   (geocentre -> station)     N = (r x v)/|r x v|   (orbit normal)     T = N x R

``C_io = [R T N]`` has the unit vectors as *columns* in ECI components, so ``x_i = C_io @ x_o`` maps RTN
components to ECI.  The report's ``[C_s]`` (rows R, T, N; "RTN <- ECI", line ~699) is ``C_io.T``.  (Erratum 693:
the printed ``R.R/|R^2|`` is ``R/|R|``.)

The angular velocity of RTN with respect to ECI, in RTN components, follows from ``dR/dt = w x R`` and
``dN/dt = w x N`` with ``h = r x v``, ``dh/dt = r x a``:

    w_o = (r a_N / |h|, 0, |h| / r^2)

(the roll component is the rotation of the orbit plane about R caused by the out-of-plane acceleration a_N; it
vanishes for a central force).  Its time derivative, with ``r' = v.R``, ``a_T = a.T``, ``|h|' = r a_T`` and
``a_N' = j.N - w_R a_T`` (``j`` = da/dt):

    w_o' = ((r' a_N + r a_N' - r a_N |h|'/|h|)/|h|, 0, |h|'/r^2 - 2 |h| r'/r^3)

Since RTN components of ``w`` and of ``w'`` coincide (``w x w = 0``), ``w_o'`` is also the inertial derivative
expressed in RTN.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def rtn_frame(r_i, v_i, a_i=None, j_i=None):
    """RTN direction-cosine matrix, angular velocity and angular acceleration (see the module docstring).

    Args:
        r_i: ECI position [m], shape ``(..., 3)``.
        v_i: ECI velocity [m/s], shape ``(..., 3)``.
        a_i: ECI acceleration [m/s^2] or None (None: a central force, ``a_N = a_T = 0``).
        j_i: ECI jerk da/dt [m/s^3] or None (None: ``j.N = 0``; only the tiny roll acceleration uses it).

    Returns:
        ``(C_io, w_o, dw_o)``: ``C_io`` ``(..., 3, 3)`` with columns R, T, N in ECI; ``w_o`` ``(..., 3)`` angular
        velocity of RTN w.r.t. ECI in RTN components [rad/s]; ``dw_o`` ``(..., 3)`` its time derivative
        [rad/s^2].
    """
    r_i = jnp.asarray(r_i, dtype=jnp.float64)
    v_i = jnp.asarray(v_i, dtype=jnp.float64)
    r = jnp.linalg.norm(r_i, axis=-1)
    h_i = jnp.cross(r_i, v_i)
    h = jnp.linalg.norm(h_i, axis=-1)
    R = r_i / r[..., None]
    N = h_i / h[..., None]
    T = jnp.cross(N, R)
    C_io = jnp.stack([R, T, N], axis=-1)
    rdot = jnp.sum(v_i * R, axis=-1)
    if a_i is None:
        a_T = jnp.zeros_like(r)
        a_N = jnp.zeros_like(r)
    else:
        a_i = jnp.asarray(a_i, dtype=jnp.float64)
        a_T = jnp.sum(a_i * T, axis=-1)
        a_N = jnp.sum(a_i * N, axis=-1)
    j_N = jnp.zeros_like(r) if j_i is None else jnp.sum(jnp.asarray(j_i, dtype=jnp.float64) * N, axis=-1)
    w_R = r * a_N / h
    w_N = h / r**2
    hdot = r * a_T
    a_N_dot = j_N - w_R * a_T
    dw_R = (rdot * a_N + r * a_N_dot - r * a_N * hdot / h) / h
    dw_N = hdot / r**2 - 2.0 * h * rdot / r**3
    zero = jnp.zeros_like(r)
    return C_io, jnp.stack([w_R, zero, w_N], axis=-1), jnp.stack([dw_R, zero, dw_N], axis=-1)


def orbit_rtn(elements, t, earth=None, **kwargs):
    """RTN frame along the Brouwer-Lyddane orbit: position, velocity and frame at time ``t`` (one instance).

    Position and velocity come from ``propagate``; the acceleration and jerk fed to :func:`rtn_frame` are those
    of the J2..J5 field at that state (``zonal_acceleration``, ``zonal_jerk``), so ``w_o`` includes the
    orbit-plane roll rate of the zonal field.  (Differentiating the closed form twice in time gives the same
    to O(J2^2) but costs ~40 s of XLA compilation inside ``jit``; this costs ~1 s.)

    Args:
        elements: Brouwer mean elements at epoch, shape ``(6,)`` (see ``propagate``).
        t: scalar time after epoch [s].
        earth: ``EarthConstants`` (default EGM96); ``kwargs`` go to ``propagate``.

    Returns:
        ``(r_i [m], v_i [m/s], C_io, w_o [rad/s], dw_o [rad/s^2])``.
    """
    from stariss_jax.orbit.brouwer import propagate
    from stariss_jax.orbit.constants import DEFAULT_EARTH
    from stariss_jax.orbit.gravity import zonal_acceleration, zonal_jerk

    earth = DEFAULT_EARTH if earth is None else earth
    r_i, v_i = propagate(elements, t, earth, **kwargs)
    a_i = zonal_acceleration(r_i, earth)
    j_i = zonal_jerk(r_i, v_i, earth)
    C_io, w_o, dw_o = rtn_frame(r_i, v_i, a_i, j_i)
    return r_i, v_i, C_io, w_o, dw_o
