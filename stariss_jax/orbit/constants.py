"""Earth constants for the orbit generator (section 4.1.6 of NASA CR-112145, lines 1951-1991).

The default set is EGM96 (Lemoine et al. 1998, NASA/TP-1998-206861): its geocentric gravitational constant,
its reference radius and its unnormalised zonal coefficients ``J_n = -sqrt(2n+1) * Cbar_n0``:

=========  ==========================  =========================================
symbol     value                       source
=========  ==========================  =========================================
mu         3.986004415e14 m^3/s^2      EGM96 GM (WGS-84 uses 3.986004418e14)
radius     6378136.3 m                 EGM96 reference radius (WGS-84 a = 6378137)
J2         1.08262668355315e-3         -sqrt(5)  * Cbar20, Cbar20 = -4.84165371736e-4
J3        -2.53265648533224e-6         -sqrt(7)  * Cbar30, Cbar30 =  9.57254173792e-7
J4        -1.61962159136700e-6         -3        * Cbar40, Cbar40 =  5.39873863789e-7
J5        -2.27296082868698e-7         -sqrt(11) * Cbar50, Cbar50 =  6.85323475630e-8
=========  ==========================  =========================================

All of mu, radius and J2..J5 come from the same gravity model, so the set is self-consistent (mixing the WGS-84
radius with EGM96 J_n would scale the J_n terms by (6378137/6378136.3)^n - 1 ~ 1e-7 n, negligible but avoidable).
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
from jaxtyping import Array, Float


class EarthConstants(eqx.Module):
    """Central-body constants of the zonal gravity field ``U = -mu/r [1 - sum_n J_n (R/r)^n P_n(sin phi)]``.

    Every field is a float64 scalar leaf, so a study may ``vmap`` or ``grad`` over them.

    Attributes:
        mu: gravitational parameter [m^3/s^2].
        radius: reference (equatorial) radius R of the J_n [m].
        j2, j3, j4, j5: unnormalised zonal harmonic coefficients [-].
    """

    mu: Float[Array, ""]
    radius: Float[Array, ""]
    j2: Float[Array, ""]
    j3: Float[Array, ""]
    j4: Float[Array, ""]
    j5: Float[Array, ""]

    def __init__(self, mu=3.986004415e14, radius=6378136.3, j2=1.08262668355315e-3, j3=-2.53265648533224e-6,
                 j4=-1.61962159136700e-6, j5=-2.27296082868698e-7):
        self.mu = jnp.asarray(mu, dtype=jnp.float64)
        self.radius = jnp.asarray(radius, dtype=jnp.float64)
        self.j2 = jnp.asarray(j2, dtype=jnp.float64)
        self.j3 = jnp.asarray(j3, dtype=jnp.float64)
        self.j4 = jnp.asarray(j4, dtype=jnp.float64)
        self.j5 = jnp.asarray(j5, dtype=jnp.float64)

    def kepler(self) -> "EarthConstants":
        """The same body with every zonal coefficient set to zero (two-body motion)."""
        return EarthConstants(mu=self.mu, radius=self.radius, j2=0.0, j3=0.0, j4=0.0, j5=0.0)


DEFAULT_EARTH = EarthConstants()
"""EGM96 constants (see the module docstring)."""

EGM96 = DEFAULT_EARTH
