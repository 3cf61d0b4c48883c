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
# # Study `ocs-cmg-tuning`: Pareto front of root moment against pointing
#
# One projected-Adam optimisation of `w M + (1 - w) P` per trade-off weight `w`, over the CMG rate gain, the OCS
# error-filter time constant and the array stiffness; all weights advance together, one batch per step
# (`docs/studies.md`). Quick size here.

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
p = run_study("ocs-cmg-tuning", out=out / "ocs-cmg-tuning", quick=True, progress=False)
print(p["headline"])
print("checks passed:", p["checks_passed"])
display(Image(filename=str(out / "ocs-cmg-tuning" / "pareto.png")))
