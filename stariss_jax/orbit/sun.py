"""Earth-to-Sun unit vector (report 4.1.5.2, lines ~1578-1590), a low-precision solar ephemeris, eclipse flag.

* The report's vector: ``S_ECI = (cos Gamma, sin Gamma cos Delta, sin Gamma sin Delta)`` with ``Gamma`` the
  rotation of the Sun in the ecliptic plane (ecliptic longitude) and ``Delta`` the "deflection of the ecliptic"
  (obliquity).  It is the ecliptic direction ``(cos Gamma, sin Gamma, 0)`` rotated about x by ``Delta``.
* The Astronomical Almanac's low-precision formulas (section C, "Sun, low-precision formulas", valid 1950-2050,
  precision 0.01 deg in longitude), which give ``Gamma`` (= apparent longitude lambda) and ``Delta`` (= mean
  obliquity epsilon) from a Julian date, so the same report vector applies.  Frame: mean equator and equinox of
  date (the ECI of the orbit generator to this precision).
* Cylindrical Earth shadow: the station is eclipsed when ``r.S < 0`` and its distance to the Earth-Sun line is
  below the Earth radius. Exact (boolean) and smooth (logistic, width ``w`` [m]) forms are given; studies that
  differentiate through eclipses use the smooth one.
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp

AU = 149597870700.0
"""Astronomical unit [m] (IAU 2012)."""

J2000 = 2451545.0
"""Julian date of J2000.0 (2000 January 1, 12h TT)."""

_DEG = math.pi / 180.0


def sun_vector_report(gamma, delta):
    """Earth-to-Sun unit vector in ECI from the report's angles (4.1.5.2).

    Args:
        gamma: Gamma, rotation of the Sun in the ecliptic plane (ecliptic longitude) [rad], any shape.
        delta: Delta, deflection (obliquity) of the ecliptic [rad], broadcastable.

    Returns:
        unit vector ``(..., 3)`` in ECI.
    """
    gamma = jnp.asarray(gamma, dtype=jnp.float64)
    delta = jnp.asarray(delta, dtype=jnp.float64)
    cg, sg = jnp.cos(gamma), jnp.sin(gamma)
    return jnp.stack([cg * jnp.ones_like(delta), sg * jnp.cos(delta), sg * jnp.sin(delta)], axis=-1)


TROPICAL_YEAR = 365.24219 * 86400.0
"""Tropical year [s] (rate of Gamma in :func:`sun_vector_linear`)."""

OBLIQUITY_J2000 = 23.4392911 * _DEG
"""Mean obliquity of the ecliptic at J2000 [rad] (IAU 1980: 23 deg 26' 21.448")."""


def sun_vector_linear(t, gamma0, delta=OBLIQUITY_J2000, period=TROPICAL_YEAR):
    """The report's Sun (4.1.5.2) with Gamma advancing uniformly: ``Gamma = gamma0 + 2 pi t / period``.

    The simplest model consistent with the report's two angles (a circular Earth orbit); the Almanac ephemeris
    :func:`sun_vector` adds the equation of centre (up to 1.9 deg).

    Args:
        t: time after epoch [s], any shape. gamma0: ecliptic longitude of the Sun at epoch [rad].
        delta: obliquity [rad]. period: period of Gamma [s].

    Returns:
        unit vector ``(..., 3)`` in ECI.
    """
    t = jnp.asarray(t, dtype=jnp.float64)
    return sun_vector_report(gamma0 + 2.0 * jnp.pi * t / period, delta)


def julian_date(year: int, month: int, day: int, hour: int = 0, minute: int = 0, second: float = 0.0) -> float:
    """Julian date of a Gregorian calendar epoch (Meeus, Astronomical Algorithms, ch. 7). Plain Python.

    Args:
        year, month (1-12), day (1-31), hour, minute, second: UT (or TT) calendar epoch.

    Returns:
        Julian date [day].

    Raises:
        ValueError: naming the field if month, day, hour, minute or second is out of range.
    """
    for name, val, lo, hi in (("month", month, 1, 12), ("day", day, 1, 31), ("hour", hour, 0, 23),
                              ("minute", minute, 0, 59), ("second", second, 0, 60.999999)):
        if not lo <= val <= hi:
            raise ValueError(f"julian_date: {name}={val} outside [{lo}, {hi}]")
    y, m = (year - 1, month + 12) if month <= 2 else (year, month)
    A = y // 100
    B = 2 - A + A // 4
    frac = (hour + minute / 60.0 + second / 3600.0) / 24.0
    return math.floor(365.25 * (y + 4716)) + math.floor(30.6001 * (m + 1)) + day + frac + B - 1524.5


def sun_almanac(jd):
    """Low-precision Sun of the Astronomical Almanac (1950-2050, ~0.01 deg): direction and distance.

    ``n = JD - 2451545``; mean longitude ``L = 280.460 + 0.9856474 n`` deg; mean anomaly
    ``g = 357.528 + 0.9856003 n`` deg; ecliptic longitude ``lambda = L + 1.915 sin g + 0.020 sin 2g`` deg;
    obliquity ``eps = 23.439 - 4e-7 n`` deg; distance ``R = 1.00014 - 0.01671 cos g - 0.00014 cos 2g`` AU.

    Args:
        jd: Julian date [day] (UT; TT - UT ~ 1 min moves the Sun by 0.0008 deg), any shape.

    Returns:
        ``(s_i, distance, gamma, delta)``: unit vector ``(..., 3)`` (mean equator/equinox of date), distance
        [m], ecliptic longitude Gamma [rad] and obliquity Delta [rad] (the report's angles).
    """
    n = jnp.asarray(jd, dtype=jnp.float64) - J2000
    L = (280.460 + 0.9856474 * n) * _DEG
    g = (357.528 + 0.9856003 * n) * _DEG
    lam = L + (1.915 * jnp.sin(g) + 0.020 * jnp.sin(2.0 * g)) * _DEG
    eps = (23.439 - 4.0e-7 * n) * _DEG
    dist = (1.00014 - 0.01671 * jnp.cos(g) - 0.00014 * jnp.cos(2.0 * g)) * AU
    lam = jnp.remainder(lam, 2.0 * jnp.pi)
    return sun_vector_report(lam, eps), dist, lam, eps


def sun_vector(epoch_jd, t):
    """Earth-to-Sun unit vector in ECI at ``t`` [s] after the calendar epoch ``epoch_jd`` (see :func:`julian_date`)."""
    return sun_almanac(epoch_jd + jnp.asarray(t, dtype=jnp.float64) / 86400.0)[0]


def right_ascension_declination(s_i):
    """Right ascension [rad, 0..2pi) and declination [rad] of an ECI unit vector ``(..., 3)``."""
    ra = jnp.remainder(jnp.arctan2(s_i[..., 1], s_i[..., 0]), 2.0 * jnp.pi)
    return ra, jnp.arcsin(jnp.clip(s_i[..., 2], -1.0, 1.0))


def in_shadow(r_i, s_i, radius):
    """Exact cylindrical-shadow eclipse flag (True: eclipsed, arrays unlit).

    Args:
        r_i: station ECI position [m] ``(..., 3)``. s_i: Earth-to-Sun unit vector ``(..., 3)``.
        radius: Earth radius [m] (e.g. ``DEFAULT_EARTH.radius``).
    """
    r_i, s_i = jnp.broadcast_arrays(r_i, s_i)  # (..., 3) each: one Sun direction may serve many positions
    along = jnp.sum(r_i * s_i, axis=-1)
    perp = jnp.linalg.norm(r_i - along[..., None] * s_i, axis=-1)
    return (along < 0.0) & (perp < radius)


def shadow_smooth(r_i, s_i, radius, width=1.0e4):
    """Smooth cylindrical-shadow factor in (0, 1), ~1 eclipsed, ~0 lit: ``sig((R - rho)/w) sig(-(r.S)/w)``.

    ``width`` [m] sets the sharpness (default 10 km: the station crosses it in ~1.3 s); it tends to
    :func:`in_shadow` as ``width -> 0``.
    """
    r_i, s_i = jnp.broadcast_arrays(r_i, s_i)  # (..., 3) each: one Sun direction may serve many positions
    along = jnp.sum(r_i * s_i, axis=-1)
    perp = jnp.linalg.norm(r_i - along[..., None] * s_i, axis=-1)
    return jax.nn.sigmoid((radius - perp) / width) * jax.nn.sigmoid(-along / width)
