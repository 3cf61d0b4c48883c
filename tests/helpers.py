"""Shared test helpers: central finite differences and pytree comparison."""

from __future__ import annotations

import numpy as np


def central_difference(fun, x: float, h: float) -> float:
    """Second-order central difference of a scalar function ``fun`` at ``x`` with step ``h``."""
    return (float(fun(x + h)) - float(fun(x - h))) / (2.0 * h)


def rel_err(a, b, floor: float = 0.0) -> float:
    """Max-norm relative difference ``|a-b|_inf / max(|b|_inf, floor)``."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), floor, 1e-300))
