"""End to end as a user without the repository: build the sdist and wheel, install the wheel (not editable) into a
fresh virtual environment, and use the command line from a folder outside the repository.

Nothing is downloaded, so the test runs offline and in a few minutes:

* ``python -m build --no-isolation`` builds with this environment's backend (``setuptools``, ``wheel`` and ``build``
  are in the ``test`` extra); ``build`` makes the sdist first and the wheel from the unpacked sdist, so the sdist
  is checked to be complete as well.
* The fresh environment is ``python -m venv --without-pip``; this environment's pip installs the wheel into it
  (``pip --python VENV/bin/python install --no-deps --no-index``). Only then does a ``.pth`` file in the new
  environment append this environment's site-packages to its ``sys.path``, so the installed wheel finds JAX,
  NumPy, SciPy ... without a download. ``--system-site-packages`` would not do: it exposes the *base*
  interpreter's packages, not those of the virtual environment the tests run in. A ``.pth`` line that names a
  folder only appends it to ``sys.path``; the ``.pth`` files inside that folder are not run, so this
  environment's editable install of stariss-jax stays inert, and the new environment's own site-packages comes
  first in any case (the test checks that the package, its data and its metadata are those of the wheel).
"""

import hashlib
import json
import os
import shutil
import subprocess
import sys
import sysconfig
import tarfile
import zipfile
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
pytestmark = pytest.mark.slow

#: Top-level entries of the checkout that are not sources (outputs, environments, build products).
SKIP_TOP = {"build", "dist", "venv", "stariss-out"}


def _copy_sources(dst: Path) -> None:
    """The checkout without version control, environments and build products (the build writes into its tree)."""
    dst.mkdir()
    for entry in ROOT.iterdir():
        if entry.name.startswith(".") or entry.name in SKIP_TOP or entry.name.endswith(".egg-info"):
            continue
        if entry.is_dir():
            shutil.copytree(entry, dst / entry.name, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "out"))
        else:
            shutil.copy2(entry, dst / entry.name)


def _run(cmd, cwd, env, timeout=600):
    res = subprocess.run([str(c) for c in cmd], cwd=cwd, env=env, capture_output=True, text=True, timeout=timeout)
    assert res.returncode == 0, (
        f"{cmd} exited {res.returncode}\nstdout:\n{res.stdout[-4000:]}\nstderr:\n{res.stderr[-4000:]}"
    )
    return res.stdout


