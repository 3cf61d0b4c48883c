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
# # Study `modal-monte-carlo`: uncertain modal data
#
# Frequencies (10 %), damping ratios (a factor of 2) and mode shapes (pairwise mixing up to 0.05 rad) of the
# arrays' 12 modes drawn uniformly within their bounds; each draw runs the three load cases through the batch
# runner; the distribution and 99th percentile of the peak root moment and of the pointing error are compared with
# the first-order estimate from forward-mode gradients at the nominal data (`docs/studies.md`). Quick size here
# (64 draws of 4-s runs); `stariss-jax study modal-monte-carlo` runs 10^4 draws.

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
mc = run_study("modal-monte-carlo", out=out / "modal-monte-carlo", quick=True, progress=False)
print(mc["headline"])
print("checks passed:", mc["checks_passed"])
display(Image(filename=str(out / "modal-monte-carlo" / "modal_monte_carlo.png")))
print(json.dumps(mc["small_uncertainty"], indent=1))
