"""Verification cases of the orbit generator (issue 6): Brouwer-Lyddane against DOP853, limits, round trip, sun.

Each case runs in a few seconds on one CPU core.  Reference values are independent of the JAX code: scipy DOP853
integrations of the J2..J5 field written in NumPy (``stariss_jax.reference.orbit_zonal``), a NumPy Kepler solver,
central finite differences and Meeus' worked example of the Sun.
"""

from __future__ import annotations

import math

import numpy as np

from stariss_jax.verify.registry import Row, register

_D = math.pi / 180.0
_R_EARTH = 6378136.3

# test orbits of the issue: name -> mean elements (a [m], e, i [rad], raan, argp, M0 [rad])
# (short names: the CLI prints the first 48 characters of a row's quantity)
ZONAL_ORBITS = {
    "leo-400km": (_R_EARTH + 400e3, 1e-3, 51.6 * _D, 30 * _D, 40 * _D, 10 * _D),
    "near-eq": (_R_EARTH + 400e3, 1e-4, 0.5 * _D, 30 * _D, 40 * _D, 10 * _D),
    "ecc-0.05": (7200e3, 0.05, 28.5 * _D, 60 * _D, 120 * _D, 200 * _D),
}
CRITICAL_ORBIT = (7000e3, 0.01, math.acos(math.sqrt(0.2)), 30 * _D, 40 * _D, 10 * _D)
HORIZONS = ((6000.0, 100.0), (86400.0, 2000.0))  # (time [s], limit [m]) of the issue

_JITTED = {}


def _jit(name):
    """Jitted public functions, compiled once per process (eager dispatch of the closed form is slow)."""
    if name not in _JITTED:
        import jax

        from stariss_jax import orbit

        fn = getattr(orbit, name)
        static = ("zonal_short_period",) + (("energy_correction",) if name == "propagate" else ())
        _JITTED[name] = jax.jit(fn, static_argnames=static)
    return _JITTED[name]


def zonal_errors(elements, times, rtol=1e-10, energy_correction=True, zonal_short_period=False):
    """Position error [m] of ``propagate`` against DOP853 of the J2..J5 field from ``mean_to_osculating``.

    The integration starts from the closed-form state at t = 0 (which is ``mean_to_osculating`` of the
    elements, converted to Cartesian).  Returns ``(errors at times, (r_ours, r_ref))``.
    """
    import jax.numpy as jnp

    from stariss_jax.orbit import DEFAULT_EARTH as E
    from stariss_jax.reference.orbit_zonal import integrate_zonal

    propagate = _jit("propagate")

    times = np.asarray(times, dtype=float)
    t_all = np.concatenate([[0.0], times])
    r, v = propagate(jnp.asarray(elements), jnp.asarray(t_all), energy_correction=energy_correction,
                     zonal_short_period=zonal_short_period)
    r, v = np.asarray(r), np.asarray(v)
    j = [float(E.j2), float(E.j3), float(E.j4), float(E.j5)]
    r_ref, _ = integrate_zonal(r[0], v[0], t_all, float(E.mu), float(E.radius), j, rtol=rtol, atol_r=1e-5)
    err = np.linalg.norm(r - r_ref, axis=-1)
    return err[1:], (r[1:], r_ref[1:])


@register("orbit-zonal", "Brouwer-Lyddane J2..J5 vs DOP853 of the zonal field: position error [m] / limit",
          expected_s=8)
def case_orbit_zonal(reduced: bool = False) -> list[Row]:
    """Brouwer-Lyddane J2..J5 vs DOP853 of the zonal field: position error [m] / limit.

    Reduced: the 6000 s horizon only (limit 100 m), not the 1-day one (2000 m): the DOP853 reference
    integrations are most of the time. The limits are the issue's, per horizon."""
    rows = []
    horizons = HORIZONS[:1] if reduced else HORIZONS
    for name, el in ZONAL_ORBITS.items():
        err, _ = zonal_errors(el, [h[0] for h in horizons])
        for (t, lim), e in zip(horizons, err):
            rows.append(Row("orbit-zonal", f"{name} |dr| at {t:.0f} s [m], limit {lim:.0f}",
                            float(e), 0.0, 1.0, scale=lim))
    return rows


@register("orbit-zonal-extended", "as orbit-zonal with the J3..J5 short-period terms (zonal_short_period=True)",
          expected_s=12)
