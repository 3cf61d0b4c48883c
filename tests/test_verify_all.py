"""Every registered ``stariss-jax verify`` case passes at its reduced size.

Each case's reduced size (``fn(reduced=True)``: fewer steps, a shorter horizon, fewer modes or samples) checks
the same physics against the same independent reference; the case's docstring says what is reduced and why
its tolerances still hold. The full sizes are what ``stariss-jax verify`` runs (several cases are also run at
full size by the topic test files). The cases run in four xdist groups of about equal
size (tests/conftest.py): the closed-loop simulations (``cases_actuators``, ``cases_control``,
``cases_phase1``), the Phase II cases, the Phase III cases and the rest (structures, rebuilt data, orbit,
flexible-array cases), so that the two workers share the file. Cases whose reduced runs share compiled
programs (e.g. ``table-6-1`` and ``free-free-step``, ``cmg-momentum`` and ``actuators-requirements``) are in
one group, so that they run in one worker process and
compile once. tests/test_sim_actuators.py joins the closed-loop group: its closed loops and its gradient are the
runs of ``actuators-requirements``, ``cmg-momentum`` and ``actuators-gradients`` (whose reduced size is their full
size since issue 10).
"""

import pytest

from stariss_jax.verify.registry import case_list, run_cases

CASE_IDS = [c.id for c in case_list()]
#: registry modules of each xdist group but the last (every other case is in "verify-structures-orbit-data"):
#: the closed-loop simulations of Phase I, and since session 7 the Phase II and the Phase III cases as groups of
#: their own (each ~150-250 CPU s cold: in one group with the structures they made it the longest group of the
#: suite, docs/testing.md "CI time"). The cases of one module stay in one group (their programs are shared).
_GROUP_MODULES = {
    "verify-closed-loop": ("cases_actuators", "cases_control", "cases_phase1"),
    "verify-phase2": ("cases_phase2", "cases_phase2_ref", "cases_phase23"),
    "verify-phase3": ("cases_phase3", "cases_phase3_complex"),
}


def _group(case) -> str:
    module = case.fn.__module__.rsplit(".", 1)[-1]
    return next((g for g, mods in _GROUP_MODULES.items() if module in mods), "verify-structures-orbit-data")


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
