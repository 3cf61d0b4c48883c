"""The JAX Phase II flexible station (:mod:`stariss_jax.sim.phase2`) against the NumPy mass-point reference
(:class:`stariss_jax.reference.flex_station.FlexStationReference`), written by another hand without seeing it.

Case: ``phase2-free`` (hybrid arrays with their 12 rollup modes on free drivers at node 47, the boom tip; no
control) reduced to the lowest ``NS`` = 4 station modes and without its flexible fixed appendage (so no fixed
appendage is compared; the reference's ``FixedAppendage`` is exercised by tests/test_phase2_references.py).

Inputs. The JAX side loads the case file with ``load_phase2_case``. The reference builds its station from the
same ``modes.npz`` with its own reader (``station_from_modes``, origin = the nodes' mass centre, computed here),
the driver node row from the file's ``node_ids``, and the drivers, arrays and initial values from the same case
file through its own loader (``reference.case_files.load_reference_case``; the case's hinge is from the driver
node, so the reference's undeformed hinge is ``q_k + hinge``). Nothing is taken from the JAX ``Params``. The
reference has no sensors at nodes, no station stiffness scale (1 here) and no orbit forces (the JAX case has none
either): only what both have is compared.

Node rotations. The two formulations parametrise a node frame's finite rotation differently: JAX applies
``theta_k = Gamma''_k eta_s`` as the 1-2-3 sequence, the reference as the exponential map. Both are exact
rotations that agree to first order, but the first-order dependence of the node's angular-velocity Jacobian on
``theta`` (hence ``dM/d eta_s`` in the station-mode rows) and the rate-squared term ``W' theta'`` depend on the
second-order part of the parametrisation, so the two are *different coordinates* at ``O(theta)``; observed: with
``eta_s`` = 1e-3 the station-mode rows of M differ by 1.7e-7 of their size, linearly in ``eta_s``; at
``eta_s = 0`` with ``eta_s'`` != 0 the accelerations differ by ~4e-12 at ``eta_s'`` = 1e-4, quadratically. Hence:

* ``test_..._with_the_same_node_rotation``: the reference with its node rotation swapped for the 1-2-3 sequence
  (a 15-line NumPy function below, checked against central differences, monkeypatched into the reference module
  for the test only; the reference's complex-step rate term then differentiates it), at random states with
  finite station deformation and rates: every generalised acceleration, the mass matrix, energy, angular
  momentum and the root loads agree to 1e-10 relative.
* ``test_..._unmodified_reference_at_undeformed_station``: the unmodified reference at ``eta_s = 0`` with small
  station modal rates (1e-6: the parametrisation's quadratic term is then ~1e-16), full rates elsewhere: same
  quantities to 1e-10.

Tolerance 1e-10 relative (to each block's largest entry): round-off of two independent formulations (JAX sums the
modal integrals once and solves a Schur-eliminated 22-unknown core; the reference sums 390 particles' inertia
forces per evaluation and solves the full system, whose driver columns carry 1/K_G = 1/6800, condition ~K_G^2
before its Jacobi scaling). Observed: accelerations <= 1.3e-14, root moment 4.5e-14, energy and momentum
<= 5e-15, mass matrix <= 1.8e-12 (its small driver-translation block); ``pytest -s`` prints them. The JAX side is
jitted once (all states share shapes).
"""

from __future__ import annotations

import dataclasses
import re

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from phase1_helpers import simple_actuator_view
from stariss_jax.frames.rotations import dcm_from_quat
from stariss_jax.paths import cases_dir, data_dir
from stariss_jax.reference import flex_station
from stariss_jax.reference.case_files import load_reference_case
from stariss_jax.reference.flex_station import FlexStationReference, station_from_modes
from stariss_jax.sim import phase2

NS = 4  # station modes kept (the lowest four: 1.56, 2.28, 2.28, 2.98 Hz)
DRIVER_NODE = 47  # the case's driver node id (both drivers)
TOL = 1e-10


# ------------------------------------------------------------------------------------------------ the 1-2-3 map
def _C(axis, a):
    """Passive elementary rotation (E - a e_axis~ to first order); complex-step safe."""
    c, s = np.cos(a), np.sin(a)
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    C = np.eye(3, dtype=np.result_type(a, float))
    C[i, i], C[i, j], C[j, i], C[j, j] = c, s, -s, c
    return C


def so3_123(theta):
    """``(R, J)`` of the 1-2-3 sequence with the reference's conventions: ``R = (C3 C2 C1)^T`` (node -> station)
    and ``J`` with the node frame's angular velocity ``J theta'`` (station components): the columns are the axes
    of the three elementary turns, ``e1``, ``C1^T e2``, ``C1^T C2^T e3``."""
    theta = np.asarray(theta)
    C1, C2, C3 = _C(0, theta[0]), _C(1, theta[1]), _C(2, theta[2])
    R = (C3 @ C2 @ C1).T
    E = np.eye(3)
    J = np.stack([E[0], C1.T @ E[1], C1.T @ C2.T @ E[2]], axis=1)
    return R, J


