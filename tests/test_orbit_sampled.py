"""The coarse-sampled, interpolated orbit frame against the exact Brouwer-Lyddane frame at the stage times."""

import jax
import jax.numpy as jnp
import numpy as np

from phase1_helpers import case
from stariss_jax.orbit.sampled import sampled_fn
from stariss_jax.sim.dynamics import orbit_frame


def test_interpolated_frame_matches_exact_frame():
    """Bound: the cubic interpolant's error is ~ (n_eff h)^4 / 24 relative with n_eff ~ 2n = 2.2e-3 rad/s
    (short-period J2 terms) for h = 1 s: ~1e-12 for the rates, less for the direction cosines; we allow 1e-11."""
    p, config = case("phase1-baseline", orbit_model="brouwer")
    exact = lambda t: orbit_frame(t, p, config)  # noqa: E731
    g = sampled_fn(exact, 3.0, 200, 1.0)
    ts = jnp.asarray(3.0 + np.random.default_rng(0).uniform(0.0, 200.0, 64))
    C_e, w_e = jax.vmap(exact)(ts)
    C_g, w_g = jax.vmap(g)(ts)
    assert np.abs(np.asarray(C_g - C_e)).max() < 1e-11
    assert np.abs(np.asarray(w_g - w_e)).max() < 1e-11 * np.abs(np.asarray(w_e)).max()
    # exact at the samples
    C_s, _ = g(jnp.asarray(13.0))
    # the sample is computed by the batched (vmapped) program and the reference by the unbatched one, which XLA may
    # vectorise differently: they agree to the round-off of the ~100-operation Brouwer propagation (~100 eps on
    # entries of size 1), not bit for bit; 1e-13 is still 100x below the interpolation error bound above
    np.testing.assert_allclose(np.asarray(C_s), np.asarray(exact(13.0)[0]), rtol=0, atol=1e-13)
