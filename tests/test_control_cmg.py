"""GE 3PM CMG (control/cmg3pm.py): frames, steering, conservation, loop characteristics, RK4 stability, limits."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from stariss_jax.control import cmg3pm as C
from stariss_jax.verify import cases_control as K


# (the case's run_cases check lives in tests/test_verify_all.py: the case has one size, so the reduced run there
# is the same run; running it here too would only repeat it)


def test_frames_outer_axis_is_roll_and_nominal_momentum_zero():
    p = C.CMG3PMParams()
    s0 = C.cmg3pm_initial_state()
    assert np.allclose(C.cmg3pm_momentum_s(s0, p), 0.0, atol=1e-9)
    # single wheel momenta lie in the pitch-yaw plane at gamma = 0 and rotate about roll with alpha
    for a in (0.0, 0.3, 1.0):
        s = K.eqx_replace(s0, alpha=jnp.array([a, 0.0, 0.0]))
        dh = C.cmg3pm_momentum_s(s, p) - C.cmg3pm_momentum_s(s0, p)
        assert abs(float(dh[0])) < 1e-9
    # inner gimbal tilts the momentum out of plane: roll component h sin(gamma)
    s = K.eqx_replace(s0, gamma=jnp.array([0.2, 0.2, 0.2]))
    assert float(C.cmg3pm_momentum_s(s, p)[0]) == pytest.approx(3 * float(p.h) * np.sin(0.2))


def test_steering_realises_commanded_torque_at_nominal():
    """With the gimbals running at the commanded rates, the gimbal-rate torque equals the command (momentum
    geometry, 4.1.5.3.1 errata: 1/(h cos gamma) in both laws)."""
    p = C.CMG3PMParams(k_p=0.0, k_ah=0.0, eps_sr=1e-12, t_stick_inner=0.0, t_run_inner=0.0, t_stick_outer=0.0,
                       t_run_outer=0.0)
    tc_s = jnp.array([40.0, -25.0, 60.0])
    s = K.eqx_replace(C.cmg3pm_initial_state(), t_cmd_g=C.P_GS @ tc_s)
    inp = C.CMG3PMInputs(jnp.zeros(3), jnp.zeros(3), jnp.zeros(3))
    # run the gimbals at the commanded rates (the commands do not depend on the rates at gamma = 0, w = 0)
    deriv = jax.jit(lambda s: C.cmg3pm_derivative(0.0, s, p, inp)[1])
    out0 = deriv(s)
    s = K.eqx_replace(s, alpha_dot=out0["rate_cmd_outer"], gamma_dot=out0["rate_cmd_inner"])
    out = deriv(s)
    # torque on station from a non-rotating station = -(dH/dt) ; with the motor torques balanced it equals T_v
    # residual: the gimbal-gyroscopic term J_i gamma' alpha' (~3e-4 N m) that the steering ignores
    assert np.allclose(out["torque_on_station_s"], tc_s, rtol=0.0, atol=1e-3)


def test_rk4_stable_at_report_dt():
    a = K.cmg_closed_loop_matrix(C.CMG3PMParams())
    z = np.linalg.eigvals(a) * C.RECOMMENDED_DT
    r = np.abs(1 + z + z**2 / 2 + z**3 / 6 + z**4 / 24)
    assert np.max(r) < 1.0 + 1e-12
    assert np.max(np.abs(z)) < 0.5  # accurate, not just stable: fastest pole 50/s -> 0.25


def test_dt_convergence_fourth_order():
    """Station + CMG, linear regime: halving dt reduces the error ~16x (RK4, smooth right-hand side)."""
    p = C.CMG3PMParams(t_stick_inner=0.0, t_run_inner=0.0, t_stick_outer=0.0, t_run_outer=0.0)
    inertia = K.I_BASE

    @jax.jit
    def final_w(n):  # one compile for every step count (dynamic trip count)
        dt = 1.0 / n

        def f(y):
            w, cs = y
            dc, out = C.cmg3pm_derivative(0.0, cs, p, C.CMG3PMInputs(w, jnp.zeros(3), -w))
            return ((out["torque_on_station_s"] - jnp.cross(w, inertia * w)) / inertia, dc), None

        y = jax.lax.fori_loop(0, n, lambda i, y: K.rk4(f, y, dt)[0],
                              (jnp.array([1e-6, 2e-6, -1e-6]), C.cmg3pm_initial_state()))
        return y[0]

    ref = final_w(800)
    e1 = np.max(np.abs(final_w(100) - ref))
    e2 = np.max(np.abs(final_w(200) - ref))
    assert 10.0 < e1 / e2 < 20.0
    assert e2 < 1e-6 * 2e-6


def test_inner_gimbal_limit_respected():
    p = C.CMG3PMParams(gamma_max=0.3, k_attitude=(0.0, 0.0, 0.0), k_rate=(0.0, 0.0, 0.0))
    inp = C.CMG3PMInputs(jnp.zeros(3), jnp.zeros(3), jnp.zeros(3), jnp.array([-800.0, 0.0, 0.0]))

    def body(s, _):
        sn, _ = K.rk4(lambda y: C.cmg3pm_derivative(0.0, y, p, inp), s, 0.005)
        sn, _ = C.cmg3pm_discrete_update(s, sn, p, inp, 0.005)
        return sn, sn.gamma

    _, g = jax.lax.scan(body, C.cmg3pm_initial_state(), None, length=2000)
    g = np.asarray(g)
    assert np.max(np.abs(g)) <= 0.3 + 1e-3
    assert np.max(np.abs(g)) > 0.29  # it did reach the limit


def test_desaturation_by_jets_conserves_with_external_torque():
    """Jets unload the CMGs: station + CMG momentum changes exactly by the jets' angular impulse."""
    from stariss_jax.control import jets as J

    inertia = K.I_BASE
    pc = C.CMG3PMParams(desat_band=0.1, k_desat=1.0)
    # 2-lb jets (180 N m couples): well inside the CMG torque capability, so the CMG holds attitude while unloading
    pj = J.rcs16_params(thrust=2.0 * J.LBF, k1=(0.0, 0.0, 0.0), k_cmd=(1e-3, 1e-3, 1e-3), e_db=(0.05, 0.05, 0.05),
                        min_on_time=0.0)
    dt = 0.005
    w0 = jnp.array([0.0, 3e-4, 0.0])  # 3400 N m s to absorb, then to dump

    def f(y, js):
        q, w, cs = y
        inp = C.CMG3PMInputs(w, K._phi(q), -w)
        dc, out = C.cmg3pm_derivative(0.0, cs, pc, inp)
        _, oj = J.jets_derivative(0.0, js, pj, J.JetsInputs(jnp.zeros(3), jnp.zeros(3)))
        tau = out["torque_on_station_s"] + oj["torque_on_station_s"]
        wd = (tau - jnp.cross(w, inertia * w)) / inertia
        return (0.5 * K.quat_mul(q, jnp.concatenate([jnp.zeros(1), w])), wd, dc), oj

    def body(c, _):
        y, js = c
        yn, oj = K.rk4(lambda z: f(z, js), y, dt)
        q, w, cs = yn
        dj, _ = J.jets_derivative(0.0, js, pj, J.JetsInputs(jnp.zeros(3), jnp.zeros(3)))
        cs, imp = C.cmg3pm_discrete_update(y[2], cs, pc, C.CMG3PMInputs(w, K._phi(q), -w), dt)
        w = w + imp / inertia
        q = q / jnp.linalg.norm(q)
        # angular impulse in inertial frame (torque constant over the step: latched jets; attitude ~ fixed)
        js = K._add(js, dj, dt)
        hs = C.cmg3pm_momentum_s(cs, pc)
        cmd = C.cmg3pm_desat_torque(hs, pc)
        js = J.jets_discrete_update(js, pj, J.JetsInputs(jnp.zeros(3), jnp.zeros(3), cmd), dt)
        ltot = K.dcm_is(q) @ (inertia * w + hs)
        return ((q, w, cs), js), (ltot, jnp.linalg.norm(hs), js.angular_impulse_s)

    y0 = (jnp.array([1.0, 0, 0, 0]), w0, C.cmg3pm_initial_state())
    _, (ltot, hn, ang) = jax.lax.scan(body, (y0, J.jets_initial_state()), None, length=6000)
    ltot, hn, ang = map(np.asarray, (ltot, hn, ang))
    l0 = np.asarray(inertia * w0)
    assert hn.max() > 2000.0  # absorbed (3390 N m s offered; jets start unloading above the 0.1 h band)
    assert hn[-1] < 0.1 * float(pc.h) + 60.0  # dumped to the band (+ the 50 N m jet threshold / k_desat)
    # momentum balance: L(t) - L(0) = angular impulse of the jets (attitude stays ~1e-5 rad: station ~ inertial)
    assert np.max(np.abs(ltot[-1] - l0 - ang[-1])) < 1e-3 * np.abs(l0).max()


