"""The modal-uncertainty model and the sampling statistics of modal-monte-carlo (no simulation: fast).

Independent checks: the mode-shape mixing is orthogonal, so the generalised-mass matrix keeps its eigenvalues
(linear algebra); the frequency and damping factors stay within the stated bounds; the distribution-free
interval of the 99th percentile covers the true quantile of a known distribution at least at its stated level
(repeated sampling of the uniform law, whose quantile is known in closed form)."""

import numpy as np
import pytest


def test_perturbation_stays_within_the_stated_bounds_and_mixing_is_orthogonal():
    import jax.numpy as jnp

    from stariss_jax.analysis.uncertainty import (UncertaintyBounds, bound_scales, n_uncertain, perturb_arrays,
                                                  sample_uniform)
    from stariss_jax.sim.case import load_case

    a = load_case("phase1-baseline").params.arrays
    N = a.frequency.shape[-1]
    bounds = UncertaintyBounds(freq_rel=0.1, damping_factor=2.0, shape_angle=0.05)
    U = sample_uniform(8, n_uncertain(N), 3)
    U[0, :2 * N] = 1.0  # the corner of the box: the largest factors
    for u in U:
        b = perturb_arrays(a, jnp.asarray(u), jnp.asarray(bound_scales(bounds)))
        f = np.asarray(b.frequency / a.frequency)
        z = np.asarray(b.damping / jnp.broadcast_to(a.damping, a.frequency.shape))
        assert np.all(f <= 1.1 * (1 + 1e-12)) and np.all(f >= 1 / 1.1 * (1 - 1e-12))
        assert np.all(z <= 2.0 * (1 + 1e-12)) and np.all(z >= 0.5 * (1 - 1e-12))
        m = np.asarray(a.point_mass)
        R0 = np.einsum("jkan,jkam,jk->jnm", np.asarray(a.shapes), np.asarray(a.shapes), m)
        R1 = np.einsum("jkan,jkam,jk->jnm", np.asarray(b.shapes), np.asarray(b.shapes), m)
        # Phi R with R orthogonal: R^T (Phi^T M Phi) R has the same eigenvalues (to round-off, 1e-12 relative)
        np.testing.assert_allclose(np.linalg.eigvalsh(R1[0]), np.linalg.eigvalsh(R0[0]), rtol=1e-12)
    np.testing.assert_allclose(np.asarray(perturb_arrays(a, jnp.asarray(U[0]), jnp.asarray(
        bound_scales(bounds))).frequency / a.frequency), 1.1, rtol=1e-14)
    with pytest.raises(ValueError, match="uncertainty vector"):
        perturb_arrays(a, jnp.zeros(3), jnp.asarray(bound_scales(bounds)))
    with pytest.raises(ValueError, match="damping_factor"):
        UncertaintyBounds(damping_factor=0.5)


def test_p99_interval_covers_the_true_quantile_at_its_level():
    """2000 repetitions of n = 2000 uniform draws (large enough that both ends of the interval are sample values): the 99 % distribution-free interval of the 0.99 quantile must
    contain the true value 0.99 in at least 98 % of them (the interval's coverage is >= 99 % by construction of
    the binomial ranks; the binomial standard error of the observed coverage over 2000 repetitions is 0.22 %, so
    98 % is more than 4 standard errors below 99 %)."""
    from stariss_jax.analysis.studies.modal_monte_carlo import quantile_interval

    rng = np.random.default_rng(7)
    hits = 0
    for _ in range(2000):
        _, lo, hi = quantile_interval(rng.uniform(size=2000))
        assert np.isfinite(lo) and np.isfinite(hi)
        hits += lo <= 0.99 <= hi
    assert hits / 2000 >= 0.98, hits
