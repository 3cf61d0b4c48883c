"""Case files (TOML) -> ``(Params, Config)``, with units converted once to SI and every error naming its field.

A case has the sections ``[case]``, ``[config]``, ``[station]``, ``[drivers]``, ``[arrays]``, ``[acs]``, ``[ocs]``,
``[orbit]``, ``[sun]``, ``[guidance]``, ``[initial]``. Quantities carry units: ``"200 s"`` or
``{ value = [..], unit = "slug*ft^2" }`` (see :mod:`stariss_jax.units`). Per-driver quantities are lists of
two. Built-in cases live in ``data/cases/NAME.toml``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import sys
from pathlib import Path

import jax.numpy as jnp
import numpy as np

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from stariss_jax.bodies.flexible import FlexArrayParams
from stariss_jax.bodies.rigid import DriverParams, RigidArrayParams, StationParams
from stariss_jax.control.ocs_continuous import OcsParams
from stariss_jax.control.simple_cmg import AcsParams
from stariss_jax.paths import cases_dir, data_search_path
from stariss_jax.sim import actuators
from stariss_jax.sim.model import Config, GuidanceParams, InitialParams, OrbitParams, Params, SunParams, get_path, set_path
from stariss_jax.units import UnitError, quantity_to_si


class CaseError(ValueError):
    """A malformed or physically inconsistent case file; the message names the field."""


#: SI unit, expected shape and whether the value must be > 0, for every parameter path.
PARAM_SCHEMA: dict[str, tuple[str, tuple[int, ...], bool]] = {
    "station.mass": ("kg", (), True),
    "station.inertia": ("kg*m^2", (3, 3), False),
    "station.cg": ("m", (3,), False),
    "drivers.mass": ("kg", (2,), True),
    "drivers.inertia": ("kg*m^2", (2, 3, 3), False),
    "drivers.hinge": ("m", (2, 3), False),
    "drivers.cg": ("m", (2, 3), False),
    "drivers.root": ("m", (2, 3), False),
    "drivers.gear_ratio": ("1", (2,), True),
    "arrays.mass": ("kg", (2,), True),
    "arrays.inertia": ("kg*m^2", (2, 3, 3), False),
    "arrays.cg": ("m", (2, 3), False),
    "acs.k_attitude": ("1/s^2", (), False),
    "acs.k_rate": ("1/s", (), False),
    "acs.tau_lag": ("s", (), True),
    "acs.torque_limit": ("N*m", (), True),
    "ocs.k_angle": ("1/s^2", (), False),
    "ocs.k_rate": ("1/s", (), False),
    "ocs.tau_error": ("s", (), True),
    "ocs.tau_rate": ("s", (), True),
    "ocs.tau_torque": ("s", (), True),
    "orbit.altitude": ("m", (), True),
    "orbit.eccentricity": ("1", (), False),
    "orbit.inclination": ("rad", (), False),
    "orbit.raan": ("rad", (), False),
    "orbit.arg_perigee": ("rad", (), False),
    "orbit.u0": ("rad", (), False),
    "sun.gamma": ("rad", (), False),
    "sun.delta": ("rad", (), False),
    "guidance.alpha_c": ("rad", (), False),
    "guidance.beta_c": ("rad", (), False),
    "guidance.gamma_c": ("rad", (), False),
    "initial.attitude": ("rad", (3,), False),
    "initial.rate_offset": ("rad/s", (3,), False),
    "initial.driver_angles": ("rad", (2, 2), False),
    "initial.driver_rates": ("rad/s", (2, 2), False),
}

#: Parameter paths of flexible arrays (``config.array_model`` = ``"hybrid"`` or ``"synthetic"``): ``None`` shapes
#: depend on the modal data (n points, N modes). Only the last four can be written in the case file or by
#: ``--set``; the mass points, shapes and frequencies come from the file named by ``arrays.modal_data``.
FLEX_ARRAY_SCHEMA: dict[str, tuple[str, tuple[int, ...] | None, bool]] = {
    "arrays.point_position": ("m", None, False),
    "arrays.point_mass": ("kg", None, True),
    "arrays.shapes": ("m", None, False),
    "arrays.frequency": ("rad/s", None, True),
    "arrays.damping": ("1", None, False),
    "arrays.stiffness_scale": ("1", (), True),
    "arrays.synthetic_frequency": ("rad/s", (2, 6), True),
    "arrays.synthetic_damping": ("1", (2, 6), True),
    "arrays.synthetic_allocation": ("1", (), False),
}
#: Defaults of the flexible-array case keys (synthetic modes: 4.1.4.2 asks sigma_s >> sigma_max, zeta_s > 0.71).
FLEX_DEFAULTS = {"stiffness_scale": 1.0, "synthetic_frequency": "200 rad/s", "synthetic_damping": 0.8,
                 "synthetic_allocation": 0.0}


def schema_for(params: Params) -> dict:
    """The parameter schema of ``params``: :data:`PARAM_SCHEMA`, with the flexible-array paths when it has them."""
    if isinstance(params.arrays, FlexArrayParams):
        out = {k: v for k, v in PARAM_SCHEMA.items() if not k.startswith("arrays.")}
        out.update(FLEX_ARRAY_SCHEMA)
        return out
    return dict(PARAM_SCHEMA)


# Full actuators (issue 5). These sections are optional: a missing section or field takes the default of
# stariss_jax.sim.actuators (report values, or documented assumptions: docs/control.md, data/control/).
_CMG3PM_SCHEMA = {
    "h": ("N*m*s", (), True), "j_inner": ("kg*m^2", (), True), "j_outer": ("kg*m^2", (), True),
    "j_inner_y": ("kg*m^2", (), True), "j_inner_z": ("kg*m^2", (), True),
    "k_m1": ("N*m*s/rad", (), True), "k_m2": ("N*m*s/rad", (), True),
    "k_torque_loop": ("1/s", (), True), "k_antiwindup": ("1/s", (), False), "k_p": ("1/s", (), False),
    "k_ah": ("1/s", (), False), "eps_sr": ("1", (), False), "mu_sr": ("1", (), False), "sr_dither": ("1", (), False),
    "sr_dither_freq": ("rad/s", (), False), "rate_max_inner": ("rad/s", (), True),
    "rate_max_outer": ("rad/s", (), True), "gamma_max": ("rad", (), True), "k_limit": ("1/s", (), True),
    "t_stick_inner": ("N*m", (), False), "t_run_inner": ("N*m", (), False), "t_stick_outer": ("N*m", (), False),
    "t_run_outer": ("N*m", (), False), "skew": ("rad", (3,), False), "desat_band": ("1", (), False),
    "k_desat": ("1/s", (), False), "sharpness_fric": ("s/rad", (), True), "v_stribeck": ("rad/s", (), True),
    "sharpness_rate": ("s/rad", (), True),
}


def _jets_schema(n):
    return {
        "positions": ("m", (n, 3), False), "directions": ("1", (n, 3), False), "thrust": ("N", (n,), True),
        "channel_map": ("1", (n, 6), False), "cg_s": ("m", (3,), False), "k1": ("1", (3,), False),
        "k2": ("1/s", (3,), False), "e_db": ("rad/s", (3,), False), "k_cmd": ("rad/s/N/m", (3,), False),
        "min_on_time": ("s", (), False), "isp": ("s", (), True), "sharpness": ("s/rad", (), True),
    }


_WOBBLE_SCHEMA = {
    "h": ("N*m*s", (), True), "j_gimbal": ("kg*m^2", (), True), "k_motor": ("N*m*s/rad", (), True),
    "k_lag": ("1/s", (), False), "rate_max": ("rad/s", (), True), "eps_rate": ("rad/s", (), True),
    "sharpness_rate": ("s/rad", (), True),
}
_OCS_BB_SCHEMA = {
    "deadband": ("rad", (), False), "tau_gen": ("s", (), True), "amp_a": ("V", (), False), "scale_g": ("1", (), False),
    "motor_gain": ("N*m/V", (), True), "back_emf": ("V*s/rad", (), False), "gear_ratio": ("1", (), True),
    "coulomb": ("N*m", (), False), "sharpness_err": ("1/rad", (), True), "sharpness_fric": ("s/rad", (), True),
}
#: optional groups -> (schema, default factory)
OPTIONAL_GROUPS = {
    "cmg3pm": (_CMG3PM_SCHEMA, actuators.default_cmg3pm),
    "rcs16": (_jets_schema(16), actuators.default_rcs16),
    "rcs6": (_jets_schema(6), actuators.default_rcs6),
    "wobble": (_WOBBLE_SCHEMA, actuators.default_wobble),
    "ocs_bb": (_OCS_BB_SCHEMA, actuators.default_ocs_bb),
}
_REQUIRED_GROUPS = sorted({p.split(".")[0] for p in PARAM_SCHEMA})
for _g, (_schema, _) in OPTIONAL_GROUPS.items():
    for _k, _v in _schema.items():
        PARAM_SCHEMA[f"{_g}.{_k}"] = _v

_CONFIG_TIME = {"dt", "t_end", "t_acquire"}
_CONFIG_KEYS = {f.name for f in dataclasses.fields(Config)}
_CONFIG_CHOICES = {
    "controller": ("simple_cmg", "rcs_proportional", "cmg3pm", "jets16", "jets6", "none"),
    "ocs": ("continuous", "bangbang", "none"),
    "cmg_desat": ("none", "rcs16", "rcs6"),
    "solver": ("rk4", "tsit5", "dopri8", "kvaerno5"),
    "array_model": ("rigid", "hybrid", "synthetic"),
    "synthetic_integration": ("continuous", "zoh", "steady_state"),
    "orbit_model": ("circular", "brouwer"),
}


def builtin_cases() -> dict[str, Path]:
    """Built-in case names -> files (``data/cases/*.toml``)."""
    return {p.stem: p for p in sorted(cases_dir().glob("*.toml"))}


def resolve_case(name_or_path: str) -> Path:
    """Path of a built-in case name or of a case file; raises ``FileNotFoundError`` listing built-ins."""
    p = Path(name_or_path)
    if p.suffix == ".toml" and p.is_file():
        return p
    cases = builtin_cases()
    if name_or_path in cases:
        return cases[name_or_path]
    raise FileNotFoundError(f"case '{name_or_path}' is neither a file nor a built-in case ({', '.join(cases)})")


def _convert(path: str, value, schema=None) -> np.ndarray:
    unit, shape, positive = (schema or PARAM_SCHEMA)[path]
    expect = None if unit == "1" else unit
    try:
        arr = quantity_to_si(value, path, expect)
    except UnitError as exc:
        raise CaseError(str(exc)) from exc
    if shape is not None and arr.shape != shape:
        if shape == (2, 6) and arr.shape in ((), (6,)):  # one value (or one per synthetic mode) for both arrays
            arr = np.broadcast_to(arr, shape).copy()
        else:
            raise CaseError(f"field '{path}': expected shape {shape}, got {arr.shape}")
    if positive and np.any(arr <= 0):
        raise CaseError(f"field '{path}': must be positive, got {arr.tolist()}")
    return arr


def _check_inertia(path: str, I: np.ndarray) -> None:
    mats = I.reshape(-1, 3, 3)
    for k, m in enumerate(mats):
        where = f"{path}[{k}]" if I.ndim == 3 else path
        if not np.allclose(m, m.T, rtol=1e-10, atol=1e-9 * max(1.0, np.abs(m).max())):
            raise CaseError(f"field '{where}': inertia matrix is not symmetric")
        ev = np.linalg.eigvalsh(m)
        if ev.min() <= 0:
            raise CaseError(f"field '{where}': inertia matrix is not positive definite (eigenvalues {ev.tolist()})")
        # triangle inequality of principal moments (a physical body)
        if ev[0] + ev[1] < ev[2] * (1 - 1e-9):
            raise CaseError(f"field '{where}': principal moments {ev.tolist()} violate the triangle inequality")


def _config_from(table: dict, base: Config | None = None) -> Config:
    kw = {}
    for key, val in table.items():
        if key not in _CONFIG_KEYS:
            raise CaseError(f"field 'config.{key}': unknown key (known: {sorted(_CONFIG_KEYS)})")
        if key in _CONFIG_TIME:
            try:
                kw[key] = float(quantity_to_si(val, f"config.{key}", "s"))
            except UnitError as exc:
                raise CaseError(str(exc)) from exc
        elif key == "locks":
            arr = np.asarray(val)
            if arr.shape != (2, 2) or arr.dtype != bool:
                raise CaseError("field 'config.locks': expected [[bool, bool], [bool, bool]] (driver x (roll, vane))")
            kw[key] = tuple(tuple(bool(x) for x in row) for row in arr)
        elif key in _CONFIG_CHOICES:
            if val not in _CONFIG_CHOICES[key]:
                raise CaseError(f"field 'config.{key}': '{val}' not one of {_CONFIG_CHOICES[key]}")
            kw[key] = val
        elif key in ("save_every", "max_steps", "orbit_sample_steps"):
            if not isinstance(val, int) or isinstance(val, bool) or val < (0 if key == "orbit_sample_steps" else 1):
                raise CaseError(f"field 'config.{key}': expected a positive integer, got {val!r}")
            kw[key] = val
        elif key in ("drivers_start_on_sun", "wobble_damper"):
            if not isinstance(val, bool):
                raise CaseError(f"field 'config.{key}': expected true/false")
            kw[key] = val
        else:  # rtol, atol, limiter_sharpness, actuator_sharpness
            if not isinstance(val, (int, float)) or isinstance(val, bool):
                raise CaseError(f"field 'config.{key}': expected a number, got {val!r}")
            kw[key] = float(val)
    cfg = dataclasses.replace(base or Config(), **kw)
    _validate_config(cfg)
    return cfg


def _validate_config(cfg: Config) -> None:
    if cfg.dt <= 0:
        raise CaseError("field 'config.dt': must be positive")
    if cfg.t_end <= 0:
        raise CaseError("field 'config.t_end': must be positive")
    if cfg.t_end < cfg.dt * cfg.save_every:
        raise CaseError("field 'config.t_end': shorter than one output interval (dt * save_every)")
    if cfg.solver != "rk4" and actuators.needs_discrete(cfg):
        raise CaseError(
            f"field 'config.solver': '{cfg.solver}' cannot integrate the exact forms of controller "
            f"'{cfg.controller}' / ocs '{cfg.ocs}' (latches updated once per fixed step): use 'rk4', or set "
            "config.actuator_sharpness for the smooth forms"
        )
    if cfg.solver != "rk4" and cfg.array_model == "synthetic" and cfg.synthetic_integration != "continuous":
        raise CaseError(
            f"field 'config.solver': '{cfg.solver}' cannot advance the synthetic modes by their difference "
            f"equation (config.synthetic_integration = '{cfg.synthetic_integration}', once per fixed step): use "
            "'rk4', or synthetic_integration = 'continuous'"
        )
    if cfg.orbit_sample_steps < 0:
        raise CaseError("field 'config.orbit_sample_steps': must be >= 0 (0 = evaluate the orbit at every stage)")
    if cfg.actuator_sharpness is not None and cfg.actuator_sharpness <= 0:
        raise CaseError("field 'config.actuator_sharpness': must be positive")


def _group(doc: dict, name: str) -> dict:
    if name not in doc:
        raise CaseError(f"section '[{name}]' is missing")
    if not isinstance(doc[name], dict):
        raise CaseError(f"field '{name}': expected a table")
    return doc[name]


def params_from_dict(doc: dict, base_dir: Path | None = None) -> Params:
    """Build ``Params`` from a parsed case document (every field required, unknown fields rejected).

    With ``config.array_model`` = ``"hybrid"``/``"synthetic"`` the ``[arrays]`` section describes flexible arrays
    (:func:`flex_arrays_from`); file names in it are relative to ``base_dir`` (the case file's folder).
    """
    model = doc.get("config", {}).get("array_model", "rigid")
    flex = model != "rigid"
    groups = [g for g in _REQUIRED_GROUPS if not (flex and g == "arrays")]
    values: dict[str, np.ndarray] = {}
    for g in groups:
        table = _group(doc, g)
        wanted = {p.split(".", 1)[1] for p in PARAM_SCHEMA if p.startswith(g + ".")}
        for key in table:
            if key not in wanted:
                raise CaseError(f"field '{g}.{key}': unknown key (known: {sorted(wanted)})")
        for key in sorted(wanted):
            path = f"{g}.{key}"
            if key not in table:
                raise CaseError(f"field '{path}' is missing (unit {PARAM_SCHEMA[path][0]})")
            values[path] = _convert(path, table[key])
    for path in ("station.inertia", "drivers.inertia") + (() if flex else ("arrays.inertia",)):
        _check_inertia(path, values[path])
    if not 0.0 <= float(values["orbit.eccentricity"]) < 1.0:
        raise CaseError("field 'orbit.eccentricity': must be in [0, 1)")
    groups_of = {
        "station": StationParams, "drivers": DriverParams, "arrays": RigidArrayParams, "acs": AcsParams,
        "ocs": OcsParams, "orbit": OrbitParams, "sun": SunParams, "guidance": GuidanceParams,
        "initial": InitialParams,
    }
    fields = {g: {} for g in groups_of}
    for path, x in values.items():
        g, key = path.split(".", 1)
        fields[g][key] = jnp.asarray(x)
    built = {g: cls(**fields[g]) for g, cls in groups_of.items() if not (flex and g == "arrays")}
    if flex:
        built["arrays"] = flex_arrays_from(_group(doc, "arrays"), base_dir or Path.cwd())
    for g in OPTIONAL_GROUPS:
        built[g] = _optional_group(doc, g)
    return Params(**built)


def _npz_fields(path: Path) -> dict:
    """Mass points and modes from an NPZ file: our format or the ``modes.npz`` of ``stariss-jax modes``."""
    try:
        d = np.load(path)
    except Exception as exc:  # noqa: BLE001 - any read failure is a case error naming the field
        raise CaseError(f"field 'arrays.modal_data': cannot read '{path}': {exc}") from exc
    if "point_position" in d:
        keys = {"point_position": "point_position", "point_mass": "point_mass", "shapes": "shapes",
                "frequency": "frequency", "damping": "damping"}
    elif "appendage_positions" in d:  # written by stariss_jax.structures.export.write_modes
        keys = {"point_position": "appendage_positions", "point_mass": "appendage_masses",
                "shapes": "appendage_shapes", "frequency": "omega", "damping": "damping"}
    else:
        raise CaseError(f"field 'arrays.modal_data': '{path}' has neither point_position nor appendage_positions")
    return {k: np.asarray(d[v], dtype=float) for k, v in keys.items() if v in d}


def _analytic_beam(spec: dict) -> dict:
    """Analytic uniform-beam cantilever modes (:func:`stariss_jax.bodies.beam_modes.uniform_cantilever_points`)
    from ``modal_data = { kind = "uniform-beam", length, mass_per_length, bending_stiffness, n_points, n_modes,
    axis, deflection }`` (verification cases). The clamped root half-segment is left out (it rides on the driver)."""
    from stariss_jax.bodies.beam_modes import uniform_cantilever_points

    known = {"kind", "length", "mass_per_length", "bending_stiffness", "n_points", "n_modes", "axis", "deflection"}
    for key in spec:
        if key not in known:
            raise CaseError(f"field 'arrays.modal_data.{key}': unknown key (known: {sorted(known)})")
    if spec.get("kind") != "uniform-beam":
        raise CaseError("field 'arrays.modal_data.kind': only \"uniform-beam\" is built in (or give an NPZ path)")
    units = {"length": "m", "mass_per_length": "kg/m", "bending_stiffness": "N*m^2"}
    vals = {}
    for key, unit in units.items():
        if key not in spec:
            raise CaseError(f"field 'arrays.modal_data.{key}' is missing (unit {unit})")
        try:
            vals[key] = float(quantity_to_si(spec[key], f"arrays.modal_data.{key}", unit))
        except UnitError as exc:
            raise CaseError(str(exc)) from exc
        if vals[key] <= 0:
            raise CaseError(f"field 'arrays.modal_data.{key}': must be positive")
    ints = {"n_points": 25, "n_modes": 5, "axis": 2, "deflection": 1}
    for key, default in ints.items():
        v = spec.get(key, default)
        if not isinstance(v, int) or isinstance(v, bool) or v < 0 or (key.startswith("n_") and v < 1):
            raise CaseError(f"field 'arrays.modal_data.{key}': expected a positive integer, got {v!r}")
        ints[key] = v
    if ints["axis"] > 2 or ints["deflection"] > 2 or ints["axis"] == ints["deflection"]:
        raise CaseError("field 'arrays.modal_data.deflection': axis and deflection must be different axes 0, 1, 2")
    d = uniform_cantilever_points(
        ints["n_modes"], n_points=ints["n_points"], length=vals["length"], mass_per_length=vals["mass_per_length"],
        EI=vals["bending_stiffness"], axis=ints["axis"], deflection=ints["deflection"],
    )
    return {k: d[k] for k in ("point_position", "point_mass", "shapes", "frequency")}


def flex_arrays_from(table: dict, base_dir: Path) -> FlexArrayParams:
    """Flexible arrays from a case's ``[arrays]`` table (both arrays get the same modal data).

    Keys: ``modal_data`` (an inline table ``{ kind = "uniform-beam", ... }`` for analytic uniform-beam modes,
    :func:`_analytic_beam`, or an NPZ path, relative to the case file, else to the data folders of
    :func:`stariss_jax.paths.data_search_path` (``$STARISS_DATA``, then the shipped data); keys ``point_position``
    (n, 3) [m], ``point_mass`` (n,) [kg], ``shapes`` (n, 3, N), ``frequency`` (N,) [rad/s], optional ``damping``
    (N,); or a ``modes.npz`` of ``stariss-jax modes``), optional ``n_modes`` (keep the first N), ``damping``
    (overrides the file's ratios), ``frame`` (3x3 matrix from the data frame to the driver frame, default
    identity), ``stiffness_scale``, ``synthetic_frequency``, ``synthetic_damping``, ``synthetic_allocation``.
    """
    known = {"modal_data", "n_modes", "damping", "frame", "stiffness_scale", "synthetic_frequency", "synthetic_damping",
             "synthetic_allocation"}
    for key in table:
        if key not in known:
            raise CaseError(f"field 'arrays.{key}': unknown key for flexible arrays (known: {sorted(known)})")
    if "modal_data" not in table:
        raise CaseError("field 'arrays.modal_data' is missing (NPZ file of mass points and cantilever modes)")
    if isinstance(table["modal_data"], dict):
        f, found = _analytic_beam(table["modal_data"]), Path("uniform-beam")
    else:
        rel = Path(str(table["modal_data"]))
        candidates = [base_dir / rel, *(folder / rel for folder in data_search_path())]
        found = next((c for c in candidates if c.is_file()), None)
        if found is None:
            raise CaseError(f"field 'arrays.modal_data': file '{rel}' not found (looked in {[str(c) for c in candidates]})")
        f = _npz_fields(found)
    n_modes = int(table.get("n_modes", f["frequency"].shape[0]))
    if not 1 <= n_modes <= f["frequency"].shape[0]:
        raise CaseError(f"field 'arrays.n_modes': must be in 1..{f['frequency'].shape[0]}, got {n_modes}")
    pos, pm, shapes, freq = f["point_position"], f["point_mass"], f["shapes"][..., :n_modes], f["frequency"][:n_modes]
    n = pm.shape[0]
    for name, arr, shape in (("point_position", pos, (n, 3)), ("shapes", shapes, (n, 3, n_modes))):
        if arr.shape != shape:
            raise CaseError(f"field 'arrays.modal_data' ({found.name}): '{name}' has shape {arr.shape}, expected {shape}")
    for name, arr in (("point_position", pos), ("point_mass", pm), ("shapes", shapes), ("frequency", freq)):
        if not np.all(np.isfinite(arr)):
            raise CaseError(f"field 'arrays.modal_data' ({found.name}): '{name}' has non-finite values")
    if np.any(pm <= 0):
        raise CaseError(f"field 'arrays.modal_data' ({found.name}): 'point_mass' must be positive")
    if np.any(freq <= 0):
        raise CaseError(f"field 'arrays.modal_data' ({found.name}): cantilever 'frequency' must be positive")
    mu = np.einsum("k,kai,kai->i", pm, shapes, shapes)
    if np.any(mu <= 0):
        raise CaseError(f"field 'arrays.modal_data' ({found.name}): a mode shape has zero generalised mass")
    if "damping" in table:
        damping = np.broadcast_to(np.asarray(table["damping"], dtype=float), (n_modes,))
    else:
        damping = f.get("damping", np.zeros(n_modes))[:n_modes]
    if np.any(np.asarray(damping) < 0):
        raise CaseError("field 'arrays.damping': damping ratios must be >= 0")
    if "frame" in table:
        C = np.asarray(table["frame"], dtype=float)
        if C.shape != (3, 3) or not np.allclose(C @ C.T, np.eye(3), atol=1e-9):
            raise CaseError("field 'arrays.frame': expected a 3x3 rotation matrix (data frame -> driver frame)")
        pos = pos @ C.T
        shapes = np.einsum("ab,kbi->kai", C, shapes)
    scalars = {}
    for key in ("stiffness_scale", "synthetic_frequency", "synthetic_damping", "synthetic_allocation"):
        scalars[key] = _convert(f"arrays.{key}", table.get(key, FLEX_DEFAULTS[key]), FLEX_ARRAY_SCHEMA)
    if not 0.0 <= float(scalars["synthetic_allocation"]) < 1.0:
        raise CaseError("field 'arrays.synthetic_allocation': must be in [0, 1)")
    two = lambda a: jnp.asarray(np.stack([a, a]))  # noqa: E731
    return FlexArrayParams(
        point_position=two(pos), point_mass=two(pm), shapes=two(shapes), frequency=two(freq),
        damping=two(np.asarray(damping, dtype=float)), stiffness_scale=jnp.asarray(scalars["stiffness_scale"]),
        synthetic_frequency=jnp.asarray(scalars["synthetic_frequency"]),
        synthetic_damping=jnp.asarray(scalars["synthetic_damping"]),
        synthetic_allocation=jnp.asarray(scalars["synthetic_allocation"]),
    )


def _optional_group(doc: dict, g: str):
    """An actuator group: defaults, with the fields the case gives replaced (units converted, shapes checked).
    For the jet groups, a changed geometry without an explicit ``channel_map`` gets its channel map recomputed."""
    schema, default = OPTIONAL_GROUPS[g]
    obj = default()
    table = doc.get(g, {})
    if not isinstance(table, dict):
        raise CaseError(f"field '{g}': expected a table")
    for key in table:
        if key not in schema:
            raise CaseError(f"field '{g}.{key}': unknown key (known: {sorted(schema)})")
    for key, val in table.items():
        obj = set_path(obj, key, _convert(f"{g}.{key}", val))
    geometry = {"positions", "directions", "thrust", "cg_s"}
    if g in ("rcs16", "rcs6") and "channel_map" not in table and table.keys() & geometry:
        try:
            cmap = actuators.channel_map_for(obj.positions, obj.directions, obj.thrust, obj.cg_s, pairs=g == "rcs16")
        except ValueError as exc:
            raise CaseError(f"field '{g}': jet geometry gives no channel map: {exc}") from exc
        obj = set_path(obj, "channel_map", cmap)
    return obj


class Case:
    """A loaded case: ``name``, ``path``, ``params`` (SI), ``config``, the raw document and ``sha256``.

    ``sha256`` is the hex SHA-256 of the case file's bytes as read (recorded in ``summary.json`` so that a result
    can be traced to the file that produced it); empty for a case not read from a file.
    """

    def __init__(self, name: str, path: Path, params: Params, config: Config, doc: dict, sha256: str = ""):
        self.name, self.path, self.params, self.config, self.doc = name, path, params, config, doc
        self.sha256 = sha256


def load_case(name_or_path: str) -> Case:
    """Load a built-in case by name or a case file by path.

    Raises:
        CaseError: malformed TOML, missing/unknown field, wrong unit or shape, non-physical inertia.
        FileNotFoundError: no such case.
    """
    path = resolve_case(name_or_path)
    raw = path.read_bytes()
    try:
        doc = tomllib.loads(raw.decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise CaseError(f"{path}: not UTF-8 text (TOML files are UTF-8): {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"{path}: malformed TOML: {exc}") from exc
    params = params_from_dict(doc, path.parent)
    config = _config_from(doc.get("config", {}))
    check_consistent(params, config)
    name = doc.get("case", {}).get("name", path.stem)
    return Case(name, path, params, config, doc, sha256=hashlib.sha256(raw).hexdigest())


def apply_overrides(params: Params, config: Config, assignments: list[str]) -> tuple[Params, Config]:
    """Apply ``PATH=VALUE`` overrides (``--set``).

    ``VALUE`` is a number (SI unit of the path, see ``stariss-jax params``), a quantity with its unit
    (``"5 deg"``), or a JSON/TOML list. Paths ``config.KEY`` set the static configuration.
    """
    for item in assignments:
        if "=" not in item:
            raise CaseError(f"--set '{item}': expected PATH=VALUE")
        path, raw = (s.strip() for s in item.split("=", 1))
        try:
            val = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            val = raw
        if path.startswith("config."):
            config = _config_from({path.split(".", 1)[1]: val}, config)
            continue
        schema = schema_for(params)
        if path not in schema or schema[path][1] is None:
            raise CaseError(f"--set '{path}': unknown or file-only parameter path (see 'stariss-jax params CASE')")
        unit = schema[path][0]
        if isinstance(val, (int, float, list)) and not isinstance(val, bool):
            val = {"value": val, "unit": "" if unit == "1" else unit}
        arr = _convert(path, val, schema)
        if path.endswith("inertia"):
            _check_inertia(path, arr)
        params = set_path(params, path, arr)
    check_consistent(params, config)
    return params, config


def check_consistent(params: Params, config: Config) -> None:
    """Raise ``CaseError`` when ``config.array_model`` does not match the kind of ``params.arrays``."""
    flex = isinstance(params.arrays, FlexArrayParams)
    if flex != (config.array_model != "rigid"):
        have = "flexible (modal data)" if flex else "rigid (mass, inertia, cg)"
        raise CaseError(
            f"field 'config.array_model': '{config.array_model}' does not match the case's [arrays] section, which "
            f"describes {have} arrays; switch between rigid and flexible arrays in the case file"
        )


def describe_params(params: Params) -> list[tuple[str, object, str]]:
    """(path, value as nested list, SI unit) for every parameter path, in schema order."""
    rows = []
    for path, (unit, _, _) in schema_for(params).items():
        rows.append((path, np.asarray(get_path(params, path)).tolist(), unit))
    return rows
