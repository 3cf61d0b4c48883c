"""Case files -> the reference's inputs, read with tomllib and NumPy alone (no JAX, no ``stariss_jax.sim``).

The JAX side reads the same ``data/cases/*.toml`` through :mod:`stariss_jax.sim.case` and
:mod:`stariss_jax.units`. This loader shares none of that code: its own unit table (written from the exact
definitions: 1 ft = 0.3048 m, 1 lbm = 0.45359237 kg, g0 = 9.80665 m/s^2, 1 nmi = 1852 m), its own parser and its
own reading of the modal-data file, so that a unit or conversion slip in either loader shows up as a
disagreement between the JAX core and the reference instead of entering both.

Only what the Phase I references need is read: ``[config]`` (controller, ocs, locks, drivers_start_on_sun),
``[station]``, ``[drivers]``, ``[arrays]`` (rigid: mass, inertia, cg; flexible: ``modal_data`` NPZ, ``n_modes``,
``damping``, ``frame``, ``stiffness_scale``), ``[acs]``, ``[ocs]``, ``[orbit]`` (circular orbit: altitude,
inclination, raan, u0), ``[sun]``, ``[guidance]``, ``[initial]``. Everything returned is SI, rad.
"""

from __future__ import annotations

import dataclasses
import os
import re
import sys
from pathlib import Path

import numpy as np

from stariss_jax.reference.flex_points import FlexPoints
from stariss_jax.reference.phase1 import Phase1Data

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

_FT, _IN, _LBM, _G0 = 0.3048, 0.0254, 0.45359237, 9.80665
_LBF = _LBM * _G0
#: SI factor of each unit symbol the case files use (angles in rad)
UNIT_FACTORS = {
    "m": 1.0, "km": 1e3, "ft": _FT, "in": _IN, "nmi": 1852.0,
    "kg": 1.0, "lbm": _LBM, "slug": _LBF / _FT,
    "s": 1.0, "min": 60.0, "hr": 3600.0,
    "N": 1.0, "lb": _LBF, "lbf": _LBF, "oz": _LBF / 16.0, "V": 1.0, "A": 1.0, "ohm": 1.0,
    "rad": 1.0, "deg": np.pi / 180.0, "rev": 2.0 * np.pi,
}


class ReferenceCaseError(ValueError):
    """A case file the reference loader cannot read; the message names the field."""


def unit_factor(expr: str, field: str = "?") -> float:
    """SI factor of a unit expression: symbols joined by ``*`` or ``-``, powers ``^n``, divisions ``/``."""
    s = expr.strip().replace(" ", "")
    if s in ("", "1", "-"):
        return 1.0
    factor = 1.0
    for k, group in enumerate(s.split("/")):
        for tok in re.split(r"\*|(?<!\^)-", group):
            if tok in ("", "1"):
                continue
            m = re.fullmatch(r"([A-Za-z]+)(?:\^(-?\d+))?", tok)
            if m is None or m.group(1) not in UNIT_FACTORS:
                raise ReferenceCaseError(f"field '{field}': unit '{tok}' of '{expr}' unknown to the reference loader")
            f = UNIT_FACTORS[m.group(1)] ** int(m.group(2) or 1)
            factor = factor * f if k == 0 else factor / f
    return factor


def to_si(quantity, field: str = "?") -> np.ndarray:
    """``"200 s"``, ``{ value = ..., unit = "..." }`` or a bare number -> float array in SI."""
    if isinstance(quantity, str):
        parts = quantity.strip().split(None, 1)
        try:
            number = float(parts[0])
        except (ValueError, IndexError):
            raise ReferenceCaseError(f"field '{field}': cannot read quantity '{quantity}'") from None
        return np.asarray(number * unit_factor(parts[1] if len(parts) > 1 else "", field))
    if isinstance(quantity, dict):
        return np.asarray(quantity["value"], dtype=float) * unit_factor(str(quantity.get("unit", "")), field)
    return np.asarray(quantity, dtype=float)


def reference_data_dir() -> Path:
    """The data folder (``$STARISS_DATA`` or the repository's ``data/``), found without importing the package."""
    env = os.environ.get("STARISS_DATA")
    return Path(env) if env else Path(__file__).resolve().parents[2] / "data"


@dataclasses.dataclass
class ReferenceCase:
    """A case as the reference reads it: ``data`` (:class:`Phase1Data`), ``points`` (:class:`FlexPoints`, or None
    for rigid arrays), ``initial`` (attitude (3,) rad, rate_offset (3,) rad/s, driver_angles (2, 2) rad,
    driver_rates (2, 2) rad/s) and ``start_on_sun``."""

    name: str
    data: Phase1Data
    points: FlexPoints | None
    initial: dict
    start_on_sun: bool


_KEYS = {
    "station": ("mass", "inertia", "cg"),
    "drivers": ("mass", "inertia", "hinge", "cg", "root", "gear_ratio"),
    "acs": ("k_attitude", "k_rate", "tau_lag", "torque_limit"),
    "ocs": ("k_angle", "k_rate", "tau_error", "tau_rate", "tau_torque"),
    "orbit": ("altitude", "inclination", "raan", "u0"),
    "sun": ("gamma", "delta"),
    "guidance": ("alpha_c", "beta_c", "gamma_c"),
    "initial": ("attitude", "rate_offset", "driver_angles", "driver_rates"),
}


