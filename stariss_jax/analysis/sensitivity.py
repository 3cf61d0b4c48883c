"""Sensitivities of any scalar summary with respect to any parameter leaves, by reverse-mode AD."""

from __future__ import annotations

import jax

from stariss_jax.sim.model import Config, Params, get_path, set_path
from stariss_jax.sim.simulate import simulate
from stariss_jax.sim.summary import SCALAR_KEYS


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
    """Value of ``objective`` and its gradient with respect to each path.

    Returns:
        ``(value, {path: gradient})``; each gradient has the shape of its leaf, in objective units per SI unit.
    """
    f = objective_fn(params, config, objective, paths)
    x0 = [get_path(params, p) for p in paths]
    val, grads = jax.value_and_grad(f)(x0)
    return val, dict(zip(paths, grads))
