"""Reverse-mode gradients of :func:`stariss_jax.integrate.rk4.rk4_solve` under each checkpoint schedule.

Reference: a forced, damped oscillator ``q'' + 2 zeta w q' + w^2 q = cos(t)`` whose exact *discrete* RK4 gradient
is computed in NumPy (no JAX) by integrating the state together with its sensitivity ``s = dy/dw`` with the same
RK4 steps: for fixed-step Runge-Kutta methods, differentiating the discrete map and discretising the
sensitivity equation ``s' = A s + (dA/dw) y`` give the same numbers (they commute), so the reference is the
gradient of the discrete solution, not of the ODE, and agrees with JAX's to round-off.
"""

from __future__ import annotations

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import stariss_jax  # noqa: F401  (float64)
from stariss_jax.integrate.rk4 import CHECKPOINT_SCHEDULES, rk4_solve

ZETA, W, DT, N_SAVE, SAVE_EVERY = 0.1, 2.0, 0.05, 4, 5
KICK = 0.01  # discrete velocity loss per step, per unit w


def _field_np(t, y, w):
    """Augmented field (q, v, dq/dw, dv/dw): the oscillator and its sensitivity to ``w``."""
    q, v, sq, sv = y
    a = -w * w * q - 2 * ZETA * w * v + np.cos(t)
    sa = -w * w * sq - 2 * ZETA * w * sv - 2 * w * q - 2 * ZETA * v
    return np.array([v, a, sv, sa])


def _reference(w, kick=False):
    """Objective ``L = sum_k q(t_k)^2`` over the saved points and dL/dw, both from NumPy RK4.

    ``kick``: a discrete update ``v <- (1 - KICK w) v`` at the start of every step (and its sensitivity
    ``dv/dw <- (1 - KICK w) dv/dw - KICK v``), as ``rk4_solve``'s ``discrete`` applies latches.
    """
    y = np.array([1.0, 0.0, 0.0, 0.0])
    loss, dloss = y[0] ** 2, 2 * y[0] * y[2]
    t = 0.0
    for _ in range(N_SAVE):
        for _ in range(SAVE_EVERY):
            if kick:
                y = np.array([y[0], (1 - KICK * w) * y[1], y[2], (1 - KICK * w) * y[3] - KICK * y[1]])
            k1 = _field_np(t, y, w)
            k2 = _field_np(t + DT / 2, y + DT / 2 * k1, w)
            k3 = _field_np(t + DT / 2, y + DT / 2 * k2, w)
            k4 = _field_np(t + DT, y + DT * k3, w)
            y = y + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            t += DT
        loss += y[0] ** 2
        dloss += 2 * y[0] * y[2]
    return loss, dloss


def _loss(w, checkpoint, kick=False):
    """The same objective through ``rk4_solve``; the forcing comes in as a time-only input (``env_fn``)."""

    def f(t, y, u):
        q, v = y["q"], y["v"]
        return {"q": v, "v": -w * w * q - 2 * ZETA * w * v + u}

    def discrete(t, y, u):
        return {"q": y["q"], "v": (1 - KICK * w) * y["v"]}

    y0 = {"q": jnp.asarray(1.0), "v": jnp.asarray(0.0)}
    _, ys, _ = rk4_solve(f, y0, DT, N_SAVE, SAVE_EVERY, checkpoint=checkpoint, env_fn=jnp.cos,
                         discrete=discrete if kick else None)
    return jnp.sum(ys["q"] ** 2)


@pytest.mark.parametrize("kick", [False, True])
@pytest.mark.parametrize("schedule", CHECKPOINT_SCHEDULES)
def test_gradient_matches_discrete_reference(schedule, kick):
    # 20 steps of a well-conditioned map: round-off ~1e-15 relative; 1e-12 leaves room for summation order
    loss_ref, dloss_ref = _reference(W, kick)
    loss, dloss = jax.jit(jax.value_and_grad(_loss), static_argnums=(1, 2))(W, schedule, kick)
    np.testing.assert_allclose(float(loss), loss_ref, rtol=1e-12)
    np.testing.assert_allclose(float(dloss), dloss_ref, rtol=1e-12)


def test_booleans_and_unknown_schedule():
    grad = jax.jit(jax.grad(_loss), static_argnums=1)
    _, dloss_ref = _reference(W)
    for flag in (True, False):  # True is the "block" schedule, False "none"
        np.testing.assert_allclose(float(grad(W, flag)), dloss_ref, rtol=1e-12)
    with pytest.raises(ValueError, match="checkpoint"):
        _loss(W, "substep")