def case_orbit_zonal_extended(reduced: bool = False) -> list[Row]:
    """As orbit-zonal with the J3..J5 short-period terms (zonal_short_period=True).

    Reduced: the rows over 0-6000 s only (limit 100 m), not the 1-day row (2000 m)."""
    rows = []
    times = np.arange(60.0, 6000.0 + 1.0, 60.0)
    for name, el in ZONAL_ORBITS.items():
        err, _ = zonal_errors(el, times if reduced else np.concatenate([times, [86400.0]]),
                              zonal_short_period=True)
        err_orbit = err[: len(times)]  # 60 .. 6000 s
        rows.append(Row("orbit-zonal-extended", f"{name} |dr| at 6000 s [m], limit 100", float(err_orbit[-1]), 0.0,
                        1.0, scale=100.0))
        rows.append(Row("orbit-zonal-extended", f"{name} max |dr| 0-6000 s [m], limit 100",
                        float(err_orbit.max()), 0.0, 1.0, scale=100.0))
        if not reduced:
            rows.append(Row("orbit-zonal-extended", f"{name} |dr| at 86400 s [m], limit 2000", float(err[-1]), 0.0,
                            1.0, scale=2000.0))
    return rows


@register("orbit-critical", "Brouwer-Lyddane at the critical inclination (63.43 deg, e=0.01) vs DOP853, 1 day",
          expected_s=7)
def case_orbit_critical(reduced: bool = False) -> list[Row]:
    """Brouwer-Lyddane at the critical inclination (63.43 deg, e=0.01) vs DOP853, 1 day.

    Reduced: the 6000 s row only (limit 100 m); the critical-inclination terms (1 / (1 - 5 cos^2 i)) enter
    the solution from the start, so a mishandled singularity shows at 6000 s already."""
    err, _ = zonal_errors(CRITICAL_ORBIT, [6000.0] if reduced else [6000.0, 86400.0])
    rows = [Row("orbit-critical", "i=63.435 |dr| at 6000 s [m], limit 100", float(err[0]), 0.0,
                1.0, scale=100.0)]
    if not reduced:
        rows.append(Row("orbit-critical", "i=63.435 |dr| at 86400 s [m], limit 2000", float(err[1]),
                        0.0, 1.0, scale=2000.0))
    return rows


def _kepler_numpy(el, t, mu):
    """Independent NumPy two-body position: Newton on Kepler's equation, perifocal -> ECI by rotations."""
    a, e, i, raan, argp, M0 = el
    n = math.sqrt(mu / a**3)
    M = M0 + n * np.asarray(t)
    E = M.copy()
    for _ in range(50):
        E = E - (E - e * np.sin(E) - M) / (1 - e * np.cos(E))
    xp = np.stack([a * (np.cos(E) - e), a * math.sqrt(1 - e * e) * np.sin(E), 0 * E])

    def R3(x):
        return np.array([[math.cos(x), -math.sin(x), 0], [math.sin(x), math.cos(x), 0], [0, 0, 1]])

    def R1(x):
        return np.array([[1, 0, 0], [0, math.cos(x), -math.sin(x)], [0, math.sin(x), math.cos(x)]])

    return (R3(raan) @ R1(i) @ R3(argp) @ xp).T


@register("orbit-kepler-limit", "J2..J5 = 0: Brouwer-Lyddane equals two-body motion to round-off", expected_s=7.5)
def case_orbit_kepler_limit(reduced: bool = False) -> list[Row]:
    """J2..J5 = 0: Brouwer-Lyddane equals two-body motion to round-off.

    The same in both sizes (a closed form and its jitted evaluation: nothing to reduce).
    """
    import jax.numpy as jnp

    from stariss_jax.orbit import DEFAULT_EARTH

    propagate = _jit("propagate")
    kep = DEFAULT_EARTH.kepler()
    t = np.linspace(0.0, 86400.0, 97)
    rows = []
    for name, el in ZONAL_ORBITS.items():
        r, _ = propagate(jnp.asarray(el), jnp.asarray(t), kep)
        ref = _kepler_numpy(el, t, float(kep.mu))
        # round-off: M reaches ~100 rad after a day; a few ulps of n*t give |dr| ~ a * 100 * 1e-15 ~ 1e-6 m
        rows.append(Row("orbit-kepler-limit", f"{name} max |r - r_kep| 1 day [m], tol 1e-5",
                        float(np.max(np.linalg.norm(np.asarray(r) - ref, axis=-1))), 0.0, 1.0, scale=1e-5))
    return rows


