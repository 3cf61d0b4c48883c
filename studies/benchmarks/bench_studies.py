"""Configurations per second of each design study's batch (one compiled chunk call, best of ``--repeats`` after a
warm-up call), at the quick or the full size, with the load average of the machine (a shared machine: indicative).

Run: ``python studies/benchmarks/bench_studies.py [--full] [--repeats 3]``; one JSON line per study.

What one configuration is: for ``array-stiffness``, ``sensitivity-map`` and ``ocs-cmg-tuning`` a design point (the
three load cases, values and forward-mode derivatives along the three design directions, i.e. 3 x (1 + 3)
simulations' worth of work); for ``modal-monte-carlo`` a draw of the modal data (the three load cases, primal).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

import numpy as np  # noqa: E402

import stariss_jax  # noqa: E402,F401
from stariss_jax import compilation_cache  # noqa: E402


def main(argv=None):
    ap = argparse.ArgumentParser()
    ap.add_argument("--full", action="store_true", help="full-size settings (default: quick)")
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--only", default=None, help="comma-separated study names")
    args = ap.parse_args(argv)
    compilation_cache.enable()
    from _timing import best_of, timed_first

    from stariss_jax.analysis.studies import registry

    reg = registry()
    names = args.only.split(",") if args.only else list(reg)
    for name in names:
        st = reg[name].settings.make(quick=not args.full)
        case, params, config = st.setup()
        if name == "modal-monte-carlo":
            model = st.model(params, config)
            k = st.chunk
            U = np.random.default_rng(0).uniform(-1, 1, (k, model.d))
            call = lambda: model.samples(U)  # noqa: E731
        else:
            k = {"array-stiffness": "n_starts", "sensitivity-map": "chunk", "ocs-cmg-tuning": "n_weights"}[name]
            k = getattr(st, k)
            ev = st.evaluator(params, config, k=k)
            Z = np.zeros((k, ev.n))
            call = lambda: ev._batch(Z)  # noqa: E731
        first = timed_first(call)
        best = best_of(call, args.repeats)
        print(json.dumps({"study": name, "size": "full" if args.full else "quick", "chunk": k,
                          "steps": config.n_steps, "first_call_s": round(first, 2), "chunk_s": round(best, 3),
                          "configs_per_s": round(k / best, 3), "loadavg_1min": os.getloadavg()[0],
                          "when": time.strftime("%Y-%m-%dT%H:%M:%SZ", time.gmtime())}), flush=True)


if __name__ == "__main__":
    main()