def _hand_torque(s, ds, p, w):
    """Hand-derived torque on the station for J_Gi(y) = J_Gi(z) (constant I_Go): the printed T_out of lines
    1727-1775 (errata signs) in each gimbal frame, rotated with P^T R3^T (erratum 1886), minus w x (J gimbal rates)."""
    th = s.alpha + p.skew
    out = jnp.zeros(3)
    i_go = p.j_outer + p.j_inner_z
    for i in range(3):
        c, si = jnp.cos(th[i]), jnp.sin(th[i])
        r3 = jnp.array([[c, si, 0.0], [-si, c, 0.0], [0.0, 0.0, 1.0]])
        om = r3 @ C.P_GS @ w
        cg, sg = jnp.cos(s.gamma[i]), jnp.sin(s.gamma[i])
        ad, gd = s.alpha_dot[i], s.gamma_dot[i]
        t_i = jnp.array([
            -p.j_inner * ds.gamma_dot[i] + (ad + om[2]) * p.h * cg - om[1] * p.h * sg,
            (gd + om[0]) * p.h * sg,
            -i_go * ds.alpha_dot[i] - (gd + om[0]) * p.h * cg,
        ])
        # gimbal-relative momentum terms the report drops (J a' g' and w x J rates)
        h_rel = jnp.array([p.j_inner * gd, 0.0, i_go * ad])
        t_i = t_i - ad * jnp.cross(jnp.array([0.0, 0.0, 1.0]), h_rel) - jnp.cross(om, h_rel)
        out = out + C.P_GS.T @ r3.T @ t_i
    return out


