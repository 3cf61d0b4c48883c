"""Each parameter declared once (issue 10): the declarations cover every leaf, and the loader, ``--set`` and the
docs table are derived from them (errors name the field)."""

import equinox as eqx
import jax
import numpy as np
import pytest

from stariss_jax.params_spec import ParamSpec, UndeclaredParameter, param, spec_tree
from stariss_jax.sim.case import CaseError, apply_overrides, builtin_cases, check_value, load_case, schema_for
from stariss_jax.sim.model import get_path, param_paths
from stariss_jax.units import dims_of

FT_LB = 0.3048 * 0.45359237 * 9.80665  # N m per ft lbf (exact definitions)


@pytest.mark.parametrize("name", sorted(builtin_cases()))
def test_every_leaf_of_every_builtin_case_is_declared(name):
    """Every leaf has a declaration whose shape fits the loaded value, whose unit parses, and whose constraint the
    loaded value meets; the schema's paths are exactly the leaves of the tree."""
    params = load_case(name).params
    schema = schema_for(params)
    leaves = param_paths(params)
    assert list(schema) == list(leaves)
    for path, spec in schema.items():
        value = np.asarray(leaves[path])
        spec.bind(value.shape, path)
        dims_of(spec.unit)  # raises on a unit the parser does not know
        assert spec.doc and spec.source in ("case", "data", "derived")
        if spec.source != "derived":  # derived leaves are overwritten at run time; their stored value is a default
            check_value(path, value, spec)


def test_an_undeclared_leaf_is_refused_by_path():
    class Inner(eqx.Module):
        a: jax.Array = param("m", (), "declared")
        b: jax.Array = eqx.field(default=0.0)

    class Outer(eqx.Module):
        inner: Inner

    with pytest.raises(UndeclaredParameter, match=r"inner\.b"):
        spec_tree(Outer(Inner(np.zeros(()))))
    with pytest.raises(ValueError, match="description"):
        param("m", ())


def test_symbolic_shapes_bind_consistently():
    pos = ParamSpec("m", (2, "n_points", 3), "positions")
    shapes = ParamSpec("m", (2, "n_points", 3, "n_modes"), "shapes")
    sizes = {}
    pos.bind((2, 190, 3), "arrays.point_position", sizes)
    shapes.bind((2, 190, 3, 12), "arrays.shapes", sizes)
    assert sizes == {"n_points": 190, "n_modes": 12}
    assert shapes.concrete(sizes) == (2, 190, 3, 12)
    with pytest.raises(ValueError, match=r"arrays\.shapes.*n_points = 190.*\(2, 189, 3, 12\)"):
        shapes.bind((2, 189, 3, 12), "arrays.shapes", sizes)
    with pytest.raises(ValueError, match=r"arrays\.point_position"):
        pos.bind((2, 190), "arrays.point_position")
    assert sizes == {"n_points": 190, "n_modes": 12}  # a failed bind leaves the sizes alone


def test_docs_table_is_the_generated_one():
    from stariss_jax.sim.param_docs import default_path, parameters_markdown

    text = default_path().read_text()
    assert text == parameters_markdown(), "docs/parameters.md is stale: run python -m stariss_jax.sim.param_docs"
    for path in ("arrays.stiffness_scale", "cmg3pm.h", "rcs6.thrust", "ocs_bb.coulomb", "initial.driver_rates"):
        assert f"`{path}`" in text


def _edited(tmp_path, case, old, new):
    src = builtin_cases()[case].read_text()
    assert src.count(old) == 1, old
    p = tmp_path / f"{case}-edited.toml"
    p.write_text(src.replace(old, new))
    return str(p)


