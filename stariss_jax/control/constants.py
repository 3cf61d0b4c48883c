"""The control constants of ``data/control/constants.toml``, loaded once and converted to SI.

That file is the single declaration of every report value and documented assumption the control models use as
a default (sections 3 and 4.1.5 of NASA CR-112145; each entry carries its ``source``: a report line or
"assumption"/"design"). The ``Params`` classes of :mod:`stariss_jax.control` and the actuator defaults of
:mod:`stariss_jax.sim.actuators` take their defaults from here, so a value is changed in one place.

Entry format: ``key = { value = NUMBER or [NUMBERS], unit = "UNIT", source = "...", param = "FIELD" }``; ``unit``
is parsed by :func:`stariss_jax.units.parse_unit` (``"1"`` = dimensionless, ``"Hz"`` = 1/s, used for gains in
1/s and rates in rad/s).
"""

from __future__ import annotations

import functools
import sys
from pathlib import Path

from stariss_jax.paths import data_dir
from stariss_jax.units import UnitError, parse_unit

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


class ConstantsError(ValueError):
    """A malformed entry of the control-constants file; the message names the entry."""


def constants_path() -> Path:
    """``data/control/constants.toml`` of the data folder (:func:`stariss_jax.paths.data_dir`)."""
    return data_dir() / "control" / "constants.toml"


def _to_si(where: str, entry) -> float | tuple[float, ...]:
    if not isinstance(entry, dict) or "value" not in entry or "unit" not in entry:
        raise ConstantsError(f"entry '{where}': expected {{ value = ..., unit = \"...\", source = \"...\" }}")
    if not str(entry.get("source", "")).strip():
        raise ConstantsError(f"entry '{where}': no source (a report line, or 'assumption' / 'design')")
    try:
        factor = parse_unit(str(entry["unit"]), where)[0]
    except UnitError as exc:
        raise ConstantsError(str(exc)) from exc
    value = entry["value"]
    if isinstance(value, list):
        if not value or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
            raise ConstantsError(f"entry '{where}': value must be a number or a list of numbers")
        return tuple(float(v) * factor for v in value)
    if not isinstance(value, (int, float)) or isinstance(value, bool):
        raise ConstantsError(f"entry '{where}': value must be a number or a list of numbers, got {value!r}")
    return float(value) * factor


def load_constants(path: str | Path | None = None) -> dict[str, dict[str, float | tuple[float, ...]]]:
    """Every entry of the constants file in SI: ``{section: {key: value}}`` (a float, or a tuple for a list).

    Raises:
        ConstantsError: malformed TOML, an entry without value/unit/source, an unknown unit (naming the entry).
    """
    path = Path(path) if path is not None else constants_path()
    try:
        doc = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise ConstantsError(f"{path}: malformed TOML: {exc}") from exc
    out: dict[str, dict[str, float | tuple[float, ...]]] = {}
    for section, table in doc.items():
        if not isinstance(table, dict):
            raise ConstantsError(f"entry '{section}': expected a table of entries")
        out[section] = {key: _to_si(f"{section}.{key}", e) for key, e in table.items()}
    return out


@functools.lru_cache(maxsize=None)
def _default_file() -> tuple[dict, dict]:
    """(raw document, SI values) of the default file, read once per process."""
    doc = tomllib.loads(constants_path().read_text())
    return doc, load_constants()


def param_defaults(section: str) -> dict[str, float | tuple[float, ...]]:
    """``{Params field: SI default}`` of the entries of ``[section]`` that name a ``param`` (a copy)."""
    doc, si = _default_file()
    return {e["param"]: si[section][key] for key, e in doc.get(section, {}).items() if "param" in e}


def value(section: str, key: str) -> float | tuple[float, ...]:
    """One entry of the default file in SI (``value("jets", "thrust")`` = 10 lb in N)."""
    si = _default_file()[1]
    if key not in si.get(section, {}):
        raise ConstantsError(f"entry '{section}.{key}' is not in {constants_path()}")
    return si[section][key]
