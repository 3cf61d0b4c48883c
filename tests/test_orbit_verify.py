"""All orbit verification cases of ``stariss-jax verify`` pass (DOP853, Kepler limit, round trip, gradient, sun)."""

import pytest

from stariss_jax.verify.registry import all_cases, run_cases

ORBIT_CASES = ["orbit-zonal", "orbit-zonal-extended", "orbit-critical", "orbit-kepler-limit", "orbit-roundtrip", "orbit-gradient",
               "orbit-sun"]
# run here at full size: the cases whose reduced size (tests/test_verify_all.py) is shorter; the others have one
# size and run only there
FULL_SIZE_ONLY_HERE = ["orbit-zonal", "orbit-zonal-extended", "orbit-critical"]


def test_cases_registered():
    assert set(ORBIT_CASES) <= set(all_cases())


@pytest.mark.parametrize("case_id", FULL_SIZE_ONLY_HERE)
def test_case_passes(case_id):
    rows = run_cases([case_id])
    assert rows
    bad = [r.as_dict() for r in rows if not r.passed]
    assert not bad, bad
