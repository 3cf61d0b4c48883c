"""Phase II with the exact-form actuators that need discrete updates (latches once per step: jets, CMG 3PM with
gimbal stiction, the bang-bang OCS with drive stiction; :func:`stariss_jax.sim.phase2.discrete_update`).

Reference: the Phase I core with its own discrete updates (:mod:`stariss_jax.sim.discrete`). With no station
modes (N = 0) the Phase II station is the rigid node composite, so both simulations must agree to round-off.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from stariss_jax.multibody import modal_station as ms
from stariss_jax.paths import data_dir
from stariss_jax.sim import phase2
from stariss_jax.sim.case import load_case
from stariss_jax.sim.simulate import simulate

NAR = data_dir() / "stations" / "nar-zero-g" / "modes.npz"


def _n0_twins(case, **cfg):
    c = load_case(case)
    st = ms.station_modes_from_file(NAR, max_frequency_hz=5.0)
    n = st.node_position.shape[0]
    st = eqx.tree_at(lambda s: (s.shapes, s.frequency, s.damping), st, (jnp.zeros((n, 6, 0)), jnp.zeros(0),
                                                                         jnp.zeros(0)))
    with np.load(NAR) as d:
        ids = list(d["node_ids"])
    k47, k21 = ids.index(47), ids.index(21)
    mass, cg, inertia = ms.rigid_properties(st)
    p1 = eqx.tree_at(lambda x: (x.station.mass, x.station.cg, x.station.inertia), c.params, (mass, cg, inertia))
    p2b = eqx.tree_at(lambda x: x.drivers.hinge, p1, p1.drivers.hinge - st.node_position[k47][None, :])
    P2 = phase2.Phase2Params(base=p2b, station=st)
    cfg1 = c.config.replace(**cfg)
    C2 = phase2.Phase2Config(base=cfg1, driver_nodes=(k47, k47), sensor_node=k21, actuator_node=k21)
    return p1, cfg1, P2, C2


@pytest.mark.parametrize("case,cfg", [
    ("phase1-jets16", dict(t_end=4.0, save_every=40)),
    ("phase1-cmg3pm", dict(t_end=4.0, save_every=40, ocs="bangbang")),
])
def test_discrete_actuators_with_no_station_modes_equal_phase1(case, cfg):
    """N = 0: Phase II with jets16 (deadband, minimum on-time latches) and with the CMG 3PM (gimbal stiction
    latches and their momentum-conserving impulsive locks) together with the bang-bang OCS (drive stiction
    locks) equals Phase I over 4 s (800 steps): every saved state leaf to 1e-9 of its largest magnitude plus
    1e-12 SI for the leaves that stay at round-off level (the station's translation under pure couples: ~1e-18)
    (round-off of two cores summing the same terms in another order, accumulated over 800 steps; a latch decided
    differently would show as an O(1) difference). The latches must have switched (jets fired / something
    stuck), so the comparison exercises the updates."""
    p1, cfg1, P2, C2 = _n0_twins(case, **cfg)
    ref = jax.jit(lambda p: simulate(p, cfg1).states)(p1)
    _, ys, _ = jax.jit(lambda P: phase2.simulate(P, C2, with_channels=False))(P2)
    a, b = jax.tree_util.tree_leaves(ref), jax.tree_util.tree_leaves(ys.base)
    for x, y in zip(a, b):
        x, y = np.asarray(x), np.asarray(y)
        if x.size:
            assert np.max(np.abs(x - y)) <= 1e-9 * np.max(np.abs(x)) + 1e-12  # leaves that stay ~0: 1e-12 SI
    act = np.concatenate([np.asarray(v).reshape(len(np.asarray(ref.r_i)), -1)
                          for v in jax.tree_util.tree_leaves(ref.act)], axis=1)
    assert np.ptp(act, axis=0).max() > 0  # the actuator states moved
