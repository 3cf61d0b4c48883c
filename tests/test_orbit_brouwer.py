"""Brouwer-Lyddane theory (stariss_jax.orbit.brouwer): internal consistency, limits, derivatives, batching.

Accuracy against a DOP853 integration of the J2..J5 field is in ``test_orbit_verify.py`` (cases orbit-zonal,
orbit-critical); here the checks are structural and independent of that integration.
"""

import math

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from stariss_jax.orbit import (DEFAULT_EARTH, EarthConstants, mean_energy, mean_to_osculating, osculating_to_mean,
                               propagate, secular_rates)
from stariss_jax.orbit import brouwer as B
from stariss_jax.orbit.gravity import zonal_acceleration as zonal_acceleration_jax
from stariss_jax.orbit.gravity import zonal_jerk, zonal_potential
from stariss_jax.reference.orbit_zonal import zonal_acceleration, zonal_potential as zonal_potential_np
from stariss_jax.verify.cases_orbit import _jit

D = math.pi / 180
MU = float(DEFAULT_EARTH.mu)
PROP = jax.jit(propagate)


def JAC(x, t):
    """d r_i / d elements. Eager on purpose: XLA needs ~10-20 s to compile jit(jacfwd) of the closed form on this
    2-core machine, the eager forward-mode pass takes ~1 s."""
    return jax.jacfwd(lambda y: propagate(y, t)[0])(x)


def _elements_from_delaunay(L, G, H, g):
    a = L**2 / MU
    e = jnp.sqrt(1.0 - (G / L) ** 2)
    i = jnp.arccos(H / G)
    return jnp.stack([a, e, i, 0.3, g, 0.0])


@pytest.mark.parametrize("a,e,i", [(7.2e6, 0.1, 0.8), (9.0e6, 0.3, 1.9), (6.9e6, 0.02, 0.3)])
def test_secular_rates_are_gradient_of_mean_energy(a, e, i):
    """dM/dt, dargp/dt, draan/dt = dF/dL, dF/dG, dF/dH of the mean Hamiltonian (Kepler + J2 + J2^2 + J4).

    ``mean_energy`` writes <U_J2> and <U_J4> from their averages over the orbit (closed forms) and the J2^2 part
    by integrating the rates once; agreement of all three partial derivatives (to 1e-12 relative, round-off of
    the 6 orders of magnitude between n and the J2^2 rates) checks Brouwer's rates for mutual consistency.
    """

    def F(LGH):
        L, G, H = LGH
        x = _elements_from_delaunay(L, G, H, 0.0)
        return mean_energy(x[0], x[1], x[2])

    L = math.sqrt(MU * a)
    G = L * math.sqrt(1 - e * e)
    H = G * math.cos(i)
    grad = np.asarray(jax.jit(jax.grad(F))(jnp.array([L, G, H])))
    rates = np.asarray(secular_rates(a, e, i))
    assert abs(grad[0] - rates[0]) / rates[0] < 1e-11
    assert np.allclose(grad[1:], rates[1:], rtol=1e-9, atol=1e-20)


@pytest.mark.parametrize("a,e,i,g", [(7.2e6, 0.1, 0.8, 0.4), (8.5e6, 0.25, 1.3, 2.0), (7.0e6, 0.05, 2.2, 4.0)])
def test_long_period_terms_derive_from_one_generating_function(a, e, i, g):
    """Brouwer's long-period terms are a canonical transformation: all follow from W(L, G, H, g).

    From de (J2^2, J3, J4, J5) we build dG = -(L e/eta) de, W = int dG dg (harmonics 1..3 of g, by exact discrete
    Fourier projection), and check dl = -dW/dL, dg = -dW/dG, dh = -dW/dH and dI from dH = 0 against the printed
    terms: an independent test of every coefficient of dl, dg, dh, dI relative to de.
    """
    L = math.sqrt(MU * a)
    G = L * math.sqrt(1 - e * e)
    H = G * math.cos(i)
    gs = jnp.arange(8, dtype=float) * (2 * math.pi / 8)

    def W(LGH, gg):
        Lx, Gx, Hx = LGH
        xs = jax.vmap(lambda q: _elements_from_delaunay(Lx, Gx, Hx, q))(gs)
        de = B.long_period_brouwer(xs)[0]
        ex = xs[0, 1]
        dG = -(Lx * ex / jnp.sqrt(1 - ex**2)) * de
        tot = 0.0
        for k in (1, 2, 3):
            A = 2.0 / 8 * jnp.sum(dG * jnp.cos(k * gs))
            Bk = 2.0 / 8 * jnp.sum(dG * jnp.sin(k * gs))
            tot = tot + (A * jnp.sin(k * gg) - Bk * jnp.cos(k * gg)) / k
        return tot

    dW = np.asarray(jax.jit(jax.grad(W))(jnp.array([L, G, H]), g))
    de, dI, dl, dg, dh = (float(v) for v in B.long_period_brouwer(_elements_from_delaunay(L, G, H, g)))
    scale = abs(de) + 1e-3 * abs(dg)  # magnitude of the terms
    assert abs(dl + dW[0]) < 1e-9 * max(abs(dl), 1e-6)
    assert abs(dg + dW[1]) < 1e-9 * max(abs(dg), 1e-6)
    assert abs(dh + dW[2]) < 1e-9 * max(abs(dh), 1e-6)
    # dI: cos I = H/G with dH = 0 -> dI = cos I dG / (G sin I)
    dGv = -(L * e / math.sqrt(1 - e * e)) * de
    assert abs(dI - math.cos(i) * dGv / (G * math.sin(i))) < 1e-12 + 1e-9 * abs(dI)
    assert scale > 0


