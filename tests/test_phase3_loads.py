"""Steady-spin root loads of a FLEXIBLE appendage in Phase III (stariss_jax/sim/phase3.py, issue 12 "steady-spin
root loads of a flexible appendage against an FE static solve with centrifugal stiffening"), against a NumPy
static solve of the appendage's cantilever FE model.

The model: a rigid station (one node mass with a diagonal inertia, no modes) carrying two identical cantilevered
beams (5 massless Euler-Bernoulli elements, 10 kg point masses at the 5 free nodes, so the FE model has only
translational inertia, as the modal export of ``structures.export.appendage_modal_data`` keeps), the second the
first turned 180 deg about the spin axis X. The pair keeps X a principal axis and the system mass centre on X
whatever the deflection, so the steady spin about X through the undeformed mass centre is an exact equilibrium
and the FE problem of one appendage is a clamped beam spinning about a FIXED axis. Each beam leans out of the
spin plane and off the radius, so the centrifugal load bends it in both planes (all root components non-zero).

The reference (NumPy/SciPy only on matrices the structures API assembles: ``assembly.assemble`` K_e,
``gyroscopic.structure_spin_matrices`` K_c = m W W, ``gyroscopic.centrifugal_prestress`` B): the linear static
solve ``(K_e + K_c + B) u = f_c`` (report 4.3.1 Eq 2 with the beam-column term B) over ALL free DOFs (rotations
included, no condensation), ``f_c = -m W W (x - p)``; the root reaction is the sum of the nodal inertial loads on
the deflected points, ``F = sum m_k W W (x_k + u_k - p)``, ``M = sum (x_k + u_k) x m_k W W (x_k + u_k - p)``
about the clamped root (carrier -> appendage, node frame). Off: ``(K_e + K_c) u = f_c``.

The model under test: ``phase3.initial_state`` (Newton on the modal accelerations of the hybrid-coordinate vector
field) and the ``fixed_flex_root_force``/``_moment`` channels of ``phase3.evaluate`` at t = 0.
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
from stariss_jax.reference.spin_static import centrifugal_static_root_load
from stariss_jax.sim import phase3 as p3
from stariss_jax.structures import assembly as asm
from stariss_jax.structures import export, gyroscopic, modal

OMEGA = 4 * 2 * np.pi / 60  # 4 rpm [rad/s]
RADIUS = 5.0  # root of appendage 1 at (0, RADIUS, 0) from the station node [m]
N_EL, LENGTH, M_PT = 5, 10.0, 10.0
DIR = np.array([0.3, 1.0, 0.4]) / np.linalg.norm([0.3, 1.0, 0.4])
R2 = np.diag([1.0, -1.0, -1.0])  # appendage 2 = appendage 1 turned by pi about X
M_ST, J_ST = 1.0e4, np.diag([4.0e5, 2.0e5, 3.0e5])


@pytest.fixture(scope="module")
def beam():
    X = np.outer(np.linspace(0.0, LENGTH, N_EL + 1), DIR)
    # EI ~ 1e4 N m^2: first cantilever frequency 1.24 rad/s, so Omega^2 / w1^2 = 0.11 (stiffening visible);
    # EA = 1e7 N keeps the axial modes (and the pre-stress' own dynamics) far above the spin rate.
    return asm.make_structure(
        X, beams=asm.Beams([(i, i + 1) for i in range(N_EL)], EA=1e7, EIy=9e3, EIz=1.2e4, GJ=1e4, ref=(0.0, 0.0, 1.0)),
        masses=asm.PointMasses(range(1, N_EL + 1), M_PT), fixed=[(0, "all")])


def _mass_centre():
    """Undeformed system mass centre (NumPy): station node at the origin, the two appendages' point masses."""
    x1 = RADIUS * np.array([0.0, 1.0, 0.0]) + np.outer(np.linspace(0.0, LENGTH, N_EL + 1)[1:], DIR)
    pts = np.concatenate([x1, x1 @ R2.T])
    return pts.sum(0) * M_PT / (M_ST + 2 * N_EL * M_PT)


