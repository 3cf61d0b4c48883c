"""Transcription checks of the Phase I rollup array tables (NASA CR-112145 section 5.1.1)."""

import numpy as np

from stariss_jax.data_tables import load_table


def test_table_5_5_twelve_modes_and_units():
    t = load_table("phase1-rollup/table_5_5_interaction_modes")
    assert t.n_rows == 12  # line 3922: at most 12 modes in the interaction program
    assert t.units["frequency"] == "Hz"
    np.testing.assert_allclose(t["participation"], t.printed["participation"] / 100.0)
    # the text lists the selection twice (lines 4121 and 4138)
    sel = {(m, s): set() for m in ("out-of-plane", "in-plane") for s in ("symmetric", "antisymmetric")}
    for m, s, k in zip(t["motion"], t["symmetry"], t["mode"]):
        sel[(m, s)].add(int(k))
    assert sel[("out-of-plane", "symmetric")] == {6, 36, 56}
    assert sel[("out-of-plane", "antisymmetric")] == {6, 31, 57, 62}
    assert sel[("in-plane", "symmetric")] == {2}
    assert sel[("in-plane", "antisymmetric")] == {1, 2, 7, 8}
    # participation of the modes of one family cannot exceed 100 %
    for key in sel:
        mask = (t["motion"] == key[0]) & (t["symmetry"] == key[1])
        assert t["participation"][mask].sum() < 1.0


def test_table_5_1_every_node_once_and_total_weight():
    t = load_table("phase1-rollup/table_5_1_nodal_weights")
    np.testing.assert_array_equal(t["node"], np.arange(1, 101))
    total = t.printed["weight"].sum()
    np.testing.assert_allclose(total, 1672.67, atol=1e-6)
    # Figure 2-1 (line 175): array weight 7590 lb for two wings; the model leaves out tunnel equipment (line 3870)
    assert 0.85 * 7590.0 < 4 * total < 7590.0
    # SI: weight in newtons
    np.testing.assert_allclose(t["weight"][0], 26.22 * 4.4482216152605)


def test_table_5_1_tributaries_follow_member_running_weights():
    """Nodal weights follow from running weights: independent data of the same section (lines 3845-3850)."""
    w = load_table("phase1-rollup/table_5_1_nodal_weights").printed["weight"]
    mem = load_table("phase1-rollup/member_properties")
    memb = load_table("phase1-rollup/membrane_properties").printed
    run = dict(zip(mem["member"], mem.printed["running_weight"]))
    half_membrane = w[1] / 2.0  # node 2 is an interior membrane node
    station = w[1] / memb["areal_weight"][0] / 36.0  # 36 in = half a 72 in strip
    np.testing.assert_allclose(w[91], run["boom"] * station, rtol=5e-3)  # node 92, boom interior
    # inner support (nodes 18, 27, ...) and outer support (10, 19, ...) carry (72 + 6)/2 in of support each
    np.testing.assert_allclose((w[17] - half_membrane) / run["inner support"], 39.0, rtol=2e-3)
    np.testing.assert_allclose((w[9] - half_membrane) / run["outer support"], 39.0, rtol=4e-3)
    np.testing.assert_allclose(memb["strip_gap"][0], 2 * 39.0 - 72.0)


def test_tables_5_2_5_3_5_4_consistent_with_5_5():
    sym = load_table("phase1-rollup/table_5_2_out_of_plane_symmetric")
    anti = load_table("phase1-rollup/table_5_3_out_of_plane_antisymmetric")
    inp = load_table("phase1-rollup/table_5_4_in_plane")
    for tab in (sym, anti):
        np.testing.assert_array_equal(tab["mode"], np.arange(1, 42))
        assert np.all(np.diff(tab["frequency"]) >= 0)  # eigenvalue order
    for s in ("symmetric", "antisymmetric"):
        f = inp["frequency"][inp["symmetry"] == s]
        assert np.all(np.diff(f) > 0) and f.max() < 5.0  # computed "up to 5 Hz" (line 4123)
    assert (inp["symmetry"] == "symmetric").sum() == 6 and (inp["symmetry"] == "antisymmetric").sum() == 8
    sel = load_table("phase1-rollup/table_5_5_interaction_modes")
    lookup = {
        ("out-of-plane", "symmetric"): dict(zip(sym["mode"], sym["frequency"])),
        ("out-of-plane", "antisymmetric"): dict(zip(anti["mode"], anti["frequency"])),
    }
    for s in ("symmetric", "antisymmetric"):
        m = inp["symmetry"] == s
        lookup[("in-plane", s)] = dict(zip(inp["mode"][m], inp["frequency"][m]))
    checked = 0
    for m, s, k, f in zip(sel["motion"], sel["symmetry"], sel["mode"], sel["frequency"]):
        if k in lookup[(m, s)]:
            assert lookup[(m, s)][k] == f
            checked += 1
    assert checked == 9  # modes 56, 57, 62 lie beyond the 41 printed modes


def _ross_membrane(tension_per_width, l1, l2):
    """Figure 5-4a membrane element with the errata's factor l2; nodes counter-clockwise (0,0),(l1,0),(l1,l2),(0,l2)."""
    k = np.array([[2, -2, -1, 1], [-2, 2, 1, -1], [-1, 1, 2, -2], [1, -1, -2, 2]], dtype=float)
    return tension_per_width * l2 / (6.0 * l1) * k


