"""The structural verification cases (``stariss-jax verify``) pass; each row is against an independent
reference (report table with line numbers, closed form, Rayleigh-Ritz, SciPy reference)."""

import pytest

from stariss_jax.verify import all_cases

CASES = ["table-6-2", "table-6-1-fe", "gyro-matrices", "spin-trend", "free-free-rigid"]


def test_cases_registered():
    assert set(CASES) <= set(all_cases())


# (the case's run_cases check lives in tests/test_verify_all.py: each of these cases has one size, so the reduced run there
# is the same run; running it here too would only repeat it)