@pytest.fixture(scope="module")
def modes(beam):
    """All cantilever modes and the modal geometric stiffness basis of both appendages on them (computed once:
    a truncated model takes the leading columns, exact for mass-normalised modes)."""
    res = modal.modal_analysis(beam)
    c = _mass_centre()
    roots = (np.array([0.0, RADIUS, 0.0]), R2 @ np.array([0.0, RADIUS, 0.0]))
    basis = jnp.stack([p3.geometric_basis_node(beam, res, R, R.T @ (c - r)) for R, r in zip((np.eye(3), R2), roots)])
    return res, basis


def _model(s, modes, n_modes):
    """Phase III params/config of the two-beam spinner with the first ``n_modes`` cantilever modes per beam."""
    res, basis = modes
    app = export.appendage_modal_data(s, res, modes=np.arange(n_modes))
    root1 = np.array([0.0, RADIUS, 0.0])
    ff = ms.copies_of_appendage(app, (np.eye(3), R2), (root1, R2 @ root1))
    st = ms.rigid_one_node_station(M_ST, J_ST)
    params = p3.Phase3Params(station=st, fixed_flex=ff, fixed=no_fixed_appendages(), wobble=W.WobbleParams(),
                             initial=p3.Phase3Initial(jnp.asarray(OMEGA), jnp.zeros(3)))
    config = p3.Phase3Config(fixed_flex_nodes=(0, 0), inertia_nodes=(0,), wobble_node=0, geometric_stiffness=True)
    return eqx.tree_at(lambda p: p.geometric, params, basis[:, :, :n_modes, :n_modes],
                       is_leaf=lambda v: v is None), config


@eqx.filter_jit
def _start(params, config):
    y0 = p3.initial_state(params, config)
    dy, ch = p3.evaluate(0.0, y0, params, config)
    return dy, ch["fixed_flex_root_force"], ch["fixed_flex_root_moment"]


def _fe_root_load(s, geometric, condensed=False):
    """NumPy static solve of appendage 1 (its structure axes = node axes) spinning at OMEGA about X through the
    system mass centre; returns the root force and moment (carrier -> appendage) [N, N m]. ``condensed``: solve
    instead in the structure's reduced coordinates u = T q (massless rotations statically condensed with K_e,
    ``assembly.reduction``), the space the modal model's full mode set spans."""
    w = np.array([OMEGA, 0.0, 0.0])
    p = _mass_centre() - np.array([0.0, RADIUS, 0.0])  # a point of the spin axis, appendage coordinates
    Wm = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    K = np.asarray(asm.assemble(s, include_preload=False)[0])
    m = np.asarray(asm.node_lumped_masses(s)[0])
    Kc = np.asarray(gyroscopic.structure_spin_matrices(s, w)[1])
    A = K + Kc
    if geometric:
        A = A + np.asarray(gyroscopic.centrifugal_prestress(s, w, p)[0])
    kw = ({"T": np.asarray(asm.reduction(s, jnp.asarray(K)).T)} if condensed else
          {"free": np.array([i for i in range(6 * s.n_nodes) if i not in set(s.fixed)])})
    F, M, u = centrifugal_static_root_load(A, m, np.asarray(s.nodes), p, Wm @ Wm, **kw)
    assert np.max(np.abs(u)) > 1e-2  # the beam really bends (~0.1 m tip)
    return F, M


def _rel(a, b):
    return float(np.linalg.norm(np.asarray(a) - b) / np.linalg.norm(b))


