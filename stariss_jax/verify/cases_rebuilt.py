"""Verification cases of the report's structures rebuilt as structure files (issue 4):
``stariss-jax verify rebuild-phase1 rebuild-lmsc-zero-g rebuild-artificial-g-array``.

The files ``data/structures/<folder>/*.toml`` are written by ``studies/build_structure_models.py`` from the
transcribed tables and solved here with the JAX FE API. Rows compare with the report's tables (NASA CR-112145;
line numbers in the data READMEs), with closed forms (beaded strings) and with the independent NumPy rebuild
of ``studies/rebuild_structures.py`` where one exists. Each row says whether the number is *calibrated* (a
parameter of the model was fitted to it) or a *prediction*; prediction tolerances are the accuracy the model
reaches, documented in the folder's ``comparison.md`` (they guard against regressions, they do not claim
agreement beyond it).
"""

from __future__ import annotations

from functools import lru_cache

import equinox as eqx
import numpy as np

from stariss_jax.verify.registry import Row, register

G_IN = 386.088  # in/s^2


def _data():
    from stariss_jax.data_tables import data_dir

    return data_dir() / "structures"


@lru_cache(maxsize=None)
def fe_frequencies(folder: str, case: str):
    """``(f [Hz], percent (N, 6))`` of ``data/structures/<folder>/<case>.toml`` (cached per process)."""
    from stariss_jax.structures import io, modal

    s, spec = io.load_structure(_data() / folder / f"{case}.toml")
    res = eqx.filter_jit(modal.modal_analysis)(s)
    pt = spec["modes"]["participation_point"]
    part = modal.participation(s, res, np.zeros(3) if pt is None else pt)
    return np.asarray(res.omega) / (2 * np.pi), np.asarray(part["percent"])


def _clusters_rows(cid, label, f, f_closed, per, tol, window=1e-3):
    """The worst of the modes within ``window`` of each closed-form string frequency, against it, and their count
    (``per`` expected: strips that do not couple with the boom)."""
    rows = []
    for k, fc in enumerate(f_closed):
        near = f[np.abs(f / fc - 1) < window]
        rows.append(Row(cid, f"{label}: number of modes in string cluster {k + 1}", len(near), per, 0.0))
        rows.append(Row(cid, f"{label}: string cluster {k + 1} vs closed form {fc:.5f} Hz, worst mode [Hz]", near[np.argmax(np.abs(near - fc))] if len(near) else np.nan,
                        fc, tol))
    return rows


@register("rebuild-phase1", "Phase I rollup array structure files (out of plane, in plane) vs Tables 5-2..5-5",
          expected_s=36)
