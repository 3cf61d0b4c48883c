"""Phase I's batched and differentiated runs over parameter paths: the programs behind ``stariss-jax sweep`` and
``stariss-jax sensitivity`` for Phase I cases (:mod:`stariss_jax.sim.formulations`) and behind
:mod:`stariss_jax.analysis.sweep` / :mod:`stariss_jax.analysis.sensitivity`, which re-export them (``sim`` does
not import ``analysis``, so the one implementation lives here).
"""

from __future__ import annotations

import jax
import jax.numpy as jnp

from stariss_jax.sim.model import Config, Params, get_path, set_path
from stariss_jax.sim.simulate import simulate
from stariss_jax.sim.summary import SCALAR_KEYS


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


def objective_fn(params: Params, config: Config, objective: str, paths: list[str]):
    """Return ``f(values) -> summary[objective]`` where ``values`` is a list of leaf values for ``paths``."""
    if objective not in SCALAR_KEYS:
        raise KeyError(f"objective '{objective}' is not a scalar summary key (one of {list(SCALAR_KEYS)})")

    def f(values):
        p = params
        for path, v in zip(paths, values):
            p = set_path(p, path, v)
        return simulate(p, config).summary[objective]

    return f


def sensitivity(params: Params, config: Config, objective: str, paths: list[str]):
    """Value of ``objective`` and its gradient with respect to each path (reverse mode).

    Returns:
        ``(value, {path: gradient})``; each gradient has the shape of its leaf, in objective units per SI unit.
    """
    f = objective_fn(params, config, objective, paths)
    x0 = [get_path(params, p) for p in paths]
    val, grads = jax.value_and_grad(f)(x0)
    return val, dict(zip(paths, grads))
