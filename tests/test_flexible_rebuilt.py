"""Rebuilt full-wing modal data of the Phase I rollup array (``data/arrays/phase1-rebuilt``) and the case using it.

The NPZ is built by ``studies/build_phase1_rebuilt_modes.py`` from the half-wing structure models of
``data/structures/phase1-rollup/`` (mirrored across the boom centreline). Line numbers refer to
``../shared/seed/NASA-CR-112145.txt``.
"""

from __future__ import annotations

import csv

import numpy as np
import pytest

from stariss_jax.paths import data_dir
from stariss_jax.sim.case import load_case
from stariss_jax.sim.simulate import simulate
from tests.phase1_helpers import case

LBM = 0.45359237
G_IN = 386.088  # in/s^2, the conversion of Table 5-1's weights used by the structure files
KG_PER_SLINCH = 175.12683524647636  # kg per lb-s^2/in


@pytest.fixture(scope="module")
def rebuilt():
    return dict(np.load(data_dir() / "arrays/phase1-rebuilt/modes.npz"))


def _table():
    path = data_dir() / "structures/phase1-rollup/table_5_5_interaction_modes.csv"
    return list(csv.reader(line for line in open(path) if not line.startswith("#")))[1:]


def _participation(m, r, S, i, motion, sym):
    """Percent participation of mode i, the report's definitions (5.1.1.3, lines 3922-3928, and line 4138), in the
    driver frame of the NPZ (boom along Z_A, supports along X_A, normal Y_A)."""
    mu = np.einsum("k,ka,ka->", m, S[:, :, i], S[:, :, i])
    if motion == "out-of-plane" and sym == "symmetric":  # (sum m phi)^2 / (R_n M): base translation along Y_A
        p = np.sum(m * S[:, 1, i]) ** 2 / (mu * m.sum())
    elif motion == "out-of-plane":  # (sum m phi r)^2 / (R_n I_x1): base rotation about the boom Z_A (u_y = x)
        p = np.sum(m * S[:, 1, i] * r[:, 0]) ** 2 / (mu * np.sum(m * r[:, 0] ** 2))
    elif sym == "symmetric":  # in plane, axial load: translation along the boom Z_A
        p = np.sum(m * S[:, 2, i]) ** 2 / (mu * m.sum())
    else:  # in plane, shear: translation along the supports X_A
        p = np.sum(m * S[:, 0, i]) ** 2 / (mu * m.sum())
    return 100.0 * p


def test_rebuilt_modes_against_table_5_5(rebuilt):
    """Frequencies within 1 % and participations within 1 point of Table 5-5, recomputed from the NPZ.

    Not exact (unlike the stand-in, whose shapes were constructed to match): these are the rebuilt structure
    models' own modes, whose deviations from the report are those of data/structures/phase1-rollup/comparison.md
    (largest: in-plane symmetric mode 2 +0.90 % in frequency, out-of-plane antisymmetric modes 57/62 -0.74/+0.87
    points: two close modes that share their participation differently). Mirroring to the full wing changes
    neither (numerator and denominator both double), which this test confirms."""
    m, r, S = rebuilt["point_mass"], rebuilt["point_position"], rebuilt["shapes"]
    rows = {f"{a} {b} mode {c}": (2 * np.pi * float(f), float(p)) for a, b, c, f, p in _table()}
    labels = [str(x) for x in rebuilt["labels"]]
    assert sorted(labels) == sorted(rows)
    assert np.all(np.diff(rebuilt["frequency"]) > 0)
    for i, lab in enumerate(labels):
        w, pct = rows[lab]
        motion, sym = lab.split()[:2]
        assert rebuilt["frequency"][i] == pytest.approx(w, rel=1e-2), lab
        p_shapes = _participation(m, r, S, i, motion, sym)
        assert p_shapes == pytest.approx(pct, abs=1.0), lab
        # the stored column is metadata copied from Table 5-5 by the builder: not compared with its own source,
        # but with what the stored shapes give (the file's columns must describe the same modes)
        assert rebuilt["participation_percent"][i] == pytest.approx(p_shapes, abs=1.0), lab


