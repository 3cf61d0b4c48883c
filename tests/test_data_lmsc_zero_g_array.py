"""Transcription checks of the zero-G LMSC rollup array (NASA CR-112145 section 5.2.3, Appendix A.2)."""

import numpy as np
import pytest

from stariss_jax.data_tables import load_table
from stariss_jax.verify.cases_data import string_frequencies, string_parameters
from stariss_jax.verify.registry import run_cases

APPX = {
    ("in-plane", "antisymmetric"): "table_a_3_in_plane_antisymmetric",
    ("in-plane", "symmetric"): "table_a_4_in_plane_symmetric",
    ("out-of-plane", "symmetric"): "table_a_5_out_of_plane_symmetric",
    ("out-of-plane", "antisymmetric"): "table_a_6_out_of_plane_antisymmetric",
}


def _t(name):
    return load_table(f"lmsc-zero-g-array/{name}")


def test_node_grid_is_regular():
    n = _t("table_5_19_nodes").printed
    np.testing.assert_array_equal(n["node"], np.arange(1, 44))
    on = n["node"] != 43  # node 43 is the root point at the origin, massless
    assert set(n["X"][on]) == set(48.0 + 168.0 * np.arange(7))
    assert set(n["Y"][on]) == {0.0, 59.0, 131.0, 203.0, 275.0, 347.0}
    assert n["weight"][~on][0] == 0.0 and n["X"][~on][0] == 0.0
    assert np.all(n["Z"] == 0.0)
    # every (X, Y) grid point appears once
    assert len({(x, y) for x, y in zip(n["X"], n["Y"])}) == 43


def test_node_weights_follow_running_weights_of_table_5_18():
    n = _t("table_5_19_nodes").printed
    mem = _t("table_5_18_members")
    run = {m: w for m, w in zip(mem["member"], mem.printed["running_weight"])}
    x, y, w = n["X"], n["Y"], n["weight"]
    # boom nodes (Y = 0) carry half their weight (note of Table 5-19); interior boom nodes: 168 in of boom
    for xi in (384.0, 552.0, 720.0):
        np.testing.assert_allclose(2 * w[(x == xi) & (y == 0)][0] / 168.0, run["extendible boom (full)"], rtol=2e-3)
    # support nodes = strip end share + support tributary (72 in for interior strip lines)
    end_share = w[(x == 48.0) & (y == 203.0)][0] - run["inner support"] * 72.0
    for yi in (131.0, 203.0, 275.0):
        np.testing.assert_allclose(w[(x == 48.0) & (y == yi)][0], end_share + 72.0 * run["inner support"], rtol=1e-3)
        np.testing.assert_allclose(w[(x == 1056.0) & (y == yi)][0], end_share + 72.0 * run["outer support"],
                                   rtol=1e-3)
    # strip running weight: 5 interior beads plus two end shares over 1008 in, printed as 0.2 lb/in
    np.testing.assert_allclose((5 * 32.3 + 2 * end_share) / 1008.0, run["membrane strip"], rtol=0.04)


@pytest.mark.parametrize("key", sorted(APPX))
def test_appendix_tables_ordered_except_flagged(key):
    t = _t(APPX[key])
    np.testing.assert_array_equal(t["mode"], np.arange(1, t.n_rows + 1))
    drops = t["mode"][1:][np.diff(t["frequency"]) < 0].astype(int)
    flagged = {int(m) for m, note in zip(t["mode"], t["note"]) if "not corrected" in note}
    # every out-of-order frequency is flagged in the file (A-6 mode 14 is flagged as the one above mode 15)
    assert set(drops) <= flagged | {m + 1 for m in flagged}
    assert np.all(t["generalized_mass"] > 0)


