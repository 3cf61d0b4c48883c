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