def test_rebuilt_modes_are_mass_orthonormal_and_in_the_driver_frame(rebuilt):
    """Unit generalised mass on the full-wing points, mutually orthogonal; root at the origin, flat in the
    X_A-Z_A plane, outward along +Z_A, mirror-symmetric about X_A = 0; no motion at the root node."""
    m, r, S = rebuilt["point_mass"], rebuilt["point_position"], rebuilt["shapes"]
    M = np.einsum("k,kai,kaj->ij", m, S, S)
    np.testing.assert_allclose(M, np.eye(12), atol=1e-10)
    assert np.all(r[:, 1] == 0) and r[:, 2].min() == 0 and r[:, 2].max() == pytest.approx(1104 * 0.0254)
    root = np.nonzero(np.all(r == 0, axis=1))[0]
    assert len(root) == 1 and np.all(S[root] == 0)
    np.testing.assert_allclose(np.sum(m * r[:, 0]), 0.0, atol=1e-9)  # symmetric about the boom
    assert len({tuple(x) for x in np.round(r, 9)}) == len(m)  # no point counted twice
    np.testing.assert_allclose(rebuilt["mass_fraction_retained"], 1.0, rtol=1e-12)  # no rotary inertia in the models


def test_rebuilt_total_mass_is_table_5_1(rebuilt):
    """Full wing = 2 x the half wing's 1672.67 lb = 3345.34 lb (Table 5-1, lines 3872-3884). Tolerance 1e-5
    relative: the printed total is rounded to 0.01 lb and the structure files convert weight with
    g = 386.088 in/s^2 (the exact 386.0886 would give 1.6e-6 relative more lbm)."""
    m = rebuilt["point_mass"]
    path = data_dir() / "structures/phase1-rollup/table_5_1_nodal_weights.csv"
    rows = list(csv.reader(line for line in open(path) if not line.startswith("#")))[1:]
    w = np.array([float(r[1]) for r in rows])
    assert 2 * w.sum() == pytest.approx(3345.34, abs=0.01)
    kg_per_lb_weight = KG_PER_SLINCH / G_IN  # mass of 1 lb of Table 5-1 weight
    assert m.sum() / LBM == pytest.approx(3345.34, rel=1e-5)
    assert m.sum() / kg_per_lb_weight == pytest.approx(2 * w.sum(), rel=1e-9)


def test_rebuilt_case_loads_the_rebuilt_data(rebuilt):
    c = load_case("phase1-baseline")  # both arrays get the same data (axis 0: the array)
    np.testing.assert_array_equal(np.asarray(c.params.arrays.point_mass)[0], np.asarray(c.params.arrays.point_mass)[1])
    np.testing.assert_allclose(np.asarray(c.params.arrays.point_mass)[1], rebuilt["point_mass"], rtol=1e-15)
    np.testing.assert_allclose(np.asarray(c.params.arrays.frequency)[1], rebuilt["frequency"], rtol=1e-15)


def test_rebuilt_case_closed_loop_meets_the_pointing_requirement():
    """30 s of the controlled baseline (simplified CMG, continuous OCS) with the rebuilt arrays: the run finishes
    and the pointing error after acquisition (t >= 20 s, [A11]) stays below the 0.25 deg requirement (3.1, line
    252). The case's own Brouwer orbit (was the circular one; the orbit model moves the measured peak from
    9.148e-4 to 9.144e-4 deg, against the 0.25 deg limit), so that the run is the quickstart notebook's first one
    and its compiled program comes from the suite's persistent cache (issue 10, CI time; the notebook runs
    early in the suite)."""
    p, config = case("phase1-baseline", t_end=30.0, orbit_model="brouwer")
    sol = simulate(p, config)
    assert bool(sol.ok)
    pe = float(sol.summary["max_pointing_error_after_acquisition_deg"])
    print(f"max pointing error after acquisition: {pe:.4g} deg")
    assert np.isfinite(pe) and pe < 0.25
