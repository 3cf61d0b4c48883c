"""Why a Monte-Carlo configuration-step of ``modal-monte-carlo`` costs more than a plain batch's (session 7), and
what the shared-leaf layout of :func:`stariss_jax.analysis.uncertainty.split_load_cases` saves.

Usage: python studies/benchmarks/mc_profile.py [--steps 1200] [--chunks 32] [--repeats 2] [--cost-only]

For each layout (``per-case``: every parameter leaf batched over the three load cases and the modal perturbation
applied per load case, the layout before session 7; ``shared``: the leaves common to the load cases kept
unbatched, the perturbed arrays built once per draw) and each chunk size it prints one JSON line:

* XLA's cost model of the compiled chunk (``compiled.cost_analysis()``: flops and bytes accessed; loop bodies are
  counted once, so these are roughly one RK4 step plus the once-per-run work), per configuration (draw x load
  case);
* the wall time of one chunk call (best of ``--repeats`` after a compiling call), draws / s and us per
  configuration-step (``wall / (chunk x 3 load cases x steps)``);
* the largest relative difference of the sampled peaks between the two layouts (same draws).

Run both layouts in one process on the same machine (the ratio is what is compared; note the load average).
"""

from __future__ import annotations

import argparse
import json
import os
import time

import jax
import numpy as np

import stariss_jax  # noqa: F401  (float64, CPU)
from stariss_jax.analysis.design import Aggregation, LoadCaseSettings
from stariss_jax.analysis.studies.modal_monte_carlo import Settings
from stariss_jax.analysis.uncertainty import make_modal_uncertainty, sample_uniform


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--steps", type=int, default=1200, help="RK4 steps per run (dt 0.025 s; 1200 = the full 30 s)")
    ap.add_argument("--chunks", default="32", help="draws per compiled call, comma-separated")
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--layouts", default="per-case,shared")
    ap.add_argument("--cost-only", action="store_true")
    a = ap.parse_args()
    s = Settings.make(sets=[f"t_end={a.steps * 0.025}"])
    case, params, config = s.setup()
    lc = LoadCaseSettings(slew_deg=s.slew_deg, manoeuvre_deg=s.manoeuvre_deg, rcs_burn_s=s.rcs_burn_s)
    models = {lay: make_modal_uncertainty(params, config, bounds=s.bounds(), settings=lc,
                                          agg=Aggregation(pointing_from=s.pointing_from), shared=(lay == "shared"))
              for lay in a.layouts.split(",")}
    L = len(next(iter(models.values())).names)
    for chunk in [int(c) for c in a.chunks.split(",")]:
        U = sample_uniform(chunk, next(iter(models.values())).d, s.seed)
        peaks = {}
        for lay, model in models.items():
            prog = jax.jit(lambda U, m=model: jax.vmap(m.candidates)(U))
            comp = prog.lower(U).compile()
            ca = comp.cost_analysis()
            ca = ca[0] if isinstance(ca, (list, tuple)) else ca
            row = {"layout": lay, "chunk": chunk, "steps": config.n_steps, "load_cases": L,
                   "flops_per_config": float(ca.get("flops", np.nan)) / (chunk * L),
                   "bytes_per_config": float(ca.get("bytes accessed", np.nan)) / (chunk * L)}
            if not a.cost_only:
                t = time.perf_counter()
                out = jax.block_until_ready(model.samples(U))
                row["first_call_s"] = time.perf_counter() - t
                best = float("inf")
                for _ in range(a.repeats):
                    t = time.perf_counter()
                    out = jax.block_until_ready(model.samples(U))
                    best = min(best, time.perf_counter() - t)
                peaks[lay] = np.asarray(out["peaks"])
                row.update(chunk_s=best, draws_per_s=chunk / best,
                           us_per_config_step=best / (chunk * L * config.n_steps) * 1e6)
            row["load_1min"] = os.getloadavg()[0]
            print(json.dumps(row), flush=True)
        if len(peaks) == 2:
            p0, p1 = peaks.values()
            print(json.dumps({"chunk": chunk, "max_rel_diff_peaks": float(np.max(np.abs(p1 - p0) / np.abs(p0)))}),
                  flush=True)


if __name__ == "__main__":
    main()