@pytest.mark.parametrize(
    "case, old, new, pattern",
    [
        # wrong unit (a torque for a momentum), in an optional actuator section
        ("phase1-cmg3pm", 'h = "2300 ft*lb*s"', 'h = "2300 ft*lb"', r"cmg3pm\.h.*dimension"),
        # non-positive, in the flexible-array section
        ("phase1-baseline", "stiffness_scale = 1.0 ", "stiffness_scale = -1.0 ", r"arrays\.stiffness_scale.*positive"),
        # wrong shape that does not broadcast to (2, 6)
        ("phase1-baseline", "synthetic_damping = 0.8 ", "synthetic_damping = [0.8, 0.8] ",
         r"arrays\.synthetic_damping.*shape"),
        # wrong shape for the jet set's size (6 jets)
        ("phase1-jets6", "value = [10.0, 10.0, 10.0, 10.0, 10.0, 10.0], unit = \"lb\"",
         "value = [10.0, 10.0, 10.0, 10.0, 10.0], unit = \"lb\"", r"rcs6\.thrust.*shape \(6,\)"),
        ("phase1-jets6", 'isp = "220 s"', 'isp = "0 s"', r"rcs6\.isp.*positive"),
        # interval
        ("phase1-baseline", "eccentricity = 0.0 ", "eccentricity = 1.5 ", r"orbit\.eccentricity.*\[0, 1\)"),
        # a required key left out: the message gives its unit
        ("phase1-rigid", 'tau_torque = "0.01 s"', "", r"ocs\.tau_torque.*missing.*unit s"),
    ],
)
def test_bad_case_values_name_the_field(tmp_path, case, old, new, pattern):
    with pytest.raises(CaseError, match=pattern):
        load_case(_edited(tmp_path, case, old, new))


@pytest.mark.parametrize(
    "case, assignment, pattern",
    [
        ("phase1-baseline", "arrays.stiffness_scale=0", r"arrays\.stiffness_scale.*positive"),
        ("phase1-baseline", "arrays.synthetic_frequency=[1, 2]", r"arrays\.synthetic_frequency.*shape"),
        ("phase1-baseline", "station.cg=[1, 2]", r"station\.cg.*shape"),
        ("phase1-baseline", "orbit.altitude=5 s", r"orbit\.altitude.*dimension"),
        ("phase1-baseline", "station.inertia=[[1, 0, 0], [0, 1, 0], [0, 0, 5]]", r"station\.inertia.*triangle"),
        ("phase1-baseline", "arrays.point_mass=1", r"arrays\.point_mass.*data file"),
        ("phase1-cmg3pm", "cmg3pm.h=-1", r"cmg3pm\.h.*positive"),
        ("phase1-cmg3pm", "cmg3pm.k_attitude=[1, 1, 1]", r"cmg3pm\.k_attitude.*derived"),
        ("phase1-rigid", "arrays.stiffness_scale=2", r"arrays\.stiffness_scale.*unknown.*arrays\.mass"),
        ("phase1-jets16", "rcs16.thrust=[1, 2]", r"rcs16\.thrust.*shape \(16,\)"),
    ],
)
def test_bad_overrides_name_the_field(case, assignment, pattern):
    c = load_case(case)
    with pytest.raises(CaseError, match=pattern):
        apply_overrides(c.params, c.config, [assignment])


def test_overrides_convert_and_broadcast_as_declared():
    c = load_case("phase1-cmg3pm")
    p, _ = apply_overrides(c.params, c.config, ["cmg3pm.h=3000 ft*lb*s", "cmg3pm.gamma_max=60 deg"])
    assert float(p.cmg3pm.h) == pytest.approx(3000 * FT_LB, rel=1e-14)
    assert float(p.cmg3pm.gamma_max) == pytest.approx(np.pi / 3, rel=1e-14)
    c = load_case("phase1-baseline")
    p, _ = apply_overrides(c.params, c.config, ["arrays.synthetic_damping=0.9", "arrays.damping=0.01",
                                                "arrays.stiffness_scale=1.5"])
    np.testing.assert_array_equal(np.asarray(p.arrays.synthetic_damping), np.full((2, 6), 0.9))
    np.testing.assert_array_equal(np.asarray(p.arrays.damping), np.full((2, 12), 0.01))
    assert float(get_path(p, "arrays.stiffness_scale")) == 1.5