def test_the_123_map_of_this_test():
    # R' R^T = (J theta')~ by central differences (step 1e-6: truncation ~1e-12), and R ~ E + theta~
    rng = np.random.default_rng(2)
    t, td = rng.normal(size=3) * 0.4, rng.normal(size=3)
    R, J = so3_123(t)
    h = 1e-6
    Rd = (so3_123(t + h * td)[0] - so3_123(t - h * td)[0]) / (2 * h)
    W = Rd @ R.T
    np.testing.assert_allclose(W, -W.T, atol=1e-9)
    np.testing.assert_allclose([W[2, 1], W[0, 2], W[1, 0]], J @ td, atol=1e-9)
    e = np.array([1e-7, -2e-7, 3e-7])
    np.testing.assert_allclose(so3_123(e)[0], np.eye(3) + _tilde(e), atol=1e-13)


def _tilde(a):
    return np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])


# ------------------------------------------------------------------------------------------------ the two models
@pytest.fixture(scope="module")
def models(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("phase2cmp")
    text = (cases_dir() / "phase2" / "phase2-free.toml").read_text()
    text, n = re.subn(r"\[\[fixed_flex\]\].*?(?=\n\[drivers\])", "", text, flags=re.S)
    assert n == 1
    assert "max_frequency_hz = 5.0" in text
    text = text.replace("max_frequency_hz = 5.0", f"n_modes = {NS}")
    (tmp / "jax.toml").write_text(text)
    # the reference's loader wants a [station] table: it feeds only the controllers' gains (no control here)
    (tmp / "ref.toml").write_text(text + "\n[station]\nmass = 1.0\ninertia = [[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]]"
                                  "\ncg = [0.0, 0, 0]\n")
    _, p, cfg, _ = phase2.load_phase2_case(tmp / "jax.toml")
    assert cfg.base.array_model == "hybrid" and cfg.base.controller == "none" and not cfg.fixed_flex_nodes
    rc = load_reference_case(str(tmp / "ref.toml"))
    with np.load(data_dir() / "stations" / "nar-zero-g" / "modes.npz") as z:
        modes = {k: z[k] for k in z.files}
    origin = modes["node_mass"] @ modes["node_xyz"] / modes["node_mass"].sum()
    st = station_from_modes(modes, n_modes=NS, damping=0.0, origin=origin)
    row = int(np.flatnonzero(modes["node_ids"] == DRIVER_NODE)[0])
    assert cfg.driver_nodes == (row, row)
    data = dataclasses.replace(rc.data, h=st.position[row] + rc.data.h)
    ref = FlexStationReference(data, rc.points, st, [row, row])
    np.testing.assert_allclose(np.asarray(p.station.frequency), st.frequency, rtol=1e-12)
    return p, cfg, ref


def _random_state(p, cfg, rng, eta_s_scale, eta_s_dot_scale):
    y0 = phase2.initial_state(p, cfg)
    b = y0.base
    N = b.eta.shape[1]
    q = np.asarray(b.q_is) + rng.normal(0, 0.05, 4)
    base = eqx.tree_at(
        lambda s: (s.r_i, s.q_is, s.v_s, s.w_s, s.theta, s.u, s.eta, s.eta_dot), b,
        (jnp.asarray(rng.normal(0, 1.0, 3)), jnp.asarray(q / np.linalg.norm(q)), jnp.asarray(rng.normal(0, 0.01, 3)),
         b.w_s + rng.normal(0, 0.003, 3), b.theta + rng.normal(0, 0.3, (2, 2)),
         jnp.asarray(rng.normal(0, 0.02, (2, 2))), jnp.asarray(rng.normal(0, 0.05, (2, N))),
         jnp.asarray(rng.normal(0, 0.2, (2, N)))))
    return phase2.Phase2State(base=base, eta_s=jnp.asarray(rng.normal(0, eta_s_scale, NS)),
                              eta_s_dot=jnp.asarray(rng.normal(0, eta_s_dot_scale, NS)))


def _to_reference(ref, y):
    b = y.base
    C0 = np.asarray(dcm_from_quat(b.q_is))
    w0 = np.asarray(b.w_s)
    R0 = C0.T @ np.asarray(b.r_i)
    R0d = np.asarray(b.v_s) - np.cross(w0, R0)  # v = R0' + w x R0
    u = np.asarray(b.u)
    what = np.stack([u[:, 0] * ref.d.KG, u[:, 1]], axis=1)
    return ref.pack(dict(R0=R0, R0d=R0d, C0=C0, w0=w0, theta=np.asarray(b.theta), what=what,
                         **simple_actuator_view(b), eta=np.asarray(b.eta), etad=np.asarray(b.eta_dot),
                         eta_s=np.asarray(y.eta_s), etad_s=np.asarray(y.eta_s_dot))), R0


def _speed_map(ref, R0):
    """``A`` with ``nu_jax = A u_ref``: ``v_s = R0' - R0~ w0``, ``u = diag(1/K_G, 1) w_hat``, the rest equal."""
    A = np.eye(ref.nz)
    A[0:3, 3:6] = -_tilde(R0)
    A[6, 6], A[8, 8] = 1.0 / ref.d.KG[0], 1.0 / ref.d.KG[1]
    return A


def _rel(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


_JITTED = {}


def _jax_side(p, cfg):
    """``(state rates, M, channels)`` at ``(y, t)``, jitted once per case (every state here has the same shapes)."""
    key = id(p)
    if key not in _JITTED:
        def f(y, t):
            dj, M, _ = phase2.derivative_and_mass(y, p, cfg, t=t)
            return dj, M, phase2.diagnostics(t, y, p, cfg)
        _JITTED[key] = (p, jax.jit(f))
    return _JITTED[key][1]


def _compare(p, cfg, ref, y, t=0.0):
    """All relative differences (JAX vs reference) at state ``y``."""
    dj, M, ch = _jax_side(p, cfg)(y, jnp.asarray(t, dtype=float))
    yr, R0 = _to_reference(ref, y)
    s = ref.unpack(yr)
    dr = ref.unpack(ref.rhs(t, yr))
    out = ref.outputs(t, yr)
    Mr, _, _, _ = ref.mass_and_forces(s, np.zeros(3), np.zeros((2, 2)))
    A = _speed_map(ref, R0)
    Mj = A.T @ np.asarray(M) @ A
    w0, R0d = s["w0"], s["R0d"]
    a_ref = dr["R0d"] + np.cross(dr["w0"], R0) + 2 * np.cross(w0, R0d) + np.cross(w0, np.cross(w0, R0))
    a_jax = np.asarray(dj.base.v_s) + np.cross(w0, np.asarray(y.base.v_s))  # transport theorem
    KG = ref.d.KG
    err = {
        "reference-point acceleration": _rel(a_jax, a_ref),
        "w_s'": _rel(dj.base.w_s, dr["w0"]),
        "u' (driver accelerations)": _rel(dj.base.u, np.stack([dr["what"][:, 0] / KG, dr["what"][:, 1]], 1)),
        "eta_s'' (station modes)": _rel(dj.eta_s_dot, dr["etad_s"]),
        "eta'' (array modes)": _rel(dj.base.eta_dot, dr["etad"]),
        "eta_s' (kinematic)": _rel(dj.eta_s, dr["eta_s"]),
        "theta' (kinematic)": _rel(dj.base.theta, dr["theta"]),
        "energy": _rel(ch["energy"], out["energy"]),
        "angular momentum": _rel(ch["angular_momentum"], out["angular_momentum"]),
        "root force": _rel(ch["root_force"], out["root_force"]),
        "root moment": _rel(ch["root_moment"], out["root_moment"]),
    }
    blocks = {"v": slice(0, 3), "w": slice(3, 6), "u": slice(6, 10), "s": slice(10, 10 + NS), "a": slice(10 + NS, None)}
    for k1, s1 in blocks.items():
        for k2, s2 in blocks.items():
            err[f"M[{k1},{k2}]"] = _rel(Mj[s1, s2], Mr[s1, s2])
    # the comparison means something: the station modes are deformed / moving, the drivers turn
    assert np.abs(dr["etad_s"]).max() > 0 and np.abs(s["what"]).max() > 0
    return err


def _check(errs, label):
    worst = {k: max(e[k] for e in errs) for k in errs[0]}
    print(f"\n{label}: worst relative differences over {len(errs)} states")
    for k, v in worst.items():
        print(f"  {k:32s} {v:.1e}")
    bad = {k: v for k, v in worst.items() if not v < TOL}
    assert not bad, f"{label}: above {TOL:.0e}: {bad}"


def test_phase2_matches_the_mass_point_reference_with_the_same_node_rotation(models, monkeypatch):
    # finite station deformation (eta_s ~ 0.3 sqrt(kg) m: node deflections up to ~4e-3 m, node-47 rotations ~5e-4
    # rad, so a missing or wrong term linear in eta_s would show at ~1e-4, far above the bound)
    # and rates (eta_s' ~ 1), the arrays deformed and vibrating, the drivers turning, the station tumbling slowly
    p, cfg, ref = models
    monkeypatch.setattr(flex_station, "so3_exp", so3_123)
    rng = np.random.default_rng(7)
    errs = [_compare(p, cfg, ref, _random_state(p, cfg, rng, 0.3, 1.0), t) for t in (0.0, 20.0, 90.0)]
    _check(errs, "same node rotation (1-2-3 in both)")


def test_phase2_matches_the_unmodified_reference_at_undeformed_station(models):
    # eta_s = 0 and small station modal rates (1e-6): the exponential map and the 1-2-3 sequence then give the same
    # kinematics up to the rate-squared term W' theta' (~1e-12 of the rates squared: far below round-off)
    p, cfg, ref = models
    assert flex_station.so3_exp is not so3_123
    rng = np.random.default_rng(8)
    errs = [_compare(p, cfg, ref, _random_state(p, cfg, rng, 0.0, 1e-6), t) for t in (0.0, 50.0)]
    _check(errs, "unmodified reference, eta_s = 0")
