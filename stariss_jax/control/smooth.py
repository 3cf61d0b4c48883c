"""Exact and smooth forms of the nonsmooth control elements (deadband, saturation, sign, step, relay, friction).

Every function takes ``smooth: bool`` (Python bool, static) and ``sharpness`` ``k`` (a float, unit 1/[x]).
The exact form reproduces the report's logic; the smooth form is C-infinity, converges to the exact form as
``k -> inf`` (pointwise, and uniformly away from the switching point), and is the one to differentiate through.

Smooth building block: ``softplus_k(x) = log(1 + exp(k x)) / k``, with ``0 <= softplus_k(x) - max(x, 0) <= log(2)/k``.
So the smooth deadband and saturation are within ``log(2)/k`` (absolute) of the exact ones everywhere, and the smooth
sign / step are ``tanh(k x)`` / ``sigmoid(k x)`` (error ``<= 2 exp(-2 k |x|)``). See docs/control.md.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp


def softplus_k(x, k):
    """Smooth ``max(x, 0)``: ``log(1 + exp(k x)) / k``; ``x`` any unit, ``k`` in 1/[x]."""
    return jnp.logaddexp(0.0, k * x) / k


def deadband(x, width, *, smooth: bool = False, sharpness=1.0):
    """Deadband ``sign(x) max(|x| - width, 0)`` (exact) or ``softplus_k(x-w) - softplus_k(-x-w)`` (smooth).

    The smooth form is odd, monotone and within ``log(2)/k`` of the exact one.
    """
    if smooth:
        return softplus_k(x - width, sharpness) - softplus_k(-x - width, sharpness)
    return jnp.sign(x) * jnp.maximum(jnp.abs(x) - width, 0.0)


def saturation(x, limit, *, smooth: bool = False, sharpness=1.0):
    """Limiter ``clip(x, -limit, limit)`` (exact) or ``x - deadband_smooth(x, limit)`` (smooth, within log2/k)."""
    if smooth:
        return x - deadband(x, limit, smooth=True, sharpness=sharpness)
    return jnp.clip(x, -limit, limit)


def sign(x, *, smooth: bool = False, sharpness=1.0):
    """``sign(x)`` (exact, 0 at 0) or ``tanh(k x)`` (smooth)."""
    if smooth:
        return jnp.tanh(sharpness * x)
    return jnp.sign(x)


def step(x, *, smooth: bool = False, sharpness=1.0):
    """Unit step ``1(x)``: 0 for ``x <= 0``, 1 for ``x > 0`` (report 3.1.2 line 316), or ``sigmoid(k x)``."""
    if smooth:
        return jax.nn.sigmoid(sharpness * x)
    return jnp.where(x > 0.0, 1.0, 0.0)


def relay(x, threshold, *, smooth: bool = False, sharpness=1.0):
    """Three-level relay with deadband: ``1(x - th) - 1(-x - th)`` in {-1, 0, 1} (jets, bang-bang OCS)."""
    return step(x - threshold, smooth=smooth, sharpness=sharpness) - step(
        -x - threshold, smooth=smooth, sharpness=sharpness
    )


def friction_torque(v, t_applied, t_stick, t_run, stuck, *, smooth: bool = False, sharpness=1.0, v_stribeck=1.0):
    """Net torque on a joint with stiction and running (Coulomb) friction.

    Exact (report 4.1.5.3.1 lines 1790-1830 and Fig 3-8 note, line 477), with ``stuck`` a latch in {0, 1}
    kept by the caller's discrete update:
      * stuck and ``|t_applied| <= t_stick``: net torque 0 (the joint follows its base);
      * stuck and ``|t_applied| > t_stick``: breaks away, ``t_applied - t_run sign(t_applied)``;
      * sliding: ``t_applied - t_run sign(v)``.
    Smooth (``stuck`` ignored): ``t_applied - (t_run + (t_stick - t_run) exp(-(v/v_s)^2)) tanh(k v)``: a steep
    (converges to the exact form as ``k -> inf`` with ``v_s ~ 10/k``; keep ``k t_run dt / J < 2.7`` for RK4)
    Stribeck curve; for ``|t_applied| < t_run`` the joint creeps at ``|v| <= atanh(|t_a|/t_run)/k -> 0``.

    Args:
        v: joint rate relative to its base [rad/s].  t_applied: drive + reaction torque about the joint [N m].
        t_stick, t_run: breakaway and running friction magnitudes [N m] (``t_stick >= t_run``).
        stuck: latch, 1.0 when stuck.  sharpness: k [s/rad].  v_stribeck: v_s [rad/s].
    Returns:
        net torque accelerating the joint [N m].
    """
    if smooth:
        fric = (t_run + (t_stick - t_run) * jnp.exp(-((v / v_stribeck) ** 2))) * jnp.tanh(sharpness * v)
        return t_applied - fric
    breaks = jnp.abs(t_applied) > t_stick
    stuck_net = jnp.where(breaks, t_applied - t_run * jnp.sign(t_applied), 0.0)
    slide_net = t_applied - t_run * jnp.sign(v)
    return jnp.where(stuck > 0.5, stuck_net, slide_net)


def stick_latch(stuck, v_old, v_new, t_applied, t_stick, v_window=0.0):
    """Exact stick/slip latch, evaluated once per fixed step after the step (discrete update).

    A sliding joint sticks when its rate changed sign during the step, or is inside the Karnopp window
    ``|v_new| <= v_window`` (callers pass ``v_window = dt * t_run / J``: the rate friction can remove in one
    step; this catches RK4's chattering fixed point at v ~ 0, where the sign never changes), and the applied torque
    cannot break it away; a stuck joint stays stuck while ``|t_applied| <= t_stick``. Returns the latch in {0, 1}.
    Event bound: the stick instant is located to within one step; the rate removed when the latch closes is at
    most ``max(|dv|, v_window)`` (callers set ``v = 0`` and, for momentum devices, hand that momentum to the base).
    """
    holds = jnp.abs(t_applied) <= t_stick
    crossed = (v_old * v_new <= 0.0) | (jnp.abs(v_new) <= v_window)
    return jnp.where(stuck > 0.5, holds, crossed & holds).astype(jnp.result_type(float))
