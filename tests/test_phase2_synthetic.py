"""Phase II with its arrays in synthetic coordinates on their drivers (report 4.1.4.2 on the modal station of 4.2;
issue 11): the synthetic arrays are one more kind of row of the core's appendage stack
(:func:`stariss_jax.multibody.modal_station.modal_mechanics`), so that

* with no station modes, Phase II with synthetic arrays equals Phase I (``sim.dynamics``) with the same synthetic
  arrays and the node composite as its rigid station, to round-off, at random states;
* a free Phase II case with synthetic arrays (no control, no damping) conserves momentum and energy over a short
  horizon (see the test for what the synthetic model conserves);
* the report's difference equations for the synthetic modes ('zoh', 'steady_state') equal Phase I's with no
  station modes.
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


def test_free_synthetic_case_conserves_momentum_and_energy_in_the_model_limit():
    """``phase2-free`` (12 undamped station modes, the hybrid flexible appendage fixed at node 3, no control, no
    external torque) with its arrays in synthetic coordinates (200 rad/s, synthetic damping 0, no structural
    damping) on locked drivers, RK4 at dt = 1 ms over 0.5 s (sigma_s dt = 0.2; locked because with free drivers
    the synthetic formulation is stiff, the coupled frequency ~45 sigma_s, see tests/test_flexible_sim.py).

    The synthetic model (4.1.4.2, as in Phase I) is not an exactly conservative mechanical system: its linear
    loads omit the velocity-product (gyroscopic and centrifugal) loads of the arrays' residual rigid inertia,
    O(Om^2) (tests/test_flexible_sim.py::test_synthetic_modes_tend_to_hybrid_coordinates). Starting undeformed,
    every motion of this free case scales with the initial rates (factor r): angular momentum ~ r, energy ~ r^2,
    the omitted loads ~ r^2, so the relative drifts of momentum and energy are c r with c fixed, and any error of
    the implementation or the integrator that does not vanish with the rates (RK4 on a conservative system:
    relative, independent of r; ~1e-15 on the hybrid phase2-free) shows as a departure from that. Checks, at
    r = 1 and 0.1 (one compiled program, two calls): each relative drift falls by 10 within 1 % (observed
    10.003 for momentum and 9.996 for energy), i.e. the drift extrapolated to r -> 0 (``(10 d(0.1) - d(1)) / 9``)
    is below 1e-3 of the drift at r = 1; momentum drift at r = 1 below 1e-4 and energy below 1e-4 relative
    (observed 1.3e-5 and 4.0e-5: the size of the omitted loads, rates ~1.5e-3 rad/s over 0.5 s)."""
    _, P, C, _ = phase2.load_phase2_case("phase2-free")
    C = _synthetic(C)
    C = C.replace(base=C.base.replace(t_end=0.5, dt=1e-3, orbit_model="circular", locks=((True, True), (True, True))))
    P = eqx.tree_at(lambda x: x.base.arrays.synthetic_damping, P, jnp.zeros((2, 6)))
    assert float(jnp.max(P.station.damping)) == 0.0 and float(jnp.max(P.base.arrays.damping)) == 0.0
    y0 = phase2.initial_state(P, C)

    @jax.jit
    def run(r):
        y = eqx.tree_at(lambda t: (t.base.w_s, t.base.v_s), y0, (r * y0.base.w_s, r * y0.base.v_s))
        _, ys, ch = phase2.simulate(P, C, y0=y, save_every=50)
        return ch["angular_momentum"], ch["energy"], jnp.max(jnp.abs(ys.base.syn)), jnp.max(jnp.abs(ys.eta_s))

    drift = {}
    for r in (1.0, 0.1):
        H, E, syn_max, eta_max = (np.asarray(v) for v in run(jnp.asarray(r)))
        assert syn_max > 0 and eta_max > 0  # the synthetic and station modes are excited
        drift[r] = (float(np.max(np.linalg.norm(H - H[0], axis=1)) / np.linalg.norm(H[0])),
                    float(np.max(np.abs(E - E[0])) / abs(E[0])))
    print("relative drifts (momentum, energy) at r = 1, 0.1:", drift)
    for k in range(2):
        d1, d01 = drift[1.0][k], drift[0.1][k]
        assert abs(d1 / d01 - 10.0) <= 0.1, drift
        assert abs(10 * d01 - d1) / 9 <= 1e-3 * d1, drift
        assert d1 <= 1e-4, drift


def _n0_synthetic(integration, allocation):
    """Phase I params and the Phase II params/config of ``phase2-baseline``'s bodies with synthetic arrays and no
    station modes (node composite as Phase I's rigid station)."""
    _, P, C, _ = phase2.load_phase2_case("phase2-baseline")
    C = C.replace(base=C.base.replace(array_model="synthetic", synthetic_integration=integration,
                                      orbit_model="circular"))
    st = P.station
    n = st.node_position.shape[0]
    st0 = eqx.tree_at(lambda s: (s.shapes, s.frequency, s.damping), st,
                      (jnp.zeros((n, 6, 0)), jnp.zeros(0), jnp.zeros(0)))
    base = eqx.tree_at(lambda x: x.arrays.synthetic_allocation, P.base, jnp.asarray(allocation))
    p1, P0 = _phase1_twin(base, st0, C.driver_nodes)
    return p1, eqx.tree_at(lambda x: x.base.station, P0, p1.station), C


@pytest.mark.parametrize("integration", ["zoh", "steady_state"])
def test_discrete_synthetic_modes_equal_phase1(integration):
    """The report's difference equations for the synthetic modes on the modal station (``synthetic_integration``
    'zoh' or 'steady_state', ``phase2.synthetic_update`` once per step) with no station modes: 20 steps of 5 ms
    (the report's step) of ``phase2-baseline``'s bodies with 90 % of the residual inertia allocated to the free
    drivers (Phase I's setting for the discrete options) against Phase I's simulation (``sim.synthetic``'s
    update) from the same state (with a reference-point velocity of ~0.02 m/s, so that ``v_s`` is not round-off): every state within 1e-9 of its largest magnitude (round-off of the two cores'
    different summation order, ~1e-14 per evaluation, grown over 20 steps; the bound of the exact-latch
    comparison of tests/test_phase2_discrete.py)."""
    from stariss_jax.sim.simulate import simulate as simulate1

    p1, P0, C = _n0_synthetic(integration, 0.9)
    C = C.replace(base=C.base.replace(t_end=0.1, save_every=20))
    cfg1 = C.base
    y0 = phase2.initial_state(P0, C).base
    y0 = eqx.tree_at(lambda s: s.v_s, y0, jnp.asarray([0.01, -0.02, 0.005]))  # a well-scaled v_s [m/s]
    sol = simulate1(p1, cfg1, y0=y0)
    y2 = phase2.Phase2State(base=y0, eta_s=jnp.zeros(0), eta_s_dot=jnp.zeros(0))
    _, ys, _ = jax.jit(lambda P, y: phase2.simulate(P, C, y0=y, with_channels=False))(P0, y2)
    a = jax.tree_util.tree_map(lambda x: np.asarray(x[-1]), sol.states)
    b = jax.tree_util.tree_map(lambda x: np.asarray(x[-1]), ys.base)
    errs = {}
    for name in ("q_is", "w_s", "v_s", "theta", "u", "eta", "eta_dot", "syn", "syn_dot"):
        x, z = getattr(a, name), getattr(b, name)
        errs[name] = float(np.max(np.abs(x - z))) / (float(np.max(np.abs(x))) or 1.0)
    print(integration, "Phase II (N = 0) vs Phase I after 20 steps:", errs)
    assert max(errs.values()) <= 1e-9, errs
    assert float(np.max(np.abs(b.syn))) > 0  # the synthetic modes moved
