"""Units at the input boundary: parse ``"<number> <unit>"`` or ``{value = ..., unit = "..."}`` into SI.

The report uses English engineering units (lb = pound-force, in, ft, slug, lb-s^2/in). Inside the package
everything is SI (m, kg, s, N, rad). A unit expression is a product/quotient of symbols with integer powers,
e.g. ``"slug*ft^2"``, ``"lb-s^2/in"`` (``-`` and ``*`` both multiply), ``"lb*in^2"``, ``"deg/s"``.

Dimensions are tracked as exponents of (mass, length, time, angle, current); a field that expects one
dimension and receives another raises :class:`UnitError` naming the field.
"""

from __future__ import annotations

import re

import numpy as np

#: Dimension exponents (M, L, T, angle, current) and SI factor of each unit symbol.
_G0 = 9.80665  # m/s^2, standard gravity (defines lbf from lbm)
_LBM = 0.45359237  # kg
_LBF = _LBM * _G0  # N
_IN = 0.0254  # m
_FT = 0.3048  # m
UNITS: dict[str, tuple[float, tuple[int, int, int, int, int]]] = {
    "1": (1.0, (0, 0, 0, 0, 0)),
    "-": (1.0, (0, 0, 0, 0, 0)),
    "m": (1.0, (0, 1, 0, 0, 0)),
    "km": (1e3, (0, 1, 0, 0, 0)),
    "cm": (1e-2, (0, 1, 0, 0, 0)),
    "mm": (1e-3, (0, 1, 0, 0, 0)),
    "in": (_IN, (0, 1, 0, 0, 0)),
    "ft": (_FT, (0, 1, 0, 0, 0)),
    "nmi": (1852.0, (0, 1, 0, 0, 0)),
    "kg": (1.0, (1, 0, 0, 0, 0)),
    "g": (1e-3, (1, 0, 0, 0, 0)),
    "lbm": (_LBM, (1, 0, 0, 0, 0)),
    "slug": (_LBF / _FT, (1, 0, 0, 0, 0)),
    "s": (1.0, (0, 0, 1, 0, 0)),
    "sec": (1.0, (0, 0, 1, 0, 0)),
    "min": (60.0, (0, 0, 1, 0, 0)),
    "hr": (3600.0, (0, 0, 1, 0, 0)),
    "ms": (1e-3, (0, 0, 1, 0, 0)),
    "N": (1.0, (1, 1, -2, 0, 0)),
    "lb": (_LBF, (1, 1, -2, 0, 0)),
    "lbf": (_LBF, (1, 1, -2, 0, 0)),
    "oz": (_LBF / 16.0, (1, 1, -2, 0, 0)),
    "J": (1.0, (1, 2, -2, 0, 0)),
    "W": (1.0, (1, 2, -3, 0, 0)),
    "rad": (1.0, (0, 0, 0, 1, 0)),
    "deg": (np.pi / 180.0, (0, 0, 0, 1, 0)),
    "rev": (2.0 * np.pi, (0, 0, 0, 1, 0)),
    "rpm": (2.0 * np.pi / 60.0, (0, 0, -1, 1, 0)),
    "Hz": (1.0, (0, 0, -1, 0, 0)),
    "A": (1.0, (0, 0, 0, 0, 1)),
    "V": (1.0, (1, 2, -3, 0, -1)),
    "ohm": (1.0, (1, 2, -3, 0, -2)),
}

_DIM_NAMES = ("kg", "m", "s", "rad", "A")


class UnitError(ValueError):
    """A quantity with a malformed or dimensionally wrong unit; the message names the field."""


def parse_unit(expr: str, field: str = "?") -> tuple[float, tuple[int, ...]]:
    """Return (SI factor, dimension exponents) of a unit expression.

    Angles are treated as a dimension of their own so that ``deg`` is never mistaken for a pure number;
    fields whose physics is angle-free in SI (rad/s for a rate) still list the angle exponent explicitly.
    """
    s = expr.strip().replace(" ", "")
    if s in ("", "1", "-", "none"):
        return 1.0, (0, 0, 0, 0, 0)
    factor = 1.0
    dims = np.zeros(5, dtype=int)
    # split into numerator / denominator groups on '/'
    parts = s.split("/")
    for k, part in enumerate(parts):
        sign = 1 if k == 0 else -1
        for tok in re.split(r"\*|·|(?<!\^)-", part):
            if not tok or tok == "1":
                continue
            m = re.fullmatch(r"([A-Za-z]+)(?:\^?(-?\d+))?", tok)
            if m is None or m.group(1) not in UNITS:
                raise UnitError(f"field '{field}': unknown unit '{tok}' in '{expr}' (known: {sorted(UNITS)})")
            f, d = UNITS[m.group(1)]
            p = int(m.group(2)) if m.group(2) else 1
            factor *= f ** (sign * p)
            dims += sign * p * np.asarray(d)
    return factor, tuple(int(x) for x in dims)


