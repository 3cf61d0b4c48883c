"""Structure TOML loading (units, field-named errors), the modes CLI output schema, the simulation's modal
data (issue 3) and the verification cases of the structural core."""

import json
import types

import numpy as np
import pytest

from stariss_jax.paths import data_dir
from stariss_jax.cli import modes as cli_modes
from stariss_jax.structures import export, modal
from stariss_jax.structures import examples as ex
from stariss_jax.structures import io as sio

EXAMPLE = data_dir() / "structures" / "examples" / "table-6-2-cantilever.toml"

BASE = {
    "nodes": {"xyz": {"value": [[0, 0, 0], [1, 0, 0]], "unit": "m"}},
    "beams": [{"nodes": [[0, 1]], "EA": "1e6 N", "EIy": "10 N*m^2", "EIz": "10 N*m^2", "GJ": "5 N*m^2"}],
    "masses": [{"nodes": [1], "mass": "2 kg"}],
    "boundary": {"fixed": [{"node": 0, "dofs": "all"}]},
}


def _with(**over):
    import copy

    d = copy.deepcopy(BASE)
    for k, v in over.items():
        path = k.split("__")
        t = d
        for p in path[:-1]:
            t = t[int(p)] if p.isdigit() else t[p]
        t[path[-1]] = v
    return d


def test_units_are_converted_once_to_si():
    spec = sio.load_spec(EXAMPLE)
    assert np.isclose(spec["nodes"][4, 0], 40 * 0.0254)
    assert np.isclose(spec["beams"]["EIz"][0], 1e7 * ex.LBF * ex.IN**2)
    assert np.isclose(spec["masses"]["mass"][0], 0.1 * ex.LB_S2_PER_IN)


@pytest.mark.parametrize(
    "over,needle",
    [
        ({"beams__0__EA": 1e6}, "beams[0].EA"),  # bare number: unit required
        ({"beams__0__EIy": "10 N*m"}, "beams[0].EIy"),  # wrong dimension
        ({"beams__0__nodes": [[0, 7]]}, "beams[0].nodes"),  # unknown node id
        ({"masses__0__mass": "2 kg*m"}, "masses[0].mass"),
        ({"beams__0__ref": [1, 0, 0]}, "beams[0].ref"),  # parallel to the axis
    ],
)
def test_errors_name_the_field(over, needle):
    with pytest.raises(sio.StructureFileError, match=needle.replace("[", r"\[").replace("]", r"\]")):
        sio.spec_from_dict(_with(**over))


def test_missing_required_field():
    d = _with()
    del d["beams"][0]["GJ"]
    with pytest.raises(sio.StructureFileError, match=r"beams\[0\]\.GJ"):
        sio.spec_from_dict(d)


def test_modes_cli_writes_schema(tmp_path):
    args = types.SimpleNamespace(structure=str(EXAMPLE), spin_rpm=[0.0, 60.0], out=str(tmp_path))
    assert cli_modes.main(args) == 0
    info = json.loads((tmp_path / "modes.json").read_text())
    assert info["schema"] == export.SCHEMA and info["boundary"] == "cantilever"
    w = np.array(info["omega_rad_s"])
    assert np.max(np.abs(w / np.array(ex.TABLE_6_2["freq_rad_s"]["NASTRAN"]) - 1)) < 2e-6
    assert set(info["participation"]["percent"]) == {"tx", "ty", "tz", "rx", "ry", "rz"}
    assert info["spin"][1]["spin_rpm"] == 60.0
    z = np.load(tmp_path / "modes.npz")
    assert z["shapes"].shape == (5, 6, 3) and z["node_xyz"].shape == (5, 3)
    assert z["appendage_shapes"].shape == (4, 3, 3) and z["spin_shapes"].shape[0] == 2
    np.testing.assert_allclose(z["appendage_masses"], 0.1 * ex.LB_S2_PER_IN)
    assert (tmp_path / "mode_1.png").is_file()


def test_appendage_modal_data_for_the_simulation():
    """Lumped point masses without rotary inertia: nothing is dropped, point-mass generalized masses are 1
    and the point-mass effective mass in z reproduces participation()'s (Table 6-2 model)."""
    s = ex.table_6_2_cantilever()
    res = modal.modal_analysis(s)
    app = export.appendage_modal_data(s, res, damping=0.005)
    assert app.shapes.shape == (4, 3, 4) and app.node_ids == (1, 2, 3, 4)
    np.testing.assert_allclose(np.asarray(app.generalized_mass), 1.0, rtol=1e-12)
    Lz = np.einsum("k,kn->n", np.asarray(app.masses), np.asarray(app.shapes[:, 2, :]))
    p = modal.participation(s, res)
    np.testing.assert_allclose(Lz**2, np.asarray(p["effective_mass"])[:, 2], rtol=1e-10)
    np.testing.assert_allclose(np.asarray(app.omega), np.asarray(res.omega))