def _points(table: dict, case_dir: Path, values: dict) -> FlexPoints:
    rel = Path(str(table["modal_data"]))
    path = next((p for p in (case_dir / rel, reference_data_dir() / rel) if p.is_file()), None)
    if path is None:
        raise ReferenceCaseError(f"field 'arrays.modal_data': '{rel}' not found")
    with np.load(path) as f:
        if "point_position" not in f:
            raise ReferenceCaseError(f"field 'arrays.modal_data': '{path.name}' is not a point-mass modal file")
        pos, mass = np.asarray(f["point_position"], float), np.asarray(f["point_mass"], float)
        shapes, freq = np.asarray(f["shapes"], float), np.asarray(f["frequency"], float)
        damping = np.asarray(f["damping"], float) if "damping" in f else np.zeros_like(freq)
    n = int(table.get("n_modes", freq.shape[0]))
    shapes, freq, damping = shapes[..., :n], freq[:n], damping[:n]
    if "damping" in table:
        damping = np.broadcast_to(np.asarray(table["damping"], float), (n,)).copy()
    if "frame" in table:  # data frame -> driver frame
        C = np.asarray(table["frame"], float)
        pos, shapes = pos @ C.T, np.einsum("ab,kbi->kai", C, shapes)
    if "arrays.damping" in values:
        damping = np.broadcast_to(values["arrays.damping"], (n,)).copy()
    scale = float(values.get("arrays.stiffness_scale", to_si(table.get("stiffness_scale", 1.0))))
    two = lambda a: np.stack([a, a])  # noqa: E731  (both arrays carry the same modal data)
    return FlexPoints(position=two(pos), mass=two(mass), shapes=two(shapes), frequency=two(freq),
                      damping=two(damping), stiffness_scale=scale)


def load_reference_case(name_or_path: str, sets=(), **config) -> ReferenceCase:
    """Read a built-in case (``data/cases/NAME.toml``) or a case file for the NumPy reference.

    ``sets``: ``"PATH=VALUE"`` overrides as the command line's ``--set`` takes them, VALUE a number or list in SI
    (``"acs.k_attitude=0.01"``) or a quantity with its unit; ``config.KEY=VALUE`` for controller / ocs.
    ``config``: keyword overrides of ``controller``, ``ocs``, ``locks``, ``drivers_start_on_sun``; other keys
    (solver, dt, orbit_model ...) concern the integration only and are ignored here.
    """
    path = Path(name_or_path)
    if not (path.suffix == ".toml" and path.is_file()):
        path = reference_data_dir() / "cases" / f"{name_or_path}.toml"
    doc = tomllib.loads(path.read_text())
    cfg = dict(doc.get("config", {}))
    values: dict[str, np.ndarray] = {}
    for group, keys in _KEYS.items():
        for key in keys:
            where = f"{group}.{key}"
            try:
                values[where] = to_si(doc[group][key], where)
            except KeyError:
                raise ReferenceCaseError(f"field '{where}' is missing") from None
    flexible = cfg.get("array_model", "rigid") != "rigid"
    if not flexible:
        for key in ("mass", "inertia", "cg"):
            values[f"arrays.{key}"] = to_si(doc["arrays"][key], f"arrays.{key}")
    for item in sets:
        where, raw = (s.strip() for s in item.split("=", 1))
        if where.startswith("config."):
            cfg[where.split(".", 1)[1]] = raw.strip('"')
            continue
        try:
            val = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            val = raw
        values[where] = to_si(val, where)
    cfg.update(config)
    points = _points(doc["arrays"], path.parent, values) if flexible else None
    if points is not None:
        rigid = [points.rigid_equivalent(J) for J in range(2)]
        arrays = (np.array([r[0] for r in rigid]), np.stack([r[1] for r in rigid]), np.stack([r[2] for r in rigid]))
    else:
        arrays = (values["arrays.mass"], values["arrays.cg"], values["arrays.inertia"])
    v = values
    data = Phase1Data(
        m0=float(v["station.mass"]), I0=v["station.inertia"], r0=v["station.cg"],
        m_d=v["drivers.mass"], I_d=v["drivers.inertia"], h=v["drivers.hinge"], r_d=v["drivers.cg"],
        l=v["drivers.root"], KG=v["drivers.gear_ratio"], m_a=arrays[0], I_a=arrays[2], c_a=arrays[1],
        acs={k: float(v[f"acs.{k}"]) for k in _KEYS["acs"]},
        ocs={k: float(v[f"ocs.{k}"]) for k in _KEYS["ocs"]},
        orbit={k: float(v[f"orbit.{k}"]) for k in _KEYS["orbit"]},
        sun={k: float(v[f"sun.{k}"]) for k in _KEYS["sun"]},
        guidance={k: float(v[f"guidance.{k}"]) for k in _KEYS["guidance"]},
        controller=cfg.get("controller", "none"), ocs_kind=cfg.get("ocs", "none"),
        locks=tuple(tuple(bool(x) for x in row) for row in cfg.get("locks", ((False, False), (False, False)))),
    )
    initial = {k: v[f"initial.{k}"] for k in _KEYS["initial"]}
    name = doc.get("case", {}).get("name", path.stem)
    return ReferenceCase(name, data, points, initial, bool(cfg.get("drivers_start_on_sun", False)))