def dims_of(expr: str) -> tuple[int, ...]:
    """Dimension exponents of a unit expression (for declaring what a field expects)."""
    return parse_unit(expr, "<schema>")[1]


def format_dims(d) -> str:
    parts = [f"{n}^{p}" if p != 1 else n for n, p in zip(_DIM_NAMES, d) if p]
    return "*".join(parts) if parts else "1"


def quantity_to_si(value, field: str, expect: str | None) -> np.ndarray:
    """Convert a case-file quantity to an SI float array.

    Args:
        value: ``"<number> <unit>"``, ``{value = number|array, unit = "..."}``, or a bare number (only when
            ``expect`` is dimensionless or ``None``).
        field: dotted path of the field, used in error messages.
        expect: unit expression whose dimension the field requires (e.g. ``"kg*m^2"``), or ``None`` to accept a
            bare dimensionless number.

    Returns:
        Float64 array in SI units (angles in rad).

    Raises:
        UnitError: malformed value, unknown unit, missing unit, or a dimension other than ``expect``'s.
    """
    want = dims_of(expect) if expect else (0, 0, 0, 0, 0)
    if isinstance(value, dict):
        if "value" not in value or "unit" not in value:
            raise UnitError(f"field '{field}': a quantity table needs keys 'value' and 'unit', got {sorted(value)}")
        raw, unit = value["value"], str(value["unit"])
    elif isinstance(value, str):
        m = re.fullmatch(r"\s*([-+0-9.eE]+)\s*(.*)", value)
        if m is None:
            raise UnitError(f"field '{field}': cannot read quantity '{value}' (write e.g. \"12.5 ft\")")
        try:
            raw = float(m.group(1))
        except ValueError as exc:
            raise UnitError(f"field '{field}': cannot read number in '{value}'") from exc
        unit = m.group(2)
    elif isinstance(value, (int, float, list)) and not isinstance(value, bool):
        if any(want):
            raise UnitError(
                f"field '{field}': a unit is required (expected dimension {format_dims(want)}, e.g. "
                f"\"{value} {expect}\")"
            )
        raw, unit = value, ""
    else:
        raise UnitError(f"field '{field}': unsupported value {value!r}")
    try:
        arr = np.asarray(raw, dtype=float)
    except (TypeError, ValueError) as exc:
        raise UnitError(f"field '{field}': value {raw!r} is not numeric") from exc
    factor, dims = parse_unit(unit, field)
    if tuple(dims) != tuple(want):
        raise UnitError(
            f"field '{field}': unit '{unit}' has dimension {format_dims(dims)}, expected {format_dims(want)}"
            f" (like '{expect}')"
        )
    if not np.all(np.isfinite(arr)):
        raise UnitError(f"field '{field}': non-finite value {raw!r}")
    return arr * factor


def values_to_si(text: str, field: str, expect: str) -> tuple[np.ndarray, np.ndarray, str]:
    """A comma-separated list of numbers with an optional unit, e.g. ``"0,2,4,8,12rpm"``, in SI.

    Each item is ``NUMBER`` or ``NUMBER UNIT`` (space optional). The unit of the LAST item applies to every item
    written without one (``"0,2,4,8,12rpm"`` = five values in rpm); items with their own unit keep it; with no unit
    anywhere the values are in ``expect``, the field's SI unit. Every unit must have ``expect``'s dimension.

    Args:
        text: the list. field: what the error names (e.g. ``--values``). expect: the field's SI unit expression.

    Returns:
        ``(si, shown, unit)``: the SI values (n,), and the values as written with the unit they share (``shown``
        in ``unit``; the SI values and ``expect`` when the items use different units).

    Raises:
        UnitError: naming ``field``, for an empty list, an unreadable item or a unit of another dimension.
    """
    items = [s.strip() for s in text.split(",") if s.strip()]
    if not items:
        raise UnitError(f"field '{field}': expected comma-separated numbers, got '{text}'")
    parsed = []
    for item in items:
        m = re.fullmatch(r"([-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?)\s*(.*)", item)
        if m is None:
            raise UnitError(f"field '{field}': cannot read '{item}' in '{text}' (write e.g. \"0,2,4 rpm\")")
        parsed.append((float(m.group(1)), m.group(2).strip()))
    last = parsed[-1][1]
    si, units = [], []
    for num, unit in parsed:
        unit = unit or last
        units.append(unit)
        if unit:
            si.append(float(quantity_to_si(f"{num} {unit}", field, expect)))
        else:
            si.append(float(quantity_to_si({"value": num, "unit": expect}, field, expect)))
    si = np.asarray(si)
    if len(set(units)) == 1 and units[0]:
        return si, np.asarray([p[0] for p in parsed]), units[0]
    return si, si.copy(), expect