def test_flexible_root_load_vs_fe_static(beam, modes):
    """Root force and moment at the steady-spin start against the FE static solve, stiffening on and off, with 2, 6
    and all 15 cantilever modes.

    Tolerances: with all 15 modes the modal basis spans the FE model's condensed translational space (massless
    rotations condensed with K_e) and the two formulations are the same up to that condensation: with the
    stiffening OFF the condensation is exact (K_c has no rotational terms, rotations are unloaded), so 1e-10
    (observed 2e-12: round-off of the eigen-solve and the three Newton steps); ON, the beam-column matrix B
    couples the rotations, which the modal model carries only through K_e's condensation, a residual of order
    |B_rot| / |K_e,rot| ~ N l / EI x (u / l) (observed 1.6e-8): 1e-7; against the same static solve in the
    condensed coordinates it is round-off again (observed 9e-13): 1e-10. The geometric stiffness is also only
    projected on the retained modes, so truncation errors are those of a Galerkin static solve: they must fall as
    modes are added (2 -> 6 -> 15; observed 6e-4, 5e-6, 1.6e-8) and stay below 1e-2 at 2 modes (no static
    correction is used: a modal model with few modes misses the quasi-static response of the higher modes to f_c).
    The two appendages are mirror images: their loads agree with R2 to 1e-12 relative."""
    ref = {g: _fe_root_load(beam, g) for g in (True, False)}
    # stiffening changes the root moment by ~3 %: the comparison can tell the two apart
    assert _rel(ref[True][1], ref[False][1]) > 1e-2
    errs = {}
    for n in (2, 6, 15):
        params, config = _model(beam, modes, n)
        for g in (True, False):
            p = params if g else eqx.tree_at(lambda q: q.geometric, params, jnp.zeros_like(params.geometric))
            dy, F, M = _start(p, config)
            # the start is an equilibrium (station rates and modal accelerations ~0)
            assert float(jnp.max(jnp.abs(dy.w_s))) < 1e-12 * OMEGA**2
            assert float(jnp.max(jnp.abs(dy.eta_f_dot))) < 1e-9
            F, M = np.asarray(F), np.asarray(M)
            np.testing.assert_allclose(F[1], R2 @ F[0], rtol=0, atol=1e-12 * np.linalg.norm(F[0]))
            np.testing.assert_allclose(M[1], R2 @ M[0], rtol=0, atol=1e-12 * np.linalg.norm(M[0]))
            errs[n, g] = max(_rel(F[0], ref[g][0]), _rel(M[0], ref[g][1]))
            if n == 15 and g:
                Fc, Mc = _fe_root_load(beam, True, condensed=True)
                errs["condensed"] = max(_rel(F[0], Fc), _rel(M[0], Mc))
    print({k: f"{v:.2e}" for k, v in errs.items()})
    for g in (True, False):
        assert errs[2, g] > errs[6, g] > errs[15, g]
        assert errs[2, g] < 1e-2
    assert errs[15, False] < 1e-10
    assert errs[15, True] < 1e-7
    assert errs["condensed"] < 1e-10


def test_gradient_peak_root_moment_stiffness(beam, modes):
    """d(peak root moment)/d(appendage stiffness_scale) and d(.)/d(spin rate) over a short disturbed run (2 modes,
    transverse rate 0.2 deg/s on the steady spin, 2 s at dt = 0.01 s) against central differences (relative steps
    1e-4). The run, the equilibrium start (Newton) and the peak are smooth in both (the peak is a max over 21
    saved instants and two appendages, away from a tie), truncation ~ h^2 ~ 1e-8 relative: rtol 1e-5."""
    params, config = _model(beam, modes, 2)
    params = eqx.tree_at(lambda p: p.initial.transverse_rate, params, jnp.array([0.0, 0.2, -0.1]) * np.pi / 180)
    cfg = config.replace(dt=0.01, n_steps=200, save_every=10)

    def peak(x):
        p = eqx.tree_at(lambda q: (q.fixed_flex.stiffness_scale, q.initial.spin_rate), params, (x[0], x[1]))
        ts, _, ch = p3.simulate(p, cfg)
        return p3.summary(ts, ch)["peak_root_moment_Nm"]

    x0 = jnp.array([1.0, OMEGA])
    # forward mode (two inputs): far cheaper to compile than reverse mode through the RK4 scan and the Newton
    # start (~10x on the shared machine). The difference points run as one vmapped batch (with channels: this
    # also covers the XLA HLO-verifier bug that a vmap of this simulate over stiffness_scale hit until the
    # channel evaluation was traced with fused small products, docs/phase3.md); the batch's first member must
    # equal the single run to round-off (1e-12 relative). The single run is the primal of the forward-mode
    # program (one jvp per input under lax.map; CI time: no separate compilation of the plain run,
    # docs/testing.md)
    h = 1e-4 * x0
    pts = jnp.stack([x0, x0 + jnp.array([h[0], 0.0]), x0 - jnp.array([h[0], 0.0]),
                     x0 + jnp.array([0.0, h[1]]), x0 - jnp.array([0.0, h[1]])])
    vals = jax.jit(jax.vmap(peak))(pts)
    primal, g = jax.jit(lambda x: jax.lax.map(lambda e: jax.jvp(peak, (x,), (e,)), jnp.eye(2)))(x0)
    np.testing.assert_allclose(vals[0], primal[0], rtol=1e-12)
    assert abs(float(g[0])) > 1e-3 * float(vals[0])  # the stiffness matters
    for i in range(2):
        fd = (vals[1 + 2 * i] - vals[2 + 2 * i]) / (2 * h[i])
        np.testing.assert_allclose(g[i], fd, rtol=1e-5)


