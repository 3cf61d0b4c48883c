"""Run time of each ``stariss-jax verify`` case, each in a fresh Python process (cold: compilation included).

Reports the wall time and the CPU time (user + system) of the child process. The CPU time fills ``expected_s``
of the registrations in ``stariss_jax/verify/cases_*.py`` (what ``stariss-jax verify --list`` shows): on a
machine shared with other jobs the wall time grows with the load, the CPU time much less, and for these
mostly single-threaded runs it is about the wall time on an idle core. Usage::

    python studies/benchmarks/time_verify_cases.py [--reduced] [--timeout 900] [--out results/verify_times.json] [IDS]

A case that runs past ``--timeout`` is reported as timed out (its time is then a lower bound). Each case runs
alone in its process, so the time includes importing JAX and compiling everything the case needs; run on an
otherwise idle machine for wall times worth quoting. The measurement behind the registered values is
``studies/benchmarks/results/verify_case_times_full.jsonl`` (full sizes, CPU and wall time, load average).
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

_CHILD = """
import sys, time
t0 = time.perf_counter()
from stariss_jax.verify.registry import run_cases
rows = run_cases([sys.argv[1]], reduced=sys.argv[2] == "1")
print("RESULT", time.perf_counter() - t0, len(rows), sum(not r.passed for r in rows))
"""


def _cpu_children() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def time_case(case_id: str, reduced: bool, timeout: float) -> dict:
    """Run one case in a child process; wall and CPU seconds, rows and failures (or ``timed_out`` / ``error``)."""
    t0, c0 = time.perf_counter(), _cpu_children()
    out = {"id": case_id, "reduced": reduced, "load_1min": os.getloadavg()[0]}
    try:
        p = subprocess.run([sys.executable, "-c", _CHILD, case_id, "1" if reduced else "0"], capture_output=True,
                           text=True, timeout=timeout)
    except subprocess.TimeoutExpired:
        # the killed child is reaped by subprocess.run, so its CPU time is counted
        return dict(out, wall_s=time.perf_counter() - t0, cpu_s=_cpu_children() - c0, timed_out=True)
    out.update(wall_s=time.perf_counter() - t0, cpu_s=_cpu_children() - c0)
    line = [ln for ln in p.stdout.splitlines() if ln.startswith("RESULT")]
    if p.returncode != 0 or not line:
        return dict(out, error=p.stderr[-2000:])
    _, in_s, n_rows, n_fail = line[0].split()
    return dict(out, in_process_s=float(in_s), rows=int(n_rows), failed=int(n_fail))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("ids", nargs="*", help="case ids (all by default)")
    ap.add_argument("--reduced", action="store_true", help="run each case at its reduced size")
    ap.add_argument("--timeout", type=float, default=900.0, help="per-case limit [s]")
    ap.add_argument("--out", default=None, help="append the results (JSON lines) to this file")
    args = ap.parse_args(argv)
    from stariss_jax.verify.registry import all_cases

    ids = args.ids or list(all_cases())
    for cid in ids:
        r = time_case(cid, args.reduced, args.timeout)
        print(json.dumps(r), flush=True)
        if args.out:
            Path(args.out).parent.mkdir(parents=True, exist_ok=True)
            with open(args.out, "a") as fh:
                fh.write(json.dumps(r) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
