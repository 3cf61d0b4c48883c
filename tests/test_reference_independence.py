"""Every module of stariss_jax/reference/ runs where JAX cannot be imported at all.

Each check runs in a fresh interpreter with an import hook that refuses ``jax``, ``jaxlib`` and the JAX libraries
(equinox, diffrax, optax, jaxtyping), so a lazy import inside a function fails as well as a top-level one. The
package ``__init__`` imports JAX (it turns on float64), so the subprocess stands a bare package object in for
``stariss_jax``: only ``stariss_jax.reference.*`` code runs, and any import of another subpackage (which would
bring JAX in) is an error. The reference's own case loader is exercised there too (a case read and a derivative
evaluated), so the reference path from case file to dynamics is JAX-free end to end.
"""

import subprocess
import sys
from pathlib import Path

import pytest

PKG_DIR = Path(__file__).resolve().parents[1] / "stariss_jax"
MODULES = sorted(p.stem for p in (PKG_DIR / "reference").glob("*.py") if p.stem != "__init__")

PRELUDE = f"""
import importlib, importlib.abc, sys, types
BLOCKED = ("jax", "jaxlib", "equinox", "diffrax", "optax", "jaxtyping")
class _Block(importlib.abc.MetaPathFinder):
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in BLOCKED:
            raise ImportError("JAX is not importable here: " + name)
        return None
sys.meta_path.insert(0, _Block())
for k in list(sys.modules):
    if k.split(".")[0] in BLOCKED:
        del sys.modules[k]
_pkg = types.ModuleType("stariss_jax")
_pkg.__path__ = [{str(PKG_DIR)!r}]
sys.modules["stariss_jax"] = _pkg
"""

EPILOGUE = """
loaded = sorted(k for k in sys.modules if k.split(".")[0] in BLOCKED)
ours = sorted(k for k in sys.modules if k.startswith("stariss_jax.") and not k.startswith("stariss_jax.reference"))
assert not loaded and not ours, (loaded, ours)
print("OK")
"""


def _run(body: str):
    return subprocess.run([sys.executable, "-c", PRELUDE + body + EPILOGUE], capture_output=True, text=True,
                          timeout=300)


def test_all_reference_modules_are_listed():
    assert {"control_ref", "flex_points", "orbit_zonal", "phase1", "structures_ref", "case_files"} <= set(MODULES)


@pytest.mark.parametrize("module", MODULES)
def test_reference_module_imports_without_jax(module):
    out = _run(f"importlib.import_module('stariss_jax.reference.{module}')\n")
    assert out.returncode == 0 and out.stdout.strip() == "OK", out.stderr[-2000:]


def test_reference_case_loader_and_dynamics_run_without_jax():
    body = """
import numpy as np
from stariss_jax.reference.case_files import load_reference_case
from stariss_jax.reference.flex_points import FlexPointsReference
from stariss_jax.reference.phase1 import Phase1Reference
rc = load_reference_case("phase1-free")
ref = Phase1Reference(rc.data)
y0 = ref.initial(rc.initial["attitude"], rc.initial["rate_offset"], rc.initial["driver_angles"],
                 rc.initial["driver_rates"], rc.start_on_sun)
assert np.all(np.isfinite(ref.rhs(0.0, y0)))
rc = load_reference_case("phase1-free-flexible")
ref = FlexPointsReference(rc.data, rc.points)
y0 = ref.initial(rc.initial["attitude"], rc.initial["rate_offset"], rc.initial["driver_angles"],
                 rc.initial["driver_rates"], rc.start_on_sun)
assert np.all(np.isfinite(ref.rhs(0.0, y0)))
"""
    out = _run(body)
    assert out.returncode == 0 and out.stdout.strip() == "OK", out.stderr[-2000:]


def test_the_blocker_blocks():
    """Control: the same subprocess refuses a module that needs JAX (else the tests above would prove nothing)."""
    out = _run("importlib.import_module('stariss_jax.sim.case')\n")
    assert out.returncode != 0 and "JAX is not importable here" in out.stderr
