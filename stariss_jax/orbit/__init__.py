"""Orbit generator of the simulation (NASA CR-112145 section 4.1.6) and the Sun (4.1.5.2).

Public API (stable):

* ``propagate(elements, t, earth=DEFAULT_EARTH)`` -> ``(r_i [m], v_i [m/s])``: Brouwer-Lyddane closed form for
  mean elements ``(a [m], e, i [rad], raan [rad], argp [rad], M0 [rad])`` at times ``t`` [s] after epoch.
* ``mean_to_osculating(elements, earth)``, ``osculating_to_mean(elements, earth)`` and
  ``mean_elements_from_state(r_i, v_i, earth)``.
* ``DEFAULT_EARTH`` (EGM96 ``EarthConstants`` with ``mu``, ``radius``, ``j2`` .. ``j5``).
* ``rtn_frame(r_i, v_i, a_i=None, j_i=None)`` -> ``(C_io, w_o, dw_o)`` and ``orbit_rtn(elements, t, earth)``.
* Kepler helpers ``solve_kepler``, ``elements_to_cartesian``, ``cartesian_to_elements``.
* Sun: ``sun_vector_report(gamma, delta)``, ``sun_vector_linear(t, gamma0, delta)``, ``julian_date``, ``sun_almanac(jd)``, ``sun_vector(epoch_jd, t)``,
  ``in_shadow``, ``shadow_smooth``.

See ``docs/orbit.md`` for the theory, conventions and the accuracy reached.
"""

from stariss_jax.orbit.brouwer import (
    CRITICAL_WIDTH,
    energy_mean_motion_correction,
    mean_elements_at,
    mean_elements_from_state,
    mean_energy,
    mean_to_osculating,
    osculating_to_mean,
    propagate,
    secular_rates,
)
from stariss_jax.orbit.constants import DEFAULT_EARTH, EGM96, EarthConstants
from stariss_jax.orbit.gravity import zonal_acceleration, zonal_jerk, zonal_potential
from stariss_jax.orbit.kepler import cartesian_to_elements, elements_to_cartesian, solve_kepler
from stariss_jax.orbit.rtn import orbit_rtn, rtn_frame
from stariss_jax.orbit.sun import (
    AU,
    in_shadow,
    julian_date,
    right_ascension_declination,
    shadow_smooth,
    sun_almanac,
    sun_vector,
    sun_vector_linear,
    sun_vector_report,
)

__all__ = [
    "AU", "CRITICAL_WIDTH", "DEFAULT_EARTH", "EGM96", "EarthConstants", "cartesian_to_elements",
    "elements_to_cartesian", "energy_mean_motion_correction", "in_shadow", "julian_date", "mean_elements_at",
    "mean_elements_from_state",
    "mean_energy", "mean_to_osculating", "orbit_rtn", "osculating_to_mean", "propagate",
    "right_ascension_declination", "rtn_frame", "secular_rates", "shadow_smooth", "solve_kepler", "sun_almanac",
    "sun_vector", "sun_vector_linear", "sun_vector_report", "zonal_acceleration", "zonal_jerk",
    "zonal_potential",
]
