"""Kepler's equation and two-body conversions between Keplerian elements and ECI Cartesian state.

Element vector convention used throughout ``stariss_jax.orbit`` (SI, radians), last axis of length 6::

    (a [m], e [-], i [rad], raan [rad], argp [rad], M [rad])

Frames: ECI (``_i``) is the inertial frame of the orbit generator of section 4.1.6 (NASA CR-112145, lines
1951-1991); the equator of the zonal field is its x-y plane.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

_NEWTON_ITERATIONS = 12


@jax.custom_jvp
def solve_kepler(M, e):
    """Eccentric anomaly ``E`` with ``E - e sin E = M`` (elliptic, ``0 <= e < 1``).

    Newton's method from Danby's starter ``E0 = M + 0.85 e sign(sin M)`` (Danby 1987), a fixed number of
    iterations (12) so that it traces to a static graph; convergence is quadratic and reaches round-off for
    every ``e < 0.99`` from that starter.  The derivative is not obtained by unrolling the iterations but from
    the implicit function theorem: ``dE = (dM + sin E de) / (1 - e cos E)``.

    Args:
        M: mean anomaly [rad], any shape.
        e: eccentricity [-], broadcastable with ``M``.

    Returns:
        E [rad], in the same revolution as ``M`` (``E - M`` is in ``[-e, e]``).
    """
    M = jnp.asarray(M, dtype=jnp.float64)
    e = jnp.asarray(e, dtype=jnp.float64)
    Mr = jnp.remainder(M + jnp.pi, 2.0 * jnp.pi) - jnp.pi  # in [-pi, pi)
    E = Mr + 0.85 * e * jnp.sign(jnp.sin(Mr))

    def body(_, E):
        f = E - e * jnp.sin(E) - Mr
        fp = 1.0 - e * jnp.cos(E)
        return E - f / fp

    E = jax.lax.fori_loop(0, _NEWTON_ITERATIONS, body, E)
    return E + (M - Mr)


@solve_kepler.defjvp
def _solve_kepler_jvp(primals, tangents):
    M, e = primals
    dM, de = tangents
    E = solve_kepler(M, e)
    dE = (dM + jnp.sin(E) * de) / (1.0 - e * jnp.cos(E))
    return E, dE


def true_from_eccentric(E, e):
    """True anomaly f [rad] from eccentric anomaly E [rad] and eccentricity e, continuous in E (same revolution)."""
    f = 2.0 * jnp.arctan2(jnp.sqrt(1.0 + e) * jnp.sin(0.5 * E), jnp.sqrt(1.0 - e) * jnp.cos(0.5 * E))
    # arctan2 keeps f within pi of 0; shift to the revolution of E.
    return f + 2.0 * jnp.pi * jnp.round((E - f) / (2.0 * jnp.pi))


def eccentric_from_true(f, e):
    """Eccentric anomaly E [rad] from true anomaly f [rad] and eccentricity e (same revolution as f)."""
    E = 2.0 * jnp.arctan2(jnp.sqrt(1.0 - e) * jnp.sin(0.5 * f), jnp.sqrt(1.0 + e) * jnp.cos(0.5 * f))
    return E + 2.0 * jnp.pi * jnp.round((f - E) / (2.0 * jnp.pi))


def perifocal_to_eci(raan, i, argp):
    """Columns P, Q, W (unit vectors to perigee, 90 deg ahead in the orbit, orbit normal) in ECI.

    ``C_ip = R3(-raan) R1(-i) R3(-argp)``; angles [rad], any broadcastable shapes. Returns shape ``(..., 3, 3)``
    with ``x_i = C_ip @ x_p``.
    """
    cO, sO = jnp.cos(raan), jnp.sin(raan)
    ci, si = jnp.cos(i), jnp.sin(i)
    cw, sw = jnp.cos(argp), jnp.sin(argp)
    P = jnp.stack([cO * cw - sO * sw * ci, sO * cw + cO * sw * ci, sw * si], axis=-1)
    Q = jnp.stack([-cO * sw - sO * cw * ci, -sO * sw + cO * cw * ci, cw * si], axis=-1)
    W = jnp.stack([sO * si, -cO * si, ci * jnp.ones_like(cO)], axis=-1)
    return jnp.stack([P, Q, W], axis=-1)


def elements_to_cartesian(elements, mu):
    """Two-body ECI position and velocity from Keplerian (osculating) elements.

    Args:
        elements: ``(..., 6)`` = (a [m], e, i [rad], raan [rad], argp [rad], M [rad]); elliptic, ``e < 1``.
        mu: gravitational parameter [m^3/s^2].

    Returns:
        ``(r_i, v_i)``: ECI position [m] and velocity [m/s], each ``(..., 3)``.
    """
    elements = jnp.asarray(elements, dtype=jnp.float64)
    a, e, i, raan, argp, M = (elements[..., k] for k in range(6))
    E = solve_kepler(M, e)
    cE, sE = jnp.cos(E), jnp.sin(E)
    eta = jnp.sqrt((1.0 - e) * (1.0 + e))
    C = perifocal_to_eci(raan, i, argp)
    P, Q = C[..., 0], C[..., 1]
    x, y = a * (cE - e), a * eta * sE
    r = a * (1.0 - e * cE)
    k = jnp.sqrt(mu * a) / r
    vx, vy = -k * sE, k * eta * cE
    r_i = x[..., None] * P + y[..., None] * Q
    v_i = vx[..., None] * P + vy[..., None] * Q
    return r_i, v_i


def cartesian_to_elements(r_i, v_i, mu):
    """Keplerian (osculating) elements from an ECI state (two-body, elliptic).

    Singular conventions: for an equatorial orbit (``i = 0``) the node is taken on the x axis (raan = 0), and for
    a circular one the perigee is put at the node (argp = 0); ``argp + M`` (and ``raan + argp + M``) stay
    meaningful there. Not differentiable exactly at ``e = 0`` or ``i = 0``.

    Args:
        r_i: ECI position [m], ``(..., 3)``.
        v_i: ECI velocity [m/s], ``(..., 3)``.
        mu: gravitational parameter [m^3/s^2].

    Returns:
        ``(..., 6)`` elements (a [m], e, i [rad], raan [rad], argp [rad], M [rad]); angles in ``[0, 2 pi)``
        except i in ``[0, pi]``.
    """
    r_i = jnp.asarray(r_i, dtype=jnp.float64)
    v_i = jnp.asarray(v_i, dtype=jnp.float64)
    r = jnp.linalg.norm(r_i, axis=-1)
    v2 = jnp.sum(v_i * v_i, axis=-1)
    h_i = jnp.cross(r_i, v_i)
    h = jnp.linalg.norm(h_i, axis=-1)
    a = 1.0 / (2.0 / r - v2 / mu)
    e_vec = jnp.cross(v_i, h_i) / mu - r_i / r[..., None]
    e = jnp.linalg.norm(e_vec, axis=-1)
    i = jnp.arctan2(jnp.hypot(h_i[..., 0], h_i[..., 1]), h_i[..., 2])
    raan = jnp.arctan2(h_i[..., 0], -h_i[..., 1])
    equatorial = jnp.hypot(h_i[..., 0], h_i[..., 1]) <= 1e-15 * h
    raan = jnp.where(equatorial, 0.0, raan)
    # node and in-plane axes
    n_i = jnp.stack([jnp.cos(raan), jnp.sin(raan), jnp.zeros_like(raan)], axis=-1)
    w_i = h_i / h[..., None]
    m_i = jnp.cross(w_i, n_i)
    u = jnp.arctan2(jnp.sum(r_i * m_i, axis=-1), jnp.sum(r_i * n_i, axis=-1))  # argument of latitude
    circular = e <= 1e-15
    argp = jnp.where(circular, 0.0, jnp.arctan2(jnp.sum(e_vec * m_i, axis=-1), jnp.sum(e_vec * n_i, axis=-1)))
    f = u - argp
    E = 2.0 * jnp.arctan2(jnp.sqrt(1.0 - e) * jnp.sin(0.5 * f), jnp.sqrt(1.0 + e) * jnp.cos(0.5 * f))
    M = E - e * jnp.sin(E)
    two_pi = 2.0 * jnp.pi
    return jnp.stack([a, e, i, jnp.remainder(raan, two_pi), jnp.remainder(argp, two_pi),
                      jnp.remainder(M, two_pi)], axis=-1)