@pytest.mark.parametrize("x", [[7.2e6, 0.05, 0.9, 0.4, 1.1, 2.3], [6.8e6, 1e-3, 0.2, 4.0, 5.5, 0.3]])
def test_numerical_generating_function_reproduces_brouwer_j2_short_period(x):
    """The DFT generating function used for the J3..J5 short-period terms, applied to J2, equals Brouwer's
    closed-form J2 short-period terms (an independent derivation of both).  Tolerance 1e-9 relative: the
    increments of e divide by e (round-off 1e-16/e of the Delaunay partials), nothing else is approximated."""
    from stariss_jax.orbit.short_period_zonal import zonal_short_period

    x = jnp.asarray(x)
    E = DEFAULT_EARTH
    ours = B.short_period(x, E)
    num = zonal_short_period(x, ((2, E.j2),), E.mu, E.radius)
    for p, q in zip(ours, num):
        assert abs(float(p) - float(q)) <= 1e-9 * abs(float(p)) + 1e-16, (p, q)


def test_nonsingular_combinations_equal_brouwer_terms():
    x = jnp.array([7.3e6, 0.12, 0.9, 0.4, 1.7, 0.0])
    da, de, e_dl, dI, sh_dh, dlam = (float(v) for v in B.long_period(x))
    de_b, dI_b, dl_b, dg_b, dh_b = (float(v) for v in B.long_period_brouwer(x))
    e, i = 0.12, 0.9
    assert da == 0.0
    assert de == pytest.approx(de_b, rel=1e-12)
    assert e_dl == pytest.approx(e * dl_b, rel=1e-12)
    assert dI == pytest.approx(dI_b, rel=1e-12)
    assert sh_dh == pytest.approx(math.sin(i / 2) * dh_b, rel=1e-12)
    assert dlam == pytest.approx(dl_b + dg_b + dh_b, rel=1e-10)


def test_j3_long_period_gives_the_frozen_orbit():
    """e'' = 0: the long-period J3 terms alone give e = -(J3/2J2)(R/a) sin i, argp = 90 deg (classical frozen
    orbit, e.g. Vallado sec. 11.4)."""
    earth = EarthConstants(j4=0.0, j5=0.0)
    a, i = 7.0e6, 1.2
    x = jnp.array([a, 0.0, i, 0.3, 0.8, 0.5])
    primed = B._apply(x, B.long_period(x, earth))
    e_frozen = -float(earth.j3) / (2 * float(earth.j2)) * float(earth.radius) / a * math.sin(i)
    assert float(primed[1]) == pytest.approx(e_frozen, rel=1e-12)
    assert float(primed[4]) % (2 * math.pi) == pytest.approx(math.pi / 2, abs=1e-12)


def test_circular_and_equatorial_limits_are_regular():
    t = 50000.0
    for base in ([6.9e6, 0.0, 0.7, 0.2, 0.4, 0.1], [6.9e6, 0.001, 0.0, 0.2, 0.4, 0.1], [6.9e6, 0.0, 0.0, 0.2, 0.4, 0.1]):
        x0 = jnp.array(base)
        x1 = x0.at[1].add(1e-10).at[2].add(1e-10)
        r0, v0 = PROP(x0, t)
        r1, _ = PROP(x1, t)
        assert np.all(np.isfinite(np.asarray(r0))) and np.all(np.isfinite(np.asarray(v0)))
        # a 1e-10 change of e and i moves the orbit by ~a*1e-10 ~ 1 mm: no singular amplification
        assert float(jnp.max(jnp.abs(r1 - r0))) < 5e-3
    J = JAC(jnp.array([6.9e6, 0.0, 0.7, 0.2, 0.4, 0.1]), 3000.0)
    assert np.all(np.isfinite(np.asarray(J)))


