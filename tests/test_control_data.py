"""data/control/constants.toml is the one declaration of the control defaults: the Params classes LOAD it
(stariss_jax/control/constants.py). Tested here: the loading (units converted by hand, not by the parser under
test), that every ``param`` entry is the default its class actually uses, the file's provenance, and the errors."""

import sys

import numpy as np
import pytest

from stariss_jax.control import cmg3pm, jets, ocs_bangbang, wobble
from stariss_jax.control import constants as K
from stariss_jax.paths import data_dir
from stariss_jax.sim import actuators

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

DATA = data_dir() / "control" / "constants.toml"
#: the objects whose defaults the sections declare
DEFAULTS = {
    "cmg3pm": cmg3pm.CMG3PMParams(),
    "jets": jets.rcs16_params(),
    "ocs_bangbang": ocs_bangbang.OCSBangBangParams(),
    "wobble": wobble.WobbleParams(),
    "sim_actuators": actuators.default_rcs16(),
}
# unit definitions written out here (exact by definition), independent of stariss_jax.units
FT, IN, LBF = 0.3048, 0.0254, 0.45359237 * 9.80665
SLUG = LBF / FT


def _doc():
    return tomllib.loads(DATA.read_text())


def _entries():
    for sec, table in _doc().items():
        for key, e in table.items():
            if "param" in e:
                yield sec, key, e


def test_loading_converts_units_to_si():
    """A sample of entries, each converted by hand from the unit printed in the file."""
    c = K.load_constants(DATA)
    assert c["ocs_bangbang"]["coulomb"] == pytest.approx(1250.0 * FT * LBF, rel=1e-15)  # ft*lb
    assert c["cmg3pm"]["h"] == pytest.approx(2300.0 * FT * LBF, rel=1e-15)  # ft*lb*s
    assert c["cmg3pm"]["k_m1"] == pytest.approx(200.0 * SLUG * FT**2, rel=1e-15)  # slug*ft^2/s
    assert c["cmg3pm"]["gamma_max"] == pytest.approx(80.0 * np.pi / 180.0, rel=1e-15)  # deg
    np.testing.assert_allclose(c["cmg3pm"]["skew"], np.deg2rad([0.0, 120.0, 240.0]), rtol=1e-15, atol=1e-15)
    np.testing.assert_allclose(c["station"]["inertia_zero_g"], np.array([6e7, 1e8, 1e8]) * LBF * IN, rtol=1e-15)
    assert c["jets"]["thrust"] == pytest.approx(10.0 * LBF, rel=1e-15)
    assert c["jets"]["e_db"] == pytest.approx(0.05 * np.pi / 180.0, rel=1e-15)  # deg/s
    assert c["ocs_bangbang"]["motor_gain"] == pytest.approx(18.9 / 3.3 * LBF / 16 * IN, rel=1e-15)  # oz*in/V
    assert c["requirements"]["cmg_integration_step"] == 0.005


@pytest.mark.parametrize("sec,key,entry", list(_entries()), ids=lambda v: v if isinstance(v, str) else "")
def test_param_entries_are_the_defaults_in_use(sec, key, entry):
    """Each ``param`` entry is the default its class (or module constant) carries: exactly, since it is loaded."""
    loaded = np.asarray(K.load_constants(DATA)[sec][key], float)
    if "." in entry["param"]:
        mod, name = entry["param"].split(".")
        ours = getattr({"cmg3pm": cmg3pm}[mod], name)
    else:
        ours = getattr(DEFAULTS[sec], entry["param"])
    ours = np.asarray(ours, float)
    np.testing.assert_array_equal(ours, np.broadcast_to(loaded, ours.shape), err_msg=f"{sec}.{key}")


def test_loader_reads_the_data_folder_in_use(tmp_path, monkeypatch):
    """The loader reads the file of the data folder in use (``STARISS_DATA``): a copy with a changed value."""
    f = tmp_path / "data" / "control" / "constants.toml"
    f.parent.mkdir(parents=True)
    f.write_text(DATA.read_text().replace("coulomb = { value = 1250.0,", "coulomb = { value = 2500.0,"))
    monkeypatch.setenv("STARISS_DATA", str(tmp_path / "data"))
    assert K.constants_path() == f
    assert K.load_constants()["ocs_bangbang"]["coulomb"] == pytest.approx(2500.0 * FT * LBF, rel=1e-15)


def test_provenance_every_entry_has_a_source_and_report_values_cite_lines():
    doc = _doc()
    for sec, table in doc.items():
        for key, e in table.items():
            assert str(e.get("source", "")).strip(), f"{sec}.{key} has no source"
            src = e["source"].lower()
            assert "line" in src or any(w in src for w in ("assumption", "design", "inferred")), (sec, key, src)
    n_report = sum(1 for t in doc.values() for e in t.values() if "line" in e["source"])
    assert n_report >= 20
    # every section that declares Params defaults is one the package loads
    assert {sec for sec, _, _ in _entries()} <= set(DEFAULTS) | {"requirements"}


def test_malformed_entries_are_errors_naming_the_entry(tmp_path):
    f = tmp_path / "c.toml"
    f.write_text('[jets]\nthrust = { value = 10.0, unit = "furlong", source = "x" }\n')
    with pytest.raises(K.ConstantsError, match="jets.thrust"):
        K.load_constants(f)
    f.write_text('[jets]\nthrust = { value = 10.0, unit = "lb" }\n')
    with pytest.raises(K.ConstantsError, match="jets.thrust.*source"):
        K.load_constants(f)
    f.write_text('[jets]\nthrust = { value = "ten", unit = "lb", source = "x" }\n')
    with pytest.raises(K.ConstantsError, match="jets.thrust"):
        K.load_constants(f)
    with pytest.raises(K.ConstantsError, match="jets.nonexistent"):
        K.value("jets", "nonexistent")
