"""Packaging without building: version in one place, the data folder's resolution, provenance in summary.json.

The end-to-end check (build the wheel, install it, run the command line outside the repository) is
tests/test_wheel_install.py.
"""

import hashlib
import json
import re
import shutil
import sys
from importlib import metadata
from pathlib import Path

import numpy as np
import pytest

from stariss_jax import paths
from stariss_jax.cli import main

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

ROOT = Path(__file__).resolve().parent.parent
PYPROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())
STANDIN = ROOT / "data" / "arrays" / "phase1-standin" / "modes.npz"
REBUILT = ROOT / "data" / "arrays" / "phase1-rebuilt" / "modes.npz"


def test_version_declared_once_and_printed(capsys):
    # pyproject takes the version from stariss_jax/_version.py instead of repeating it
    assert "version" not in PYPROJECT["project"] and "version" in PYPROJECT["project"]["dynamic"]
    assert PYPROJECT["tool"]["setuptools"]["dynamic"]["version"] == {"attr": "stariss_jax._version.__version__"}
    # the literal in _version.py, read as text (not imported), is what the installed metadata and the CLI report
    text = (ROOT / "stariss_jax" / "_version.py").read_text()
    (literal,) = re.findall(r'^__version__ = "([^"]+)"$', text, flags=re.M)
    import stariss_jax

    assert stariss_jax.__version__ == literal == metadata.version("stariss-jax")
    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0
    assert capsys.readouterr().out.strip() == f"stariss-jax {literal}"


def test_every_subpackage_is_listed_for_the_wheel():
    # the package list is explicit (the data package is mapped from data/); a new subpackage must be added
    listed = set(PYPROJECT["tool"]["setuptools"]["packages"])
    on_disk = {".".join(p.parent.relative_to(ROOT).parts) for p in (ROOT / "stariss_jax").rglob("__init__.py")}
    assert on_disk <= listed, f"add to [tool.setuptools] packages in pyproject.toml: {sorted(on_disk - listed)}"
    assert listed - on_disk == {"stariss_jax.data"}
    assert PYPROJECT["tool"]["setuptools"]["package-dir"] == {"stariss_jax.data": "data"}
    assert PYPROJECT["tool"]["setuptools"]["package-data"]["stariss_jax.data"] == ["**/*"]
    assert "jax[cuda12]" in " ".join(PYPROJECT["project"]["optional-dependencies"]["cuda"])


def test_checkout_reads_the_repository_data(monkeypatch):
    monkeypatch.delenv("STARISS_DATA", raising=False)
    assert not (ROOT / "stariss_jax" / "data").exists()  # the data is mapped at build time, never copied
    assert paths.shipped_data_dir() == ROOT / "data"
    assert paths.data_dir() == ROOT / "data" and paths.data_search_path() == [ROOT / "data"]


def test_installed_layout_is_found_through_importlib_resources(tmp_path, monkeypatch):
    # an installed package has its data at <package>/data; importlib.resources.files gives that folder
    pkg = tmp_path / "site-packages" / "stariss_jax"
    (pkg / "data" / "cases").mkdir(parents=True)
    monkeypatch.delenv("STARISS_DATA", raising=False)
    monkeypatch.setattr(paths.resources, "files", lambda name: pkg if name == "stariss_jax" else None)
    assert paths.shipped_data_dir() == pkg / "data" and paths.cases_dir() == pkg / "data" / "cases"


def test_stariss_data_override_and_missing_folder(tmp_path, monkeypatch):
    monkeypatch.setenv("STARISS_DATA", str(tmp_path / "nowhere"))
    with pytest.raises(FileNotFoundError, match="STARISS_DATA"):
        paths.data_dir()
    monkeypatch.setenv("STARISS_DATA", str(tmp_path))
    assert paths.data_dir() == tmp_path and paths.data_search_path() == [tmp_path, ROOT / "data"]


def _point_count(case) -> int:
    return int(np.asarray(case.params.arrays.point_mass).shape[-1])


def test_relative_modal_data_from_a_users_folder(tmp_path, monkeypatch):
    """A copy of phase1-standin (modal_data = "arrays/phase1-standin/modes.npz") outside the repository."""
    from stariss_jax.sim.case import builtin_cases, load_case

    monkeypatch.delenv("STARISS_DATA", raising=False)
    n_standin = np.load(STANDIN)["point_mass"].shape[0]
    n_rebuilt = np.load(REBUILT)["point_mass"].shape[0]
    assert n_standin != n_rebuilt  # the two files tell apart which one a case picked up
    text = (ROOT / "data" / "cases" / "phase1-standin.toml").read_text()
    assert 'modal_data = "arrays/phase1-standin/modes.npz"' in text

    # 1. the case alone in a user's folder: the shipped modal data
    user = tmp_path / "user"
    user.mkdir()
    (user / "mine.toml").write_text(text)
    assert _point_count(load_case(str(user / "mine.toml"))) == n_standin
    # 2. a file of that name next to the case wins
    (user / "arrays" / "phase1-standin").mkdir(parents=True)
    shutil.copy(REBUILT, user / "arrays" / "phase1-standin" / "modes.npz")
    assert _point_count(load_case(str(user / "mine.toml"))) == n_rebuilt

    # 3. STARISS_DATA holding only cases: its cases are the built-ins, the modal data still the shipped one
    own = tmp_path / "own-data"
    (own / "cases").mkdir(parents=True)
    (own / "cases" / "mine.toml").write_text(text)
    monkeypatch.setenv("STARISS_DATA", str(own))
    assert set(builtin_cases()) == {"mine"}
    assert _point_count(load_case("mine")) == n_standin
    # 4. ... and its own arrays/ shadow the shipped ones
    (own / "arrays" / "phase1-standin").mkdir(parents=True)
    shutil.copy(REBUILT, own / "arrays" / "phase1-standin" / "modes.npz")
    assert _point_count(load_case("mine")) == n_rebuilt


def test_case_hash_is_that_of_the_file(tmp_path):
    from stariss_jax.sim.case import builtin_cases, load_case

    case = load_case("phase1-rigid")
    assert case.sha256 == hashlib.sha256(builtin_cases()["phase1-rigid"].read_bytes()).hexdigest()
    edited = tmp_path / "edited.toml"
    edited.write_bytes(builtin_cases()["phase1-rigid"].read_bytes() + b"\n# a comment changes the hash\n")
    assert load_case(str(edited)).sha256 == hashlib.sha256(edited.read_bytes()).hexdigest() != case.sha256


def test_summary_records_version_and_case_hash(tmp_path):
    """write_outputs on a two-sample record: the provenance fields, without running a simulation."""
    from stariss_jax._version import __version__
    from stariss_jax.sim.case import load_case
    from stariss_jax.sim.run import write_outputs

    case = load_case("phase1-rigid")
    ts = np.array([0.0, case.config.dt])
    summary = write_outputs(tmp_path, case.name, case.config, ts, {}, {"solver_ok": True}, plots=False,
                            case_file=case.path, case_sha256=case.sha256, overrides=["acs.k_rate=2.5"])
    on_disk = json.loads((tmp_path / "summary.json").read_text())
    assert on_disk == summary
    assert on_disk["stariss_jax_version"] == __version__
    assert on_disk["case_file"] == str(case.path.resolve())
    assert on_disk["case_sha256"] == hashlib.sha256(case.path.read_bytes()).hexdigest()
    assert on_disk["overrides"] == ["acs.k_rate=2.5"]