def case_rebuild_phase1(reduced: bool = False) -> list[Row]:
    """The same in both sizes: the structure file fixes the model's size (the report's model)."""
    from stariss_jax.data_tables import load_table

    cid = "rebuild-phase1"
    rows = []
    sel = load_table("phase1-rollup/table_5_5_interaction_modes")
    for name, tab, col in (("symmetric", "table_5_2_out_of_plane_symmetric", 2),
                           ("antisymmetric", "table_5_3_out_of_plane_antisymmetric", 3)):
        f, pct = fe_frequencies("phase1-rollup", f"out_of_plane_{name}")
        t = load_table(f"phase1-rollup/{tab}")
        rep = np.asarray(t["frequency"])
        # all 41 printed modes (3-4 digits); the report's own boom model differs slightly: 0.6 %
        err = np.abs(f[: len(rep)] / rep - 1)
        rows.append(Row(cid, f"{name}: max rel diff over Table {tab[6:9].replace('_', '-')}'s 41 modes",
                        float(err.max()), 0.0, 6e-3, scale=1.0))
        m5 = (sel["motion"] == "out-of-plane") & (sel["symmetry"] == name)
        for k, fr, pr in zip(sel["mode"][m5].astype(int), sel["frequency"][m5], sel.printed["participation"][m5]):
            rows.append(Row(cid, f"{name} mode {k} frequency vs Table 5-5 [Hz]", f[k - 1], fr, 6e-3))
            # participations: 1 point (modes 57/62 antisymmetric share theirs differently, README)
            rows.append(Row(cid, f"{name} mode {k} participation vs Table 5-5 [%]", pct[k - 1, col], pr, 1.0,
                            rel_err=abs(pct[k - 1, col] - pr)))
    # in plane (plane-stress CST strips, no fitted parameter): Table 5-4, 14 modes below 5 Hz
    t54 = load_table("phase1-rollup/table_5_4_in_plane")
    for name, col in (("symmetric", 0), ("antisymmetric", 1)):
        f, pct = fe_frequencies("phase1-rollup", f"in_plane_{name}")
        m4 = t54["symmetry"] == name
        rep = np.asarray(t54["frequency"][m4])
        rows.append(Row(cid, f"in-plane {name}: number of modes below 5 Hz vs Table 5-4", int(np.sum(f < 5.0)),
                        len(rep), 0.0))
        # worst: symmetric mode 2 (+0.90 %), antisymmetric mode 2 (+0.76 %), comparison.md: 1 %
        err = np.abs(f[: len(rep)] / rep - 1)
        rows.append(Row(cid, f"in-plane {name}: max rel diff over Table 5-4's {len(rep)} modes", float(err.max()),
                        0.0, 1e-2, scale=1.0))
        m5 = (sel["motion"] == "in-plane") & (sel["symmetry"] == name)
        for k, fr, pr in zip(sel["mode"][m5].astype(int), sel["frequency"][m5], sel.printed["participation"][m5]):
            rows.append(Row(cid, f"in-plane {name} mode {k} frequency vs Table 5-5 [Hz]", f[k - 1], fr, 1e-2))
            # participations within 1 point (worst: symmetric mode 2, 56.3 vs 57 %)
            rows.append(Row(cid, f"in-plane {name} mode {k} participation vs Table 5-5 [%]", pct[k - 1, col], pr, 1.0,
                            rel_err=abs(pct[k - 1, col] - pr)))
    return rows


@register("rebuild-lmsc-zero-g", "zero-G LMSC array structure files vs Tables A-3..A-6, 5-20 (clusters, boom modes)",
          expected_s=30)
def case_rebuild_lmsc(reduced: bool = False) -> list[Row]:
    """The same in both sizes: the structure file fixes the model's size (the report's model)."""
    from stariss_jax.data_tables import load_table
    from stariss_jax.verify.cases_data import string_frequencies

    cid = "rebuild-lmsc-zero-g"
    rows = []
    m = 32.3 / G_IN
    f_in = string_frequencies(22.2, m, 168.0, 5)
    for case, per in (("in_plane_antisymmetric", 4), ("in_plane_symmetric", 5)):
        f, _ = fe_frequencies("lmsc-zero-g-array", case)
        # strings on supports that hardly move in these modes: closed form to 1e-5 (A-3/A-4 agree to 1.5e-4)
        rows += _clusters_rows(cid, case, f, f_in, per, 2e-5)
    a3 = load_table("lmsc-zero-g-array/table_a_3_in_plane_antisymmetric").printed["frequency"]
    a5 = load_table("lmsc-zero-g-array/table_a_5_out_of_plane_symmetric").printed["frequency"]
    a6 = load_table("lmsc-zero-g-array/table_a_6_out_of_plane_antisymmetric").printed["frequency"]
    f, _ = fe_frequencies("lmsc-zero-g-array", "out_of_plane_antisymmetric")
    rows.append(Row(cid, "out-of-plane antisym. mode 1 vs A-6 (CALIBRATED: boom GJ) [Hz]", f[0], a6[0], 1e-3))
    rows.append(Row(cid, "out-of-plane antisym. mode 6 vs A-6 (prediction, 4.4 % high) [Hz]", f[5], a6[5], 0.06))
    f, _ = fe_frequencies("lmsc-zero-g-array", "out_of_plane_symmetric")
    # four lower out-of-plane clusters (strings + 3.33 lb/in end spring), A-5 5-digit values: 0.2 %
    for k0 in (1, 6, 11, 16):
        rows.append(Row(cid, f"out-of-plane sym. cluster mode {k0 + 2} vs A-5 [Hz]", f[k0 + 1], a5[k0 + 1], 2e-3))
    for k in (1, 6, 11, 16, 21):
        # boom-coupled modes, predictions: mode 1 is 8.7 % low with the half-model boom (comparison.md)
        rows.append(Row(cid, f"out-of-plane sym. mode {k} vs A-5 (prediction) [Hz]", f[k - 1], a5[k - 1], 0.1))
    f, _ = fe_frequencies("lmsc-zero-g-array", "in_plane_antisymmetric")
    for k in (1, 6, 11, 16, 21, 26):
        # predictions; A-3 modes 6 and 11 disagree with Table 5-20 by 11 % / 1 % (README): 8 %
        rows.append(Row(cid, f"in-plane antisym. mode {k} vs A-3 (prediction) [Hz]", f[k - 1], a3[k - 1], 0.08))
    return rows


