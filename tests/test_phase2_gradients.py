"""Phase II gradients with respect to the fixed flexible appendage's stiffness and the control gains, forward
mode against central differences (issue 11, "Gradients"; the station stiffness has its test in test_phase2.py)."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.sim import phase2
from stariss_jax.sim.case import load_case


def test_gradients_wrt_appendage_stiffness_and_gains_match_central_differences():
    """``phase2-noncollocated`` (sensor at the boom tip, CMG at node 21) with rigid arrays (``phase1-rigid``'s
    bodies: a cheaper compile) and ``phase2-free``'s flexible appendage fixed at node 3, the CMG torque limit
    lifted (1e8 N m: the acquisition error saturates it, and a saturated loop does not depend on its gains), over
    1 s. Objectives:
    sum |array root moment|^2, sum |sensed attitude error|^2 and sum |fixed-appendage root moment|^2 over the
    saved samples; parameters x = (``fixed_flex.stiffness_scale``, ``acs.k_attitude``, ``acs.k_rate``).
    ``jax.jvp`` (3 tangents under ``lax.map``, one program) against Richardson-extrapolated central differences
    ``(4 D(h/2) - D(h)) / 3`` with h = 1e-3 relative per parameter (truncation O(h^4)), evaluated with the primal
    of the same compiled function. Tolerance: 1e-5 relative to each objective's largest gradient entry (the
    differences carry the simulation round-off ~1e-13 f / h ~ 1e-10 f; weakly coupled entries, e.g. the
    appendage stiffness on the pointing error, are small against the row's scale and are checked at that
    scale). Every entry must be nonzero (each parameter reaches each objective)."""
    _, P, C, _ = phase2.load_phase2_case("phase2-noncollocated")
    _, Pf, Cf, _ = phase2.load_phase2_case("phase2-free")
    rig = load_case("phase1-rigid")
    P = eqx.tree_at(lambda x: x.base.arrays, P, rig.params.arrays)
    P = phase2.Phase2Params(base=P.base, station=P.station, fixed_flex=Pf.fixed_flex)
    # the acquisition error puts the simplified CMG on its torque limit, where the gains have no effect: lift it
    P = eqx.tree_at(lambda p: p.base.acs.torque_limit, P, jnp.asarray(1e8))
    base = C.base.replace(t_end=1.0, save_every=20, array_model="rigid")
    C = C.replace(base=base, fixed_flex_nodes=Cf.fixed_flex_nodes)
    x0 = jnp.stack([P.fixed_flex.stiffness_scale, P.base.acs.k_attitude, P.base.acs.k_rate])

    def objective(x):
        Px = eqx.tree_at(lambda p: (p.fixed_flex.stiffness_scale, p.base.acs.k_attitude, p.base.acs.k_rate), P,
                         (x[0], x[1], x[2]))
        _, _, ch = phase2.simulate(Px, C)
        return jnp.stack([jnp.sum(ch["root_moment"] ** 2), jnp.sum(ch["sensed_attitude_error"] ** 2),
                          jnp.sum(ch["fixed_flex_root_moment"] ** 2)])

    # forward mode, one tangent at a time under lax.map (one trace; jacfwd's vmap over tangents would batch the
    # channels' vmap over time, which trips an XLA layout check of a doubly batched dot on CPU). The primal is the
    # jvp's own (every tangent carries the same one): no separate primal run in the program (CI time: a smaller
    # compilation, docs/testing.md)
    fj = jax.jit(lambda x: jax.lax.map(lambda e: jax.jvp(objective, (x,), (e,)), jnp.eye(3)))
    _, J = fj(x0)
    J = np.asarray(J).T  # (objective, parameter)
    f = lambda x: np.asarray(fj(jnp.asarray(x))[0][0])  # noqa: E731
    fd = np.zeros_like(J)
    for i in range(3):
        h = 1e-3 * float(x0[i])
        e = np.zeros(3)
        e[i] = 1.0
        x = np.asarray(x0)
        D1 = (f(x + h * e) - f(x - h * e)) / (2 * h)
        D2 = (f(x + h / 2 * e) - f(x - h / 2 * e)) / h
        fd[:, i] = (4 * D2 - D1) / 3
    scale = np.max(np.abs(fd), axis=1, keepdims=True)
    assert np.all(np.abs(J - fd) <= 1e-5 * scale), (J, fd)
    assert np.all(np.abs(J) > 0)