def test_one_strip_of_ross_elements_reproduces_table_5_2_strip_modes():
    """A 72 in strip of 8 printed Ross elements with Table 5-1 masses gives the 0.0441 / 0.0763 Hz clusters."""
    import scipy.linalg

    memb = load_table("phase1-rollup/membrane_properties").printed
    w = load_table("phase1-rollup/table_5_1_nodal_weights").printed["weight"]
    tau = memb["tension_per_width"][0] / 12.0  # lb/in
    l1, l2, n_el = 132.0, 72.0, 8
    n_st = n_el + 1
    K = np.zeros((2 * n_st, 2 * n_st))  # dof 2i: edge y=0 at station i, 2i+1: edge y=l2
    for e in range(n_el):
        idx = [2 * e, 2 * (e + 1), 2 * (e + 1) + 1, 2 * e + 1]
        K[np.ix_(idx, idx)] += _ross_membrane(tau, l1, l2)
    free = np.arange(2, 2 * n_st - 2)  # ends on the supports
    m = w[1] / 386.088  # Table 5-1 interior membrane node
    lam = scipy.linalg.eigh(K[np.ix_(free, free)], m * np.eye(len(free)), eigvals_only=True)
    f = np.sort(np.sqrt(lam)) / (2 * np.pi)
    sym = load_table("phase1-rollup/table_5_2_out_of_plane_symmetric")
    torsion1 = np.median(sym["frequency"][sym["description"] == "First torsion modes of membrane strips"])
    bending1 = np.median(sym["frequency"][sym["description"] == "First bending modes of membrane strips"])
    np.testing.assert_allclose(f[0], torsion1, rtol=2e-3)  # the lowest strip mode is torsion
    torsion2 = np.median(sym["frequency"][sym["description"] == "Second torsion modes of membrane strips"])
    np.testing.assert_allclose(f[1:3], [bending1, torsion2], rtol=2e-3)  # order: T1, B1, T2 as in Table 5-2
    bend = [fi for fi in f if abs(fi / bending1 - 1) < 0.01]
    assert len(bend) == 1
    # torsion / bending = 1 / sqrt(3): the cross-edge terms (-1, +1) of Figure 5-4a make torsion the softer one
    np.testing.assert_allclose(f[0] / bend[0], 1 / np.sqrt(3), rtol=1e-3)


def test_rollup_strip_modes_case():
    from stariss_jax.verify.registry import run_cases

    rows = run_cases(["rollup-strip-modes"])
    assert len(rows) == 16 and all(r.passed for r in rows)


def _study():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parent.parent / "studies" / "rebuild_structures.py"
    spec = importlib.util.spec_from_file_location("rebuild_structures", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_rebuilt_phase1_model_reproduces_tables_5_2_5_3_5_5():
    """The inferred topology (README) with half the boom stiffness reproduces the report's out-of-plane modes."""
    mod = _study()
    sel = load_table("phase1-rollup/table_5_5_interaction_modes")
    for symmetric, tab, name, tol in ((True, "table_5_2_out_of_plane_symmetric", "symmetric", 2e-3),
                                      (False, "table_5_3_out_of_plane_antisymmetric", "antisymmetric", 6e-3)):
        f, vec, mass, keys = mod.phase1_out_of_plane(symmetric)
        rep = load_table(f"phase1-rollup/{tab}")["frequency"]
        np.testing.assert_allclose(f[:41], rep, rtol=tol)
        pf = mod.phase1_participation(symmetric, vec, mass, keys)
        np.testing.assert_allclose(pf.sum(), 100.0, rtol=1e-9)  # complete modal set
        m5 = (sel["motion"] == "out-of-plane") & (sel["symmetry"] == name)
        for k, fr, pr in zip(sel["mode"][m5].astype(int), sel["frequency"][m5], sel.printed["participation"][m5]):
            np.testing.assert_allclose(f[k - 1], fr, rtol=tol)
            assert abs(pf[k - 1] - pr) < (0.1 if k < 50 else 1.0), (name, k, pf[k - 1], pr)
    # with the full boom stiffness in the half model the boom modes miss by 15 % (the half is not optional)
    f_full = mod.phase1_out_of_plane(False, boom_factor=1.0)[0]
    assert f_full[5] / 0.0557 > 1.1


def test_rebuilt_phase1_in_plane_model_reproduces_tables_5_4_5_5():
    mod = _study()
    t54 = load_table("phase1-rollup/table_5_4_in_plane")
    sel = load_table("phase1-rollup/table_5_5_interaction_modes")
    for symmetric, name in ((True, "symmetric"), (False, "antisymmetric")):
        f, vec, mass, keys = mod.phase1_in_plane(symmetric)
        m4 = t54["symmetry"] == name
        np.testing.assert_allclose(f[: m4.sum()], t54["frequency"][m4], rtol=1e-2)
        assert f[m4.sum()] > 5.0  # no further mode below 5 Hz (line 4123)
        pf = mod.phase1_in_plane_participation(symmetric, vec, mass, keys)
        m5 = (sel["motion"] == "in-plane") & (sel["symmetry"] == name)
        for k, pr in zip(sel["mode"][m5].astype(int), sel.printed["participation"][m5]):
            assert abs(pf[k - 1] - pr) < 0.1 * pr + 0.1, (name, k, pf[k - 1], pr)
