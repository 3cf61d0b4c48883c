"""Cost of one right-hand-side evaluation of the NumPy flexible reference (issue 10, session 14).

Usage:
  OPENBLAS_NUM_THREADS=1 python studies/benchmarks/reference_speed.py [--profile]

:class:`stariss_jax.reference.flex_points.FlexPointsReference` on ``phase1-baseline`` (its own case loader): 200
RK4 steps at dt = 0.025 s with the attitude as a quaternion (the integration of
``tests/test_flexible_reference.py::test_trajectory_baseline_200s``), process CPU time per evaluation [ms]. One BLAS
thread, as the test suite runs it (tests/conftest.py). ``--profile`` adds a ``cProfile`` table of 100 steps.
"""

from __future__ import annotations

import sys
import time

from stariss_jax.reference.case_files import load_reference_case
from stariss_jax.reference.flex_points import FlexPointsReference

N_STEPS = 200
DT = 0.025


def main(argv):
    rc = load_reference_case("phase1-baseline")
    ref = FlexPointsReference(rc.data, rc.points)
    ini = rc.initial
    y0 = ref.initial(ini["attitude"], ini["rate_offset"], ini["driver_angles"], ini["driver_rates"], rc.start_on_sun)
    c0 = time.process_time()
    ref.rk4(y0, DT, N_STEPS, 50, attitude="quaternion")
    cpu = time.process_time() - c0
    print(f"FlexPointsReference phase1-baseline: {cpu / (4 * N_STEPS) * 1e3:.3f} ms CPU per evaluation "
          f"({N_STEPS} RK4 steps)")
    if "--profile" in argv:
        import cProfile
        import pstats

        prof = cProfile.Profile()
        prof.runcall(ref.rk4, y0, DT, 100, 50, attitude="quaternion")
        pstats.Stats(prof).sort_stats("tottime").print_stats(20)


if __name__ == "__main__":
    main(sys.argv)
