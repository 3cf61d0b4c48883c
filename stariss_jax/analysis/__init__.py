"""Study helpers: sweeps (vmap), sensitivities (grad) and optimisation, over the public simulate entry point."""

from stariss_jax.analysis.sensitivity import objective_fn, sensitivity  # noqa: F401
from stariss_jax.analysis.sweep import sweep, sweep_params  # noqa: F401
