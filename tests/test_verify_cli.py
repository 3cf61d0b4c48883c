"""``stariss-jax verify``: --list, the quick set by default, --all, --reduced, and the registry's checks.

The behaviour tests run a stand-in registry (two trivial cases, one quick and one slow) so that no physics
runs; ``--list`` is also checked on the real registry (listing runs nothing).
"""

import pytest

from stariss_jax.cli import main
from stariss_jax.verify import registry
from stariss_jax.verify.registry import QUICK_LIMIT_S, Row


@pytest.fixture
def fake_registry(monkeypatch):
    """Replace the registered cases by a quick and a slow stand-in; return the list of (id, reduced) calls."""
    registry._discover()  # import the real case modules first, so that nothing registers into the stand-in
    calls = []
    monkeypatch.setattr(registry, "_CASES", {})

    @registry.register("fake-quick", "a quick stand-in case", expected_s=1.5)
    def _quick(reduced: bool = False):
        calls.append(("fake-quick", reduced))
        return [Row("fake-quick", "one [-]", 1.0, 1.0, 1e-12)]

    @registry.register("fake-slow", "a slow stand-in case", expected_s=QUICK_LIMIT_S * 10)
    def _slow(reduced: bool = False):
        calls.append(("fake-slow", reduced))
        return [Row("fake-slow", "two [-]", 2.0, 2.0, 1e-12)]

    return calls


def test_no_ids_runs_the_quick_set_and_says_how_to_run_the_rest(fake_registry, capsys):
    assert main(["verify"]) == 0
    out = capsys.readouterr().out
    assert fake_registry == [("fake-quick", False)]
    assert "1 passed, 0 failed" in out
    assert "not run: 1 slower cases" in out and "fake-slow" in out.split("not run:")[1]
    assert "stariss-jax verify --all" in out and "stariss-jax verify ID" in out


def test_all_ids_and_reduced(fake_registry, capsys):
    assert main(["verify", "--all"]) == 0
    assert fake_registry == [("fake-quick", False), ("fake-slow", False)]
    assert "not run" not in capsys.readouterr().out
    fake_registry.clear()
    assert main(["verify", "fake-slow", "--reduced"]) == 0
    assert fake_registry == [("fake-slow", True)]
    assert "(reduced sizes)" in capsys.readouterr().out


def test_list_runs_nothing_and_shows_times(fake_registry, capsys):
    assert main(["verify", "--list"]) == 0
    out = capsys.readouterr().out
    assert fake_registry == []
    lines = {ln.split()[0]: ln for ln in out.splitlines() if ln.startswith("fake-")}
    assert "~2 s" in lines["fake-quick"] and "quick" in lines["fake-quick"]
    assert "~3 min" in lines["fake-slow"] and "slow" in lines["fake-slow"]
    assert "a slow stand-in case" in lines["fake-slow"]
    assert "2 cases: 1 quick" in out and "--all" in out


def test_conflicting_arguments_are_refused(fake_registry, capsys):
    assert main(["verify", "fake-quick", "--all"]) == 2
    assert "--all" in capsys.readouterr().err
    assert main(["verify", "--list", "fake-quick"]) == 2
    assert "--list" in capsys.readouterr().err
    assert fake_registry == []


def test_list_of_the_real_registry(capsys):
    assert main(["verify", "--list"]) == 0
    out = capsys.readouterr().out
    cases = registry.case_list()
    listed = [ln.split()[0] for ln in out.splitlines()[1 : 1 + len(cases)]]
    assert listed == [c.id for c in cases]
    for c in cases:
        line = next(ln for ln in out.splitlines() if ln.startswith(c.id + " "))
        assert ("quick" if c.quick else "slow") in line
    n_quick = sum(c.quick for c in cases)
    assert 0 < n_quick < len(cases)
    assert f"{len(cases)} cases: {n_quick} quick" in out


def test_register_refuses_bad_registrations(monkeypatch):
    monkeypatch.setattr(registry, "_CASES", {})
    with pytest.raises(ValueError, match="'reduced'"):
        registry.register("no-size", expected_s=1.0)(lambda: [])
    with pytest.raises(ValueError, match="expected_s"):
        registry.register("negative", expected_s=-1.0)(lambda reduced=False: [])
    registry.register("once", expected_s=1.0)(lambda reduced=False: [])
    with pytest.raises(ValueError, match="twice"):
        registry.register("once", expected_s=1.0)(lambda reduced=False: [])
