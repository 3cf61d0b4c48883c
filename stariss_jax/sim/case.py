"""Case files (TOML) -> ``(Params, Config)``, with units converted once to SI and every error naming its field.

A case has the sections ``[case]``, ``[config]``, ``[station]``, ``[drivers]``, ``[arrays]``, ``[acs]``, ``[ocs]``,
``[orbit]``, ``[sun]``, ``[guidance]``, ``[initial]``. Quantities carry units: ``"200 s"`` or
``{ value = [..], unit = "slug*ft^2" }`` (see :mod:`stariss_jax.units`). Per-driver quantities are lists of
two. Built-in cases live in ``data/cases/NAME.toml``.

Nothing here lists parameters: the keys of each section, their SI units, shapes, ranges and defaults are the
field declarations of the ``Params`` classes (:func:`stariss_jax.params_spec.param`), read through
:func:`schema_for` / :func:`~stariss_jax.params_spec.declared`. The optional sections ``[cmg3pm]``, ``[rcs16]``,
``[rcs6]``, ``[wobble]``, ``[ocs_bb]`` start from :data:`OPTIONAL_GROUPS`' defaults.
"""

from __future__ import annotations

import dataclasses
import hashlib
import sys
import typing
from pathlib import Path

import jax.numpy as jnp
import numpy as np

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from stariss_jax.bodies.flexible import FlexArrayParams
from stariss_jax.bodies.rigid import RigidArrayParams
from stariss_jax.params_spec import ParamSpec, UndeclaredParameter, declared, spec_tree
from stariss_jax.paths import cases_dir, data_search_path
from stariss_jax.sim import actuators
from stariss_jax.multibody.fixed import FixedAppendageParams, no_fixed_appendages
from stariss_jax.sim.model import Config, Params, get_path, set_path
from stariss_jax.units import UnitError, quantity_to_si


class CaseError(ValueError):
    """A malformed or physically inconsistent case file; the message names the field."""


#: Params groups a case may leave out or give in part (the full actuators, issue 5): group -> factory of its
#: defaults (report values, or documented assumptions: docs/control.md, data/control/). Every other group of
#: ``Params`` is a required section whose declared case keys are all required unless they declare a default.
OPTIONAL_GROUPS = {
    "cmg3pm": actuators.default_cmg3pm,
    "rcs16": actuators.default_rcs16,
    "rcs6": actuators.default_rcs6,
    "wobble": actuators.default_wobble,
    "ocs_bb": actuators.default_ocs_bb,
}


def group_classes(array_model: str = "rigid") -> dict[str, type]:
    """``Params`` group name -> its class (from ``Params``' annotations), ``arrays`` chosen by ``array_model``."""
    hints = typing.get_type_hints(Params)
    out = {}
    for f in dataclasses.fields(Params):
        if f.name == "arrays":
            out[f.name] = RigidArrayParams if array_model == "rigid" else FlexArrayParams
        else:
            out[f.name] = hints[f.name]
    return out


def schema_for(params: Params) -> dict[str, ParamSpec]:
    """Dotted path -> declaration (:class:`~stariss_jax.params_spec.ParamSpec`) of every leaf of ``params``.

    Derived from the field declarations of the loaded tree, so it has the flexible-array paths exactly when
    ``params.arrays`` is flexible, and the actuator groups' paths (jets sized by the case's jet sets).
    """
    try:
        return spec_tree(params)
    except UndeclaredParameter as exc:  # pragma: no cover - guarded by tests/test_params_spec.py
        raise CaseError(str(exc)) from exc


def spec_of(params: Params, path: str, use: str) -> ParamSpec:
    """The declaration of ``path`` in ``params`` for ``use`` (``"--set"``, ``"--param"``, ``"--wrt"``).

    ``--set`` accepts case keys; ``--param``/``--wrt`` (sweep, sensitivity) accept every leaf that is a real
    input of the run (case keys and modal data), not the ones overwritten at run time.

    Raises:
        CaseError: naming ``path`` when the loaded case has no such leaf or it cannot be used that way.
    """
    return spec_in(schema_for(params), path, use)


def spec_in(schema: dict, path: str, use: str) -> ParamSpec:
    """:func:`spec_of` over a given ``schema`` (public path -> declaration), for any station formulation."""
    if path not in schema:
        group = path.split(".", 1)[0]
        near = sorted(p for p in schema if p.startswith(group + "."))
        hint = f" (paths of '{group}': {', '.join(near)})" if near else ""
        raise CaseError(f"{use} '{path}': unknown parameter path for this case{hint}; see 'stariss-jax params CASE'")
    spec = schema[path]
    if spec.source == "derived":
        raise CaseError(f"{use} '{path}': derived at run time, not an input ({spec.doc})")
    if use == "--set" and spec.source != "case":
        raise CaseError(f"{use} '{path}': comes from a data file ({spec.doc}); change the file in the case instead")
    return spec


