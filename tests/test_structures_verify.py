"""The structural verification cases (``stariss-jax verify``) pass; each row is against an independent
reference (report table with line numbers, closed form, Rayleigh-Ritz, SciPy reference)."""

import pytest

from stariss_jax.verify import all_cases, run_cases

CASES = ["table-6-2", "table-6-1-fe", "gyro-matrices", "spin-trend", "free-free-rigid"]


def test_cases_registered():
    assert set(CASES) <= set(all_cases())


@pytest.mark.parametrize("case", CASES)
def test_case_passes(case):
    rows = run_cases([case])
    bad = [(r.quantity, r.ours, r.reference, r.rel_err, r.tol) for r in rows if not r.passed]
    assert rows and not bad, bad
