"""Parameter declarations: every tunable leaf of the simulation's ``Params`` is declared once, on its field.

A Params class (an ``equinox.Module``) declares each float leaf with :func:`param`::

    class DriverParams(eqx.Module):
        mass: jax.Array = param("kg", (2,), "driver masses", positive=True)

The declaration (:class:`ParamSpec`: SI unit, shape, positivity or interval, a one-line description, where the
value comes from) is kept as the field's metadata. Everything that needs to know about a parameter reads it from
there: the case loader (unit conversion, shape and range checks, :mod:`stariss_jax.sim.case`), ``stariss-jax
params``, ``--set``, the path checks of ``sweep`` and ``sensitivity``, and the table in ``docs/parameters.md``
(:mod:`stariss_jax.sim.param_docs`).

Shapes may name symbolic dimensions (``("n_points", 3)``) for sizes that come from data (mass points, modes,
jets); :meth:`ParamSpec.bind` checks a concrete shape against the declaration and returns the sizes it binds.

This module is at the package's top level (it imports no other stariss_jax module) so that ``bodies`` and
``control`` can declare their parameters without importing ``sim``.
"""

from __future__ import annotations

import dataclasses
from typing import Literal

import equinox as eqx

#: Key of the :class:`ParamSpec` in a field's metadata.
PARAM_KEY = "stariss_param"

#: Where a leaf's value comes from: ``"case"`` a case-file key (also ``--set``), ``"data"`` a data file named by
#: the case (modal data: differentiable and sweepable, not settable one value at a time), ``"derived"``
#: overwritten at run time from other parameters (neither settable nor a meaningful study variable).
Source = Literal["case", "data", "derived"]


@dataclasses.dataclass(frozen=True)
class ParamSpec:
    """Declaration of one parameter leaf.

    Attributes:
        unit: SI unit expression of the stored value (:mod:`stariss_jax.units`; ``"1"`` = dimensionless). Case
            files may give any unit of the same dimension.
        shape: shape of the leaf; ints, or names of dimensions set by data (``"n_points"``, ``"n_modes"``,
            ``"n_jets"``).
        doc: one-line description (frame, meaning, report section).
        positive: every element must be > 0.
        interval: ``(lo, hi)``: every element must satisfy ``lo <= x < hi`` (``hi`` may be ``inf``).
        inertia: the value holds inertia matrices (..., 3, 3): symmetric, positive definite, triangle inequality.
        source: see :data:`Source`.
        default: value in ``unit`` a case file may leave out (``None``: required, or the group's own default).
        broadcast: a case value may be given with fewer dimensions and is broadcast to ``shape`` (one value for
            every array or mode).
    """

    unit: str
    shape: tuple[int | str, ...]
    doc: str
    positive: bool = False
    interval: tuple[float, float] | None = None
    inertia: bool = False
    source: Source = "case"
    default: float | None = None
    broadcast: bool = False

    def bind(self, shape: tuple[int, ...], where: str, sizes: dict[str, int] | None = None) -> dict[str, int]:
        """Check a concrete ``shape`` against the declared one and return the symbolic sizes.

        ``sizes`` (updated in place when given) holds sizes already bound by other leaves, e.g. ``n_points`` from
        ``point_position`` when checking ``shapes``.

        Raises:
            ValueError: naming ``where`` when the rank or a fixed size differs, or a symbol's size differs from
                the one already bound.
        """
        shape = tuple(int(n) for n in shape)
        sizes = {} if sizes is None else sizes
        known = dict(sizes)
        bad = len(shape) != len(self.shape)
        for want, got in zip(self.shape, shape):
            if isinstance(want, str):
                bad |= known.setdefault(want, got) != got
            else:
                bad |= want != got
        if bad:
            bound = ", ".join(f"{k} = {v}" for k, v in sizes.items() if k in self.shape)
            raise ValueError(f"field '{where}': expected shape {self.shape_text()}"
                             f"{f' with {bound}' if bound else ''}, got {shape}")
        sizes.update(known)
        return sizes

    def concrete(self, sizes: dict[str, int] | None = None) -> tuple[int, ...]:
        """The shape with symbolic dimensions replaced from ``sizes`` (``KeyError`` naming a missing one)."""
        sizes = sizes or {}
        return tuple(sizes[d] if isinstance(d, str) else d for d in self.shape)

    def shape_text(self) -> str:
        return "(" + ", ".join(str(d) for d in self.shape) + ("," if len(self.shape) == 1 else "") + ")"

    def constraint_text(self) -> str:
        """``"> 0"``, ``"in [0, 1)"``, ``"inertia"`` or ``""``, for tables and messages."""
        parts = []
        if self.positive:
            parts.append("> 0")
        if self.interval is not None:
            lo, hi = self.interval
            parts.append(f"in [{lo:g}, {hi:g})")
        if self.inertia:
            parts.append("inertia matrix")
        return ", ".join(parts)


def param(unit: str, shape: tuple[int | str, ...] = (), doc: str = "", *, positive: bool = False,
          interval: tuple[float, float] | None = None, inertia: bool = False, source: Source = "case",
          case_default: float | None = None, broadcast: bool = False, **field_kwargs):
    """Declare a parameter leaf: an ``equinox.field`` carrying its :class:`ParamSpec` as metadata.

    ``field_kwargs`` (``default``, ``converter``) pass through to :func:`equinox.field`; ``case_default`` is the
    value (in ``unit``) a case file may leave out, :attr:`ParamSpec.default`.
    """
    if not doc:
        raise ValueError("param(): every parameter needs a one-line description (doc=...)")
    spec = ParamSpec(unit=unit, shape=tuple(shape), doc=doc, positive=positive, interval=interval,
                     inertia=inertia, source=source, default=case_default, broadcast=broadcast)
    return eqx.field(metadata={PARAM_KEY: spec}, **field_kwargs)


def declared(cls) -> dict[str, ParamSpec]:
    """Field name -> :class:`ParamSpec` for the declared leaves of a Params class (in field order)."""
    return {f.name: f.metadata[PARAM_KEY] for f in dataclasses.fields(cls) if PARAM_KEY in f.metadata}


class UndeclaredParameter(TypeError):
    """A leaf of a Params tree without a :func:`param` declaration."""


def spec_tree(tree, prefix: str = "") -> dict[str, ParamSpec]:
    """Dotted path -> :class:`ParamSpec` for every leaf of a Params instance (nested ``eqx.Module`` groups).

    Raises:
        UndeclaredParameter: naming the path of a leaf whose field has no declaration.
    """
    out: dict[str, ParamSpec] = {}
    for f in dataclasses.fields(tree):
        value = getattr(tree, f.name)
        path = f"{prefix}{f.name}"
        if isinstance(value, eqx.Module):
            out.update(spec_tree(value, path + "."))
        elif PARAM_KEY in f.metadata:
            out[path] = f.metadata[PARAM_KEY]
        else:
            raise UndeclaredParameter(f"parameter '{path}' ({type(tree).__name__}.{f.name}) has no param() declaration")
    return out
