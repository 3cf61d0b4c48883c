"""Sensitivities of any scalar summary with respect to any parameter leaves, by reverse-mode AD.

The programs are :func:`stariss_jax.sim.param_sweep.objective_fn` and :func:`~stariss_jax.sim.param_sweep.sensitivity`
(one implementation, shared with the command line's Phase I registration), re-exported here.
"""

from __future__ import annotations

from stariss_jax.sim.param_sweep import objective_fn, sensitivity

__all__ = ["objective_fn", "sensitivity"]
