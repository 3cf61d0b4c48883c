"""docs/parameters.md covers every formulation's declared parameters (Phase II and III included).

The generator (stariss_jax.sim.param_docs) walks the params classes' type hints; this test takes the paths from
the other route, the schema the command line uses (``Formulation.param_schema`` of a params instance: what
``stariss-jax params``, ``--set`` and the sweep/sensitivity path checks read), and from the output of ``stariss-jax
params``, and checks each path has a row with its declared SI unit. Cheap: a Phase III tree of placeholder leaves
(the schema reads declarations, not values) and the phase2-free and phase3-rigid loads (no FE analysis).
"""

from __future__ import annotations

import jax.numpy as jnp

from stariss_jax.cli import main
from stariss_jax.control.wobble import WobbleParams
from stariss_jax.multibody import modal_station as ms
from stariss_jax.multibody.fixed import no_fixed_appendages
from stariss_jax.sim import formulations as F
from stariss_jax.sim import phase3
from stariss_jax.sim.param_docs import default_path, parameters_markdown


def _rows() -> dict[str, str]:
    text = default_path().read_text()
    assert text == parameters_markdown(), "docs/parameters.md is stale: run python -m stariss_jax.sim.param_docs"
    return {line.split("`")[1]: line for line in text.splitlines() if line.startswith("| `")}


def _full_phase3_params() -> phase3.Phase3Params:
    """Every group and leaf of Phase3Params present (placeholder values)."""
    z = jnp.zeros
    st = ms.StationModesParams(node_position=z((2, 3)), node_mass=z(2), node_inertia=z((2, 3, 3)),
                               shapes=z((2, 6, 1)), frequency=z(1), damping=z(1), stiffness_scale=z(()))
    ff = ms.FixedFlexParams(root=z((1, 3)), point_position=z((1, 2, 3)), point_mass=z((1, 2)),
                            shapes=z((1, 2, 3, 1)), frequency=z((1, 1)), damping=z((1, 1)), stiffness_scale=z(()))
    dist = phase3.Phase3Disturbance(impulse=z(3), jet_force=z(3), jet_start=z(()), jet_duration=z(()))
    return phase3.Phase3Params(station=st, fixed_flex=ff, fixed=no_fixed_appendages(), wobble=WobbleParams(),
                               initial=phase3.Phase3Initial(z(()), z(3)), geometric=z((1, 6, 1, 1)),
                               station_geometric=z((6, 1, 1)), disturbance=dist)


def test_every_phase3_path_has_a_row_with_its_unit():
    rows = _rows()
    schema = F.get("phase3").param_schema(_full_phase3_params())
    assert {"geometric", "station_geometric", "disturbance.jet_force", "initial.spin_rate", "fixed_flex.root",
            "wobble.k_motor", "station.stiffness_scale", "fixed.mass"} <= set(schema)
    for path, spec in schema.items():
        assert path in rows, path
        assert f"| `{spec.unit}` |" in rows[path], (path, spec.unit, rows[path])


def test_every_phase2_path_has_a_row_with_its_unit():
    rows = _rows()
    form, case = F.load("phase2-free")  # has a flexible fixed appendage
    schema = form.param_schema(case.params)
    assert {"station.frequency", "fixed_flex.stiffness_scale", "acs.k_rate"} <= set(schema)
    for path, spec in schema.items():
        assert path in rows, path
        assert f"| `{spec.unit}` |" in rows[path], (path, spec.unit, rows[path])


def test_params_command_lists_phase3_paths_that_the_doc_has(capsys):
    rows = _rows()
    assert main(["params", "phase3-rigid"]) == 0
    lines = [ln for ln in capsys.readouterr().out.splitlines() if ln and not ln.startswith("#")]
    paths = [ln.split()[0] for ln in lines]
    assert {"initial.spin_rate", "initial.transverse_rate", "wobble.k_motor", "station.stiffness_scale"} <= set(paths)
    assert all(p in rows for p in paths), [p for p in paths if p not in rows]