def test_table_5_20_agrees_with_appendix_except_documented():
    sel = _t("table_5_20_selected_modes")
    for d, s, k, f, gm in zip(sel["direction"], sel["type"], sel["mode"], sel["frequency"], sel["generalized_mass"]):
        t = _t(APPX[(d, s)])
        i = int(k) - 1
        np.testing.assert_allclose(gm, t["generalized_mass"][i], rtol=6e-3)  # 3 digits
        if (d, s, int(k)) in {("in-plane", "antisymmetric", 6), ("in-plane", "antisymmetric", 11)}:
            # documented disagreement: 0.189 vs 0.1687 and 0.265 vs 0.2684 Hz
            assert abs(f - t["frequency"][i]) > 0.003
        else:
            np.testing.assert_allclose(f, t["frequency"][i], rtol=6e-3)


def test_string_parameters_from_data():
    p = string_parameters()
    np.testing.assert_allclose(p["T"], 22.2 * 4.4482216152605)
    np.testing.assert_allclose(p["a"], 168 * 0.0254)
    np.testing.assert_allclose(p["m"], 32.3 * 0.45359237)
    assert p["n"] == 5
    # errata: f_max = 0.40005 Hz
    np.testing.assert_allclose(string_frequencies(**p)[-1] / np.sin(5 * np.pi / 12), 0.40005, rtol=1e-4)


def test_string_clusters_case_passes_and_needs_the_ocr_fix():
    rows = run_cases(["string-clusters"])
    assert len(rows) == 10 and all(r.passed for r in rows)
    # the printed (unfixed) A-3 cluster 3 would miss the closed form by 7 %
    t = _t("table_a_3_in_plane_antisymmetric")
    fixed = [n for n in t["note"] if n.startswith("OCR fix")]
    assert len(fixed) == 8
    printed = float(fixed[0].split()[3])
    f3 = string_frequencies(**string_parameters())[2]
    assert abs(printed - f3) / f3 > 0.05


def test_cluster_members_are_nearly_repeated():
    for name in ("table_a_3_in_plane_antisymmetric", "table_a_4_in_plane_symmetric"):
        f = _t(name)["frequency"]
        for lo, hi in ((0.1, 0.104), (0.199, 0.2001), (0.282, 0.2830), (0.346, 0.3466), (0.386, 0.3865)):
            c = f[(f > lo) & (f < hi)]
            assert len(c) >= 4 and (c.max() - c.min()) / c.mean() < 1e-4


def test_rebuilt_in_plane_antisymmetric_model():
    """The NumPy rebuild of studies/rebuild_structures.py: exact 4-fold clusters and the first mode of A-3."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "studies" / "rebuild_structures.py"
    spec = importlib.util.spec_from_file_location("rebuild_structures", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    f = mod.in_plane_antisymmetric(guy=True)
    clusters = string_frequencies(22.2, 32.3 / 386.088, 168.0, 5)
    for c in clusters:  # the 4 strip combinations that do not move the boom stay at the string value
        assert np.sum(np.abs(f - c) < 1e-9 * c) == 4
    coupled = mod.coupled_modes(f, clusters)
    a3 = _t("table_a_3_in_plane_antisymmetric")["frequency"]
    np.testing.assert_allclose(coupled[0], a3[0], rtol=0.03)  # 0.0986 vs 0.0974 Hz


def test_out_of_plane_clusters_identify_the_3_33_spring():
    """A-5/A-6 clusters = the in-plane strings plus Table 5-18's 3.33 lb/in on one end bead (README)."""
    rows = run_cases(["string-clusters-out-of-plane"])
    assert len(rows) == 10 and all(r.passed for r in rows)
    assert max(r.rel_err for r in rows if "k=5" not in r.quantity) < 1e-3
    # without the spring the out-of-plane clusters would equal the in-plane ones, 18 % lower at k = 1
    from stariss_jax.verify.cases_data import string_with_end_spring

    p = string_parameters()
    f0 = string_with_end_spring(p["T"], p["m"], p["a"], p["n"], 0.0)
    np.testing.assert_allclose(f0, string_frequencies(**p), rtol=1e-12)
    assert rows[0].reference / f0[0] > 1.15
