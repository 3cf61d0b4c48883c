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
# # stariss-jax quickstart
#
# Load the default case (NAR station with two LMSC rollup arrays, simplified CMG, continuous array drive,
# earth pointing), simulate it, look at the pointing error and the array root loads, then sweep a gain with
# `vmap` and differentiate an objective with `grad`. Only the public API is used.

# %%
import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

import stariss_jax  # noqa: F401  (float64, CPU)
from stariss_jax.analysis import sensitivity, sweep
from stariss_jax.sim.case import load_case
from stariss_jax.sim.simulate import simulate

case = load_case("phase1-baseline")
config = case.config.replace(t_end=30.0)  # a short run for the notebook
sol = simulate(case.params, config)
print("solver ok:", bool(sol.ok))
print({k: float(np.max(v)) for k, v in sol.summary.items() if np.ndim(v) == 0})

# %% [markdown]
# Pointing error (degrees) and the magnitude of the moment at each array root (N m):

# %%
t = np.asarray(sol.ts)
fig, ax = plt.subplots(2, 1, sharex=True, figsize=(7, 5))
ax[0].plot(t, np.degrees(np.asarray(sol.channels["attitude_error"])))
ax[0].set_ylabel("attitude error [deg]")
ax[1].plot(t, np.linalg.norm(np.asarray(sol.channels["root_moment"]), axis=-1))
ax[1].set_ylabel("|root moment| [N m]")
ax[1].set_xlabel("t [s]")
fig.tight_layout()

# %% [markdown]
# A vectorised sweep of the station rate gain (one batched simulation), then the gradient of the RMS array
# root moment with respect to two controller gains and the arrays' stiffness scale (reverse-mode AD through a
# 10-s run with the smooth torque limiter, whose derivative exists everywhere):

# %%
values = np.array([1.0, 2.0, 4.0])
res = sweep(case.params, config, "acs.k_rate", values)
for v, e in zip(values, np.asarray(res["rms_pointing_error_deg"])):
    print(f"acs.k_rate = {v:4.1f} 1/s  ->  RMS pointing error {e:.5f} deg")

# 10 s, outputs every 50 steps, smooth limiter: the run of the test suite's gradient checks
# (tests/phase1_helpers.gradient_case), so the suite compiles this gradient once for both
smooth = case.config.replace(t_end=10.0, save_every=50, limiter_sharpness=4.0)
wrt = ["acs.k_rate", "ocs.tau_error", "arrays.stiffness_scale"]
value, grads = sensitivity(case.params, smooth, "rms_root_moment_Nm", wrt)
print("objective", float(value), {k: float(g) for k, g in grads.items()})
