"""Transcription checks of the Boeing foldout panel array (NASA CR-112145 section 5.1.2)."""

import numpy as np

from stariss_jax.data_tables import load_table


def _t(name):
    return load_table(f"boeing-foldout/{name}")


def test_table_5_6_subtotals_and_total():
    t = _t("table_5_6_weight_breakdown")
    w, kind, group = t.printed["weight"], t["kind"], t["group"]
    for g in set(group[kind == "subtotal"]):
        np.testing.assert_allclose(w[(group == g) & (kind == "item")].sum(), w[(group == g) & (kind == "subtotal")])
    np.testing.assert_allclose(w[kind == "item"].sum(), w[kind == "grand total"][0])  # 6092 lb
    assert abs(w[kind == "grand total"][0] - 6090.0) < 5  # Figure 2-2 (line 182): array weight 6090 lb


def test_table_5_7_half_wing_is_a_quarter_of_the_array():
    t = _t("table_5_7_nodal_weights").printed
    assert len(np.unique(t["node"])) == len(t["node"]) == 49
    total6 = _t("table_5_6_weight_breakdown").printed["weight"][-1]
    np.testing.assert_allclose(4 * t["weight"].sum(), total6, rtol=2e-4)  # 2 wings x 2 halves


def test_frequency_tables_counts_order_and_table_5_11():
    sym = _t("table_5_8_out_of_plane_symmetric")
    anti = _t("table_5_9_out_of_plane_antisymmetric")
    inp = _t("table_5_10_in_plane")
    assert sym.n_rows == 48 and anti.n_rows == 42  # line 4329
    assert (inp["symmetry"] == "symmetric").sum() == 1 and (inp["symmetry"] == "antisymmetric").sum() == 5
    for f in (sym["frequency"], anti["frequency"], inp["frequency"][inp["symmetry"] == "antisymmetric"]):
        assert np.all(np.diff(f) > 0) and f.max() < 25.0  # "computed up to 25 Hz"
    sel = _t("table_5_11_participation")
    look = {("out-of-plane", "symmetric"): sym, ("out-of-plane", "antisymmetric"): anti}
    for m, s, k, f in zip(sel["motion"], sel["symmetry"], sel["mode"], sel["frequency"]):
        if m == "out-of-plane":
            assert look[(m, s)]["frequency"][int(k) - 1] == f
        else:
            mask = (inp["symmetry"] == s) & (inp["mode"] == k)
            assert inp["frequency"][mask][0] == f
    assert 0.99 > sel["participation"][sel["motion"] == "out-of-plane"][:4].sum() > 0.9


def test_member_properties_units():
    t = _t("figure_5_32_member_properties")
    assert t.units["I_x1"] == "in^4"
    np.testing.assert_allclose(t["I_x1"][2], 0.175 * 0.0254**4)
    np.testing.assert_allclose(t.printed["E"] / t.printed["G"], 2.125)


#: Table 5-12 as printed (lines 4547-4558): (weight [lb], nodes sharing it), written here from the report's grouped
#: rows, independently of the CSV's one-row-per-node expansion
TABLE_5_12_PRINTED = [
    (2.059, (1, 5)), (3.401, (2, 4)), (4.578, (3,)), (1.955, (6, 9, 12, 13, 16, 19, 20, 24, 25, 29)),
    (2.261, (7, 11, 14, 18)), (2.066, (8, 10, 15, 17)), (3.708, (21, 23, 26, 28)), (3.191, (22, 27, 33, 40)),
    (1.336, (30, 36, 37, 43)), (2.064, (31, 35, 38, 42)), (2.284, (32, 34, 39, 41)),
]


def test_breathing_model_nodes_against_the_printed_rows():
    """The expansion is the report's grouped rows: 43 free nodes (53 minus the 10 constrained, 44-53, line 4532),
    each node's weight that of its printed row (exact: same printed digits)."""
    t = _t("table_5_12_breathing_model_weights").printed
    np.testing.assert_array_equal(t["node"], np.arange(1, 44))
    expected = {n: w for w, nodes in TABLE_5_12_PRINTED for n in nodes}
    assert sorted(expected) == list(range(1, 44)) == list(range(1, 53 - 10 + 1))
    np.testing.assert_array_equal(t["weight"], [expected[int(n)] for n in t["node"]])
    # total from the printed rows (weight x multiplicity), a sum of 11 positive 4-digit products: 1e-12 relative
    # covers its rounding. The report prints no total for this table, so this is the check against the report.
    total = sum(w * len(nodes) for w, nodes in TABLE_5_12_PRINTED)
    np.testing.assert_allclose(t["weight"].sum(), total, rtol=1e-12)


def test_breathing_model_total_regression_pin():
    """REGRESSION PIN, not a report value: 102.688 lb is the total of our transcription when it was made (README);
    it guards the CSV against silent edits. The check against the report is the test above."""
    t = _t("table_5_12_breathing_model_weights").printed
    np.testing.assert_allclose(t["weight"].sum(), 102.688, atol=1e-6)