@register("rebuild-artificial-g-array", "artificial-G array structure file vs Table A-13 clusters, Table 5-22 spin law",
          expected_s=25)
def case_rebuild_artificial_g_array(reduced: bool = False) -> list[Row]:
    """The same in both sizes: the structure file fixes the model's size (the report's model)."""
    from stariss_jax.data_tables import load_table
    from stariss_jax.structures import gyroscopic, io
    from stariss_jax.verify.cases_data import string_frequencies

    cid = "rebuild-artificial-g-array"
    f, pct = fe_frequencies("artificial-g-array", "model")
    fc = string_frequencies(340.0, 0.1252, 252.0, 3)
    # closed form of our own strings; the 340 lb strings move the flexible supports a little: 3e-4
    rows = _clusters_rows(cid, "model", f, fc, 5, 3e-4)
    a13 = load_table("artificial-g-array/table_a_13_modes").printed["frequency"]
    for k, i in ((1, 4), (2, 12), (3, 21)):
        # the report's clusters sit uniformly 0.46 % below the closed form (effective tension 336.9 lb): 0.6 %
        rows.append(Row(cid, f"string cluster {k} vs A-13 mode {i + 1} [Hz]", fc[k - 1], a13[i], 6e-3))
    rows.append(Row(cid, "out-of-plane symmetric mode: shear participation vs Table 5-21 mode 2 (41.9 %) [%]",
                    pct[0, 2], 41.9, 1.0, rel_err=abs(pct[0, 2] - 41.9)))
    rows.append(Row(cid, "first out-of-plane mode vs A-13 mode 1 (prediction, 9 % low) [Hz]", f[0], a13[0], 0.12))
    # spin: out-of-plane modes unchanged, the lowest in-plane mode follows f^2 = f0^2 - f_spin^2 (Table 5-22 law)
    s, spec = io.load_structure(_data() / "artificial-g-array" / "model.toml")
    rpm = np.array([0.0, 12.0])
    w = np.asarray(gyroscopic.spin_sweep(s, gyroscopic.rpm_to_rad_s(rpm), n_modes=4, axis=(0.0, 0.0, 1.0),
                                         prestress=False, rotational_centrifugal=False)) / (2 * np.pi)
    rows.append(Row(cid, "out-of-plane modes 1, 2: max rel change 0 -> 12 rpm (Table 5-22: 6e-4)",
                    float(np.max(np.abs(w[1, :2] / w[0, :2] - 1))), 0.0, 1e-3, scale=1.0))
    f3 = w[0, 2]
    rows.append(Row(cid, "in-plane mode 3 at 12 rpm vs sqrt(f0^2 - (12/60)^2) [Hz] (Table 5-22 law, 0.25 %)",
                    w[1, 2], np.sqrt(f3**2 - 0.2**2), 1e-2))
    return rows


def _free_spin_elastic(folder: str, rpm, n: int, f_min: float = 0.5) -> np.ndarray:
    """Elastic frequencies [Hz] (len(rpm), n) of a free-free structure file spinning about Z."""
    from stariss_jax.structures import gyroscopic, io

    s, _ = io.load_structure(_data() / folder / "model.toml")
    return gyroscopic.free_spin_frequencies(s, rpm, n, f_min)


