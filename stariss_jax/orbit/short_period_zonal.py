"""First-order short-period terms of any zonal J_n by a numerically exact generating function (experimental).

``W(L, G, H, l, g) = -(1/n) int (U_n - <U_n>_l) dl`` with ``dl = r^2/(a^2 eta) df``, so that
``int U_n dl = K int (1 + e cos f)^(n-1) P_n(sin i sin(f + g)) df`` (``K = mu J_n R^n / (a^2 eta p^(n-1))``): the
integrand is a trigonometric polynomial of degree 2n - 1 in f, integrated exactly by a discrete Fourier
transform on ``N >= 2(2n-1)+1`` points.  W has Brouwer's convention (zero mean over f), and the Delaunay
increments follow from its partial derivatives (``dL = W_l``, ``dG = W_g``, ``dH = 0``, ``dl = -W_L``,
``dg = -W_G``, ``dh = -W_H``), taken by forward-mode autodiff and recombined into Lyddane's variables.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from stariss_jax.orbit.kepler import solve_kepler, true_from_eccentric

_NF = 24
_E_FLOOR = 1e-7
_I_FLOOR = 1e-7


def _legendre(n, x):
    if n == 2:
        return 0.5 * (3 * x**2 - 1)
    if n == 3:
        return 0.5 * (5 * x**3 - 3 * x)
    if n == 4:
        return (35 * x**4 - 30 * x**2 + 3) / 8
    if n == 5:
        return (63 * x**5 - 70 * x**3 + 15 * x) / 8
    raise ValueError(n)


def _W(LGHlg, js, mu, R):
    """Short-period generating function of the zonals ``js = ((n, J_n), ...)`` at Delaunay (L, G, H, l, g)."""
    L, G, H, l, g = LGHlg
    a = L * L / mu
    eta = G / L
    e = jnp.sqrt(jnp.maximum(1.0 - eta * eta, 0.0))
    s = jnp.sqrt(jnp.maximum(1.0 - (H / G) ** 2, 0.0))
    p = a * eta * eta
    nmean = jnp.sqrt(mu / a**3)
    fj = jnp.arange(_NF, dtype=float) * (2.0 * jnp.pi / _NF)
    integrand = 0.0
    for n, jn in js:
        K = mu * jn * R**n / (a * a * eta * p ** (n - 1))
        integrand = integrand + K * (1.0 + e * jnp.cos(fj)) ** (n - 1) * _legendre(n, s * jnp.sin(fj + g))
    c = jnp.fft.fft(integrand) / _NF  # c_k, k = 0.._NF-1 (negative k wrap)
    k = jnp.fft.fftfreq(_NF, 1.0 / _NF)
    E = solve_kepler(l, e)
    f = true_from_eccentric(E, e)
    kk = jnp.where(k == 0, 1.0, k)
    kf, kk = (k * f).astype(c.dtype), kk.astype(c.dtype)  # complex, explicitly (strict dtype promotion)
    periodic = jnp.real(jnp.sum(jnp.where(k == 0, 0.0, c * jnp.exp(1j * kf) / (1j * kk))))
    # Brouwer's convention: the periodic part has zero mean over f (not over l); with it this generating
    # function reproduces his closed-form J2 short-period terms to round-off (tested)
    return -(jnp.real(c[0]) * (f - l) + periodic) / nmean


def zonal_short_period(elements, js, mu, R):
    """Lyddane increments ``(da, de, e_dl, dI, sh_dh, dlam)`` of the first-order short-period terms of the zonals
    ``js = ((n, J_n), ...)`` (n in 2..5) at the elements ``(6,)`` (one instance; vmap outside)."""
    a, e, i, h, g, l = (elements[k] for k in range(6))
    e = jnp.maximum(e, _E_FLOOR)
    i = jnp.maximum(i, _I_FLOOR)
    L = jnp.sqrt(mu * a)
    eta = jnp.sqrt((1.0 - e) * (1.0 + e))
    G = L * eta
    H = G * jnp.cos(i)
    x = jnp.stack([L, G, H, l, g])
    dW = jax.jacfwd(lambda y: _W(y, js, mu, R))(x)
    WL, WG, WH, Wl, Wg = (dW[k] for k in range(5))
    dL, dG = Wl, Wg
    da = 2.0 * L * dL / mu
    de = eta / (e * L) * (eta * dL - dG)
    e_dl = -e * WL
    dI = jnp.cos(i) * dG / (jnp.sin(i) * G)
    sh_dh = -jnp.sin(0.5 * i) * WH
    dlam = -(WL + WG + WH)
    return da, de, e_dl, dI, sh_dh, dlam