def test_string_slack_limit_closed_form():
    """``phase3.string_slack_limit`` on a two-member line: node 0 clamped on the spin axis, node 1 (mass m) at
    radius L held by a beam 0-1 (EA_b), and a pre-tensioned string 1-2 (EA_s, T0) to node 2 clamped at 2L. The
    centrifugal load m Omega^2 L moves node 1 outward by u = m Omega^2 L / (EA_b / L + EA_s / L), which shortens the
    string: its force is T0 - EA_s u / L, slack at Omega^2 = T0 (EA_b + EA_s) / (m L EA_s) (by hand). Tolerance
    1e-10 relative: a linear solve of a 2-DOF axial problem (round-off)."""
    L, m, EA_b, EA_s, T0 = 3.0, 40.0, 2.0e6, 5.0e5, 300.0
    X = np.array([[0.0, 0.0, 0.0], [L, 0.0, 0.0], [2 * L, 0.0, 0.0]])
    s = asm.make_structure(X, beams=asm.Beams([(0, 1)], EA=EA_b, EIy=1e5, EIz=1e5, GJ=1e5, ref=(0.0, 0.0, 1.0)),
                           rods=asm.Rods([(1, 2)], EA=EA_s, tension=T0), masses=asm.PointMasses([1], m),
                           fixed=[(0, "all"), (2, "all")])
    rate, why = p3.string_slack_limit(s, np.array([0.0, 0.0, 1.0]), np.zeros(3))
    expect = np.sqrt(T0 * (EA_b + EA_s) / (m * L * EA_s))
    assert abs(rate / expect - 1.0) < 1e-10, (rate, expect)
    assert "string 1-2" in why or "string 2-3" in why, why
    # a string that gains tension (the spin axis at node 2: node 1 is pulled towards node 0's side) is never slack
    rate_far, _ = p3.string_slack_limit(s, np.array([0.0, 0.0, 1.0]), np.array([2 * L, 0.0, 0.0]))
    assert rate_far == np.inf


def test_spin_validity_names_the_limit():
    """``phase3.spin_validity``: None below ``config.spin_limit`` or with the stiffening off; past it, a sentence
    with the rate, the reason and the switch (host-side check used by run/batch and marked in sweeps)."""
    params = p3.Phase3Params(station=None, fixed_flex=None, fixed=None, wobble=None,
                             initial=p3.Phase3Initial(jnp.asarray(1.0), jnp.zeros(3)))
    cfg = p3.Phase3Config(spin_limit=0.9, spin_limit_reason="fixed_flex[0]: string 8-16 goes slack")
    why = p3.spin_validity(params, cfg)
    assert why is not None and "string 8-16" in why and "geometric_stiffness=false" in why
    assert p3.spin_validity(params, cfg.replace(spin_limit=1.5)) is None
    assert p3.spin_validity(params, cfg.replace(geometric_stiffness=False)) is None
