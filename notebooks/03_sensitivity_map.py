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
# # Study `sensitivity-map`: stiffness x CMG rate gain
#
# Smooth peak root moment and pointing error, with their forward-mode gradients, over a grid of the array stiffness
# scale and the CMG rate gain, in one compiled batch (`docs/studies.md`). This notebook runs it through the
# command line's entry point, exactly as `stariss-jax study sensitivity-map --quick --out
# study-out/sensitivity-map` in a shell.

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
from stariss_jax.cli import main

status = main(["study", "sensitivity-map", "--quick", "--out", str(out / "sensitivity-map"), "--no-progress"])
print("exit status:", status)
m = json.loads((out / "sensitivity-map" / "result.json").read_text())
print("gradient check, max relative error:", f"{m['fd_max_rel_error']:.2e}")
display(Image(filename=str(out / "sensitivity-map" / "sensitivity_map.png")))
print(open_results(out / "sensitivity-map" / "map.zarr")["smooth"])