def test_critical_inclination_is_finite_and_bounded():
    """Across the critical inclination the regularised long-period terms stay finite and bounded.

    Bound: |q_w| <= 0.64/w, so |de| <= (gamma2'/8 e (2 |q| + 3) + J3, J5 terms) ~ 2e-3 for e = 0.05 (Brouwer's
    unregularised de would diverge like 1/(1 - 5 cos^2 i)). Accuracy there is checked by orbit-critical.
    """
    ic = math.acos(math.sqrt(0.2))
    incs = ic + jnp.linspace(-0.02, 0.02, 5)
    els = jnp.stack([jnp.full_like(incs, 7.0e6), jnp.full_like(incs, 0.05), incs, 0.3 + 0 * incs,
                     0.8 + 0 * incs, 0.1 + 0 * incs], axis=-1)
    r, _ = jax.vmap(PROP)(els, jnp.zeros(5))  # same shapes as test_vmap_batch_equals_single_calls: one compile
    assert np.all(np.isfinite(np.asarray(r)))
    da, de, e_dl, dI, sh_dh, dlam = (np.asarray(v) for v in B.long_period(els))
    assert np.max(np.abs(de)) < 3e-3 and np.max(np.abs(e_dl)) < 3e-3 and np.max(np.abs(dlam)) < 3e-3
    # exactly at the critical inclination q_w = 0: only the non-resonant parts remain (finite derivative too)
    dr_di = JAC(els[2], 0.0)[:, 2]
    assert np.all(np.isfinite(np.asarray(dr_di))) and float(jnp.linalg.norm(dr_di)) < 5e7


def test_bad_input_raises_naming_the_field():
    good = np.array([7.0e6, 0.01, 0.9, 0.0, 0.0, 0.0])
    for k, val, name in ((0, 6.0e6, "'a'"), (1, 1.2, "'e'"), (1, -0.1, "'e'"), (2, -0.1, "'i'"), (2, 4.0, "'i'")):
        bad = good.copy()
        bad[k] = val
        with pytest.raises(ValueError, match=name):
            propagate(jnp.asarray(bad), 0.0)
        with pytest.raises(ValueError, match=name):
            mean_to_osculating(jnp.asarray(bad))
    with pytest.raises(ValueError, match="perigee"):
        propagate(jnp.array([7.0e6, 0.2, 0.9, 0.0, 0.0, 0.0]), 0.0)
    # no check under tracing: the jitted call just computes
    assert np.all(np.isfinite(np.asarray(PROP(jnp.asarray(good), 0.0)[0])))


def test_vmap_batch_equals_single_calls():
    rng = np.random.default_rng(0)
    n = 5
    els = np.stack([rng.uniform(6.8e6, 8e6, n), rng.uniform(0, 0.1, n), rng.uniform(0.01, 3.0, n),
                    rng.uniform(0, 6.28, n), rng.uniform(0, 6.28, n), rng.uniform(0, 6.28, n)], axis=-1)
    t = rng.uniform(0, 1e5, n)
    rb, vb = jax.vmap(PROP)(jnp.asarray(els), jnp.asarray(t))
    for k in range(n):
        r, v = PROP(jnp.asarray(els[k]), t[k])
        assert np.allclose(rb[k], r, rtol=0, atol=1e-6) and np.allclose(vb[k], v, rtol=0, atol=1e-9)


def test_osculating_to_mean_derivative_vs_finite_differences():
    """Implicit-function derivative of osculating_to_mean (custom_root) vs central differences (h = 1e-7
    relative: truncation ~1e-14, round-off ~1e-9 relative)."""
    osc = np.array([7.1e6, 0.02, 0.9, 0.3, 1.0, 2.0])
    # one directional derivative (a mixed direction exercises every column); step 1e-7 in scaled units
    direction = np.array([7.1e6, 0.3, 1.0, -0.5, 0.7, 1.2]) * 1e-7
    _, jvp = jax.jvp(osculating_to_mean, (jnp.asarray(osc),), (jnp.asarray(direction),))
    # a (4, 6) batch reuses the compiled function of the orbit-roundtrip verification case
    out = np.asarray(_jit("osculating_to_mean")(jnp.asarray(np.stack([osc + direction, osc - direction, osc, osc]))))
    fd = (out[0] - out[1]) / 2.0
    assert np.allclose(np.asarray(jvp), fd, rtol=1e-5, atol=1e-6 * np.max(np.abs(fd))), (jvp, fd)


