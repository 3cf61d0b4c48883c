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


def test_breathing_model_nodes():
    t = _t("table_5_12_breathing_model_weights").printed
    np.testing.assert_array_equal(t["node"], np.arange(1, 44))  # 44-53 constrained (line 4532)
    np.testing.assert_allclose(t["weight"].sum(), 102.688, atol=1e-6)
