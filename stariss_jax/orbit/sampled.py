"""Time-only inputs (the orbit frame) sampled on a coarse grid and interpolated to the integrator's stage times.

The RTN frame turns at the orbital rate n ~ 1.1e-3 rad/s (plus J2 short-period terms at 2n), so a 4-point
Lagrange (cubic) interpolant on a uniform grid of spacing h has a relative error below ``(n_eff h)^4 / 24``
with ``n_eff`` the fastest rate in the signal: 1e-13 for h = 1 s in low Earth orbit (tested in
tests/test_orbit_sampled.py against the exact frame). Evaluating the Brouwer-Lyddane generator once per second
instead of twice per 5 ms step removes it from the cost of a run.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def sampled_fn(fn, t0, n_intervals: int, h):
    """Return ``g(t)`` that interpolates the pytree-valued ``fn(t)`` on ``[t0, t0 + n_intervals h]``.

    ``fn`` is evaluated (vectorised) at ``t0 + k h`` for ``k = -1 .. K + 2`` (``K = n_intervals + 1``); ``g``
    evaluates the cubic through the four samples around ``t`` (exact at the samples). ``t0`` and the spacing
    ``h`` [s] may be traced; the count ``n_intervals`` is static.
    """
    K = int(n_intervals) + 1
    ks = jnp.arange(-1, K + 3, dtype=jnp.float64)
    samples = jax.vmap(fn)(t0 + h * ks)

    def g(t):
        x = (t - t0) / h  # sample coordinate; sample k sits at index k + 1
        i = jnp.clip(jnp.floor(x).astype(jnp.int32), 0, K)
        s = x - i.astype(x.dtype)
        # Lagrange weights on nodes -1, 0, 1, 2 (relative to i)
        w = jnp.stack([
            -s * (s - 1.0) * (s - 2.0) / 6.0,
            (s + 1.0) * (s - 1.0) * (s - 2.0) / 2.0,
            -(s + 1.0) * s * (s - 2.0) / 2.0,
            (s + 1.0) * s * (s - 1.0) / 6.0,
        ])
        return jax.tree_util.tree_map(
            lambda a: jnp.tensordot(w, jax.lax.dynamic_slice_in_dim(a, i, 4, axis=0), axes=1), samples
        )

    return g
