"""Phase II with its arrays in synthetic coordinates on their drivers (report 4.1.4.2 on the modal station of 4.2;
issue 11): the synthetic arrays are one more kind of row of the core's appendage stack
(:func:`stariss_jax.multibody.modal_station.modal_mechanics`), so that

* with no station modes, Phase II with synthetic arrays equals Phase I (``sim.dynamics``) with the same synthetic
  arrays and the node composite as its rigid station, to round-off, at random states;
* a free Phase II case with synthetic arrays (no control, no damping) conserves momentum and energy over a short
  horizon (see the test for what the synthetic model conserves).
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from stariss_jax.sim import dynamics, phase2
from stariss_jax.verify.cases_phase2 import _phase1_twin


def _synthetic(C):
    return C.replace(base=C.base.replace(array_model="synthetic", synthetic_integration="continuous"))


def test_no_station_modes_synthetic_equals_phase1():
    """``phase2-baseline``'s bodies (flexible arrays on drivers at node 47, simplified CMG with sensor and CMG at
    node 21, continuous OCS) with synthetic arrays (200 rad/s, zeta 0.8, allocation 0.3: both the allocated
    inertia and the synthetic rows are exercised) and the station modes removed: state rates (rigid, driver,
    cantilever and synthetic modes, actuator states), array root loads, base accelerations, energy, angular
    momentum and control torque against Phase I with the node composite as its rigid station, at 3 random
    states. Bound: 1e-11 of each quantity's largest magnitude (the two cores sum the same terms in a different
    order: the station as one rigid row vs node masses and node inertias on node frames; round-off ~1e-14 times
    the condition of the mass matrix, observed ~1e-14), the bound of the hybrid ``phase2-n0`` case."""
    _, P, C, _ = phase2.load_phase2_case("phase2-baseline")
    C = _synthetic(C)
    st = P.station
    n = st.node_position.shape[0]
    st0 = eqx.tree_at(lambda s: (s.shapes, s.frequency, s.damping), st,
                      (jnp.zeros((n, 6, 0)), jnp.zeros(0), jnp.zeros(0)))
    base = eqx.tree_at(lambda x: x.arrays.synthetic_allocation, P.base, jnp.asarray(0.3))
    p1, P0 = _phase1_twin(base, st0, C.driver_nodes)
    P0 = eqx.tree_at(lambda x: x.base.station, P0, p1.station)
    cfg1 = C.base
    y = phase2.initial_state(P0, C).base
    assert y.syn.shape == (2, 6)
    rng = np.random.default_rng(7)
    k = 3

    def rnd(x, s):
        return x[None] + s * jnp.asarray(rng.normal(size=(k,) + x.shape))

    ys = eqx.tree_at(lambda s: (s.v_s, s.w_s, s.u, s.theta, s.eta, s.eta_dot, s.syn, s.syn_dot, s.act),
                     jax.tree_util.tree_map(lambda x: jnp.broadcast_to(x, (k,) + x.shape), y),
                     (rnd(y.v_s, 0.1), rnd(y.w_s, 0.01), rnd(y.u, 0.01), rnd(y.theta, 0.5), rnd(y.eta, 0.01),
                      rnd(y.eta_dot, 0.01), rnd(y.syn, 0.01), rnd(y.syn_dot, 0.1),
                      jax.tree_util.tree_map(lambda x: rnd(x, 0.01), y.act)))
    keys = ("root_force", "root_moment", "energy", "angular_momentum", "control_torque", "base_acceleration")
    sub = ("v_s", "w_s", "u", "eta", "eta_dot", "syn", "syn_dot", "act", "q_is")

    def both(yb):
        d1, ch1 = dynamics.evaluate(0.7, yb, p1, cfg1)
        y2 = phase2.Phase2State(base=yb, eta_s=jnp.zeros(0), eta_s_dot=jnp.zeros(0))
        d2, ch2 = phase2.evaluate(0.7, y2, P0, C)
        return ({s: getattr(d1, s) for s in sub} | {kk: ch1[kk] for kk in keys},
                {s: getattr(d2.base, s) for s in sub} | {kk: ch2[kk] for kk in keys})

    a, b = jax.jit(jax.vmap(both))(ys)
    errs = {}
    for name in a:
        for x, z in zip(jax.tree_util.tree_leaves(a[name]), jax.tree_util.tree_leaves(b[name])):
            x, z = np.asarray(x), np.asarray(z)
            if x.size:
                errs[name] = max(errs.get(name, 0.0), float(np.max(np.abs(x - z))) / (float(np.max(np.abs(x))) or 1.0))
    print("N = 0 synthetic, Phase II vs Phase I:", errs)
    assert max(errs.values()) <= 1e-11, errs
    assert float(np.max(np.abs(np.asarray(a["syn_dot"])))) > 0  # the synthetic modes are driven
