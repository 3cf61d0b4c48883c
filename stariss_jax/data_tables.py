"""Loader for the report's transcribed structural tables in ``data/structures/<name>/*.csv``.

File format (see ``data/structures/phase1-rollup/README.md``):

- lines starting with ``#`` are provenance comments;
- the first other line is the header, one ``name [unit]`` per column; ``[-]`` is a dimensionless number,
  ``[%]`` a percentage (SI value is the fraction), ``[text]`` a text column, anything else a unit expression
  read by :func:`stariss_jax.units.parse_unit` (``lb`` is pound-force, ``lb-s^2/in`` the report's mass unit);
- values are the report's printed values (after the OCR fixes documented in the folder's README), in the
  report's units. An empty cell of a numeric column reads as NaN.

:func:`load_table` converts every numeric column to SI once, here at the boundary, and keeps the printed
values beside the SI ones.
"""

from __future__ import annotations

import csv
import re
from pathlib import Path

import numpy as np

from stariss_jax.paths import data_dir
from stariss_jax.units import UnitError, format_dims, parse_unit

_HEADER = re.compile(r"^\s*([^\[\]]+?)\s*\[([^\[\]]*)\]\s*$")


class Table(dict):
    """Columns of one CSV: ``table[col]`` is the SI array (text columns: array of str).

    Attributes:
        printed: column name -> values as printed in the report (report units).
        units: column name -> unit written in the header (``"text"`` for text columns).
        si_dims: column name -> SI dimension string (e.g. ``"kg*m^2"``), ``"1"`` for pure numbers.
        factor: column name -> multiplier from printed unit to SI.
        comments: the ``#`` provenance lines of the file, without the ``#``.
        path: the file read.
    """

    def __init__(self, path: Path):
        super().__init__()
        self.path = path
        self.printed: dict[str, np.ndarray] = {}
        self.units: dict[str, str] = {}
        self.si_dims: dict[str, str] = {}
        self.factor: dict[str, float] = {}
        self.comments: list[str] = []

    @property
    def n_rows(self) -> int:
        return len(next(iter(self.printed.values()))) if self.printed else 0


def _unit_factor(unit: str, field: str) -> tuple[float, str]:
    if unit in ("-", "1", ""):
        return 1.0, "1"
    if unit == "%":
        return 0.01, "1"
    factor, dims = parse_unit(unit, field)
    return factor, format_dims(dims)


def read_csv(path: str | Path) -> Table:
    """Read one transcribed table.

    Args:
        path: CSV file in the format described in the module docstring.

    Returns:
        :class:`Table` of SI columns with the printed values, units and comments beside them.

    Raises:
        UnitError: a header cell without ``[unit]``, or with an unknown unit.
        ValueError: a row with the wrong number of cells, or a non-numeric cell in a numeric column.
    """
    path = Path(path)
    table = Table(path)
    with path.open(newline="", encoding="utf-8") as fh:
        lines = fh.read().splitlines()
    body = []
    for line in lines:
        if line.startswith("#"):
            table.comments.append(line[1:].strip())
        elif line.strip():
            body.append(line)
    if not body:
        raise ValueError(f"{path}: no header line")
    rows = list(csv.reader(body))
    header, data = rows[0], rows[1:]
    names = []
    for cell in header:
        m = _HEADER.match(cell)
        if m is None:
            raise UnitError(f"{path}: header cell {cell!r} must read 'name [unit]'")
        names.append(m.group(1))
        table.units[m.group(1)] = m.group(2).strip()
    if len(set(names)) != len(names):
        raise ValueError(f"{path}: duplicate column names in {names}")
    for row in data:
        if len(row) != len(names):
            raise ValueError(f"{path}: row {row} has {len(row)} cells, header has {len(names)}")
    for j, name in enumerate(names):
        unit = table.units[name]
        cells = [r[j].strip() for r in data]
        if unit == "text":
            arr = np.asarray(cells, dtype=str)
            table.printed[name] = arr
            table[name] = arr
            table.si_dims[name] = "text"
            table.factor[name] = 1.0
            continue
        try:
            vals = np.asarray([float(c) if c else np.nan for c in cells], dtype=float)
        except ValueError as exc:
            raise ValueError(f"{path}: column {name!r} has a non-numeric cell: {exc}") from exc
        factor, dims = _unit_factor(unit, f"{path.name}:{name}")
        table.printed[name] = vals
        table[name] = vals * factor
        table.si_dims[name] = dims
        table.factor[name] = factor
    return table


def structures_dir() -> Path:
    """Folder ``data/structures`` holding one sub-folder per report structure."""
    return data_dir() / "structures"


def list_tables() -> list[str]:
    """Names ``"<structure>/<file stem>"`` of every transcribed table, sorted."""
    root = structures_dir()
    return sorted(str(p.relative_to(root).with_suffix("")) for p in root.glob("*/*.csv"))


def load_table(name: str) -> Table:
    """Load ``data/structures/<name>.csv``, e.g. ``load_table("phase1-rollup/table_5_5_interaction_modes")``.

    Returns:
        :class:`Table` (a ``dict[str, np.ndarray]`` of SI columns; ``.printed`` holds the report's values).

    Raises:
        KeyError: naming the unknown table and listing the known ones.
    """
    path = structures_dir() / f"{name}.csv"
    if not path.is_file():
        raise KeyError(f"unknown structural table {name!r}; known: {list_tables()}")
    return read_csv(path)
