"""Discrete advance of the synthetic modes (4.1.4.2): the report's zero-order-hold difference equation or its
steady-state option, once per fixed step (a per-subsystem update of :mod:`stariss_jax.sim.discrete`).

With ``Config.synthetic_integration = "zoh"`` the synthetic coordinates ``(eta_s, eta_s')`` of each array are held
constant inside an RK4 step and advanced at its start by the exact ZOH map of
``eta_s'' + 2 zeta_s sigma_s eta_s' + sigma_s^2 eta_s = -Delta'' a_b`` with the base acceleration ``a_b`` sampled
at the step start (:func:`stariss_jax.bodies.flexible.zoh_coefficients`): unconditionally stable for the modes
themselves at any ``sigma_s dt``; the coupling to the base is explicit, delayed by one step as in the report
(whose printed form has one more sample of delay, see ERRATA.md). ``"steady_state"`` sets ``eta_s`` to its
quasi-static value ``-Delta'' a_b / sigma_s^2`` and ``eta_s' = 0`` (the report's ``K = 1`` option). The loads
of the synthetic modes therefore lag the base by one step: a first-order coupling error in ``dt``.
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp

from stariss_jax.sim.dynamics import evaluate, prepare, synthetic_split


def synthetic_update(t, state, params, config, frame=None, prep=None):
    """Advance the synthetic modes over the step starting at ``t`` [s]; a no-op unless they are discrete."""
    if config.array_model != "synthetic" or config.synthetic_integration == "continuous":
        return state
    prep = prepare(params, config) if prep is None else prep
    _, ch = evaluate(t, state, params, config, frame, prep)
    _, rows = synthetic_split(prep.integrals, params.arrays.synthetic_allocation)
    u = -jnp.einsum("jsk,jk->js", rows, ch["base_acceleration"])  # (2, 6)
    if config.synthetic_integration == "steady_state":
        syn = u / params.arrays.synthetic_frequency**2
        return eqx.tree_at(lambda s: (s.syn, s.syn_dot), state, (syn, jnp.zeros_like(syn)))
    Ad, Bd = prep.zoh
    x = jnp.stack([state.syn, state.syn_dot], axis=-1)  # (2, 6, 2)
    x_new = jnp.einsum("jsab,jsb->jsa", Ad, x) + Bd * u[..., None]
    return eqx.tree_at(lambda s: (s.syn, s.syn_dot), state, (x_new[..., 0], x_new[..., 1]))
