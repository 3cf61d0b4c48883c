"""Work-precision table (issue 10): wall time against the error of ``max_root_moment_Nm`` and of the pointing
error for RK4 at several steps and for Tsit5 / Dopri8 at several tolerances.

Pointing: ``max_pointing_error_deg`` is the maximum over the whole run, which for ``phase1-baseline`` is the
initial attitude offset at t = 0 (the same number for every solver: its "error" is 0 by construction). The
column that measures the integration is the one after acquisition,
``max_pointing_error_after_acquisition_deg`` (t >= ``t_acquire``, 20 s in the baseline: the requirement window
[A11]), with ``rms_pointing_error_deg`` beside it.

Usage: python studies/benchmarks/work_precision.py [--case phase1-baseline] [--t-end 60] [--out FILE.json]

The reference is RK4 at dt = 0.0005 s (10x below the report's step; RK4's error falls as dt^4, so the
reference's own error is 1e-4 of the 5 ms run's). Every run writes its outputs every 0.1 s (the maxima are
taken over the same grid). Wall time is the best of two calls of the compiled run, compile time apart. One JSON
line per run; a markdown table at the end.
"""

from __future__ import annotations

import argparse
import json
import time

import jax
import numpy as np

import stariss_jax  # noqa: F401
from stariss_jax.sim.case import load_case
from stariss_jax.sim.simulate import simulate

KEYS = ("max_root_moment_Nm", "max_pointing_error_deg", "max_pointing_error_after_acquisition_deg",
        "rms_pointing_error_deg")


def _run(params, config):
    t = time.perf_counter()
    sol = jax.block_until_ready(simulate(params, config))
    first = time.perf_counter() - t
    t = time.perf_counter()
    sol = jax.block_until_ready(simulate(params, config))
    wall = time.perf_counter() - t
    return sol, wall, first - wall


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--case", default="phase1-baseline")
    ap.add_argument("--t-end", type=float, default=60.0)
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    case = load_case(args.case)
    p, base = case.params, case.config.replace(t_end=args.t_end)

    def rk4(dt):
        return base.replace(solver="rk4", dt=dt, save_every=max(1, int(round(0.1 / dt))))

    ref, _, _ = _run(p, rk4(0.0005))
    ref_vals = {k: float(ref.summary[k]) for k in KEYS}
    rows = []
    runs = [("rk4", f"dt={dt:g}", rk4(dt)) for dt in (0.0025, 0.005, 0.01, 0.02, 0.04)]
    runs += [(s, f"rtol={tol:g}", base.replace(solver=s, rtol=tol, atol=tol * 1e-2, dt=0.005, save_every=20))
             for s, tols in (("tsit5", (1e-6, 1e-8)), ("dopri8", (1e-8, 1e-10))) for tol in tols]
    for solver, setting, cfg in runs:
        sol, wall, compile_s = _run(p, cfg)
        row = {"solver": solver, "setting": setting, "wall_s": wall, "compile_s": compile_s, "ok": bool(sol.ok)}
        for k in KEYS:
            v = float(sol.summary[k])
            row[k] = v
            row[f"{k}_rel_err"] = abs(v - ref_vals[k]) / abs(ref_vals[k]) if np.isfinite(v) else float("inf")
        rows.append(row)
        print(json.dumps(row), flush=True)
    print(f"\nreference (rk4, dt = 0.0005 s, {args.t_end:g} s of {args.case}): {ref_vals}\n")
    print("| solver | setting | wall [s] | compile [s] | rel. error: max root moment | max pointing (whole run) | "
          "max pointing after acquisition | rms pointing |")
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for r in rows:
        errs = " | ".join(f"{r[k + '_rel_err']:.1e}" for k in KEYS)
        print(f"| {r['solver']} | {r['setting']} | {r['wall_s']:.2f} | {r['compile_s']:.1f} | {errs} |")
    if args.out:
        from stariss_jax.outputs import write_json_atomic

        write_json_atomic(args.out, {"reference": ref_vals, "rows": rows})


if __name__ == "__main__":
    main()
