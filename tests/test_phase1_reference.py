"""The JAX core (Kane's equations with autodiff Jacobians) against the NumPy reference (report's A-matrix form).

The two share no dynamics code: different generalised speeds (array-side vs station-side driver rates),
different attitude parameters (quaternion vs nine direction cosines), separate vs composite driver bodies,
Kane projection vs Newton-Euler with the hinge force and constrained-axis torque eliminated as in 4.1.3.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from phase1_helpers import (
    CONTROLLED_SETS,
    case,
    jax_run,
    jax_trajectory,
    ref_trajectory,
    reference_for,
    simple_actuator_view,
    with_simple_actuators,
)
from stariss_jax.sim.dynamics import evaluate
from stariss_jax.sim.initial import initial_state

LOCKS = [
    ((False, False), (False, False)),
    ((True, False), (False, True)),
    ((False, True), (True, False)),
    ((True, True), (True, True)),
]


def _random_state(y0, rng, config):
    """Perturb every state leaf so that all terms (rates, filters, translation) are exercised."""
    locked = np.array(config.locks, dtype=bool)
    u = np.where(locked, 0.0, rng.normal(0, 0.01, (2, 2)))
    r_i = jnp.asarray(rng.normal(0, 1.0, 3))
    v_s = jnp.asarray(rng.normal(0, 0.01, 3))
    w_s = y0.w_s + jnp.asarray(rng.normal(0, 0.003, 3))
    theta = y0.theta + jnp.asarray(rng.normal(0, 0.3, (2, 2)))
    sim_draws = (jnp.asarray(rng.normal(0, 1e-3, 3)), jnp.asarray(rng.normal(0, 1e-3, (2, 2))),
                 jnp.asarray(rng.normal(0, 1e-3, (2, 2))), jnp.asarray(rng.normal(0, 5.0, (2, 2))))
    return y0.__class__(
        r_i=r_i,
        q_is=y0.q_is,
        v_s=v_s,
        w_s=w_s,
        theta=theta,
        u=jnp.asarray(u),
        eta=y0.eta,
        eta_dot=y0.eta_dot,
        syn=y0.syn,
        syn_dot=y0.syn_dot,
        # the simple actuators' states where the case selects them (the full actuators' states: unused here)
        act=with_simple_actuators(y0.act, *sim_draws),
    )


def _to_reference_state(ref, y, p):
    from stariss_jax.frames.rotations import dcm_from_quat

    C0 = np.asarray(dcm_from_quat(y.q_is))
    w0 = np.asarray(y.w_s)
    R0 = C0.T @ np.asarray(y.r_i)
    R0d = np.asarray(y.v_s) - np.cross(w0, R0)  # v = R0' + w x R0
    what = np.stack([np.asarray(y.u)[:, 0] * ref.d.KG, np.asarray(y.u)[:, 1]], axis=1)  # the reference's own K_G
    return ref.pack(dict(R0=R0, R0d=R0d, C0=C0, w0=w0, theta=np.asarray(y.theta), what=what,
                         **simple_actuator_view(y)))


@pytest.mark.parametrize("locks", LOCKS)
@pytest.mark.parametrize("controlled", [False, True])
def test_instantaneous_dynamics_agree(locks, controlled):
    # Same state in both formulations -> accelerations, root loads, constraint torques, energy and momentum
    # agree to round-off. Tolerance 1e-10 relative: ~1e6 x machine epsilon allows for the 1/K_G^2 = 2e-8 scaling
    # of the reference's matrix (equilibrated before LU) and different summation orders.
    name, sets = ("phase1-rigid", CONTROLLED_SETS) if controlled else ("phase1-free", ())
    p, config = case(name, sets, locks=locks)
    rng = np.random.default_rng(7)
    ref, _ = reference_for(name, sets, locks=locks)
    y0 = initial_state(p, config)
    ev = jax.jit(lambda t, y: evaluate(t, y, p, config))
    for trial in range(3):
        y = _random_state(y0, rng, config)
        t = 10.0 * trial
        dj, ch = ev(t, y)
        yr = _to_reference_state(ref, y, p)
        dr = ref.unpack(ref.rhs(t, yr))
        out = ref.outputs(t, yr)
        w_dot = np.asarray(dj.w_s)
        np.testing.assert_allclose(w_dot, dr["w0"], rtol=1e-10, atol=1e-10 * np.abs(dr["w0"]).max())
        u_dot_ref = np.stack([dr["what"][:, 0] / ref.d.KG, dr["what"][:, 1]], axis=1)
        np.testing.assert_allclose(np.asarray(dj.u), u_dot_ref, rtol=1e-10, atol=1e-10 * np.abs(u_dot_ref).max())
        # translational: JAX v_s' (inertial accel of the reference point, station axes) vs R0'' + w' x R0 + ...
        R0 = ref.unpack(yr)["R0"]
        R0d = ref.unpack(yr)["R0d"]
        w0 = np.asarray(y.w_s)
        a_ref = dr["R0d"] + np.cross(dr["w0"], R0) + 2 * np.cross(w0, R0d) + np.cross(w0, np.cross(w0, R0))
        a_jax = np.asarray(dj.v_s) + np.cross(w0, np.asarray(y.v_s))  # transport theorem
        np.testing.assert_allclose(a_jax, a_ref, rtol=1e-9, atol=1e-10 * np.abs(a_ref).max())
        for key in ("root_force", "root_moment", "constraint_torque", "energy", "angular_momentum", "attitude_error",
                    "array_error", "control_torque", "drive_torque"):
            a, b = np.asarray(ch[key]), np.asarray(out[key])
            np.testing.assert_allclose(a, b, rtol=1e-10, atol=1e-10 * max(np.abs(b).max(), 1e-30), err_msg=key)


def _compare_trajectories(sol, ref, y0, tol):
    ts, w, th, C = jax_trajectory(sol)
    _, w_r, th_r, C_r = ref_trajectory(ref, y0, ts)
    assert np.abs(w - w_r).max() / np.abs(w_r).max() < tol
    assert np.abs(th - th_r).max() / np.abs(th_r).max() < tol
    assert np.abs(C - C_r).max() < tol


def test_trajectory_free_200s():
    # RK4 (dt = 0.05 s) on the free system vs DOP853 (rtol 1e-12): both integration errors are far below the
    # issue's 1e-9 target (the fastest free motion has a period of minutes; (w dt)^4 ~ 1e-16).
    p, config, sol = jax_run("phase1-free", t_end=200.0, dt=0.05, save_every=100)
    ref, y0 = reference_for("phase1-free")
    _compare_trajectories(sol, ref, y0, 1e-9)


def test_trajectory_controlled_200s():
    # Proportional RCS + continuous OCS (sun tracking on): JAX Dopri8 (rtol 1e-12) vs reference DOP853.
    p, config, sol = jax_run(
        "phase1-rigid", CONTROLLED_SETS, t_end=200.0, dt=0.05, save_every=100, solver="dopri8", rtol=1e-12, atol=1e-14
    )
    assert bool(sol.ok)
    ref, y0 = reference_for("phase1-rigid", CONTROLLED_SETS)
    _compare_trajectories(sol, ref, y0, 1e-9)


def test_reference_loader_agrees_with_the_jax_loader():
    """The reference's loader (stariss_jax/reference/case_files.py) and the JAX one read the rigid cases alike.
    Elementwise rtol 1e-14: each input is a printed number times a product of <= 5 exact unit factors (no sums),
    so the two conversions differ by a few roundings (~1e-15) at most; zeros are exact zeros on both sides."""
    from stariss_jax.reference.case_files import load_reference_case
    from stariss_jax.reference.phase1 import data_from_params

    for name, sets in (("phase1-rigid", CONTROLLED_SETS), ("phase1-free", ())):
        p, config = case(name, sets)
        jd, rd = data_from_params(p, config), load_reference_case(name, sets).data
        for f in ("m0", "I0", "r0", "m_d", "I_d", "h", "r_d", "l", "KG", "m_a", "I_a", "c_a"):
            np.testing.assert_allclose(getattr(rd, f), getattr(jd, f), rtol=1e-14, atol=0, err_msg=f)
        for group in ("acs", "ocs", "orbit", "sun", "guidance"):
            for k, v in getattr(jd, group).items():
                assert getattr(rd, group)[k] == pytest.approx(v, rel=1e-14, abs=0), (name, group, k)
        assert (rd.controller, rd.ocs_kind, rd.locks) == (jd.controller, jd.ocs_kind, jd.locks)

