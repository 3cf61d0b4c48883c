"""Registry of verification cases used by ``stariss-jax verify`` and by the tests.

Each case is registered with its expected run time ``expected_s``: the CPU time (user + system) of the case at
full size run alone in a fresh process (importing JAX and compiling included), measured with
``studies/benchmarks/time_verify_cases.py`` on the development machine (2 x86 cores shared with other jobs,
load average 10-14; CPU time rather than wall time because the wall time there grew 2-5x with the load, the
CPU time is close to the wall time on an idle core). ``docs/verify.md`` describes the quick set and the
reduced sizes.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import math
import pkgutil
from typing import Callable

#: Cases whose expected run time (full size) is at most this many seconds form the quick set: what
#: ``stariss-jax verify`` runs when no id is given.
QUICK_LIMIT_S = 20.0


@dataclasses.dataclass(frozen=True)
class Case:
    """One registered verification case.

    Attributes:
        id: case identifier, e.g. ``"table-6-1"``.
        fn: ``fn(reduced: bool = False) -> list[Row]``; ``reduced=True`` runs a smaller size of the same
            comparison (fewer steps, shorter horizon, fewer modes or samples) against the same reference.
        description: one line for ``stariss-jax verify --list``.
        expected_s: expected run time [s] of the full-size case run alone in a fresh process (compilation
            included): CPU time measured on the development machine (module docstring); ``None`` when not
            measured.
    """

    id: str
    fn: Callable[..., list["Row"]]
    description: str
    expected_s: float | None

    @property
    def quick(self) -> bool:
        """Whether the case belongs to the quick set (``expected_s <= QUICK_LIMIT_S``)."""
        return self.expected_s is not None and self.expected_s <= QUICK_LIMIT_S


_CASES: dict[str, Case] = {}


@dataclasses.dataclass(frozen=True)
class Row:
    """One compared quantity of a verification case.

    Attributes:
        id: case identifier, e.g. ``"table-6-1"``.
        quantity: what is compared, with its unit, e.g. ``"mode 2 frequency ratio [-]"``.
        ours: value computed by stariss-jax.
        reference: independent value (report table, closed form, scipy, NumPy reference).
        tol: tolerance on ``rel_err``.
        rel_err: ``|ours - reference| / max(|reference|, scale)``; computed when not given.
        scale: absolute floor of the denominator (use it when the reference is ~0).
    """

    id: str
    quantity: str
    ours: float
    reference: float
    tol: float
    rel_err: float | None = None
    scale: float = 0.0

    def __post_init__(self):
        if self.rel_err is None:
            denom = max(abs(float(self.reference)), float(self.scale))
            err = abs(float(self.ours) - float(self.reference))
            object.__setattr__(self, "rel_err", err / denom if denom > 0 else err)

    @property
    def passed(self) -> bool:
        return bool(math.isfinite(self.rel_err) and self.rel_err <= self.tol)

    def as_dict(self) -> dict:
        return {
            "id": self.id,
            "quantity": self.quantity,
            "ours": float(self.ours),
            "reference": float(self.reference),
            "rel_err": float(self.rel_err),
            "tol": float(self.tol),
            "pass": self.passed,
        }


def register(case_id: str, description: str = "", *, expected_s: float | None = None):
    """Decorator: register ``fn(reduced: bool = False) -> list[Row]`` as verification case ``case_id``.

    Args:
        case_id: the id ``stariss-jax verify`` takes.
        description: one line (default: the first line of the function's docstring).
        expected_s: expected run time [s] at full size, run alone in a fresh process, compilation included
            (the ``cpu_s`` of ``studies/benchmarks/time_verify_cases.py``); it decides the quick set
            (:data:`QUICK_LIMIT_S`) and is shown by ``stariss-jax verify --list``.

    Raises:
        ValueError: a case registered twice, a function without the ``reduced`` parameter, or a negative
            ``expected_s``.
    """

    def deco(fn):
        if case_id in _CASES:
            raise ValueError(f"verification case {case_id!r} registered twice")
        if "reduced" not in inspect.signature(fn).parameters:
            raise ValueError(f"verification case {case_id!r}: its function must take a 'reduced' argument")
        if expected_s is not None and not (math.isfinite(expected_s) and expected_s >= 0):
            raise ValueError(f"verification case {case_id!r}: expected_s must be a finite number >= 0, "
                             f"got {expected_s!r}")
        doc_lines = (fn.__doc__ or "").strip().splitlines()
        _CASES[case_id] = Case(case_id, fn, description or (doc_lines[0] if doc_lines else ""),
                               None if expected_s is None else float(expected_s))
        return fn

    return deco


def _discover() -> None:
    import stariss_jax.verify as pkg

    for mod in pkgutil.iter_modules(pkg.__path__):
        if mod.name.startswith("cases_"):
            importlib.import_module(f"stariss_jax.verify.{mod.name}")


def all_cases() -> dict[str, str]:
    """Map of case id to one-line description, in registration order."""
    _discover()
    return {k: c.description for k, c in _CASES.items()}


def case_list() -> list[Case]:
    """The registered cases, in registration order."""
    _discover()
    return list(_CASES.values())


def quick_case_ids() -> list[str]:
    """Ids of the quick set (expected full-size time <= :data:`QUICK_LIMIT_S`), in registration order."""
    return [c.id for c in case_list() if c.quick]


def run_cases(ids: list[str] | None = None, *, reduced: bool = False) -> list[Row]:
    """Run the named cases (all when ``ids`` is empty) and return their rows.

    Args:
        ids: case ids; every registered case when empty or ``None``.
        reduced: run each case at its reduced size (the size the test suite uses).

    Raises:
        KeyError: naming an unknown case id.
    """
    _discover()
    ids = list(ids) if ids else list(_CASES)
    unknown = [i for i in ids if i not in _CASES]
    if unknown:
        raise KeyError(f"unknown verification case(s) {unknown}; known: {sorted(_CASES)}")
    rows: list[Row] = []
    for i in ids:
        rows.extend(_CASES[i].fn(reduced=reduced))
    return rows


def table_6_1() -> dict:
    """Table 6-1 of the report (``data/verification/table_6_1.csv``, lines 4951-4963) as
    ``{"free_free": [5], "cantilever": [5], "coupled": {N: [N values]}}`` (frequency ratios, symmetric modes)."""
    import csv

    from stariss_jax.paths import data_dir

    with open(data_dir() / "verification" / "table_6_1.csv") as fh:
        rows = list(csv.reader(line for line in fh if not line.startswith("#")))[1:]
    cols = list(zip(*rows))
    coupled = {n: [float(v) for v in cols[2 + n] if v] for n in range(1, 6)}
    return {"free_free": [float(v) for v in cols[1]], "cantilever": [float(v) for v in cols[2]], "coupled": coupled}
