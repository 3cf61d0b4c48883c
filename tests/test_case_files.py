"""Case files: unit conversion at the boundary and clear errors naming the offending field."""

import shutil

import numpy as np
import pytest

from stariss_jax.sim.case import CaseError, apply_overrides, builtin_cases, load_case
from stariss_jax.sim.model import get_path
from stariss_jax.units import UnitError, quantity_to_si


def test_unit_conversions_closed_form():
    # slug = lbf s^2 / ft; lbf = 0.45359237 kg * 9.80665 m/s^2; ft = 0.3048 m (exact definitions)
    lbf = 0.45359237 * 9.80665
    assert quantity_to_si("1 slug*ft^2", "x", "kg*m^2") == pytest.approx(lbf / 0.3048 * 0.3048**2, rel=1e-15)
    assert quantity_to_si("1 lb-s^2/in", "x", "kg") == pytest.approx(lbf / 0.0254, rel=1e-15)
    assert quantity_to_si("1 lb*in^2", "x", "N*m^2") == pytest.approx(lbf * 0.0254**2, rel=1e-15)
    assert quantity_to_si("90 deg", "x", "rad") == pytest.approx(np.pi / 2, rel=1e-15)
    assert quantity_to_si("270 nmi", "x", "m") == pytest.approx(270 * 1852.0, rel=1e-15)
    assert quantity_to_si({"value": 2.0, "unit": "1/s^2"}, "x", "1/s^2") == 2.0


def test_unit_errors_name_the_field():
    with pytest.raises(UnitError, match="station.inertia"):
        quantity_to_si("5 lb", "station.inertia", "kg*m^2")
    with pytest.raises(UnitError, match="orbit.altitude.*unit is required"):
        quantity_to_si(400e3, "orbit.altitude", "m")
    with pytest.raises(UnitError, match="unknown unit 'furlong'"):
        quantity_to_si("3 furlong", "x", "m")


def test_builtin_cases_load_in_si():
    cases = builtin_cases()
    assert {"phase1-baseline", "phase1-free"} <= set(cases)
    c = load_case("phase1-baseline")
    # Fig 2-1: 210,000 lb core module -> kg; 2.3e6 slug ft^2 -> kg m^2 (1 slug ft^2 = 1.3558179483 kg m^2)
    assert float(get_path(c.params, "station.mass")) == pytest.approx(210000 * 0.45359237, rel=1e-12)
    assert float(get_path(c.params, "station.inertia")[0, 0]) == pytest.approx(2.3e6 * 1.3558179483314004, rel=1e-12)
    assert c.config.dt == pytest.approx(0.005)
    for path in ("acs.k_attitude", "acs.k_rate", "ocs.k_angle", "ocs.k_rate", "ocs.tau_error", "ocs.tau_rate", "ocs.tau_torque"):
        get_path(c.params, path)


def _broken_case(tmp_path, old, new):
    src = builtin_cases()["phase1-baseline"].read_text()
    assert old in src
    p = tmp_path / "broken.toml"
    p.write_text(src.replace(old, new, 1))
    return str(p)


@pytest.mark.parametrize(
    "old,new,pattern",
    [
        ('mass = "210000 lbm"', 'mass = "210000 ft"', r"station\.mass.*dimension"),
        ('mass = "210000 lbm"', 'mass = "-5 kg"', r"station\.mass.*positive"),
        ("[[2.3e6, 0, 0], [0, 5.4e6, 0], [0, 0, 3.9e6]]", "[[2.3e6, 0, 0], [0, -5.4e6, 0], [0, 0, 3.9e6]]", r"station\.inertia.*positive definite"),
        ("[[2.3e6, 0, 0], [0, 5.4e6, 0], [0, 0, 3.9e6]]", "[[2.3e6, 1e6, 0], [0, 5.4e6, 0], [0, 0, 3.9e6]]", r"station\.inertia.*symmetric"),
        ("[[2.3e6, 0, 0], [0, 5.4e6, 0], [0, 0, 3.9e6]]", "[[1e6, 0, 0], [0, 1e6, 0], [0, 0, 3.9e6]]", r"station\.inertia.*triangle"),
        ('tau_lag = "0.01 s"', 'tau_lag = "0.01 s"\nfoo = 3', r"acs\.foo.*unknown key"),
        ('tau_lag = "0.01 s"', "", r"acs\.tau_lag.*missing"),
        ('controller = "simple_cmg"', 'controller = "magic"', r"config\.controller"),
        ('dt = "0.005 s"', 'dt = "0.005 m"', r"config\.dt"),
        ("gear_ratio = [6800.0, 6800.0]", "gear_ratio = [6800.0]", r"drivers\.gear_ratio.*shape"),
        ("[station]", "[station\n", r"malformed TOML"),
    ],
)
def test_malformed_cases_name_the_field(tmp_path, old, new, pattern):
    path = _broken_case(tmp_path, old, new)
    with pytest.raises(CaseError, match=pattern):
        load_case(path)


def test_overrides():
    c = load_case("phase1-baseline")
    p, cfg = apply_overrides(c.params, c.config, ["acs.k_rate=3.5", "orbit.inclination=28.5 deg", "config.controller=none"])
    assert float(get_path(p, "acs.k_rate")) == 3.5
    assert float(get_path(p, "orbit.inclination")) == pytest.approx(np.radians(28.5))
    assert cfg.controller == "none"
    with pytest.raises(CaseError, match="nope.x"):
        apply_overrides(c.params, c.config, ["nope.x=1"])
    with pytest.raises(CaseError, match="acs.tau_lag.*positive"):
        apply_overrides(c.params, c.config, ["acs.tau_lag=-1"])


def test_unknown_case_lists_builtins():
    with pytest.raises(FileNotFoundError, match="phase1-baseline"):
        load_case("no-such-case")