@pytest.mark.parametrize("smooth", [False, True])
def test_torque_matches_hand_derivation_and_momentum_rate(smooth):
    """Torque on the station vs the report's T_out (hand-derived, independent code) and vs -(dH/dt + w x H)."""
    p = C.CMG3PMParams(j_inner_y=C.SLUG_FT2 * 4.0)  # J_Gi(y) = J_Gi(z): the report's constant-inertia case
    s = C.CMG3PMState(jnp.array([0.3, -0.2, 1.1]), jnp.array([0.02, -0.05, 0.01]), jnp.array([0.2, -0.4, 0.1]),
                      jnp.array([-0.03, 0.04, 0.02]), jnp.array([50.0, -20.0, 10.0]), jnp.zeros(3), jnp.zeros(3))
    w = jnp.array([1e-3, -2e-3, 5e-4])
    inp = C.CMG3PMInputs(w, jnp.array([1e-4, 0, -1e-4]), -w)
    ds, out = jax.jit(lambda s: C.cmg3pm_derivative(0.0, s, p, inp, smooth))(s)
    assert np.allclose(out["torque_on_station_s"], _hand_torque(s, ds, p, w), rtol=1e-10, atol=1e-9)
    h, hdot = jax.jvp(lambda st: C.cmg3pm_momentum_s(st, p), (s,), (ds,))
    assert np.allclose(out["torque_on_station_s"], -(hdot + jnp.cross(w, h)), rtol=1e-10, atol=1e-9)


def test_diffrax_adaptive_setting_matches_fixed_step():
    """The adaptive setting recommended in docs/control.md (Tsit5, PID rtol 1e-8, atol 1e-12, dtmax 0.005 s) on
    the smooth form agrees with fixed-step RK4 at the report's 0.005 s."""
    import diffrax

    inertia = K.I_BASE
    p = C.CMG3PMParams()

    def vf(t, y, args):
        q, w, cs = y
        dc, out = C.cmg3pm_derivative(t, cs, p, C.CMG3PMInputs(w, K._phi(q), -w), True)
        wd = (out["torque_on_station_s"] - jnp.cross(w, inertia * w)) / inertia
        return (0.5 * K.quat_mul(q, jnp.concatenate([jnp.zeros(1), w])), wd, dc)

    w0 = jnp.array([1e-4, 2e-4, -1.5e-4])
    y0 = (jnp.array([1.0, 0, 0, 0]), w0, C.cmg3pm_initial_state())
    sol = jax.jit(lambda y: diffrax.diffeqsolve(
        diffrax.ODETerm(vf), diffrax.Tsit5(), 0.0, 2.0, 0.005, y,
        stepsize_controller=diffrax.PIDController(rtol=1e-8, atol=1e-12, dtmax=0.005), max_steps=100000))(y0)
    w_rk4 = K.simulate_station_cmg(p, w0, t_end=2.0, smooth=True)["w"][-1]
    assert np.max(np.abs(np.asarray(sol.ys[1][-1]) - np.asarray(w_rk4))) < 1e-4 * float(jnp.max(jnp.abs(w0)))
