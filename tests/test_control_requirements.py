"""Rigid-station closed loops of the full actuators against the 3.1 requirements (verify case)."""

from stariss_jax.verify.registry import run_cases


def test_case_acs_rigid_requirements():
    bad = [r.as_dict() for r in run_cases(["acs-rigid-requirements"]) if not r.passed]
    assert not bad, bad
