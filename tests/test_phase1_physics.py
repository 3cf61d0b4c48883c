"""Phase I physics checks: conservation, locks against rigid-body closed forms, closed-loop requirements."""

import jax
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from phase1_helpers import jax_run
from stariss_jax.frames.rotations import dcm_from_quat

ALL_LOCKED = ((True, True), (True, True))


@pytest.mark.xla_full_opt  # 200000 RK4 steps: running the program, not compiling it, is the cost
def test_free_conservation_1000s():
    # phase1-free: no control, no external torque. Angular momentum about the system CM is a first integral;
    # RK4 at dt = 0.005 s conserves it to round-off accumulation (2e5 steps x 1e-16 ~ 1e-13): bound 1e-10.
    # Energy (all kinetic) drifts only by the integrator's truncation error, ~ (w dt)^4 ~ 1e-20 per step: 1e-9.
    p, config, sol = jax_run("phase1-free", t_end=1000.0)
    assert bool(sol.ok)
    H = np.asarray(sol.channels["angular_momentum"])
    E = np.asarray(sol.channels["energy"])
    assert np.max(np.linalg.norm(H - H[0], axis=1)) / np.linalg.norm(H[0]) < 1e-10
    assert np.max(np.abs(E - E[0])) / E[0] < 1e-9
    assert float(sol.summary["angular_momentum_drift_rel"]) < 1e-10
    # the drivers really move (the check is not vacuous)
    th = np.asarray(sol.states.theta)
    assert np.abs(th[-1] - th[0]).max() > np.radians(1.0)


def _composite(p):
    """Mass, CM (station axes) and inertia about the CM of the locked system, from the case's mass data."""
    from stariss_jax.bodies.rigid import MIRROR
    from stariss_jax.reference.phase1 import R1, R3

    th = np.asarray(p.initial.driver_angles)
    bodies = [(float(p.station.mass), np.asarray(p.station.cg), np.asarray(p.station.inertia))]
    for J in range(2):
        C = (MIRROR[J] @ R3(th[J, 1]) @ R1(th[J, 0])).T
        h = np.asarray(p.drivers.hinge[J])
        rd = np.asarray(p.drivers.cg[J])
        ra = rd + np.asarray(p.drivers.root[J]) + np.asarray(p.arrays.cg[J])
        bodies.append((float(p.drivers.mass[J]), h + C @ rd, C @ np.asarray(p.drivers.inertia[J]) @ C.T))
        bodies.append((float(p.arrays.mass[J]), h + C @ ra, C @ np.asarray(p.arrays.inertia[J]) @ C.T))
    m = sum(b[0] for b in bodies)
    cm = sum(b[0] * b[1] for b in bodies) / m
    I = sum(b[2] + b[0] * ((b[1] - cm) @ (b[1] - cm) * np.eye(3) - np.outer(b[1] - cm, b[1] - cm)) for b in bodies)
    return bodies, cm, I


def test_all_locked_is_one_rigid_body_and_constraint_torques():
    # With all four axes locked the system is one rigid body: its rate must follow Euler's torque-free equations
    # for the composite inertia (scipy DOP853, rtol 1e-12), and each locked axis must carry the torque that a
    # direct Newton-Euler balance of driver + array about the hinge requires.
    p, config, sol = jax_run("phase1-free", locks=ALL_LOCKED, t_end=300.0, dt=0.01, save_every=500)
    bodies, cm, I = _composite(p)
    w0 = np.asarray(sol.states.w_s[0])
    ts = np.asarray(sol.ts)
    euler = lambda t, w: np.linalg.solve(I, -np.cross(w, I @ w))  # noqa: E731
    ref = solve_ivp(euler, (0, ts[-1]), w0, t_eval=ts, method="DOP853", rtol=1e-12, atol=1e-16)
    w = np.asarray(sol.states.w_s)
    assert np.abs(w - ref.y.T).max() / np.abs(ref.y).max() < 1e-9
    assert np.abs(np.asarray(sol.states.theta) - np.asarray(sol.states.theta[0])).max() < 1e-14

    Tc = np.asarray(sol.channels["constraint_torque"])
    for k in range(0, len(ts), 3):
        wk = ref.y[:, k]
        al = euler(0.0, wk)
        for J in range(2):
            h = np.asarray(p.drivers.hinge[J])
            Mh = np.zeros(3)
            for mb, pb, Ib in bodies[1 + 2 * J : 3 + 2 * J]:
                rel = pb - cm  # system CM is unaccelerated (free system)
                a = np.cross(al, rel) + np.cross(wk, np.cross(wk, rel))  # station axes, rotating-frame accel
                Mh += Ib @ al + np.cross(wk, Ib @ wk) + mb * np.cross(pb - h, a)
            th = np.asarray(p.initial.driver_angles[J])
            vane = np.array([0.0, -np.sin(th[0]), np.cos(th[0])])  # vane axis in station axes (4.1.5.2 i_psi)
            scale = np.abs(Mh).max()
            np.testing.assert_allclose(Tc[k, J, 0], Mh[0], rtol=1e-7, atol=1e-9 * scale)
            np.testing.assert_allclose(Tc[k, J, 1], vane @ Mh, rtol=1e-7, atol=1e-9 * scale)


