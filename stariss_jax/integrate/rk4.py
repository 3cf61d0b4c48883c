"""Classical fixed-step RK4 under ``lax.scan`` (the report integrated with a fixed step too, 4.1.4/Fig 4-5)."""

from __future__ import annotations

import jax
import jax.numpy as jnp


def _axpy(a, x, y):
    return jax.tree_util.tree_map(lambda xi, yi: yi + a * xi, x, y)


def rk4_step(f, t, y, dt):
    """One RK4 step of ``y' = f(t, y)`` for a pytree ``y``."""
    k1 = f(t, y)
    k2 = f(t + 0.5 * dt, _axpy(0.5 * dt, k1, y))
    k3 = f(t + 0.5 * dt, _axpy(0.5 * dt, k2, y))
    k4 = f(t + dt, _axpy(dt, k3, y))
    return jax.tree_util.tree_map(
        lambda yi, a, b, c, d: yi + (dt / 6.0) * (a + 2.0 * b + 2.0 * c + d), y, k1, k2, k3, k4
    )


def rk4_solve(f, y0, dt: float, n_save: int, save_every: int, checkpoint: bool = True, t0=0.0):
    """Integrate from ``t0`` and return the states at ``t = t0 + k * save_every * dt``, k = 0..n_save.

    The inner loop over ``save_every`` steps is rematerialised in reverse mode (``jax.checkpoint``), so the
    memory of a gradient scales with the number of saved points, not of steps.

    Returns:
        ``(ts (n_save + 1,), ys)`` with every leaf of ``ys`` stacked along a new leading axis.
    """

    def inner(carry, _):
        t, y = carry
        return (t + dt, rk4_step(f, t, y, dt)), None

    def block(carry):
        return jax.lax.scan(inner, carry, None, length=save_every)[0]

    if checkpoint:
        block = jax.checkpoint(block)

    def outer(carry, _):
        carry = block(carry)
        return carry, carry[1]

    t0 = jnp.asarray(t0, dtype=jnp.float64)
    _, ys = jax.lax.scan(outer, (t0, y0), None, length=n_save)
    ys = jax.tree_util.tree_map(lambda a, b: jnp.concatenate([a[None], b]), y0, ys)
    ts = t0 + jnp.arange(n_save + 1) * (save_every * dt)
    return ts, ys
