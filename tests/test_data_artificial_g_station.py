"""Transcription checks of the artificial-G station (NASA CR-112145 section 5.2.2, Appendix A.3)."""

import numpy as np

from stariss_jax.data_tables import load_table

G_IN = 386.088


def _t(name):
    return load_table(f"artificial-g-station/{name}")


def test_mass_tables_agree_and_total_matches_figure_2_5():
    nodes = _t("table_a_9_nodes").printed
    model = _t("table_a_10_model_data").printed
    np.testing.assert_array_equal(np.nan_to_num(model["mass"]), nodes["mass"])
    stated = _t("figure_2_5_stated_properties").printed
    np.testing.assert_allclose(nodes["mass"].sum() * G_IN, stated["weight"][0], rtol=1e-4)
    # DOF numbering: 6 per node, consecutive
    np.testing.assert_array_equal(model["dof_first"], 1 + 6 * np.arange(17))
    np.testing.assert_array_equal(model["dof_last"] - model["dof_first"] + 1, model["n_dof"])


def test_inertia_about_x_matches_figure_2_5_but_centroid_does_not():
    n = _t("table_a_9_nodes").printed
    model = _t("table_a_10_model_data").printed
    st = _t("figure_2_5_stated_properties").printed
    m = n["mass"]
    xc = (m * n["X"]).sum() / m.sum()
    i_x = (m * (n["Y"] ** 2 + n["Z"] ** 2)).sum() + np.nansum(model["I_x"])
    np.testing.assert_allclose(i_x, st["I_x"][0], rtol=0.01)
    # the disagreement with the stated centroid (249.5 in, Figure 2-5; ERRATA.md) is not a transcription slip in
    # one table: the node masses the report prints a second time, in the centrifugal matrix A-12 (-m per Omega^2
    # on the X translation DOF), give the same centroid to their 1e-4 agreement with A-9
    cen = _t("table_a_12_centrifugal").printed
    m12 = -cen["translational"][cen["node_dof"] == 1]
    xc12 = (m12 * n["X"]).sum() / m12.sum()
    np.testing.assert_allclose(xc12, xc, rtol=2e-4)
    assert abs(xc - st["x_bar"][0]) > 20 and abs(xc12 - st["x_bar"][0]) > 20


def test_centroid_regression_pin():
    """REGRESSION PIN, not a report value: 271.59 in is the centroid of our Table A-9 transcription when it was
    made (README); it guards the CSV against silent edits. What the report allows us to check is above."""
    n = _t("table_a_9_nodes").printed
    np.testing.assert_allclose((n["mass"] * n["X"]).sum() / n["mass"].sum(), 271.59, atol=0.01)


def test_coriolis_is_twice_and_centrifugal_once_the_node_mass():
    """A-11 = 2 m (per Omega), A-12 = m (per Omega^2) for X,Y; rotational A-11 = node inertia I_x."""
    m = _t("table_a_9_nodes").printed["mass"]
    ix = np.nan_to_num(_t("table_a_10_model_data").printed["I_x"])
    cor = _t("table_a_11_coriolis").printed
    cen = _t("table_a_12_centrifugal").printed
    assert len(cor["dof"]) == len(cen["dof"]) == 102
    nd = cor["node_dof"]
    c_t = -cor["translational"][nd == 1]
    ok = np.arange(17) != 13  # node 14: documented disagreement (25.49926 vs 2 x 12.795)
    np.testing.assert_allclose(c_t[ok], 2 * m[ok], rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(c_t[13] / 2, 12.7496, atol=1e-4)
    np.testing.assert_allclose(-cor["rotational"][nd == 4], ix, rtol=3e-4)
    for k in (2, 3, 5, 6):
        col = cor["translational"] if k <= 3 else cor["rotational"]
        assert np.all(col[nd == k] == 0.0)
    for k in (1, 2):
        np.testing.assert_allclose(-cen["translational"][cen["node_dof"] == k], m, rtol=1e-4, atol=1e-4)
    assert np.all(cen["translational"][cen["node_dof"] == 3] == 0.0)
    assert np.all(cen["rotational"][cen["node_dof"] >= 4] == 0.0)


def test_table_5_17_nastran_column_matches_table_a_8():
    modes = _t("table_a_8_modes").printed
    spin = _t("table_5_17_spin_frequencies").printed
    np.testing.assert_allclose(spin["nastran_0rpm"], modes["frequency"][6:10], atol=6e-5)
    # NASTRAN vs Gupta at zero spin: "excellent" correlation (line 4755)
    np.testing.assert_allclose(spin["gupta_0rpm"], spin["nastran_0rpm"], rtol=2e-3)
    # mode 2 (out of the spin plane) does not change with spin
    row2 = [spin[k][1] for k in ("gupta_0rpm", "gupta_4rpm", "gupta_8rpm", "gupta_12rpm")]
    assert np.ptp(row2) <= 1e-4


def test_table_a_8_elastic_frequencies_match_figure_labels():
    f = _t("table_a_8_modes").printed["frequency"]
    labels = [2.30, 4.20, 8.42, 8.68, 10.5, 12.5]  # Figures A-27..A-32 (lines 5791-5821)
    for k, lab in enumerate(labels):
        step = 0.05 if lab >= 10 else 0.005
        assert abs(f[6 + k] - lab) <= step + 1e-9, (k, f[6 + k])