@register("orbit-roundtrip", "osculating_to_mean(mean_to_osculating(x)) == x", expected_s=8.7)
def case_orbit_roundtrip(reduced: bool = False) -> list[Row]:
    """osculating_to_mean(mean_to_osculating(x)) == x.

    The same in both sizes (a closed form and its jitted evaluation: nothing to reduce).
    """
    import jax.numpy as jnp

    mean_to_osculating, osculating_to_mean = _jit("mean_to_osculating"), _jit("osculating_to_mean")
    els = np.array(list(ZONAL_ORBITS.values()) + [CRITICAL_ORBIT])
    back = np.asarray(osculating_to_mean(mean_to_osculating(jnp.asarray(els))))
    d = back - els
    d[:, 0] /= els[:, 0]
    d[:, 3:] = (d[:, 3:] + np.pi) % (2 * np.pi) - np.pi
    # argp and M are individually ill-conditioned at small e (only argp + M is well defined): weight by e
    d[:, 4] *= els[:, 1]
    d[:, 5] *= els[:, 1]
    return [Row("orbit-roundtrip", "roundtrip (da/a,de,di,dW,e dw,e dM), tol 1e-10",
                float(np.max(np.abs(d))), 0.0, 1.0, scale=1e-10)]


@register("orbit-gradient", "d(position)/d(mean elements) of propagate vs central finite differences", expected_s=12)
def case_orbit_gradient(reduced: bool = False) -> list[Row]:
    """d(position)/d(mean elements) of propagate vs central finite differences.

    The same in both sizes (a closed form and its jitted evaluation: nothing to reduce).
    """
    import jax
    import jax.numpy as jnp

    from stariss_jax import orbit

    propagate = _jit("propagate")
    el = np.array(ZONAL_ORBITS["leo-400km"])
    t = 5000.0
    # eager forward-mode Jacobian: compiling jit(jacfwd) of the closed form costs more than running it eagerly
    J = np.asarray(jax.jacfwd(lambda x: orbit.propagate(x, t)[0])(jnp.asarray(el)))
    steps = np.array([1.0, 1e-6, 1e-6, 1e-6, 1e-6, 1e-6])  # [m, -, rad ...]: truncation ~h^2, round-off ~1e-9/h
    fd = np.zeros((3, 6))
    for k in range(6):
        dp, dm = el.copy(), el.copy()
        dp[k] += steps[k]
        dm[k] -= steps[k]
        fd[:, k] = (np.asarray(propagate(jnp.asarray(dp), t)[0]) - np.asarray(propagate(jnp.asarray(dm), t)[0])) / (
            2 * steps[k])
    colscale = np.max(np.abs(fd), axis=0)
    rel = float(np.max(np.abs(J - fd) / colscale))
    return [Row("orbit-gradient", "dr/d(elements) vs FD, col-rel err, tol 1e-5",
                rel, 0.0, 1.0, scale=1e-5)]


@register("orbit-sun", "Almanac low-precision Sun vs Meeus example 25.b (1992 Oct 13.0 TD), deg", expected_s=4.5)
def case_orbit_sun(reduced: bool = False) -> list[Row]:
    """Almanac low-precision Sun vs Meeus example 25.b (1992 Oct 13.0 TD), deg.

    The same in both sizes (a closed form and its jitted evaluation: nothing to reduce).
    """
    from stariss_jax.orbit import julian_date, right_ascension_declination, sun_almanac

    jd = julian_date(1992, 10, 13)
    s, dist, lam, _ = sun_almanac(jd)
    ra, dec = right_ascension_declination(s)
    deg = 180.0 / math.pi
    # Meeus, Astronomical Algorithms (2nd ed.), example 25.b (VSOP87): apparent lambda 199 deg 54' 21.818",
    # alpha = 13h13m30.749s, delta = -7 deg 47' 01.74", R = 0.99760775 AU. Almanac precision: 0.01 deg.
    return [
        Row("orbit-sun", "apparent longitude [deg], tol 0.01", float(lam) * deg, 199.906060, 1.0,
            rel_err=abs(float(lam) * deg - 199.906060) / 0.01),
        Row("orbit-sun", "right ascension [deg], tol 0.01", float(ra) * deg, 198.378121, 1.0,
            rel_err=abs(float(ra) * deg - 198.378121) / 0.01),
        Row("orbit-sun", "declination [deg], tol 0.01", float(dec) * deg, -7.783817, 1.0,
            rel_err=abs(float(dec) * deg + 7.783817) / 0.01),
        Row("orbit-sun", "distance [AU], tol 1e-4", float(dist) / 149597870700.0, 0.99760775, 1.0,
            rel_err=abs(float(dist) / 149597870700.0 - 0.99760775) / 1e-4),
    ]
