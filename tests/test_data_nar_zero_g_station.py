"""Transcription checks of the zero-G NAR station (NASA CR-112145 section 5.2.1, Appendix A.1)."""

import numpy as np

from stariss_jax.data_tables import load_table

G_IN = 386.088  # in/s^2


def _t(name):
    return load_table(f"nar-zero-g-station/{name}")


def _mass_props():
    n = _t("table_5_14_nodes").printed
    m = n["mass"]
    x = np.stack([n["X"], n["Y"], n["Z"]], axis=1)
    c = (m[:, None] * x).sum(0) / m.sum()
    d = x - c
    inertia = [(m * (d[:, 1] ** 2 + d[:, 2] ** 2)).sum(), (m * (d[:, 0] ** 2 + d[:, 2] ** 2)).sum(),
               (m * (d[:, 0] ** 2 + d[:, 1] ** 2)).sum()]
    return m.sum(), c, np.array(inertia), x


def test_total_mass_matches_stated_weights():
    total, _, _, _ = _mass_props()
    comp = _t("table_5_13_mass_properties").printed
    stated = _t("figure_2_4_stated_properties").printed["weight"][0]
    np.testing.assert_allclose((comp["weight_each"] * comp["count"]).sum(), stated)  # 242 500 lb, twice stated
    np.testing.assert_allclose(total * G_IN, stated, rtol=2e-4)
    # the 8 common modules are the 32 off-axis nodes of 16.189 each (25 000 lb / g = 64.75 per module)
    m = _t("table_5_14_nodes").printed["mass"]
    np.testing.assert_allclose(4 * 16.189 * G_IN, 25000.0, rtol=2e-4)
    assert (m == 16.189).sum() == 32


def test_rigid_body_generalized_masses():
    """Modes 1-3 are translations (gen. mass = total mass); 4-6 rotations normalised to unit peak displacement."""
    total, c, inertia, x = _mass_props()
    t = _t("table_5_15_a_1_modes").printed
    gm = t["generalized_mass"]
    np.testing.assert_allclose(gm[:3], total, rtol=1e-6)
    r_max = np.max(np.hypot(x[:, 1], x[:, 2]))  # 492 in
    # about X: point masses give 247.11; NASTRAN adds module torsional inertias (not tabulated): +0.25 %
    assert 1.0 < gm[3] / (inertia[0] / r_max**2) < 1.005
    d_max = x[:, 0].max() - c[0]  # tip of the power boom from the mass centre
    lower = min(inertia[1], inertia[2]) / d_max**2  # 123.8
    assert gm[4] >= lower and gm[4] / lower < 1.01  # A-1 124.4991 adopted
    assert t["generalized_mass_5_15"][4] < lower  # 5-15's 120.0991 is below the point-mass value


def test_adopted_frequencies_ordered_and_match_figure_labels():
    t = _t("table_5_15_a_1_modes").printed
    f = t["frequency"]
    assert np.all(f[:6] == 0.0) and np.all(np.diff(f[6:]) >= 0)
    assert np.any(np.diff(t["frequency_5_15"][6:]) < 0)  # 5-15 as printed is out of order at mode 15
    lab = _t("figure_labels").printed
    for k, fl in zip(lab["table_mode"].astype(int), lab["frequency_label"]):
        assert abs(f[k - 1] - fl) <= 0.0125, k
    assert abs(t["frequency_a_1"][6] - lab["frequency_label"][0]) > 0.3  # A-1's 1.957 Hz is excluded


def test_stated_inertias_are_about_the_origin_but_centroid_disagrees():
    """Figure 2-4 inertias follow from Table 5-14 about the origin (X = 0), not about the centroid (README)."""
    n = _t("table_5_14_nodes").printed
    total, c, inertia_cm, x = _mass_props()
    m = n["mass"]
    inertia_0 = [(m * (x[:, 1] ** 2 + x[:, 2] ** 2)).sum(), (m * (x[:, 0] ** 2 + x[:, 2] ** 2)).sum(),
                 (m * (x[:, 0] ** 2 + x[:, 1] ** 2)).sum()]
    st = _t("figure_2_4_stated_properties").printed
    np.testing.assert_allclose(inertia_0, [st["I_x"][0], st["I_y"][0], st["I_z"][0]], rtol=0.01)
    assert inertia_cm[1] / st["I_y"][0] < 0.55  # about the centroid: 5.08e7, not 10e7
    # the centroid is checked against the report through the A-1 rigid-rotation generalised masses (test above:
    # I / (921 in - x_bar)^2 within 1 % of 124.4991 needs x_bar near the computed one) and disagrees with the
    # stated 273.2 in (Figure 2-4; ERRATA.md)
    assert abs(c[0] - st["x_bar"][0]) > 7.0


def test_centroid_regression_pin():
    """REGRESSION PIN, not a report value: (280.33, 1.39, 0) in is the centroid of our Table 5-14 transcription
    when it was made (README); it guards the CSV against silent edits."""
    _, c, _, _ = _mass_props()
    np.testing.assert_allclose(c, [280.33, 1.39, 0.0], atol=0.01)


def test_power_boom_rigidities_units():
    p = _t("power_boom_rigidities")
    np.testing.assert_allclose(p["EI"][0], 1.44e11 * 4.4482216152605 * 0.0254**2)
    assert p.si_dims["AG"] == "kg*m*s^-2"
