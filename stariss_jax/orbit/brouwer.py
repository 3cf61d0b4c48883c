"""Brouwer-Lyddane closed-form orbit: mean elements in, osculating elements and ECI state out.

Section 4.1.6 of NASA CR-112145 (lines 1951-1991) drives the guidance from "Lyddane's method", an extension of
Brouwer's theory evaluated in Poincare-like variables that avoid the divisions by ``e`` and ``sin I``.  This module
is a fresh implementation of that theory for the zonal field J2..J5:

* secular rates of l, g, h to second order in J2 and first order in J4 (Brouwer 1959, AJ 64, 378, eqs. for
  l'', g'', h''); J3 and J5 have no secular effect;
* long-period terms to first order in J2 (from the J2^2 part of the averaged Hamiltonian) and in J3/J2, J4/J2,
  J5/J2 (Brouwer 1959), evaluated at the mean elements;
* short-period terms to first order in J2 (Brouwer 1959), evaluated at the long-period-corrected elements
  (Brouwer's primed elements), which keeps the J2 x J3 cross terms of near-circular orbits whose long-period
  eccentricity is larger than their mean eccentricity;
* optionally (``zonal_short_period=True``) the first-order short-period terms of J3, J4, J5, which Brouwer
  omits, from a numerically exact generating function (``stariss_jax.orbit.short_period_zonal``);
* Lyddane's (1963, AJ 68, 555) nonsingular recombination: the increments are added to
  ``a, e cos l, e sin l, sin(I/2) cos h, sin(I/2) sin h, l + g + h`` and each group is simplified by hand so that
  no term divides by ``e`` or ``sin I`` (e.g. ``(1 - eta^3)/e = e (eta + 1/(1+eta))``, ``(1 - cos I)/sin I =
  sin I/(1 + cos I)``); the theory is therefore valid at ``e -> 0`` and ``I -> 0`` (not at ``I -> 180 deg``).

Critical inclination (``1 - 5 cos^2 I = 0``, I = 63.43 or 116.57 deg): the long-period terms contain
``q = 1/(1 - 5 cos^2 I)`` and ``q^2``.  We replace ``q`` by the smooth, bounded ``q_w = (1 - exp(-(T/w)^2))/T``
with ``T = 1 - 5 cos^2 I`` and width ``w = 0.05`` (``|q_w| <= 0.64/w``): it equals ``1/T`` to a relative
``exp(-(T/w)^2)`` (1e-4 beyond 2.1 deg from the critical inclination) and damps the resonant part of the
long-period terms inside that band, where first-order long-period theory is invalid anyway.  The non-resonant
parts are kept (each factor is split as ``(1 - 15 cos^2 I)/T = 3 - 2/T`` and so on).  Near the critical
inclination the long-period terms vary on a very long time scale (``dg/dt -> 0``), so the damping changes the
state by a nearly constant offset; the accuracy measured there is stated in ``docs/orbit.md``.

The J5 ``cos g`` coefficient of ``dg`` is the canonical ``e sin I (22 + 6 e^2)`` (the tests derive every
long-period term from one generating function; the commonly reproduced ``26 + 9 e^2`` fails that test).

The mean motion is made consistent with the energy of the epoch state (:func:`energy_mean_motion_correction`),
an addition to the theory that removes its 1.4-2.1 km/day along-track drift against numerical integration.

Element vectors are ``(..., 6) = (a [m], e, i [rad], raan [rad], argp [rad], M [rad])``; Brouwer's Delaunay angles
are ``l = M``, ``g = argp``, ``h = raan``.  Double-primed (mean) quantities carry no suffix in the code.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from stariss_jax.orbit.constants import DEFAULT_EARTH, EarthConstants
from stariss_jax.orbit.gravity import zonal_potential
from stariss_jax.orbit.kepler import elements_to_cartesian, solve_kepler, true_from_eccentric

CRITICAL_WIDTH = 0.05
"""Width ``w`` of the critical-inclination regularisation in ``T = 1 - 5 cos^2 I`` (see the module docstring)."""

_TWO_PI = 2.0 * jnp.pi


# ----------------------------------------------------------------------------------------------------------------
# small safe helpers (finite values and finite derivatives at the singular points e = 0, I = 0)


def _safe_hypot(x, y):
    return jnp.sqrt(x * x + y * y + 1e-200)


def _safe_atan2(y, x):
    zero = (x == 0.0) & (y == 0.0)
    return jnp.where(zero, 0.0, jnp.arctan2(y, jnp.where(zero, 1.0, x)))


def _wrap_near(angle, ref):
    """``angle`` shifted by a multiple of 2 pi to lie within pi of ``ref``."""
    return ref + jnp.remainder(angle - ref + jnp.pi, _TWO_PI) - jnp.pi


def _q_regularised(theta2, width):
    """Smooth bounded stand-in for ``1/(1 - 5 theta^2)`` (critical inclination); see the module docstring."""
    T = 1.0 - 5.0 * theta2
    small = jnp.abs(T) < 1e-12
    Ts = jnp.where(small, 1.0, T)
    return jnp.where(small, T / width**2, -jnp.expm1(-((Ts / width) ** 2)) / Ts)


def _gammas(a, e, earth):
    """Brouwer's gamma_n = k_n/a^n and gamma_n' = gamma_n/eta^(2n) with k2 = J2 R^2/2, k3 = -J3 R^3,
    k4 = -3/8 J4 R^4, k5 = -J5 R^5 (Brouwer 1959, sec. 2)."""
    eta2 = (1.0 - e) * (1.0 + e)
    rr = earth.radius / a
    g2 = 0.5 * earth.j2 * rr**2
    g3 = -earth.j3 * rr**3
    g4 = -0.375 * earth.j4 * rr**4
    g5 = -earth.j5 * rr**5
    g2p = g2 / eta2**2
    g3p = g3 / eta2**3
    g4p = g4 / eta2**4
    g5p = g5 / eta2**5
    # ratios gamma_n'/gamma_2'; the long-period theory divides by J2 (J2 = 0 is allowed only with J3..J5 = 0)
    g2p_safe = jnp.where(g2p == 0.0, 1.0, g2p)
    r3 = jnp.where(g2p == 0.0, 0.0, g3p / g2p_safe)
    r4 = jnp.where(g2p == 0.0, 0.0, g4p / g2p_safe)
    r5 = jnp.where(g2p == 0.0, 0.0, g5p / g2p_safe)
    return g2, g2p, g4p, r3, r4, r5


# ----------------------------------------------------------------------------------------------------------------
# secular part


def secular_rates(a, e, i, earth: EarthConstants = DEFAULT_EARTH):
    """Secular rates of the mean anomaly, argument of perigee and node (Brouwer 1959).

    Second order in J2 and first order in J4 (odd zonals have no secular effect).

    Args:
        a: mean semi-major axis [m]; e: mean eccentricity [-]; i: mean inclination [rad] (broadcastable).
        earth: central-body constants.

    Returns:
        ``(dM/dt, dargp/dt, draan/dt)`` [rad/s].
    """
    n0 = jnp.sqrt(earth.mu / a**3)
    e2 = e * e
    eta = jnp.sqrt((1.0 - e) * (1.0 + e))
    eta2 = eta * eta
    th = jnp.cos(i)
    th2 = th * th
    th4 = th2 * th2
    _, g2p, g4p, _, _, _ = _gammas(a, e, earth)
    ldot = n0 * (1.0 + 1.5 * g2p * eta * (3.0 * th2 - 1.0)
                 + (3.0 / 32.0) * g2p**2 * eta * (-15.0 + 16.0 * eta + 25.0 * eta2
                                                   + (30.0 - 96.0 * eta - 90.0 * eta2) * th2
                                                   + (105.0 + 144.0 * eta + 25.0 * eta2) * th4)
                 + (15.0 / 16.0) * g4p * eta * e2 * (3.0 - 30.0 * th2 + 35.0 * th4))
    gdot = n0 * (-1.5 * g2p * (1.0 - 5.0 * th2)
                 + (3.0 / 32.0) * g2p**2 * (-35.0 + 24.0 * eta + 25.0 * eta2
                                            + (90.0 - 192.0 * eta - 126.0 * eta2) * th2
                                            + (385.0 + 360.0 * eta + 45.0 * eta2) * th4)
                 + (5.0 / 16.0) * g4p * (21.0 - 9.0 * eta2 + (-270.0 + 126.0 * eta2) * th2
                                         + (385.0 - 189.0 * eta2) * th4))
    hdot = n0 * (-3.0 * g2p * th
                 + (3.0 / 8.0) * g2p**2 * ((-5.0 + 12.0 * eta + 9.0 * eta2) * th
                                           + (-35.0 - 36.0 * eta - 5.0 * eta2) * th * th2)
                 + 1.25 * g4p * (5.0 - 3.0 * eta2) * th * (3.0 - 7.0 * th2))
    return ldot, gdot, hdot


def mean_energy(a, e, i, earth: EarthConstants = DEFAULT_EARTH):
    """Specific energy [m^2/s^2] of the doubly averaged (secular) Hamiltonian at mean elements (a [m], e, i [rad]).

    ``F** = -mu/(2a) + <U_J2> + F2*(J2^2) + <U_J4>`` with ``<U_J2> = -(mu/a)(gamma2/2)(3 theta^2 - 1)/eta^3`` and
    ``<U_J4> = (3/64) mu J4 R^4 (1 + 3e^2/2)(3 - 30 theta^2 + 35 theta^4)/(a^5 eta^7)``; the J2^2 part
    ``F2*`` is the function whose derivatives with respect to the Delaunay momenta (L, G, H) are the second-order
    rates of :func:`secular_rates` (Brouwer 1959; the tests check dF/dL = dM/dt, dF/dG = dargp/dt,
    dF/dH = draan/dt).  Because canonical transformations preserve the Hamiltonian, this equals the energy
    ``v^2/2 + U(r)`` of the osculating state up to the neglected orders.
    """
    mu = earth.mu
    eta = jnp.sqrt((1.0 - e) * (1.0 + e))
    th = jnp.cos(i)
    th2 = th * th
    th4 = th2 * th2
    g2, g2p, _, _, _, _ = _gammas(a, e, earth)
    n0 = jnp.sqrt(mu / a**3)
    L = jnp.sqrt(mu * a)
    f1 = -(mu / a) * 0.5 * g2 * (3.0 * th2 - 1.0) / eta**3
    # k2^2 mu^6 / L^10 = gamma2^2 * mu / a
    f2 = (0.375 * g2p**2 * n0 * L * eta * ((-5.0 + 12.0 * eta + 9.0 * eta**2) * 0.5 * th2
                                          + (-35.0 - 36.0 * eta - 5.0 * eta**2) * 0.25 * th4)
          + (3.0 / 32.0) * g2**2 * (mu / a) * (5.0 * eta**-7 - 4.0 * eta**-6 - 5.0 * eta**-5))
    f4 = (3.0 / 64.0) * mu * earth.j4 * earth.radius**4 * (1.0 + 1.5 * e * e) * (3.0 - 30.0 * th2 + 35.0 * th4) / (
        a**5 * eta**7)
    return -0.5 * mu / a + f1 + f2 + f4


# ----------------------------------------------------------------------------------------------------------------
# periodic parts, as Lyddane increments (da, de, e*dl, dI, sin(I/2)*dh, d(l+g+h))


def long_period(elements, earth: EarthConstants = DEFAULT_EARTH, width: float = CRITICAL_WIDTH):
    """Brouwer's long-period terms (J2^2 via gamma_2', J3, J4, J5 via gamma_n'/gamma_2'), nonsingular form.

    Args:
        elements: mean elements ``(..., 6)``.
        earth: central-body constants. width: critical-inclination regularisation width in ``1 - 5 cos^2 I``.

    Returns:
        tuple ``(da, de, e_dl, dI, sh_dh, dlam)`` of ``(...)`` arrays: increments of a [m], e, e*l, I [rad],
        sin(I/2)*h and l+g+h [rad]; ``da = 0`` (a has no long-period term).
    """
    a, e, i, _, g, _ = (elements[..., k] for k in range(6))
    e2 = e * e
    eta = jnp.sqrt((1.0 - e) * (1.0 + e))
    eta2 = eta * eta
    eta3 = eta2 * eta
    s, th = jnp.sin(i), jnp.cos(i)
    s2, th2 = s * s, th * th
    th4 = th2 * th2
    th6 = th4 * th2
    ch = jnp.cos(0.5 * i)
    tan_half = s / (1.0 + th)  # (1 - cos I)/sin I
    _, g2p, _, r3, r4, r5 = _gammas(a, e, earth)
    q = _q_regularised(th2, width)
    q2 = q * q
    # inclination factors, split so that only the resonant part carries q (see module docstring)
    A2 = s2 * (3.0 - 2.0 * q)  # 1 - 11 th^2 - 40 th^4 q
    A4 = s2 * (1.4 - 0.4 * q)  # 1 - 3 th^2 - 8 th^4 q
    B5 = 1.0 - 9.0 * th2 - 24.0 * th4 * q
    C5 = s2 * (1.8 - 0.8 * q)  # 1 - 5 th^2 - 16 th^4 q
    D5 = 3.0 + 16.0 * th2 * q + 40.0 * th4 * q2
    E5 = 5.0 + 32.0 * th2 * q + 80.0 * th4 * q2
    G2 = 2.0 + e2 - 11.0 * (2.0 + 3.0 * e2) * th2 - 40.0 * (2.0 + 5.0 * e2) * th4 * q - 400.0 * e2 * th6 * q2
    G4 = 2.0 + e2 - 3.0 * (2.0 + 3.0 * e2) * th2 - 8.0 * (2.0 + 5.0 * e2) * th4 * q - 80.0 * e2 * th6 * q2
    H2 = 11.0 + 80.0 * th2 * q + 200.0 * th4 * q2
    H4 = 3.0 + 16.0 * th2 * q + 40.0 * th4 * q2
    c1, s1 = jnp.cos(g), jnp.sin(g)
    c2, s2g = jnp.cos(2.0 * g), jnp.sin(2.0 * g)
    c3, s3 = jnp.cos(3.0 * g), jnp.sin(3.0 * g)
    k5 = 4.0 + 3.0 * e2

    de = ((0.125 * g2p * A2 - (5.0 / 12.0) * r4 * A4) * e * eta2 * c2
          + (0.25 * r3 + (5.0 / 64.0) * r5 * k5 * B5) * eta2 * s * s1
          - (35.0 / 384.0) * r5 * e2 * eta2 * s * C5 * s3)
    e_dl = ((0.125 * g2p * A2 - (5.0 / 12.0) * r4 * A4) * e * eta3 * s2g
            - (0.25 * r3 + (5.0 / 64.0) * r5 * (4.0 + 9.0 * e2) * B5) * eta3 * s * c1
            + (35.0 / 384.0) * r5 * eta3 * e2 * s * C5 * c3)
    # dI = -e de / (eta^2 tan I), divided analytically
    dI = (-(0.125 * g2p * (3.0 - 2.0 * q) - (5.0 / 12.0) * r4 * (1.4 - 0.4 * q)) * e2 * s * th * c2
          - (0.25 * r3 + (5.0 / 64.0) * r5 * k5 * B5) * e * th * s1
          + (35.0 / 384.0) * r5 * e2 * e * th * C5 * s3)
    # sin(I/2) dh, with sin(I/2)/sin I = 1/(2 cos(I/2))
    sh = jnp.sin(0.5 * i)
    dh_reg = ((-0.125 * g2p * H2 + (5.0 / 12.0) * r4 * H4) * e2 * th * s2g
              + (15.0 / 32.0) * r5 * e * th * s * k5 * D5 * c1
              - (35.0 / 576.0) * r5 * e2 * e * th * s * E5 * c3)  # terms without 1/sin I
    dh_sing = (0.25 * r3 * e * th * c1 + (5.0 / 64.0) * r5 * e * th * k5 * B5 * c1
               - (35.0 / 1152.0) * r5 * e2 * e * th * C5 * c3)  # terms = (this)/sin I
    sh_dh = sh * dh_reg + dh_sing / (2.0 * ch)
    # d(l + g + h): the 1/e and 1/sin I parts of dl, dg, dh cancel analytically
    dlam = (0.125 * g2p * (eta3 * A2 - 0.5 * G2 - e2 * th * H2) * s2g
            + (5.0 / 12.0) * r4 * (-eta3 * A4 + 0.5 * G4 + e2 * th * H4) * s2g
            + 0.25 * r3 * e * s * (eta + 1.0 / (1.0 + eta) + th / (1.0 + th)) * c1
            + (5.0 / 64.0) * r5 * B5 * s * (e * e2 * (2.0 / (1.0 + eta) ** 2 + 5.0 / (1.0 + eta) + 9.0 * eta)
                                            + e * (22.0 + 6.0 * e2) + k5 * e * th / (1.0 + th)) * c1
            + (15.0 / 32.0) * r5 * e * s * k5 * D5 * th * (1.0 - th) * c1
            + (35.0 / 384.0) * r5 * eta3 * e * s * C5 * c3
            - (35.0 / 1152.0) * r5 * C5 * (e * s * (3.0 + 2.0 * e2) + e2 * e * th * tan_half) * c3
            - (35.0 / 576.0) * r5 * e2 * e * s * E5 * th * (1.0 - th) * c3)
    return jnp.zeros_like(a), de, e_dl, dI, sh_dh, dlam


def long_period_brouwer(elements, earth: EarthConstants = DEFAULT_EARTH, width: float = CRITICAL_WIDTH):
    """Brouwer's long-period terms in his own (singular) variables: ``(de, dI, dl, dg, dh)``.

    Divides by ``e`` and ``sin I``; used only by the tests, to check that the nonsingular combinations of
    :func:`long_period` equal the original ones and that all terms derive from one generating function.
    """
    a, e, i, _, g, _ = (elements[..., k] for k in range(6))
    e2 = e * e
    eta = jnp.sqrt((1.0 - e) * (1.0 + e))
    eta2 = eta * eta
    eta3 = eta2 * eta
    s, th = jnp.sin(i), jnp.cos(i)
    th2 = th * th
    th4 = th2 * th2
    th6 = th4 * th2
    _, g2p, _, r3, r4, r5 = _gammas(a, e, earth)
    q = _q_regularised(th2, width)
    q2 = q * q
    f2 = 1.0 - 11.0 * th2 - 40.0 * th4 * q
    f4 = 1.0 - 3.0 * th2 - 8.0 * th4 * q
    B5 = 1.0 - 9.0 * th2 - 24.0 * th4 * q
    C5 = 1.0 - 5.0 * th2 - 16.0 * th4 * q
    D5 = 3.0 + 16.0 * th2 * q + 40.0 * th4 * q2
    E5 = 5.0 + 32.0 * th2 * q + 80.0 * th4 * q2
    k5 = 4.0 + 3.0 * e2
    c1, s1 = jnp.cos(g), jnp.sin(g)
    c2, s2g = jnp.cos(2.0 * g), jnp.sin(2.0 * g)
    c3, s3 = jnp.cos(3.0 * g), jnp.sin(3.0 * g)
    de = ((0.125 * g2p * f2 - (5.0 / 12.0) * r4 * f4) * e * eta2 * c2
          + (0.25 * r3 + (5.0 / 64.0) * r5 * k5 * B5) * eta2 * s * s1
          - (35.0 / 384.0) * r5 * e2 * eta2 * s * C5 * s3)
    dI = -e * de / (eta2 * jnp.tan(i))
    dl = ((0.125 * g2p * f2 - (5.0 / 12.0) * r4 * f4) * eta3 * s2g
          - (0.25 * r3 + (5.0 / 64.0) * r5 * (4.0 + 9.0 * e2) * B5) * eta3 * (s / e) * c1
          + (35.0 / 384.0) * r5 * eta3 * e * s * C5 * c3)
    dg = (-(1.0 / 16.0) * g2p * (2.0 + e2 - 11.0 * (2.0 + 3.0 * e2) * th2 - 40.0 * (2.0 + 5.0 * e2) * th4 * q
                                 - 400.0 * e2 * th6 * q2) * s2g
          + (5.0 / 24.0) * r4 * (2.0 + e2 - 3.0 * (2.0 + 3.0 * e2) * th2 - 8.0 * (2.0 + 5.0 * e2) * th4 * q
                                 - 80.0 * e2 * th6 * q2) * s2g
          + 0.25 * r3 * (s / e - e * th2 / s) * c1
          + (5.0 / 64.0) * r5 * ((s / e - e * th2 / s) * k5 + e * s * (22.0 + 6.0 * e2)) * B5 * c1
          - (15.0 / 32.0) * r5 * e * th2 * s * k5 * D5 * c1
          - (35.0 / 1152.0) * r5 * (e * s * (3.0 + 2.0 * e2) - e2 * e * th2 / s) * C5 * c3
          + (35.0 / 576.0) * r5 * e2 * e * th2 * s * E5 * c3)
    dh = (-0.125 * g2p * e2 * th * (11.0 + 80.0 * th2 * q + 200.0 * th4 * q2) * s2g
          + (5.0 / 12.0) * r4 * e2 * th * (3.0 + 16.0 * th2 * q + 40.0 * th4 * q2) * s2g
          + 0.25 * r3 * e * th / s * c1
          + (5.0 / 64.0) * r5 * e * th / s * k5 * B5 * c1
          + (15.0 / 32.0) * r5 * e * th * s * k5 * D5 * c1
          - (35.0 / 1152.0) * r5 * e2 * e * th / s * C5 * c3
          - (35.0 / 576.0) * r5 * e2 * e * th * s * E5 * c3)
    return de, dI, dl, dg, dh


def short_period(elements, earth: EarthConstants = DEFAULT_EARTH):
    """Brouwer's first-order J2 short-period terms, nonsingular (Lyddane) form.

    Args:
        elements: ``(..., 6)`` elements at which the terms are evaluated (Brouwer's primed elements: mean a,
            long-period-corrected e, I, angles).
        earth: central-body constants.

    Returns:
        tuple ``(da, de, e_dl, dI, sh_dh, dlam)`` as in :func:`long_period`.
    """
    a, e, i, _, g, l = (elements[..., k] for k in range(6))
    e2 = e * e
    eta = jnp.sqrt((1.0 - e) * (1.0 + e))
    eta2 = eta * eta
    eta3 = eta2 * eta
    eta6 = eta3 * eta3
    s, th = jnp.sin(i), jnp.cos(i)
    s2, th2 = s * s, th * th
    g2, g2p, _, _, _, _ = _gammas(a, e, earth)
    E = solve_kepler(l, e)
    f = true_from_eccentric(E, e)
    cf, sf = jnp.cos(f), jnp.sin(f)
    ar = (1.0 + e * cf) / eta2  # a/r
    ar2, ar3 = ar * ar, ar * ar * ar
    c2f, s2f = jnp.cos(2.0 * g + 2.0 * f), jnp.sin(2.0 * g + 2.0 * f)
    c1f, s1f = jnp.cos(2.0 * g + f), jnp.sin(2.0 * g + f)
    c3f, s3f = jnp.cos(2.0 * g + 3.0 * f), jnp.sin(2.0 * g + 3.0 * f)
    p3 = 3.0 * th2 - 1.0

    poly = 3.0 * cf + 3.0 * e * cf * cf + e2 * cf**3  # ((1 + e cf)^3 - 1)/e
    da = a * g2 * (p3 * (e * (eta + 1.0 / (1.0 + eta)) + poly) * e / eta6 + 3.0 * s2 * ar3 * c2f)
    # note (a/r)^3 - eta^-3 = e ((1-eta^3)/e^2 ... ) written without cancellation:
    #   (a/r)^3 - eta^-3 = [(1 + e cf)^3 - eta^3]/eta^6 = e [e (eta + 1/(1+eta)) + poly]/eta^6
    de = 0.5 * eta2 * (g2 * (p3 * (e * (eta + 1.0 / (1.0 + eta)) + poly) + 3.0 * s2 * (e + poly) * c2f) / eta6
                       - g2p * s2 * (3.0 * c1f + c3f))
    dI = 0.5 * g2p * th * s * (3.0 * c2f + 3.0 * e * c1f + e * c3f)
    X = (2.0 * p3 * (ar2 * eta2 + ar + 1.0) * sf
         + 3.0 * s2 * ((-ar2 * eta2 - ar + 1.0) * s1f + (ar2 * eta2 + ar + 1.0 / 3.0) * s3f))
    e_dl = -0.25 * g2p * eta3 * X
    Y = 3.0 * s2f + 3.0 * e * s1f + e * s3f
    eq_centre = f - l + e * sf  # f - M + e sin f
    dh = -0.5 * g2p * th * (6.0 * eq_centre - Y)
    dg_reg = 0.25 * g2p * (6.0 * (5.0 * th2 - 1.0) * eq_centre + (3.0 - 5.0 * th2) * Y)  # dg without its X/e part
    dlam = 0.25 * g2p * eta2 * e / (1.0 + eta) * X + dg_reg + dh
    sh_dh = jnp.sin(0.5 * i) * dh
    return da, de, e_dl, dI, sh_dh, dlam


def _apply(elements, incr):
    """Lyddane's recombination: add the increments to the nonsingular variables and return classical elements.

    ``e' = |(e + de) (sin l, cos l) + e dl (cos l, -sin l)|``, ``sin(I'/2) = |(sin(I/2) + cos(I/2) dI/2)
    (sin h, cos h) + sin(I/2) dh (cos h, -sin h)|``, ``g' = (l + g + h)' - l' - h'`` (report lines 1971-1989).
    """
    a, e, i, h, g, l = (elements[..., k] for k in range(6))
    da, de, e_dl, dI, sh_dh, dlam = incr
    sl, cl = jnp.sin(l), jnp.cos(l)
    d1 = (e + de) * sl + e_dl * cl
    d2 = (e + de) * cl - e_dl * sl
    e_new = _safe_hypot(d1, d2)
    l_new = _wrap_near(_safe_atan2(d1, d2), l)
    sh, ch = jnp.sin(0.5 * i), jnp.cos(0.5 * i)
    shh, chh = jnp.sin(h), jnp.cos(h)
    p = sh + 0.5 * ch * dI
    d3 = p * shh + sh_dh * chh
    d4 = p * chh - sh_dh * shh
    i_new = 2.0 * jnp.arcsin(jnp.clip(_safe_hypot(d3, d4), 0.0, 1.0))
    h_new = _wrap_near(_safe_atan2(d3, d4), h)
    g_new = (l + g + h + dlam) - l_new - h_new
    return jnp.stack([a + da, e_new, i_new, h_new, g_new, l_new], axis=-1)


# ----------------------------------------------------------------------------------------------------------------
# public conversions


def _check(elements, earth, what):
    """Eager validation (skipped under tracing): clear errors naming the field."""
    if any(isinstance(v, jax.core.Tracer) for v in jax.tree_util.tree_leaves((elements, earth))):
        return
    import numpy as np

    x = np.asarray(elements, dtype=float)
    if x.shape[-1:] != (6,):
        raise ValueError(f"{what}: elements must have last axis 6 (a, e, i, raan, argp, M); got shape {x.shape}")
    a, e, i = x[..., 0], x[..., 1], x[..., 2]
    R = float(earth.radius)
    if not np.all(np.isfinite(x)):
        raise ValueError(f"{what}: elements contain non-finite values")
    if np.any(a <= R):
        raise ValueError(f"{what}: semi-major axis 'a' must exceed the Earth radius {R} m; got min {a.min()} m")
    if np.any((e < 0.0) | (e >= 1.0)):
        raise ValueError(f"{what}: eccentricity 'e' must be in [0, 1); got {e[(e < 0) | (e >= 1)].ravel()[:3]}")
    if np.any((i < 0.0) | (i > np.pi)):
        raise ValueError(f"{what}: inclination 'i' must be in [0, pi] rad; got {i[(i < 0) | (i > np.pi)].ravel()[:3]}")
    if np.any(a * (1.0 - e) <= R):
        raise ValueError(f"{what}: perigee radius a(1 - e) (fields 'a', 'e') is inside the Earth radius {R} m")
    if float(earth.j2) == 0.0 and any(float(v) != 0.0 for v in (earth.j3, earth.j4, earth.j5)):
        raise ValueError("earth: J3..J5 need a nonzero J2 in Brouwer's theory (long-period terms divide by J2)")


def mean_to_osculating(elements, earth: EarthConstants = DEFAULT_EARTH, width: float = CRITICAL_WIDTH,
                       zonal_short_period: bool = False):
    """Osculating elements from Brouwer mean elements (closed form; Brouwer 1959 with Lyddane 1963).

    Long-period terms are evaluated at the mean elements, short-period terms at the long-period-corrected
    (primed) elements.

    Args:
        elements: mean elements ``(..., 6)`` = (a [m], e, i [rad], raan [rad], argp [rad], M [rad]) at the
            time of interest (not the epoch values: apply :func:`secular_rates` first, or use ``propagate``).
        earth: central-body constants (default EGM96). width: critical-inclination regularisation width.
        zonal_short_period: (static) also add the first-order short-period terms of J3, J4, J5 (not in
            Brouwer's theory; see ``short_period_zonal``): 2-3x smaller periodic errors, ~3x the compile time.

    Returns:
        osculating elements ``(..., 6)``; angles continuous with the inputs (not wrapped).
    """
    elements = jnp.asarray(elements, dtype=jnp.float64)
    _check(elements, earth, "mean_to_osculating")
    return _osculating(elements, earth, width, zonal_short_period)


def _osculating(elements, earth, width, zonal_short_period=False):
    """Long-period then short-period increments.  The optimisation barriers keep XLA from fusing (and
    recomputing) the three stages into one graph, which halves the compile time of derivatives."""
    barrier = jax.lax.optimization_barrier
    primed = barrier(_apply(elements, barrier(long_period(elements, earth, width))))
    sp = short_period(primed, earth)
    if zonal_short_period:
        from stariss_jax.orbit.short_period_zonal import zonal_short_period as _zsp_terms

        flat = primed.reshape(-1, 6)
        js = ((3, earth.j3), (4, earth.j4), (5, earth.j5))
        extra = jax.vmap(lambda x: _zsp_terms(x, js, earth.mu, earth.radius))(flat)
        sp = tuple(a + b.reshape(a.shape) for a, b in zip(sp, extra))
    return _apply(primed, barrier(sp))


def _lyddane_vars(x):
    """Nonsingular variables ``(a, e cos l, e sin l, sin(I/2) cos h, sin(I/2) sin h, l+g+h)`` of elements x."""
    a, e, i, h, g, l = (x[..., k] for k in range(6))
    sh = jnp.sin(0.5 * i)
    return jnp.stack([a, e * jnp.cos(l), e * jnp.sin(l), sh * jnp.cos(h), sh * jnp.sin(h), l + g + h], axis=-1)


def _from_lyddane_vars(y, ref):
    a = y[..., 0]
    e = _safe_hypot(y[..., 1], y[..., 2])
    l = _wrap_near(_safe_atan2(y[..., 2], y[..., 1]), ref[..., 5])
    sh = _safe_hypot(y[..., 3], y[..., 4])
    i = 2.0 * jnp.arcsin(jnp.clip(sh, 0.0, 1.0))
    h = _wrap_near(_safe_atan2(y[..., 4], y[..., 3]), ref[..., 3])
    g = y[..., 5] - l - h
    return jnp.stack([a, e, i, h, g, l], axis=-1)


_O2M_ITERATIONS = 12


def _o2m_single(osc, earth, width, zonal_short_period=False):
    """Osculating -> mean for one element vector (6,), by fixed-point iteration with implicit derivative."""
    y_osc = _lyddane_vars(osc)

    def residual(y):
        x = _from_lyddane_vars(y, osc)
        r = _lyddane_vars(_osculating(x, earth, width, zonal_short_period)) - y_osc
        # l+g+h residual modulo 2 pi
        return r.at[5].set(jnp.remainder(r[5] + jnp.pi, _TWO_PI) - jnp.pi)

    def solve(f, y0):
        # x_{k+1} = x_k - f(x_k): contraction with ratio O(J2), converges to round-off in < 12 steps
        return jax.lax.fori_loop(0, _O2M_ITERATIONS, lambda _, y: y - f(y), y0)

    def tangent_solve(g, b):
        return jnp.linalg.solve(jax.jacfwd(g)(b), b)

    y = jax.lax.custom_root(residual, y_osc, solve, tangent_solve)
    return _from_lyddane_vars(y, osc)


def osculating_to_mean(elements, earth: EarthConstants = DEFAULT_EARTH, width: float = CRITICAL_WIDTH,
                       zonal_short_period: bool = False):
    """Brouwer mean elements from osculating elements: the inverse of :func:`mean_to_osculating`.

    Solved by fixed-point iteration on Lyddane's nonsingular variables (``y <- y - (Y(m2o(x(y))) - Y_osc)``,
    12 iterations; the contraction ratio is O(J2), so this reaches round-off).  Its derivative is obtained from
    the implicit function theorem through ``jax.lax.custom_root`` (a 6x6 linear solve with the Jacobian of the
    closed form), not by differentiating the iterations.  Not differentiable at exactly ``e = 0`` or ``i = 0``
    of the mean elements (polar-coordinate singularity of the classical elements themselves).

    Args:
        elements: osculating elements ``(..., 6)`` (a [m], e, i [rad], raan [rad], argp [rad], M [rad]).
        earth: central-body constants. width: critical-inclination regularisation width.
        zonal_short_period: (static) invert the extended closed form (see :func:`mean_to_osculating`).

    Returns:
        mean elements ``(..., 6)``, angles within pi of the osculating ones.
    """
    elements = jnp.asarray(elements, dtype=jnp.float64)
    _check(elements, earth, "osculating_to_mean")
    fn = lambda x: _o2m_single(x, earth, width, zonal_short_period)  # noqa: E731
    flat = elements.reshape(-1, 6)
    out = jax.vmap(fn)(flat)
    return out.reshape(elements.shape)


def energy_mean_motion_correction(elements, earth: EarthConstants = DEFAULT_EARTH, width: float = CRITICAL_WIDTH,
                                  zonal_short_period: bool = False):
    """Correction [rad/s] of the mean-anomaly rate that makes the orbit's mean motion consistent with its energy.

    Brouwer's short-period terms are first order (J2 only): the osculating state built from the mean elements
    has an energy that differs from the mean Hamiltonian :func:`mean_energy` by O(J2^2, J3, J4, J5) terms, i.e.
    a mean semi-major axis error of up to ~30 m in LEO and an along-track drift of 1-4 km/day against a numerical
    integration of the same field.  The energy ``E = v^2/2 + U(r)`` of the epoch state is an exact integral of
    the zonal problem, so we attribute the energy mismatch ``dE`` to the mean Delaunay momentum L and correct
    the mean motion by ``dn = d(dF/dL) = -3 dE / L`` (``dn/n = -3 a dE/mu``).  Everything else in the theory is
    unchanged.  This is an addition to Brouwer-Lyddane (``energy_correction=False`` in :func:`propagate` gives
    the plain theory).

    Args:
        elements: mean elements at epoch ``(..., 6)``. earth, width: as in :func:`mean_to_osculating`.

    Returns:
        ``dn``, shape ``elements.shape[:-1]`` [rad/s].
    """
    a, e, i = elements[..., 0], elements[..., 1], elements[..., 2]
    r_i, v_i = elements_to_cartesian(_osculating(elements, earth, width, zonal_short_period), earth.mu)
    energy = 0.5 * jnp.sum(v_i * v_i, axis=-1) + zonal_potential(r_i, earth)
    dE = energy - mean_energy(a, e, i, earth)
    return -3.0 * dE / jnp.sqrt(earth.mu * a)


def mean_elements_from_state(r_i, v_i, earth: EarthConstants = DEFAULT_EARTH, width: float = CRITICAL_WIDTH,
                             zonal_short_period: bool = False):
    """Brouwer mean elements ``(..., 6)`` of an ECI state: ``osculating_to_mean(cartesian_to_elements(r, v))``.

    Args:
        r_i: ECI position [m] ``(..., 3)``; v_i: ECI velocity [m/s] ``(..., 3)``; earth, width: as above.
    """
    from stariss_jax.orbit.kepler import cartesian_to_elements

    return osculating_to_mean(cartesian_to_elements(r_i, v_i, earth.mu), earth, width, zonal_short_period)


def mean_elements_at(elements, t, earth: EarthConstants = DEFAULT_EARTH, dn=0.0):
    """Mean elements at time ``t`` [s] after epoch: secular drift of M, argp and raan (a, e, i are constant).

    Args:
        elements: mean elements at epoch ``(..., 6)``; t: time [s], broadcastable with ``elements[..., 0]``.
        dn: extra mean-anomaly rate [rad/s] (see :func:`energy_mean_motion_correction`).

    Returns:
        ``(...)``-broadcast mean elements ``(..., 6)`` at ``t``.
    """
    elements = jnp.asarray(elements, dtype=jnp.float64)
    t = jnp.asarray(t, dtype=jnp.float64)
    a, e, i, h0, g0, l0 = (elements[..., k] for k in range(6))
    ldot, gdot, hdot = secular_rates(a, e, i, earth)
    ldot = ldot + dn
    shape = jnp.broadcast_shapes(a.shape, t.shape)
    bc = lambda v: jnp.broadcast_to(v, shape)  # noqa: E731
    return jnp.stack([bc(a), bc(e), bc(i), h0 + hdot * t, g0 + gdot * t, l0 + ldot * t], axis=-1)


def propagate(elements, t, earth: EarthConstants = DEFAULT_EARTH, width: float = CRITICAL_WIDTH,
              energy_correction: bool = True, zonal_short_period: bool = False):
    """ECI position and velocity of the Brouwer-Lyddane orbit (report 4.1.6) at times ``t`` after epoch.

    Closed form, no numerical integration; jit, vmap and grad friendly (with respect to the elements, the times
    and the Earth constants).

    Args:
        elements: Brouwer mean elements at epoch ``(..., 6)`` = (a [m], e [-], i [rad], raan [rad], argp [rad],
            M0 [rad]); ``0 <= e < 1``, ``0 <= i < pi`` (i -> pi is singular in Lyddane's variables).
        t: time after epoch [s]; any shape broadcastable with ``elements[..., 0]`` (e.g. a vector of times for
            one orbit, or one time per orbit of a batch).
        earth: ``EarthConstants`` (default ``DEFAULT_EARTH``, EGM96). width: critical-inclination width.
        energy_correction: (static) add :func:`energy_mean_motion_correction` to the mean motion (default);
            ``False`` gives plain Brouwer-Lyddane.
        zonal_short_period: (static) add the first-order J3..J5 short-period terms (see
            :func:`mean_to_osculating`).

    Returns:
        ``(r_i, v_i)``: ECI position [m] and velocity [m/s], shape ``broadcast(elements[..., 0], t) + (3,)``;
        the velocity is the osculating (two-body) velocity of the osculating elements.

    Raises:
        ValueError: (eager calls only) naming the offending field for ``a <= radius``, ``e`` outside [0, 1),
            ``i`` outside [0, pi] or a perigee inside the Earth.
    """
    elements = jnp.asarray(elements, dtype=jnp.float64)
    _check(elements, earth, "propagate")
    zsp = zonal_short_period
    dn = energy_mean_motion_correction(elements, earth, width, zsp) if energy_correction else 0.0
    mean_t = mean_elements_at(elements, t, earth, dn)
    return elements_to_cartesian(_osculating(mean_t, earth, width, zsp), earth.mu)