@register("rebuild-nar-zero-g-station", "zero-G NAR station structure file vs Tables 5-15/A-1 (free-free)",
          expected_s=10)
def case_rebuild_nar_station(reduced: bool = False) -> list[Row]:
    """The same in both sizes: the structure file fixes the model's size (the report's model)."""
    from stariss_jax.data_tables import load_table

    cid = "rebuild-nar-zero-g-station"
    t = load_table("nar-zero-g-station/table_5_15_a_1_modes").printed
    fr, gr = t["frequency"], t["generalized_mass"]
    f, _ = fe_frequencies("nar-zero-g-station", "model")
    m = load_table("nar-zero-g-station/table_5_14_nodes").printed["mass"]
    rows = [Row(cid, "rigid-body gen. mass (translation) = Table 5-14 total vs Table A-1 modes 1-3 [lb-s^2/in]",
                float(np.sum(m)), gr[0], 1e-5),
            Row(cid, "number of rigid-body modes (< 1e-3 Hz)", int(np.sum(f < 1e-3)), 6, 0.0),
            # Table 5-15 (1.557577, Figure A-2 label 1.57 Hz) trusted over A-1 (1.957377): README
            Row(cid, "mode 7 vs Table 5-15 (CALIBRATED: core torsion factor) [Hz]", f[6], fr[6], 1e-4)]
    for k in (8, 9):
        # CALIBRATED on the mean of the pair; each member within the pair's own 0.06 % split
        rows.append(Row(cid, f"mode {k} vs Table A-1 (CALIBRATED: module EI, pair mean) [Hz]", f[k - 1], fr[k - 1],
                        1e-3))
    for k in (10, 11, 12, 13):
        # predictions of the thin-shell model, 5-14 % low (comparison.md): 16 %
        rows.append(Row(cid, f"mode {k} vs Table A-1 (prediction, 5-14 % low) [Hz]", f[k - 1], fr[k - 1], 0.16))
    return rows


@register("rebuild-artificial-g-station", "artificial-G station structure file vs Table A-8, Table 5-17 spin trend",
          expected_s=12)
def case_rebuild_artificial_g_station(reduced: bool = False) -> list[Row]:
    """The same in both sizes: the structure file fixes the model's size (the report's model)."""
    from stariss_jax.data_tables import load_table

    cid = "rebuild-artificial-g-station"
    fr = load_table("artificial-g-station/table_a_8_modes").printed["frequency"]
    f, _ = fe_frequencies("artificial-g-station", "model")
    rows = [Row(cid, "A-8 mode 7 (CALIBRATED: boom EI) [Hz]", f[6], fr[6], 1e-4),
            # NAR module/core beams reused unchanged: the out-of-plane elastic mode 2 is a prediction (0.4 % low)
            Row(cid, "A-8 mode 8 (prediction, NAR calibration transferred) [Hz]", f[7], fr[7], 1e-2)]
    for k in (12, 13):
        rows.append(Row(cid, f"A-8 mode {k} (prediction, 7-9 % low) [Hz]", f[k - 1], fr[k - 1], 0.1))
    w = _free_spin_elastic("artificial-g-station", [0.0, 4.0, 12.0], 2)
    # Table 5-17: elastic mode 2 (out of the spin plane) constant to 1e-4 Hz
    rows.append(Row(cid, "elastic mode 2: rel change 0 -> 12 rpm (Table 5-17: < 1e-4)",
                    float(abs(w[2, 1] / w[0, 1] - 1)), 0.0, 1e-4, scale=1.0))
    # elastic mode 1 (in the spin plane) falls: 12/0 rpm ratio vs Gupta 2.2851 (12 rpm listing header, line 6769)
    # / 2.2948 (0 rpm, Table 5-17); ours -0.44 % vs -0.42 %: 1e-3
    rows.append(Row(cid, "elastic mode 1: 12/0 rpm frequency ratio vs Gupta 2.2851/2.2948", w[2, 0] / w[0, 0],
                    2.2851 / 2.2948, 1e-3))
    rows.append(Row(cid, "elastic mode 1: 4/0 rpm frequency ratio vs Table 5-17 2.2929/2.2948", w[1, 0] / w[0, 0],
                    2.2929 / 2.2948, 1e-3))
    return rows