_CONFIG_TIME = {"dt", "t_end", "t_acquire"}
_CONFIG_KEYS = {f.name for f in dataclasses.fields(Config)}
_CONFIG_CHOICES = {
    # the actuator choices come from the actuator registry (stariss_jax/sim/actuators/__init__.py)
    "controller": actuators.choices("controller") + ("none",),
    "ocs": actuators.choices("ocs") + ("none",),
    "cmg_desat": ("none",) + actuators.choices("cmg_desat"),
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


def _convert(path: str, value, spec: ParamSpec, shape: tuple[int, ...]) -> np.ndarray:
    """A case-file or ``--set`` value of ``path`` -> SI float array of ``shape``, checked against ``spec``."""
    expect = None if spec.unit == "1" else spec.unit
    try:
        arr = quantity_to_si(value, path, expect)
    except UnitError as exc:
        raise CaseError(str(exc)) from exc
    if arr.shape != tuple(shape):
        try:
            if not spec.broadcast:
                raise ValueError
            arr = np.broadcast_to(arr, shape).copy()  # one value for both arrays / every mode
        except ValueError:
            raise CaseError(f"field '{path}': expected shape {tuple(shape)}, got {arr.shape}") from None
    check_value(path, arr, spec)
    return arr


def check_value(path: str, arr: np.ndarray, spec: ParamSpec) -> None:
    """Raise ``CaseError`` naming ``path`` when ``arr`` breaks ``spec`` (finite, positive, interval, inertia)."""
    arr = np.asarray(arr, dtype=float)
    shown = arr.tolist() if arr.size <= 12 else f"min {arr.min():g} (of {arr.size} values)"
    if not np.all(np.isfinite(arr)):
        raise CaseError(f"field '{path}': non-finite value {shown}")
    if spec.positive and np.any(arr <= 0):
        raise CaseError(f"field '{path}': must be positive, got {shown}")
    if spec.interval is not None:
        lo, hi = spec.interval
        if np.any(arr < lo) or np.any(arr >= hi):
            raise CaseError(f"field '{path}': must be in [{lo:g}, {hi:g}), got {shown}")
    if spec.inertia:
        _check_inertia(path, arr)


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
    """Build ``Params`` from a parsed case document (declared case keys required unless they have a default,
    unknown keys rejected; units, shapes and ranges from the field declarations, :mod:`stariss_jax.params_spec`).

    With ``config.array_model`` = ``"hybrid"``/``"synthetic"`` the ``[arrays]`` section describes flexible arrays
    (:func:`flex_arrays_from`); file names in it are relative to ``base_dir`` (the case file's folder).
    """
    model = doc.get("config", {}).get("array_model", "rigid")
    built = {}
    for g, cls in group_classes(model).items():
        if g == "fixed":
            built[g] = fixed_appendages_from(doc.get("fixed"))
        elif g in OPTIONAL_GROUPS:
            built[g] = _optional_group(doc, g)
        elif cls is FlexArrayParams:
            built[g] = flex_arrays_from(_group(doc, g), base_dir or Path.cwd())
        else:
            built[g] = _required_group(g, cls, _group(doc, g))
    return Params(**built)


def _case_keys(cls) -> dict[str, ParamSpec]:
    return {k: sp for k, sp in declared(cls).items() if sp.source == "case"}


def _check_keys(g: str, table: dict, known) -> None:
    for key in table:
        if key not in known:
            raise CaseError(f"field '{g}.{key}': unknown key (known: {sorted(known)})")


def _case_value(g: str, key: str, table: dict, spec: ParamSpec, shape) -> np.ndarray:
    """The value of ``g.key`` from its section (or the declared default), converted and checked."""
    path = f"{g}.{key}"
    if key in table:
        raw = table[key]
    elif spec.default is not None:
        raw = {"value": spec.default, "unit": spec.unit}
    else:
        raise CaseError(f"field '{path}' is missing (unit {spec.unit}, shape {spec.shape_text()}: {spec.doc})")
    return _convert(path, raw, spec, shape)


def _required_group(g: str, cls, table: dict):
    """A required section: every declared field of ``cls`` from the case (fixed shapes)."""
    specs = declared(cls)
    _check_keys(g, table, _case_keys(cls))
    values = {key: jnp.asarray(_case_value(g, key, table, sp, sp.concrete())) for key, sp in specs.items()}
    return cls(**values)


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
    flex_keys = _case_keys(FlexArrayParams)
    known = {"modal_data", "n_modes", "frame"} | set(flex_keys)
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
    data = {"point_position": f["point_position"], "point_mass": f["point_mass"],
            "shapes": f["shapes"][..., :n_modes], "frequency": f["frequency"][:n_modes]}
    if "frame" in table:
        C = np.asarray(table["frame"], dtype=float)
        if C.shape != (3, 3) or not np.allclose(C @ C.T, np.eye(3), atol=1e-9):
            raise CaseError("field 'arrays.frame': expected a 3x3 rotation matrix (data frame -> driver frame)")
    # both arrays get the same modal data: the declared shapes have a leading axis of 2
    values, sizes = {}, {}
    for key, spec in declared(FlexArrayParams).items():
        if spec.source != "data":
            continue
        arr = np.stack([data[key], data[key]])
        try:
            spec.bind(arr.shape, f"arrays.{key}", sizes)
            check_value(f"arrays.{key}", arr, spec)
        except (ValueError, CaseError) as exc:
            raise CaseError(f"field 'arrays.modal_data' ({found.name}): '{key}': {exc}") from exc
        values[key] = arr
    pm, shapes = data["point_mass"], data["shapes"]
    mu = np.einsum("k,kai,kai->i", pm, shapes, shapes)
    if np.any(mu <= 0):
        raise CaseError(f"field 'arrays.modal_data' ({found.name}): a mode shape has zero generalised mass")
    if "frame" in table:
        values["point_position"] = values["point_position"] @ C.T
        values["shapes"] = np.einsum("ab,jkbi->jkai", C, values["shapes"])
    file_damping = f.get("damping", np.zeros(f["frequency"].shape[0]))[:n_modes]
    for key, spec in flex_keys.items():
        shape = spec.concrete(sizes)
        if key == "damping" and key not in table:  # the modal data's ratios (0 when the file has none)
            values[key] = _convert("arrays.damping", {"value": file_damping.tolist(), "unit": "1"}, spec, shape)
        else:
            values[key] = _case_value("arrays", key, table, spec, shape)
    return FlexArrayParams(**{k: jnp.asarray(v) for k, v in values.items()})


def fixed_appendages_from(table) -> FixedAppendageParams:
    """The optional ``[fixed]`` section: rigid appendages fixed on the station, one list entry per appendage
    (``root``, ``cg`` as lists of 3-vectors, ``mass`` a list, ``inertia`` a list of 3x3 matrices, each with its
    unit). Without the section the station carries none."""
    if table is None:
        return no_fixed_appendages()
    if not isinstance(table, dict):
        raise CaseError("field 'fixed': expected a table")
    specs = _case_keys(FixedAppendageParams)
    _check_keys("fixed", table, specs)
    raw_mass = table.get("mass")
    if raw_mass is None:
        raise CaseError("field 'fixed.mass' is missing (one mass per fixed appendage)")
    values = raw_mass.get("value") if isinstance(raw_mass, dict) else raw_mass
    n = int(np.size(values))
    out = {}
    for key, spec in specs.items():
        out[key] = jnp.asarray(_case_value("fixed", key, table, spec, spec.concrete({"n_fixed": n})))
    return FixedAppendageParams(**out)


def _optional_group(doc: dict, g: str):
    """An actuator group: defaults, with the fields the case gives replaced (units converted, shapes checked).
    For the jet groups, a changed geometry without an explicit ``channel_map`` gets its channel map recomputed."""
    obj = OPTIONAL_GROUPS[g]()
    specs = _case_keys(type(obj))
    table = doc.get(g, {})
    if not isinstance(table, dict):
        raise CaseError(f"field '{g}': expected a table")
    _check_keys(g, table, specs)
    for key, val in table.items():
        shape = np.shape(getattr(obj, key))  # the default's shape (jets: sized by the jet set)
        obj = set_path(obj, key, _convert(f"{g}.{key}", val, specs[key], shape))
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
        spec = spec_of(params, path, "--set")
        if isinstance(val, (int, float, list)) and not isinstance(val, bool):
            val = {"value": val, "unit": "" if spec.unit == "1" else spec.unit}
        arr = _convert(path, val, spec, np.shape(get_path(params, path)))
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


def describe_params(params: Params) -> list[tuple[str, object, ParamSpec]]:
    """(path, value as nested list, declaration) for every leaf of ``params``, in declaration order."""
    return [(path, np.asarray(get_path(params, path)).tolist(), spec) for path, spec in schema_for(params).items()]