def _dependency_paths() -> list[str]:
    """This environment's site-packages folders (where JAX and the other dependencies are installed).

    They may lie inside the checkout (``.venv/``, ``.venv-ci/``), but the checkout's source folders are not among
    them (a stariss-jax installed there would in any case come after the fresh environment's own copy).
    """
    import site

    found = [sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"], *site.getsitepackages()]
    if site.ENABLE_USER_SITE:
        found.append(site.getusersitepackages())
    out = []
    for p in found:
        if p not in out and Path(p).is_dir():
            out.append(p)
    return out


def test_wheel_installs_and_runs_outside_the_repository(tmp_path):
    assert ROOT not in tmp_path.resolve().parents
    unset = ("PYTHONPATH", "PYTHONHOME", "PYTHONSTARTUP", "STARISS_DATA")
    env = {k: v for k, v in os.environ.items() if k not in unset}

    # --- sdist and wheel
    src, dist = tmp_path / "src", tmp_path / "dist"
    _copy_sources(src)
    _run([sys.executable, "-m", "build", "--no-isolation", "--outdir", dist, src], tmp_path, env)
    (wheel,) = dist.glob("stariss_jax-*.whl")
    (sdist,) = dist.glob("stariss_jax-*.tar.gz")
    version = wheel.name.split("-")[1]
    data_files = sorted(p.relative_to(ROOT / "data").as_posix() for p in (ROOT / "data").rglob("*") if p.is_file())
    modules = sorted(p.relative_to(ROOT).as_posix() for p in (ROOT / "stariss_jax").rglob("*.py"))
    with zipfile.ZipFile(wheel) as zf:
        names = set(zf.namelist())
    missing = [f for f in [f"stariss_jax/data/{d}" for d in data_files] + modules if f not in names]
    assert not missing, f"not in the wheel: {missing[:10]}"
    assert not any(n.startswith("data/") for n in names)  # the data lives inside the package, not beside it
    with tarfile.open(sdist) as tf:
        snames = {n.split("/", 1)[1] for n in tf.getnames() if "/" in n}
    assert not [d for d in data_files if f"data/{d}" not in snames] and "pyproject.toml" in snames

    # --- a fresh environment with the wheel installed (not editable), dependencies borrowed through a .pth
    venv = tmp_path / "venv"
    _run([sys.executable, "-m", "venv", "--without-pip", venv], tmp_path, env)
    bindir = venv / ("Scripts" if os.name == "nt" else "bin")
    py = bindir / ("python.exe" if os.name == "nt" else "python")
    _run([sys.executable, "-m", "pip", "--python", py, "install", "--no-deps", "--no-index", "--no-cache-dir",
          "--disable-pip-version-check", "-q", wheel], tmp_path, env)
    purelib = _run([py, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"], tmp_path, env)
    site_dir = Path(purelib.strip())
    assert (site_dir / "stariss_jax" / "__init__.py").is_file() and not list(site_dir.glob("__editable__*"))
    (site_dir / "_stariss_test_dependencies.pth").write_text("\n".join(_dependency_paths()) + "\n")
    shipped = site_dir / "stariss_jax" / "data"
    cli = bindir / "stariss-jax"

    # --- use it from a folder outside the repository
    work = tmp_path / "work"
    work.mkdir()
    where = json.loads(_run([py, "-c", "import json, stariss_jax; from stariss_jax import paths; from importlib import "
                             "metadata; print(json.dumps([stariss_jax.__file__, str(paths.data_dir()), "
                             "metadata.version('stariss-jax'), stariss_jax.__version__]))"], work, env))
    assert Path(where[0]).parent == site_dir / "stariss_jax" and Path(where[1]) == shipped
    assert where[2] == where[3] == version
    assert _run([cli, "--version"], work, env).strip() == f"stariss-jax {version}"

    listed = [line.split()[0] for line in _run([cli, "cases"], work, env).splitlines() if line.strip()]
    cases = ROOT / "data" / "cases"  # every formulation's built-ins: data/cases/*.toml and data/cases/*/*.toml
    assert sorted(listed) == sorted(p.stem for p in [*cases.glob("*.toml"), *cases.glob("*/*.toml")])

    out = work / "rigid"
    _run([cli, "run", "phase1-rigid", "--t-end", "2", "--out", out, "--no-progress"], work, env)
    summary = json.loads((out / "summary.json").read_text())
    installed_case = shipped / "cases" / "phase1-rigid.toml"
    assert summary["stariss_jax_version"] == version and Path(summary["case_file"]) == installed_case.resolve()
    assert summary["case_sha256"] == hashlib.sha256(installed_case.read_bytes()).hexdigest()
    assert summary["case_sha256"] == hashlib.sha256((ROOT / "data/cases/phase1-rigid.toml").read_bytes()).hexdigest()
    assert summary["t_end_s"] == pytest.approx(2.0, abs=1e-12) and summary["solver_ok"] is True
    t = np.load(out / "timeseries.npz")["t"]
    assert t[0] == 0.0 and t[-1] == pytest.approx(2.0, abs=1e-12)
    assert (out / "timeseries.csv").stat().st_size > 0
    assert all((out / "plots" / f).stat().st_size > 1000 for f in ("attitude_errors.png", "array_angles.png"))

    # a copy of a flexible case in the user's folder: its relative modal data comes from the installed data
    (work / "mine.toml").write_text((shipped / "cases" / "phase1-standin.toml").read_text())
    lines = _run([cli, "params", "mine.toml"], work, env).splitlines()
    (mass_line,) = [line for line in lines if line.startswith("arrays.point_mass ")]
    # `params` summarises large leaves as "<shape (2, n), ...>": the point count tells which modal file was found
    n_points = np.load(shipped / "arrays" / "phase1-standin" / "modes.npz")["point_mass"].size
    assert f"<shape (2, {n_points})," in mass_line, mass_line

    structure = shipped / "structures" / "examples" / "table-6-2-cantilever.toml"
    _run([cli, "modes", structure, "--out", work / "modes"], work, env)
    modes = np.load(work / "modes" / "modes.npz")
    f_hz = modes["frequencies_hz"]
    assert (work / "modes" / "modes.json").is_file() and f_hz.size > 0 and np.all(np.diff(f_hz) > 0) and f_hz[0] > 0

    text = _run([cli, "verify", "string-clusters"], work, env)
    assert text.strip().splitlines()[-1].endswith("passed, 0 failed")
