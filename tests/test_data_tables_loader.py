"""Tests of the CSV loader stariss_jax.data_tables (format, units, errors) and of every stored table."""

import numpy as np
import pytest

from stariss_jax.data_tables import list_tables, load_table, read_csv
from stariss_jax.units import UnitError


def test_every_table_loads_with_units_and_provenance():
    names = list_tables()
    assert len(names) >= 47
    for name in names:
        t = load_table(name)
        assert t.n_rows > 0, name
        assert any("NASA CR-112145" in c for c in t.comments), f"{name}: no source line"
        for col, unit in t.units.items():
            assert unit, f"{name}:{col} has no unit"
            if unit != "text":
                np.testing.assert_allclose(t[col], t.printed[col] * t.factor[col], equal_nan=True)


def test_every_folder_has_a_readme_naming_each_file():
    from stariss_jax.data_tables import structures_dir

    for folder in sorted(p for p in structures_dir().iterdir() if p.is_dir()):
        readme = (folder / "README.md").read_text()
        for csv in folder.glob("*.csv"):
            assert csv.name in readme, f"{folder.name}/README.md does not describe {csv.name}"


def test_si_conversion_of_report_units():
    t = load_table("lmsc-zero-g-array/table_a_3_in_plane_antisymmetric")
    np.testing.assert_allclose(t["generalized_mass"][0], 1.350713 * 4.4482216152605 / 0.0254)  # lb-s^2/in -> kg
    assert t.si_dims["generalized_mass"] == "kg"
    m = load_table("phase1-rollup/member_properties")
    assert m.si_dims["EI_x2"] == "kg*m^3*s^-2"


def test_read_csv_rejects_bad_files(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("# x\nmode,frequency [Hz]\n1,2\n")
    with pytest.raises(UnitError):
        read_csv(p)
    p.write_text("a [furlong]\n1\n")
    with pytest.raises(UnitError):
        read_csv(p)
    p.write_text("a [in],b [in]\n1\n")
    with pytest.raises(ValueError):
        read_csv(p)
    p.write_text("a [in]\nx\n")
    with pytest.raises(ValueError):
        read_csv(p)
    with pytest.raises(KeyError):
        load_table("no-such/table")