@pytest.mark.xla_full_opt  # the case as shipped, 40000 flexible RK4 steps: 17.7 -> 10.8 CPU s (docs/testing.md, session 10)
def test_baseline_closed_loop_meets_requirements():
    # Section 3.1 (line 252): +-0.25 deg attitude and 0.05 deg/s rate after acquisition (t >= t_acquire).
    p, config, sol = jax_run("phase1-baseline", orbit_model="brouwer")  # the case as shipped
    assert bool(sol.ok)
    s = sol.summary
    assert float(s["max_pointing_error_after_acquisition_deg"]) < 0.25
    assert float(s["max_rate_error_after_acquisition_deg_s"]) < 0.05
    # sun tracking: following error of a rate-feedback loop at orbital rate n is 2 zeta n / omega (closed form)
    n = np.sqrt(3.986004418e14 / (6378137.0 + float(p.orbit.altitude)) ** 3)
    err = np.asarray(sol.channels["array_error"])[-1]
    expected = float(p.ocs.k_rate) * n / float(p.ocs.k_angle)
    # the sun turns about the station roll axis (orbit normal) at -n in station axes; the roll loop lags it
    np.testing.assert_allclose(np.abs(err[:, 0]), expected, rtol=0.05)
    assert np.abs(err[:, 1]).max() < 1e-3 * expected + 1e-6


def test_rk4_fourth_order():
    # Global error of the fixed-step integrator on the free system scales as dt^4 (fit of log error vs log dt).
    # Fast initial rates (tens of deg/s) so that truncation error dominates round-off at these steps.
    fast = ("initial.driver_rates=[[0.35, -0.26], [0.17, 0.44]]", "initial.rate_offset=[0.03, -0.05, 0.02]")
    # The three coarse steps share one compiled program (issue 10, CI time): the step count and the save stride
    # are static, dt is traced, so each runs N = 200 steps with outputs every 50 and is read at the save where
    # n dt = 20 s (step 50, 100 and 200). That save is the same sequence of RK4 steps from the same start as a
    # run that stops at 20 s, and the orbit frame's sample grid (orbit_sample_steps = 200: one interval of 200 dt
    # from t = 0) is the same as that run's; what the coarse runs do after 20 s is not used.
    errs = []
    ref = jax_run("phase1-free", fast, t_end=20.0, dt=0.0125, save_every=1600)[2]
    n_steps, every = 200, 50
    for dt in (0.4, 0.2, 0.1):
        sol = jax_run("phase1-free", fast, t_end=n_steps * dt, dt=dt, save_every=every)[2]
        k = int(round(20.0 / dt)) // every  # the save at t = 20 s
        assert abs(float(sol.ts[k]) - 20.0) <= 1e-12 and float(ref.ts[-1]) == pytest.approx(20.0, abs=1e-12)
        errs.append(np.abs(np.asarray(sol.states.w_s[k]) - np.asarray(ref.states.w_s[-1])).max())
    slope = np.polyfit(np.log([0.4, 0.2, 0.1]), np.log(errs), 1)[0]
    assert 3.5 < slope < 4.5, (slope, errs)
