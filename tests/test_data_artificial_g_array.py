"""Transcription checks of the artificial-G rollup array (NASA CR-112145 section 5.2.4, Appendix A.4)."""

import numpy as np

from stariss_jax.data_tables import load_table

G_IN = 386.088


def _t(name):
    return load_table(f"artificial-g-array/{name}")


def test_masses_agree_and_total_matches_figure_2_7():
    n = _t("table_a_14_nodes").printed
    model = _t("table_a_15_model_data").printed
    np.testing.assert_array_equal(n["mass"], model["mass"])
    st = _t("figure_2_7_stated_properties").printed
    np.testing.assert_allclose(n["mass"].sum() * G_IN, st["weight"][0], rtol=1e-3)  # 2042.6 vs 2044 lb
    # DOF numbering is consecutive and complete (114 DOFs, node 26 has none)
    has = ~np.isnan(model["dof_first"])
    np.testing.assert_array_equal((model["dof_last"] - model["dof_first"] + 1)[has], model["n_dof"][has])
    assert model["n_dof"].sum() == 114 and model["dof_last"][has].max() == 114
    np.testing.assert_array_equal(model["dof_first"][has][1:], model["dof_last"][has][:-1] + 1)


def test_stated_inertias_are_about_the_root():
    n = _t("table_a_14_nodes").printed
    st = _t("figure_2_7_stated_properties").printed
    m, x, y, z = n["mass"], n["X"], n["Y"], n["Z"]
    i0 = [(m * (y**2 + z**2)).sum(), (m * (x**2 + z**2)).sum(), (m * (x**2 + y**2)).sum()]
    np.testing.assert_allclose(i0, [st["I_x"][0], st["I_y"][0], st["I_z"][0]], rtol=0.02)
    xc = (m * x).sum() / m.sum()
    assert abs(xc - st["x_bar"][0]) > 100  # 345.0 computed vs 205 stated: documented


def test_coriolis_and_centrifugal_follow_node_masses():
    mass = dict(zip(_t("table_a_15_model_data").printed["node"], _t("table_a_15_model_data").printed["mass"]))
    cor = _t("table_a_16_coriolis").printed
    cen = _t("table_a_17_centrifugal").printed
    assert len(cor["dof"]) == len(cen["dof"]) == 114
    np.testing.assert_array_equal(cor["node"], cen["node"])
    for node in np.unique(cor["node"]):
        m = mass[node]
        c = cor["value"][cor["node"] == node]
        k = cen["value"][cen["node"] == node]
        if node == 22:  # inner-boom extremity (presumably Y restrained, README): no Coriolis, K_c on X only
            assert np.all(c == 0) and k[0] == -0.78787 and np.all(k[1:] == 0)
            np.testing.assert_allclose(-k[0], m, rtol=1e-3)  # 0.78787 vs 0.7873 (documented)
            continue
        np.testing.assert_allclose(-c[0], 2 * m, rtol=2e-3, atol=1e-4)
        assert np.all(c[1:] == 0)
        np.testing.assert_allclose(-k[:2], [m, m], rtol=2e-3, atol=1e-4)
        assert np.all(k[2:] == 0)


def test_table_5_22_against_a_13_5_21_and_listings():
    t = _t("table_5_22_spin_frequencies").printed
    plane = _t("table_5_22_spin_frequencies")["plane"]
    a13 = _t("table_a_13_modes").printed["frequency"]
    np.testing.assert_allclose(t["nastran_0rpm"], a13[t["mode"].astype(int) - 1], atol=6e-5)
    # out-of-plane modes do not change with spin (text after Table 5-22, line 4917)
    out = plane == "out-of-plane"
    spin = np.stack([t[k] for k in ("gupta_4rpm", "gupta_8rpm", "gupta_12rpm")], axis=1)
    assert np.all(np.ptp(spin[out], axis=1) <= 1e-4)
    # mode 3 drops by about 15 % at 12 RPM (line 4917)
    i3 = list(t["mode"]).index(3)
    np.testing.assert_allclose(1 - t["gupta_12rpm"][i3] / t["gupta_0rpm"][i3], 0.15, atol=0.01)
    sel = _t("table_5_21_participation").printed
    ok = ~np.isnan(sel["frequency"])
    np.testing.assert_allclose(sel["frequency"][ok], a13[sel["mode"][ok].astype(int) - 1], rtol=1.3e-3, atol=6e-4)
    lst = _t("jpl_listing_headers")
    col = {0: "gupta_0rpm", 4: "gupta_4rpm", 8: "gupta_8rpm", 12: "gupta_12rpm"}
    n_ok = 0
    for k, rpm, w, status in zip(lst["mode"], lst.printed["spin_rate"], lst["eigenvalue"], lst["status"]):
        ref = t[col[int(rpm)]][list(t["mode"]).index(k)]
        if status.startswith("consistent"):
            np.testing.assert_allclose(w / (2 * np.pi), ref, atol=6e-5)
            n_ok += 1
    assert n_ok == 16


def test_a_13_matches_figure_labels_and_is_ordered():
    a13 = _t("table_a_13_modes")
    f = a13.printed["frequency"]
    assert np.all(np.diff(f) > 0)
    lab = _t("figure_labels").printed
    for k, fl in zip(lab["mode"].astype(int), lab["frequency_label"]):
        assert abs(f[k - 1] - fl) <= (0.005 if fl >= 1 else 0.0005) + 1e-9, k
    assert sum(n.startswith("OCR fix") for n in a13["note"]) == 1  # mode 17


def test_string_clusters_artificial_g_case():
    from stariss_jax.verify.registry import run_cases

    rows = run_cases(["string-clusters-artificial-g"])
    assert len(rows) == 3 and all(r.passed for r in rows)
    # the offset is uniform (same physics in all three clusters): spread of the ratios below 1e-4
    ratios = [r.reference / r.ours for r in rows]
    assert np.ptp(ratios) < 1e-4
