"""Phase III disturbances on top of the steady spin (issue 12: a docking or crew push-off impulse, a jet firing;
``phase3.Phase3Disturbance``), checked against the momentum laws, not against the code's own outputs.

Model: a rigid two-node station (node 0 with the mass and inertia at the reference point, node 1 massless at an
offset: the disturbance node) carrying two mirrored 3-element cantilever beams at node 0 (as
tests/test_phase3_loads.py, smaller), spinning at 4 rpm, stiffening off.

* Impulse ``P`` at node 1 at t = 0: the linear momentum (station axes, :func:`phase3.linear_momentum`) jumps by
  exactly ``P``, and the angular momentum about the system mass centre (the ``angular_momentum_s`` channel) by
  ``(x_1 - c) x P``, ``c`` the mass centre computed here with NumPy from the state's deflected mass points.
  Tolerance 1e-10 of |P| and |x_1 - c||P| (one linear solve of a well-conditioned mass matrix).
* Jet ``F`` at node 1, on during its window: along the vector field (``jax.jvp``), ``dP_s/dt + w x P_s = F`` and
  ``dH_c/dt = (x_1 - c) x F`` (inertial rate of the angular momentum about the mass centre, station axes):
  Newton's and Euler's laws for an external force. Tolerance 1e-9 of |F| and |x_1 - c||F| (derivatives of
  the channels through the solve, round-off). Outside the window the vector field equals the undisturbed one
  (bitwise: the force is selected away).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from stariss_jax.control import wobble as W
from stariss_jax.multibody import modal_station as ms
from stariss_jax.multibody.fixed import no_fixed_appendages
from stariss_jax.sim import phase3 as p3
from stariss_jax.structures import assembly as asm
from stariss_jax.structures import export, modal

OMEGA = 4 * 2 * np.pi / 60
R2 = np.diag([1.0, -1.0, -1.0])
X1 = np.array([2.0, 3.0, -1.5])  # the disturbance node (node 1) from the reference point [m]
P_IMP = np.array([30.0, -80.0, 55.0])  # [N s]
F_JET = np.array([-12.0, 40.0, 25.0])  # [N]


@pytest.fixture(scope="module")
def model():
    d = np.array([0.2, 1.0, 0.3]) / np.linalg.norm([0.2, 1.0, 0.3])
    s = asm.make_structure(np.outer(np.linspace(0.0, 6.0, 4), d),
                           beams=asm.Beams([(i, i + 1) for i in range(3)], EA=1e7, EIy=6e3, EIz=8e3, GJ=1e4,
                                           ref=(0.0, 0.0, 1.0)),
                           masses=asm.PointMasses(range(1, 4), 15.0), fixed=[(0, "all")])
    res = modal.modal_analysis(s)
    app = export.appendage_modal_data(s, res, modes=np.arange(3))
    root = np.array([0.0, 4.0, 0.0])
    ff = ms.copies_of_appendage(app, (np.eye(3), R2), (root, R2 @ root))
    st = ms.StationModesParams(node_position=jnp.asarray(np.stack([np.zeros(3), X1])),
                               node_mass=jnp.array([8.0e3, 0.0]),
                               node_inertia=jnp.asarray(np.stack([np.diag([3e5, 1.5e5, 2.5e5]), np.zeros((3, 3))])),
                               shapes=jnp.zeros((2, 6, 0)), frequency=jnp.zeros(0), damping=jnp.zeros(0),
                               stiffness_scale=jnp.asarray(1.0))
    dist = p3.Phase3Disturbance(jnp.asarray(P_IMP), jnp.asarray(F_JET), jnp.asarray(0.5), jnp.asarray(1.0))
    params = p3.Phase3Params(station=st, fixed_flex=ff, fixed=no_fixed_appendages(), wobble=W.WobbleParams(),
                             initial=p3.Phase3Initial(jnp.asarray(OMEGA), jnp.asarray([0.0, 1e-3, -2e-3])),
                             disturbance=dist)
    config = p3.Phase3Config(fixed_flex_nodes=(0, 0), inertia_nodes=(0,), wobble_node=0,
                             geometric_stiffness=False, impulse_node=1, jet_node=1)
    return params, config, np.asarray(ff.point_position), np.asarray(ff.point_mass), np.asarray(ff.shapes), root


def _centre(state, model):
    """System mass centre from the reference point, station axes (NumPy): station mass at node 0 (the origin),
    the appendage points at root + position + shapes . eta_f (the station is rigid: node frames = station)."""
    _, _, pos, mass, shapes, root = model
    roots = (root, R2 @ root)
    eta = np.asarray(state.eta_f)
    pts = [roots[a][None] + pos[a] + np.einsum("kan,n->ka", shapes[a], eta[a]) for a in range(2)]
    m = np.concatenate([mass[0], mass[1]])
    x = np.concatenate(pts)
    return (m[:, None] * x).sum(0) / (8.0e3 + m.sum())


def test_impulse_changes_momentum_by_p_and_moment(model):
    params, config = model[0], model[1]

    @eqx.filter_jit
    def start(p, c):
        before = p3.initial_state(p, c.replace(impulse_node=None))
        after = p3.initial_state(p, c)
        hb = p3.evaluate(0.0, before, p, c)[1]["angular_momentum_s"]
        ha = p3.evaluate(0.0, after, p, c)[1]["angular_momentum_s"]
        return before, after, p3.linear_momentum(before, p, c), p3.linear_momentum(after, p, c), hb, ha

    before, after, Pb, Pa, Hb, Ha = start(params, config)
    np.testing.assert_allclose(np.asarray(Pa - Pb), P_IMP, rtol=0, atol=1e-10 * np.linalg.norm(P_IMP))
    arm = X1 - _centre(after, model)
    np.testing.assert_allclose(np.asarray(Ha - Hb), np.cross(arm, P_IMP), rtol=0,
                               atol=1e-10 * np.linalg.norm(arm) * np.linalg.norm(P_IMP))
    assert np.linalg.norm(np.cross(arm, P_IMP)) > 100.0  # the check has a lever arm


def test_jet_force_obeys_newton_and_euler(model):
    params, config = model[0], model[1]
    no_jet = eqx.tree_at(lambda p: p.disturbance.jet_force, params, jnp.zeros(3))

    @eqx.filter_jit
    def rates(p, c, t):
        y = p3.initial_state(p, c)
        dy = p3.derivative(t, y, p, c)
        P, dP = jax.jvp(lambda s: p3.linear_momentum(s, p, c), (y,), (dy,))
        H, dH = jax.jvp(lambda s: p3.evaluate(t, s, p, c)[1]["angular_momentum"], (y,), (dy,))
        C = jnp.asarray(p3.dcm_from_quat(y.q_is))
        return y, dy, P, dP, C.T @ dH

    y, dy, P, dP, dH_s = rates(params, config, jnp.asarray(1.0))  # inside the window [0.5, 1.5)
    w = np.asarray(y.w_s)
    np.testing.assert_allclose(np.asarray(dP) + np.cross(w, np.asarray(P)), F_JET, rtol=0,
                               atol=1e-9 * np.linalg.norm(F_JET))
    arm = X1 - _centre(y, model)
    np.testing.assert_allclose(np.asarray(dH_s), np.cross(arm, F_JET), rtol=0,
                               atol=1e-9 * np.linalg.norm(arm) * np.linalg.norm(F_JET))
    for t in (0.2, 1.6):  # outside the window: the undisturbed field
        a = rates(params, config, jnp.asarray(t))[1]
        b = rates(no_jet, config, jnp.asarray(t))[1]
        for u, v in zip(jax.tree_util.tree_leaves(a), jax.tree_util.tree_leaves(b)):
            np.testing.assert_array_equal(np.asarray(u), np.asarray(v))


def test_case_file_disturbance_table(tmp_path):
    """``[disturbance]`` in a case file: units from the declarations (lbf*s -> N s by hand), nodes by the data's
    labels, and errors that name the field (a missing node, an unknown key, a wrong unit)."""
    from stariss_jax.paths import data_dir
    from stariss_jax.sim.case import CaseError

    src = (data_dir() / "cases/phase3/phase3-rigid.toml").read_text().replace('"stations/', f'"{data_dir()}/stations/')
    table = ('\n[disturbance]\nimpulse = { value = [0.0, 10.0, 0.0], unit = "lbf*s" }\nimpulse_node = 5\n'
             'jet_force = { value = [1.0, 0.0, 0.0], unit = "N" }\njet_node = 3\njet_start = "2 s"\n'
             'jet_duration = "500 ms"\n')
    f = tmp_path / "dist.toml"
    f.write_text(src + table)
    _, params, config, _ = p3.load_phase3_case(f)
    np.testing.assert_allclose(np.asarray(params.disturbance.impulse), [0.0, 10.0 * 4.4482216152605, 0.0],
                               rtol=1e-12)
    assert float(params.disturbance.jet_duration) == pytest.approx(0.5, rel=1e-15)
    assert config.node_ids[config.impulse_node] == 5 and config.node_ids[config.jet_node] == 3
    for bad, field in ((table.replace("impulse_node = 5\n", ""), "disturbance.impulse_node"),
                       (table + "jet_angle = 3\n", "disturbance.jet_angle"),
                       (table.replace('unit = "lbf*s"', 'unit = "N"'), "disturbance.impulse")):
        f.write_text(src + bad)
        with pytest.raises((CaseError, ValueError), match=field.replace(".", r"\.")):
            p3.load_phase3_case(f)