def _foldout_reference(case: str) -> np.ndarray:
    from stariss_jax.data_tables import load_table

    if case == "out_of_plane_symmetric":
        return np.asarray(load_table("boeing-foldout/table_5_8_out_of_plane_symmetric")["frequency"])
    if case == "out_of_plane_antisymmetric":
        return np.asarray(load_table("boeing-foldout/table_5_9_out_of_plane_antisymmetric")["frequency"])
    t = load_table("boeing-foldout/table_5_10_in_plane")
    return np.asarray(t["frequency"][t["symmetry"] == case.split("_")[-1]])


@register("rebuild-boeing-foldout", "Boeing foldout panel array structure files vs Tables 5-8..5-11 (layout reconstructed)",
          expected_s=32)
def case_rebuild_boeing_foldout(reduced: bool = False) -> list[Row]:
    """The same in both sizes: the structure file fixes the model's size (the report's model)."""
    from stariss_jax.data_tables import load_table

    cid = "rebuild-boeing-foldout"
    rows = []
    t511 = load_table("boeing-foldout/table_5_11_participation")
    # (case, participation column, Table 5-11 motion/symmetry, tolerance on modes 2.. of the first few)
    cases = (("out_of_plane_symmetric", 2, ("out-of-plane", "symmetric"), 0.05),
             ("out_of_plane_antisymmetric", 3, ("out-of-plane", "antisymmetric"), 0.04),
             ("in_plane_symmetric", 0, ("in-plane", "symmetric"), 0.05),
             ("in_plane_antisymmetric", 1, ("in-plane", "antisymmetric"), 0.04))
    for case, col, (motion, sym), tol in cases:
        f, pct = fe_frequencies("boeing-foldout", case)
        fr = _foldout_reference(case)
        name = case.replace("_", " ")
        # section 5.1.2.2 (line 4329) counts the modes below 25 Hz: 48 / 42 / 1 / 5; our model has as many
        rows.append(Row(cid, f"{name}: number of modes below 25 Hz", int(np.sum(f < 25.0)), len(fr), 0.0))
        for k in range(min(len(fr), 5 if "in_plane" in case else 4)):
            if k == 0 and "out_of_plane" in case:
                what = "length" if case.endswith("_symmetric") else "width"
                rows.append(Row(cid, f"{name} mode 1 (CALIBRATED: wing {what}) [Hz]", f[0], fr[0], 1e-3))
            else:
                # predictions: out-of-plane modes 2-4 are 0.7-4.0 % low, in-plane 0.8-4.2 % off (comparison.md)
                rows.append(Row(cid, f"{name} mode {k + 1} (prediction) [Hz]", f[k], fr[k], tol))
        if "out_of_plane" in case:
            # all 48 / 42 printed modes: median 4.7-4.8 %, worst 8.0 % low (comparison.md)
            err = np.abs(f[: len(fr)] / fr - 1)
            rows.append(Row(cid, f"{name}: median rel diff over all {len(fr)} printed modes", float(np.median(err)),
                            0.0, 0.06, scale=1.0))
            rows.append(Row(cid, f"{name}: max rel diff over all {len(fr)} printed modes", float(err.max()),
                            0.0, 0.09, scale=1.0))
        m = (t511["motion"] == motion) & (t511["symmetry"] == sym)
        for k, p in zip(t511["mode"][m].astype(int), t511.printed["participation"][m]):
            # Table 5-11: ours within 3 points (worst: in-plane antisymmetric mode 1, 61.6 vs 64.5 %)
            rows.append(Row(cid, f"{name} mode {k} participation vs Table 5-11 [%]", pct[k - 1, col], p, 3.0,
                            rel_err=abs(pct[k - 1, col] - p)))
    return rows
