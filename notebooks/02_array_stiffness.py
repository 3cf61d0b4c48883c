# ---
# jupyter:
#   jupytext:
#     formats: py:percent
#     text_representation:
#       extension: .py
#       format_name: percent
#   kernelspec:
#     display_name: Python 3
#     language: python
#     name: python3
# ---

# %% [markdown]
# # Study `array-stiffness`: the least array stiffness
#
# The three load cases (OCS slew to the sun, a commanded CMG manoeuvre, an impulsive RCS firing) run as one batch
# of simulations of the flexible Phase I station; smooth peaks of the array root moment and of the pointing error
# are differentiated through the whole simulation (`docs/studies.md`). Boom mass grows as `s^(1/2)` and the
# allowable root moment as `s^(3/4)` of the stiffness scale `s` (a boom tube of fixed cross-section shape scaled
# in size). The augmented Lagrangian (optax Adam) and SLSQP work on the same values and gradients; a grid brackets
# the optimum. Quick size here (4-s runs); `stariss-jax study array-stiffness` runs the full size.

# %%
import json
from pathlib import Path

from IPython.display import Image, display

import stariss_jax  # noqa: F401  (float64, CPU)
from stariss_jax import compilation_cache
from stariss_jax.analysis.batch import open_results
from stariss_jax.analysis.studies import run_study

compilation_cache.enable()  # compiled programs are kept on disk (STARISS_JAX_CACHE moves or disables it)
out = Path("study-out")

# %%
r = run_study("array-stiffness", out=out / "array-stiffness", quick=True, progress=False)
print(r["headline"])
print("checks passed:", r["checks_passed"])
display(Image(filename=str(out / "array-stiffness" / "array_stiffness.png")))

# %% [markdown]
# The grid is a zarr store that xarray opens, labelled by the swept design variable:

# %%
print(open_results(out / "array-stiffness" / "grid.zarr"))
