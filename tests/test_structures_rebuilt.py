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
from stariss_jax.verify.cases_rebuilt import fe_frequencies

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "data" / "structures"


# (each rebuild case's run_cases check lives in tests/test_verify_all.py: the rebuild-* cases have one size, so the reduced run there
# is the same run; running it here too would only repeat it)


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


@pytest.mark.parametrize("symmetric", [True, False])
def test_phase1_in_plane_file_equals_the_numpy_rebuild(symmetric):
    """In plane: the TOML file (CST strips through the JAX FE API) against the hand-assembled NumPy model of the
    study (its own CST and frame elements, written independently): all 189 modes to 1e-8 (observed 8e-10)."""
    sys.path.insert(0, str(ROOT / "studies"))
    import rebuild_structures as rb

    f, _ = fe_frequencies("phase1-rollup", f"in_plane_{'symmetric' if symmetric else 'antisymmetric'}")
    fn = rb.phase1_in_plane(symmetric)[0]
    assert len(f) == len(fn)
    np.testing.assert_allclose(f, fn, rtol=1e-8)


def test_phase1_in_plane_file_through_the_scipy_reference():
    """The in-plane antisymmetric file through the SciPy reference (its own CST twin, cst_matrices_ref): 1e-8
    (observed 1.5e-9 on mode 1: the boom's EA/EI are 1e6 x the film's stiffness, round-off of the condensation)."""
    spec = io.load_spec(DATA / "phase1-rollup" / "in_plane_antisymmetric.toml")
    w_ref, _ = ref.modes_ref(spec)
    f, _ = fe_frequencies("phase1-rollup", "in_plane_antisymmetric")
    np.testing.assert_allclose(f, w_ref / (2 * np.pi), rtol=1e-8)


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


@pytest.mark.parametrize("case", ["out_of_plane_antisymmetric", "in_plane_symmetric"])
def test_boeing_foldout_file_through_the_scipy_reference(case):
    """The reconstructed foldout half wing (246 beams, merged hinge beams, symmetry-line DOF sets, massless
    rotations and mid-edge nodes condensed): JAX modes vs scipy.linalg.eigh of the reference assembly, 1e-9."""
    spec = io.load_spec(DATA / "boeing-foldout" / f"{case}.toml")
    w_ref, _ = ref.modes_ref(spec)
    f, _ = fe_frequencies("boeing-foldout", case)
    assert len(f) == len(w_ref)
    np.testing.assert_allclose(f, w_ref / (2 * np.pi), rtol=1e-9)


def test_boeing_foldout_layout_matches_table_5_7():
    """The reconstructed layout carries every Table 5-7 weight once (1522.77 lb per half wing), has 98 nodes
    like the report's model (nodes 1..98 named in section 5.1.2.1) and the panel mass rule of line 4296: each
    subpanel's centre node holds 1/4 of the panel weight and each corner 3/16 (checked on panel 1, the root bay)."""
    sys.path.insert(0, str(ROOT / "studies"))
    import build_structure_models as b

    ids, xyz, beams, weight = b.foldout_layout()
    assert len(ids) == 98 and len(set(ids)) == 98
    assert set(weight) <= set(ids)
    assert abs(sum(weight.values()) - 1522.77) < 1e-6
    w_panel = 4 * weight[88]  # subpanel A centre of the root bay
    np.testing.assert_allclose([weight[93], weight[95] / 2], 3 * w_panel / 16, rtol=2e-3)
