"""The report's structures rebuilt as structure files (data/structures/<folder>/*.toml).

Independent references: the report's tables and closed forms (through the ``rebuild-*`` verify cases, each row
with its own tolerance and justification in ``stariss_jax/verify/cases_rebuilt.py``), the NumPy rebuild of
``studies/rebuild_structures.py`` (another implementation of the same Phase I model), and the SciPy reference
(``stariss_jax.reference.structures_ref``) reading the same file.
"""

import sys
from pathlib import Path

import numpy as np
import pytest

from stariss_jax.reference import structures_ref as ref
from stariss_jax.structures import io
from stariss_jax.verify import run_cases
from stariss_jax.verify.cases_rebuilt import fe_frequencies

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data" / "structures"


@pytest.mark.parametrize("case", ["rebuild-phase1", "rebuild-lmsc-zero-g", "rebuild-artificial-g-array",
                                  "rebuild-nar-zero-g-station", "rebuild-artificial-g-station"])
def test_rebuild_case_passes(case):
    rows = run_cases([case])
    bad = [(r.quantity, r.ours, r.reference, r.rel_err, r.tol) for r in rows if not r.passed]
    assert rows and not bad, bad


@pytest.mark.parametrize("symmetric", [True, False])
def test_phase1_file_equals_the_numpy_rebuild(symmetric):
    """The TOML model through the JAX FE API and the hand-assembled NumPy model of the study (Ross element,
    beam-column boom, Guyan condensation, written independently) give the same frequencies: 1e-6 (both exact
    discretisations of one model; the residual is eigen-solver round-off in clusters of 5 nearly equal modes)."""
    sys.path.insert(0, str(ROOT / "studies"))
    import rebuild_structures as rb

    f, _ = fe_frequencies("phase1-rollup", f"out_of_plane_{'symmetric' if symmetric else 'antisymmetric'}")
    fn = rb.phase1_out_of_plane(symmetric)[0]
    assert len(f) == len(fn)
    np.testing.assert_allclose(f, fn, rtol=1e-6)


def test_lmsc_file_through_the_scipy_reference():
    """The out-of-plane antisymmetric zero-G array file (beams with rotations condensed, strings, springs to
    ground, active-DOF sets): JAX modes vs scipy.linalg.eigh of the reference assembly, 1e-9."""
    spec = io.load_spec(DATA / "lmsc-zero-g-array" / "out_of_plane_antisymmetric.toml")
    w_ref, _ = ref.modes_ref(spec)
    f, _ = fe_frequencies("lmsc-zero-g-array", "out_of_plane_antisymmetric")
    np.testing.assert_allclose(f, w_ref / (2 * np.pi), rtol=1e-9)


def test_model_files_are_up_to_date():
    """The committed TOML files equal what studies/build_structure_models.py writes from the CSVs."""
    sys.path.insert(0, str(ROOT / "studies"))
    import build_structure_models as b

    for (folder, case), build in b.BUILDERS.items():
        assert (DATA / folder / f"{case}.toml").read_text() == b.to_toml(build(), b.HEADER), (folder, case)


def test_artificial_g_station_file_through_the_scipy_reference():
    """The artificial-G station file (free-free, shear-flexible thin-shell beams, node rotary inertias on some
    rotations, massless rotations condensed): JAX modes vs scipy.linalg.eigh of the reference assembly; the six
    rigid-body roots are compared absolutely (1e-4 Hz), the elastic ones to 1e-8."""
    spec = io.load_spec(DATA / "artificial-g-station" / "model.toml")
    w_ref, _ = ref.modes_ref(spec)
    f, _ = fe_frequencies("artificial-g-station", "model")
    f_ref = w_ref / (2 * np.pi)
    assert len(f) == len(f_ref)
    np.testing.assert_allclose(f[:6], 0.0, atol=1e-4)
    np.testing.assert_allclose(f_ref[:6], 0.0, atol=1e-4)
    np.testing.assert_allclose(f[6:], f_ref[6:], rtol=1e-8)
