"""data/control/constants.toml (report values with provenance) agrees with the Params defaults."""

import sys

import numpy as np
import pytest

from stariss_jax import paths  # noqa: F401
from stariss_jax.control import cmg3pm, jets, ocs_bangbang, wobble
from stariss_jax.units import parse_unit

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from pathlib import Path

DATA = Path(__file__).resolve().parents[1] / "data" / "control" / "constants.toml"
DEFAULTS = {
    "cmg3pm": cmg3pm.CMG3PMParams(),
    "jets": jets.rcs16_params(),
    "ocs_bangbang": ocs_bangbang.OCSBangBangParams(),
    "wobble": wobble.WobbleParams(),
}


def _entries():
    doc = tomllib.loads(DATA.read_text())
    for sec, table in doc.items():
        for key, e in table.items():
            if "param" in e:
                yield sec, key, e


@pytest.mark.parametrize("sec,key,entry", list(_entries()), ids=lambda v: v if isinstance(v, str) else "")
def test_default_matches_data(sec, key, entry):
    factor = parse_unit(entry["unit"])[0] if entry["unit"] != "1" else 1.0
    si = np.asarray(entry["value"], float) * factor
    if "." in entry["param"]:
        mod, name = entry["param"].split(".")
        ours = getattr({"cmg3pm": cmg3pm}[mod], name)
    else:
        ours = getattr(DEFAULTS[sec], entry["param"])
    assert np.allclose(np.asarray(ours, float), si, rtol=1e-3, atol=1e-12), (sec, key, ours, si)
    assert entry["source"]


def test_report_values_are_cited_by_line():
    doc = tomllib.loads(DATA.read_text())
    n_report = sum(1 for t in doc.values() for e in t.values() if "line" in e["source"])
    assert n_report >= 20
