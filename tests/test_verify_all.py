"""Every registered ``stariss-jax verify`` case passes at its reduced size.

Each case's reduced size (``fn(reduced=True)``: fewer steps, a shorter horizon, fewer modes or samples) checks
the same physics against the same independent reference; the case's docstring says what is reduced and why
its tolerances still hold. The full sizes are what ``stariss-jax verify`` runs (several cases are also run at
full size by the topic test files). The cases run in two xdist groups of about equal
size (tests/conftest.py): the closed-loop simulations (``cases_actuators``, ``cases_control``,
``cases_phase1``) and the rest (structures, rebuilt data, orbit, flexible-array cases), so that the two workers
share the file. Cases whose reduced runs share compiled programs (e.g. ``table-6-1`` and ``free-free-step``,
``cmg-momentum`` and ``actuators-requirements``) are in one group, so that they run in one worker process and
compile once. tests/test_sim_actuators.py joins the closed-loop group: its closed loops and its gradient are the
runs of ``actuators-requirements``, ``cmg-momentum`` and ``actuators-gradients`` (whose reduced size is their full
size since issue 10).
"""

import pytest

from stariss_jax.verify.registry import case_list, run_cases

CASE_IDS = [c.id for c in case_list()]
#: registry modules whose cases form the closed-loop-simulation group; every other case is in the second group
_SIMULATION_MODULES = ("cases_actuators", "cases_control", "cases_phase1")


def _group(case) -> str:
    simulation = case.fn.__module__.rsplit(".", 1)[-1] in _SIMULATION_MODULES
    return "verify-closed-loop" if simulation else "verify-structures-orbit-data"


CASES = [pytest.param(c.id, marks=pytest.mark.xdist_group(_group(c)), id=c.id) for c in case_list()]


def test_registry_is_complete():
    # every case declares its expected run time (it decides the quick set of `stariss-jax verify`)
    cases = case_list()
    assert len(cases) == len(CASE_IDS) >= 38
    missing = [c.id for c in cases if c.expected_s is None]
    assert not missing, f"cases without expected_s: {missing}"


@pytest.mark.parametrize("case_id", CASES)
def test_case_passes_at_reduced_size(case_id):
    rows = run_cases([case_id], reduced=True)
    assert rows, f"{case_id} returned no rows"
    assert {r.id for r in rows} == {case_id}
    bad = [(r.quantity, r.ours, r.reference, r.rel_err, r.tol) for r in rows if not r.passed]
    assert not bad, bad
