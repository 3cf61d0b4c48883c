"""Interface contract for the lead's vector field: pure, jit/vmap-able over parameter pytrees, float leaves."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.control import cmg3pm as C
from stariss_jax.control import jets as J
from stariss_jax.control import ocs_bangbang as O
from stariss_jax.control import wobble as W


def _all_float_leaves(tree):
    leaves = jax.tree.leaves(eqx.filter(tree, eqx.is_array))
    assert leaves and all(jnp.issubdtype(x.dtype, jnp.floating) for x in leaves)
    assert len(leaves) == len(jax.tree.leaves(tree))  # no non-array leaves


def test_params_and_states_are_float_pytrees():
    for tree in (C.CMG3PMParams(), C.cmg3pm_initial_state(), J.rcs16_params(), J.rcs6_params(),
                 J.jets_initial_state(), O.OCSBangBangParams(), O.ocs_bb_initial_state(), W.WobbleParams(),
                 W.wobble_initial_state()):
        _all_float_leaves(tree)


def test_vmap_over_gains_matches_loop():
    """Batch over K_D scalings with vmap (domain-randomisation style): same as a Python loop."""
    p0 = C.CMG3PMParams()
    scales = jnp.array([0.5, 1.0, 2.0])
    batched = jax.vmap(lambda k: eqx.tree_at(lambda p: p.k_attitude, p0, p0.k_attitude * k))(scales)
    inp = C.CMG3PMInputs(jnp.zeros(3), jnp.array([1e-4, -2e-4, 3e-4]), jnp.zeros(3))
    s = C.cmg3pm_initial_state()
    f = jax.jit(jax.vmap(lambda p: C.cmg3pm_derivative(0.0, s, p, inp, True)[0].t_cmd_g))
    out = f(batched)
    for i, k in enumerate(scales):
        p = eqx.tree_at(lambda q: q.k_attitude, p0, p0.k_attitude * k)
        assert np.allclose(out[i], C.cmg3pm_derivative(0.0, s, p, inp, True)[0].t_cmd_g)


def test_outputs_have_the_documented_keys_and_shapes():
    w = jnp.array([1e-3, 0.0, 0.0])
    _, oc = C.cmg3pm_derivative(0.0, C.cmg3pm_initial_state(), C.CMG3PMParams(),
                                C.CMG3PMInputs(w, jnp.zeros(3), -w))
    _, oj = J.jets_derivative(0.0, J.jets_initial_state(), J.rcs16_params(), J.JetsInputs(jnp.zeros(3), -w))
    _, ow = W.wobble_derivative(0.0, W.wobble_initial_state(), W.WobbleParams(), W.WobbleInputs(w))
    _, oo = O.ocs_bb_derivative(0.0, O.ocs_bb_initial_state(), O.OCSBangBangParams(), O.OCSInputs(0.0, 0.0))
    for o in (oc, ow):
        assert o["torque_on_station_s"].shape == (3,) and o["momentum_s"].shape == (3,)
    assert oj["torque_on_station_s"].shape == (3,) and oj["force_on_station_s"].shape == (3,)
    assert oj["firing"].shape == (16,) and oj["mass_flow"].shape == ()
    assert oo["drive_torque"].shape == () and oo["locked"].shape == ()
