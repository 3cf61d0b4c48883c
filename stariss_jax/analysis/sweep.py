"""Vectorised parameter sweeps: one ``vmap``-ed simulation over many values of one parameter path."""

from __future__ import annotations

import jax
import jax.numpy as jnp

from stariss_jax.sim.model import Config, Params, set_path
from stariss_jax.sim.simulate import simulate


def sweep(params: Params, config: Config, path: str, values) -> dict:
    """Run one batched simulation with ``path`` set to each of ``values``.

    Args:
        params: base parameters; config: static configuration (shared by every member of the batch).
        path: dotted parameter path, e.g. ``"acs.k_rate"``; values: (B,) or (B, *leaf_shape) in SI units.

    Returns:
        dict of summary arrays with a leading batch axis B, plus ``"ok"`` (B,) solver flags.
    """
    values = jnp.asarray(values, dtype=jnp.float64)
    sols = jax.vmap(lambda v: simulate(set_path(params, path, v), config))(values)
    out = dict(sols.summary)
    out["ok"] = sols.ok
    return out


def sweep_params(batched_params: Params, config: Config) -> dict:
    """Simulate a batch of ``Params`` (every leaf with a leading batch axis); returns batched summaries."""
    sols = jax.vmap(lambda p: simulate(p, config))(batched_params)
    out = dict(sols.summary)
    out["ok"] = sols.ok
    return out
