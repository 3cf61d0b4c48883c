"""Vectorised parameter sweeps: one ``vmap``-ed simulation over many values of one parameter path."""

from __future__ import annotations

import jax

from stariss_jax.sim.model import Config, Params
from stariss_jax.sim.param_sweep import sweep  # noqa: F401  (the one implementation; re-exported)
from stariss_jax.sim.simulate import simulate


def sweep_params(batched_params: Params, config: Config) -> dict:
    """Simulate a batch of ``Params`` (every leaf with a leading batch axis); returns batched summaries."""
    sols = jax.vmap(lambda p: simulate(p, config))(batched_params)
    out = dict(sols.summary)
    out["ok"] = sols.ok
    return out
