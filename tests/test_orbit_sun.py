"""Sun vector of the report, Almanac low-precision ephemeris and the eclipse flag (stariss_jax.orbit.sun)."""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from stariss_jax.orbit import (in_shadow, julian_date, right_ascension_declination, shadow_smooth, sun_almanac,
                               sun_vector_report)

D = math.pi / 180


def test_julian_date_meeus_examples():
    # Meeus, Astronomical Algorithms, ch. 7: 2000 Jan 1.5 = 2451545.0, 1957 Oct 4.81 = 2436116.31, 1987 Jun 19.5
    assert julian_date(2000, 1, 1, 12) == 2451545.0
    assert julian_date(1957, 10, 4, 19, 26, 24) == pytest.approx(2436116.31, abs=1e-8)
    assert julian_date(1987, 6, 19, 12) == 2446966.0
    with pytest.raises(ValueError, match="month"):
        julian_date(2000, 13, 1)


def test_report_vector_is_rotated_ecliptic():
    g, d = 0.7, 23.44 * D
    s = np.asarray(sun_vector_report(g, d))
    Rx = np.array([[1, 0, 0], [0, math.cos(d), -math.sin(d)], [0, math.sin(d), math.cos(d)]])
    assert np.allclose(s, Rx @ np.array([math.cos(g), math.sin(g), 0.0]), atol=1e-15)


def test_linear_sun_matches_almanac_to_equation_of_centre():
    from stariss_jax.orbit import sun_vector, sun_vector_linear

    jd0 = julian_date(2024, 3, 20, 3, 6)
    t = jnp.linspace(0.0, 365.0 * 86400.0, 50)
    ang = jnp.arccos(jnp.clip(jnp.sum(sun_vector(jd0, t) * sun_vector_linear(t, 0.0), -1), -1, 1))
    # the Almanac adds 1.915 sin g + 0.020 sin 2g deg, and the linear model is phased at the equinox (g ~ 76 deg,
    # where the equation of centre is +1.86 deg): their difference stays below 1.935 + 1.86 + obliquity effect
    assert 3.0 < float(jnp.max(ang)) / D < 3.9


def test_almanac_equinox_and_solstice():
    # March equinox 2024-03-20 03:06 UT: longitude 0; June solstice 2024-06-20 20:51 UT: declination +eps
    s, _, lam, eps = sun_almanac(julian_date(2024, 3, 20, 3, 6))
    assert abs(((float(lam) + math.pi) % (2 * math.pi)) - math.pi) / D < 0.01
    s, _, lam, eps = sun_almanac(julian_date(2024, 6, 20, 20, 51))
    _, dec = right_ascension_declination(s)
    assert abs(float(dec) - float(eps)) / D < 0.001  # the declination is stationary at the solstice


def test_eclipse_flags():
    R = 6378136.3
    s = jnp.array([1.0, 0.0, 0.0])
    pts = jnp.array([[-7e6, 0, 0], [7e6, 0, 0], [-7e6, 6.5e6, 0], [-7e6, 6.3e6, 0], [0, 7e6, 0]])
    assert list(np.asarray(in_shadow(pts, s, R))) == [True, False, False, True, False]
    sm = np.asarray(shadow_smooth(pts, s, R, width=1e3))
    assert np.allclose(sm, [1, 0, 0, 1, 0], atol=1e-6)
    # differentiable across the shadow boundary
    g = jax.grad(lambda y: shadow_smooth(jnp.array([-7e6, y, 0.0]), s, R, 1e4))(R)
    assert float(g) < 0 and np.isfinite(float(g))