def test_zonal_field_reference_against_jax_potential():
    """NumPy acceleration == -grad of the (separately written) JAX potential; potentials agree."""
    E = DEFAULT_EARTH
    j = [float(E.j2), float(E.j3), float(E.j4), float(E.j5)]
    for r in ([6.9e6, 1.0e6, 2.0e6], [1.0e6, -2.0e6, 6.6e6], [7.0e6, 0.0, 0.0]):
        r = np.array(r)
        acc = zonal_acceleration(r, float(E.mu), float(E.radius), j)
        grad = np.asarray(zonal_acceleration_jax(jnp.asarray(r), E))  # -grad of the JAX potential
        # normwise (a component can be a small remainder, e.g. a J3 term along z): the two sides sum the same
        # O(|a|) terms in different forms, so they differ by ~10 eps |a|; 1e-13 |a| is a 50x margin
        np.testing.assert_allclose(acc, grad, rtol=0, atol=1e-13 * np.abs(acc).max())
        # jerk (da/dr) v against a central difference of the NumPy acceleration along v (h = 1e-2 s)
        v = np.array([1.0e3, 7.0e3, -2.0e3])
        jerk = np.asarray(zonal_jerk(jnp.asarray(r), jnp.asarray(v), E))
        h = 1e-2
        fd = (zonal_acceleration(r + h * v, float(E.mu), float(E.radius), j)
              - zonal_acceleration(r - h * v, float(E.mu), float(E.radius), j)) / (2 * h)
        assert np.allclose(jerk, fd, rtol=1e-7, atol=1e-12)
        assert zonal_potential_np(r, float(E.mu), float(E.radius), j) == pytest.approx(
            float(zonal_potential(jnp.asarray(r), E)), rel=1e-14)
    # textbook J2 acceleration (Vallado eq. 8-30)
    r = np.array([6.9e6, 1.0e6, 2.0e6])
    rn = np.linalg.norm(r)
    k = -1.5 * float(E.j2) * float(E.mu) * float(E.radius) ** 2 / rn**5
    z2 = 5 * r[2] ** 2 / rn**2
    a_j2 = k * np.array([r[0] * (1 - z2), r[1] * (1 - z2), r[2] * (3 - z2)])
    a_num = zonal_acceleration(r, float(E.mu), float(E.radius), [float(E.j2), 0, 0, 0]) + float(E.mu) * r / rn**3
    # a_num is the total acceleration minus the central term: a ~1e-2 m/s^2 remainder of ~8 m/s^2 terms (cancelling
    # by ~1e3), so its round-off is ~eps mu/r^2 per component, not eps |a_J2|: bound 64 eps mu/r^2 (1.1e-13 m/s^2,
    # 1e-11 of the J2 acceleration), element-wise relative tolerances on the remainder are machine-dependent
    np.testing.assert_allclose(a_num, a_j2, rtol=0, atol=64 * np.finfo(float).eps * float(E.mu) / rn**2)


def test_gradient_with_respect_to_earth_constants_and_state_to_mean():
    """grad through EarthConstants (traced J2) vs central difference; mean elements of a propagated state."""
    from stariss_jax.orbit import cartesian_to_elements

    x = jnp.array([6.9e6, 0.01, 0.9, 0.2, 0.4, 0.1])

    def f(j2):
        return propagate(x, 3000.0, EarthConstants(j2=j2))[0][0]

    g = float(jax.grad(f)(1.08e-3))
    h = 1e-7  # relative step 1e-4: truncation ~1e-8 relative
    fd = (float(f(1.08e-3 + h)) - float(f(1.08e-3 - h))) / (2 * h)
    assert g == pytest.approx(fd, rel=1e-5)
    # the epoch state of propagate (energy_correction does not touch t = 0) maps back to the mean elements
    r, v = PROP(x, 0.0)
    # mean_elements_from_state(r, v) = osculating_to_mean(cartesian_to_elements(r, v)); the jitted (4, 6) batch
    # of the verification cases avoids another compilation
    osc = np.asarray(cartesian_to_elements(r, v, MU))
    back = np.asarray(_jit("osculating_to_mean")(jnp.asarray(np.stack([osc] * 4))))[0]
    d = back - np.asarray(x)
    d[3:] = (d[3:] + np.pi) % (2 * np.pi) - np.pi
    assert abs(d[0]) < 1e-6 and np.max(np.abs(d[1:3])) < 1e-12 and np.max(np.abs(d[3:])) < 1e-9
