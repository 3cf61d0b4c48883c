"""Forward-mode gradients against central differences, with a tolerance derived from the difference step: the
shared machinery of the ``phase2-gradients`` and ``phase3-gradients`` verify cases.

:func:`jvp_and_differences` evaluates, in one compiled call, the objective's Jacobian (``jax.jvp`` along each unit
tangent at ``x0``) and the objective at ``x0 + (-2, -1, 1, 2) h_i e_i`` (``h = h_rel x0``): a ``lax.map`` of the
jvp over ``n + 4 n`` (point, tangent) pairs (zero tangents at the difference points). :func:`gradient_rows`
compares ``J`` with the central difference ``D = (f(x + h) - f(x - h)) / 2h`` within
``3 (h^2 / 6 |f'''| + eps_f |f| / h)``: the difference's truncation, with ``f'''`` estimated from the same points
(``(f(x + 2h) - 2 f(x + h) + 2 f(x - h) - f(x - 2h)) / 2 h^3``), and its round-off with the evaluation's relative
round-off bound ``eps_f`` (factor 3: a margin for the error of the ``f'''`` estimate). Each entry is compared on
the scale of its objective's largest entry; the bound itself must be below 1e-5 of that scale (the check is
sharp) and no entry may vanish (each parameter reaches each objective).
"""

from __future__ import annotations

import numpy as np

from stariss_jax.verify.registry import Row


def jvp_and_differences(objective, x0, h_rel: float = 2e-4):
    """``(f0 (m,), J (m, n), F (n, 4, m), h (n,))`` for ``objective: (n,) -> (m,)`` (JAX-traceable) at ``x0`` (n,),
    ``F[i]`` the objective at ``x0 + (-2, -1, 1, 2) h_i e_i``; one compiled call (module docstring)."""
    import jax
    import jax.numpy as jnp

    x0 = jnp.asarray(x0, dtype=jnp.float64)
    n = x0.shape[0]
    h = h_rel * x0
    offs = jnp.asarray([-2.0, -1.0, 1.0, 2.0])
    X = x0[None, None, :] + offs[None, :, None] * (h[:, None, None] * jnp.eye(n)[:, None, :])  # (n, 4, n)
    # lax.map rather than vmap: the batched program took 1.3x the CPU time to trace and compile for the Phase II
    # case (36 s against 28 s at its reduced size), and the run itself is short
    pts = jnp.concatenate([jnp.broadcast_to(x0, (n, n)), X.reshape(-1, n)])
    tan = jnp.concatenate([jnp.eye(n), jnp.zeros((4 * n, n))])
    f, df = jax.jit(lambda p, t: jax.lax.map(lambda xe: jax.jvp(objective, (xe[0],), (xe[1],)), (p, t)))(pts, tan)
    f, df = np.asarray(f), np.asarray(df)
    return f[0], df[:n].T, f[n:].reshape(n, 4, -1), np.asarray(h)


def gradient_rows(cid: str, objectives, parameters, f0, J, F, h, eps_f: float, zero_rtol: float) -> list[Row]:
    """The rows of a gradient case (module docstring): one per (objective, parameter) entry, one sharpness row per
    objective, and the count of entries with ``|J| <= zero_rtol`` of their objective's largest (must be 0)."""
    D = ((F[:, 2] - F[:, 1]) / (2 * h[:, None])).T  # (objective, param)
    d3 = (F[:, 3] - 2 * F[:, 2] + 2 * F[:, 1] - F[:, 0]) / (2 * h[:, None] ** 3)
    bound = (3.0 * (h[:, None] ** 2 / 6.0 * np.abs(d3) + eps_f * np.abs(f0)[None, :] / h[:, None])).T
    scale = np.max(np.abs(D), axis=1)
    rows = []
    for i, obj in enumerate(objectives):
        for j, par in enumerate(parameters):
            rows.append(Row(cid, f"d({obj}) / d({par})  (relative to the objective's largest entry)",
                            float(J[i, j]), float(D[i, j]), float(bound[i, j] / scale[i]), scale=float(scale[i])))
        rows.append(Row(cid, f"{obj}: largest difference error bound / largest entry (sharp check) [-]",
                        float(np.max(bound[i]) / scale[i]), 0.0, 1e-5, scale=1.0))
    rows.append(Row(cid, f"gradient entries with |J| <= {zero_rtol:g} of their objective's largest (each parameter "
                    "reaches each objective) [count]", float(np.sum(np.abs(J) <= zero_rtol * scale[:, None])), 0.0,
                    0.0, scale=1.0))
    return rows
