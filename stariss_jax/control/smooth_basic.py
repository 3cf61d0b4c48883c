"""Exact and smooth saturation used by the simple controllers of issue 2."""

from __future__ import annotations

import jax.numpy as jnp


def saturate(x, limit, sharpness=None):
    """Clip ``x`` to ``[-limit, limit]``.

    ``sharpness=None`` gives the exact clip (reproduction runs). A float ``k`` gives the smooth form
    ``limit * tanh(x / limit)`` sharpened as ``limit * s / (1 + |s|^k)^(1/k)`` with ``s = x / limit``; it tends
    to the exact clip as ``k -> inf`` and has a continuous derivative everywhere (gradient studies).
    """
    if sharpness is None:
        return jnp.clip(x, -limit, limit)
    s = x / limit
    return limit * s / (1.0 + jnp.abs(s) ** sharpness) ** (1.0 / sharpness)
