"""Verification cases of the full-fidelity actuators (issue 5): CMG, jets, bang-bang OCS, wobble damper.

Each case drives the actuator with a small self-contained plant (a rigid station obeying
``I w' + w x (I w) = T``, or a drive on a fixed base) integrated by classical RK4 under ``lax.scan`` with the
actuators' discrete updates once per step, and compares against an independent value: a conservation law, a
closed form (phase plane, square-wave limit cycle, Eq 3 of 3.2.1) or an eigen-analysis.
The rigs here are test stands, not the simulator's vector field (that is the lead's ``sim/``).
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp
import numpy as np
from jax.flatten_util import ravel_pytree

from stariss_jax.control import cmg3pm as C
from stariss_jax.control import jets as J
from stariss_jax.control import ocs_bangbang as O
from stariss_jax.control import wobble as W
from stariss_jax.reference import control_ref as R
from stariss_jax.verify.registry import Row, register

I_BASE = C.BASELINE_INERTIA


# ------------------------------------------------------------------------------------------------ rig utilities
def _add(y, k, a):
    return jax.tree.map(lambda u, v: u + a * v, y, k)


def rk4(f, y, dt):
    """One classical RK4 step of ``f(y) -> (dy, aux)``; returns (y_next, aux at the step start).

    The four stages run as a ``lax.scan`` over the Butcher coefficients, so ``f`` is traced once, not four times
    (a 4x smaller program: compile time dominates these short test runs)."""
    c = jnp.array([0.0, 0.5, 0.5, 1.0])
    b = jnp.array([1.0, 2.0, 2.0, 1.0]) / 6.0
    zero = jax.tree.map(jnp.zeros_like, y)

    def stage(carry, cb):
        k_prev, acc = carry
        k, aux = f(_add(y, k_prev, cb[0] * dt))
        return (k, _add(acc, k, cb[1] * dt)), aux

    (_, acc), aux = jax.lax.scan(stage, (zero, zero), jnp.stack([c, b], -1))
    return _add(y, acc, 1.0), jax.tree.map(lambda a: a[0], aux)


def quat_mul(a, b):
    """Hamilton product, scalar first."""
    a0, av, b0, bv = a[0], a[1:], b[0], b[1:]
    return jnp.concatenate([jnp.array([a0 * b0 - av @ bv]), a0 * bv + b0 * av + jnp.cross(av, bv)])


def dcm_is(q):
    """``C_is`` (maps station components to inertial) of the scalar-first unit quaternion ``q``."""
    q0, q1, q2, q3 = q
    return jnp.array([
        [1 - 2 * (q2 * q2 + q3 * q3), 2 * (q1 * q2 - q0 * q3), 2 * (q1 * q3 + q0 * q2)],
        [2 * (q1 * q2 + q0 * q3), 1 - 2 * (q1 * q1 + q3 * q3), 2 * (q2 * q3 - q0 * q1)],
        [2 * (q1 * q3 - q0 * q2), 2 * (q2 * q3 + q0 * q1), 1 - 2 * (q1 * q1 + q2 * q2)],
    ])


def _phi(q):
    """Small-angle attitude error commanded(identity) - actual [rad]."""
    return -2.0 * jnp.sign(q[0]) * q[1:]


# ------------------------------------------------------------------------------------------------ CMG rigs
def simulate_station_cmg(p: C.CMG3PMParams, w0, phi0=(0.0, 0.0, 0.0), t_end=20.0, dt=C.RECOMMENDED_DT,
                         smooth=False, inertia=I_BASE):
    """Rigid station + 3PM CMG, inertial attitude hold. Returns dict of histories (per step end).

    Compiled once per (number of steps, dt, smooth): parameters, initial state and inertia are traced, so cases
    that share a horizon share the compiled program."""
    n = int(round(t_end / dt))
    return _sim_cmg(p, jnp.asarray(w0, float), jnp.asarray(phi0, float), jnp.asarray(inertia, float), n=n,
                    dt=float(dt), smooth=bool(smooth))


@functools.partial(jax.jit, static_argnames=("n", "dt", "smooth"))
def _sim_cmg(p, w0, phi0, inertia, *, n, dt, smooth):
    q0 = jnp.concatenate([jnp.ones(1), -0.5 * phi0])
    q0 = q0 / jnp.linalg.norm(q0)

    def f(y):
        q, w, cs = y
        inp = C.CMG3PMInputs(w, _phi(q), -w)
        dc, out = C.cmg3pm_derivative(0.0, cs, p, inp, smooth)
        wd = (out["torque_on_station_s"] - jnp.cross(w, inertia * w)) / inertia
        return (0.5 * quat_mul(q, jnp.concatenate([jnp.zeros(1), w])), wd, dc), out

    def l_i(y):
        q, w, cs = y
        return dcm_is(q) @ (inertia * w + C.cmg3pm_momentum_s(cs, p))

    def body(y, _):
        yn, out = rk4(f, y, dt)
        q, w, cs = yn
        if not smooth:
            cs, imp = C.cmg3pm_discrete_update(y[2], cs, p, C.CMG3PMInputs(w, _phi(q), -w), dt)
            w = w + imp / inertia
        yn = (q / jnp.linalg.norm(q), w, cs)
        return yn, dict(L_i=l_i(yn), w=w, phi=_phi(q), H_s=C.cmg3pm_momentum_s(cs, p),
                        sat=out["saturation"], stuck=jnp.sum(cs.stuck_inner + cs.stuck_outer))

    y0 = (q0, w0, C.cmg3pm_initial_state())
    _, hist = jax.lax.scan(body, y0, None, length=n)
    hist["L0_i"] = l_i(y0)
    return hist


def cmg_closed_loop_matrix(p: C.CMG3PMParams, inertia=I_BASE):
    """Jacobian of (phi, w, CMG state) of the linearised inertial-hold loop at the nominal state (no friction)."""
    return np.asarray(_closed_loop_jac(p, jnp.asarray(inertia)))


@jax.jit
def _closed_loop_jac(p, inertia):
    p = eqx_replace(p, t_stick_inner=0.0, t_run_inner=0.0, t_stick_outer=0.0, t_run_outer=0.0)

    def f(y):
        phi, w, cs = y
        dc, out = C.cmg3pm_derivative(0.0, cs, p, C.CMG3PMInputs(w, phi, -w), False)
        return (-w, (out["torque_on_station_s"] - jnp.cross(w, inertia * w)) / inertia, dc)

    x0, unravel = ravel_pytree((jnp.zeros(3), jnp.zeros(3), C.cmg3pm_initial_state()))
    return jax.jacfwd(lambda x: ravel_pytree(f(unravel(x)))[0])(x0)


def eqx_replace(p, **kw):
    import equinox as eqx

    names = list(kw)
    return eqx.tree_at(lambda m: [getattr(m, k) for k in names], p, [jnp.asarray(kw[k], float) for k in names])


def dominant_modes(a_mat):
    """(omega_n [rad/s], zeta) of the three slowest oscillatory eigenpairs (the attitude loops)."""
    ev = np.linalg.eigvals(a_mat)
    ev = ev[(np.abs(ev.imag) > 1e-8) & (ev.imag > 0)]
    ev = ev[np.argsort(np.abs(ev))][:3]
    return np.abs(ev), -ev.real / np.abs(ev)


def cmg_gains_for(omega_n=np.sqrt(2.0), zeta=1.0 / np.sqrt(2.0), p=None, inertia=I_BASE):
    """K_D, K_R (3,) that place the full linearised CMG loop's attitude poles at (omega_n, zeta), by Newton on
    ``K_D = a I, K_R = b I`` (the torque loop and gimbal servos lag, so a = b = 2 gives slightly off poles)."""
    from scipy.optimize import fsolve

    p = p or C.CMG3PMParams()
    inertia = np.asarray(inertia)

    def resid(ab):
        pp = eqx_replace(p, k_attitude=ab[0] * inertia, k_rate=ab[1] * inertia)
        wn, z = dominant_modes(cmg_closed_loop_matrix(pp, inertia))
        return [np.mean(wn) / omega_n - 1.0, np.mean(z) / zeta - 1.0]

    ab = fsolve(resid, [omega_n**2, 2 * zeta * omega_n], xtol=1e-10)
    return ab[0] * inertia, ab[1] * inertia


def cmg_hangup_run(k_ah, t_end=12.0, dt=C.RECOMMENDED_DT, torque_yaw=300.0, dither=0.5, stiction=C.FT_LB):
    """CMG on a fixed test stand (w = 0) started at the antiparallel internal singularity
    ``alpha = (0, 60, -60) deg`` (theta = 0/180/180: H = h along -yaw, planar Jacobian rank 1) and commanded a
    yaw torque along the singular direction. Default gimbal friction (1 ft-lb stiction): without friction the exact singular
    point is an unstable equilibrium that round-off alone eventually leaves. Returns (singularity measure, delivered yaw torque) histories."""
    p = C.CMG3PMParams(k_ah=k_ah, sr_dither=dither, k_attitude=(0.0, 0.0, 0.0), k_rate=(0.0, 0.0, 0.0),
                       t_stick_inner=stiction, t_run_inner=0.7 * stiction, t_stick_outer=stiction,
                       t_run_outer=0.7 * stiction)
    s0 = C.cmg3pm_initial_state()
    s0 = eqx_replace(s0, alpha=np.deg2rad([0.0, 60.0, -60.0]))
    m, ty = _hangup(p, s0, jnp.asarray(torque_yaw, float), n=int(round(t_end / dt)), dt=float(dt))
    return np.asarray(m), np.asarray(ty)


@functools.partial(jax.jit, static_argnames=("n", "dt"))
def _hangup(p, s0, torque_yaw, *, n, dt):
    """Compiled once per (n, dt): the parameters (anti-hang-up gain, dither, friction) are traced."""
    inp = C.CMG3PMInputs(jnp.zeros(3), jnp.zeros(3), jnp.zeros(3), jnp.zeros(3).at[2].set(torque_yaw))

    def g(z):
        d, out = C.cmg3pm_derivative(z[0], z[1], p, inp, False)
        return (jnp.ones(()), d), out

    def body(c, _):
        (t, sn), out = rk4(g, c, dt)
        sn, _imp = C.cmg3pm_discrete_update(c[1], sn, p, inp, dt)
        return (t, sn), (out["singularity"], out["torque_on_station_s"][2])

    _, (m, ty) = jax.lax.scan(body, (jnp.zeros(()), s0), None, length=n)
    return m, ty


def cmg_rms_pointing(scale_kd, scale_kr, t_end=10.0, dt=C.RECOMMENDED_DT):
    """RMS pointing error [rad] of the CMG-held station (smooth forms) vs scalings of K_D and K_R."""
    p0 = C.CMG3PMParams()
    p = eqx_replace(p0, k_attitude=p0.k_attitude * scale_kd, k_rate=p0.k_rate * scale_kr)
    hist = simulate_station_cmg(p, w0=(2e-6, -1e-6, 1e-6), phi0=(1e-5, -2e-5, 1e-5), t_end=t_end, dt=dt,
                                smooth=True)
    return jnp.sqrt(jnp.mean(jnp.sum(hist["phi"] ** 2, -1)))


# ------------------------------------------------------------------------------------------------ jets rig
def simulate_jets_axis(p: J.JetsParams, axis, inertia, theta0, rate0, t_end, dt, smooth=False):
    """Single-axis rigid station (angle theta about ``axis``) under the jets. Returns histories.

    Compiled once per (axis, number of steps, dt, smooth); parameters and initial conditions are traced."""
    ys, ch, jsf = _sim_jets(p, jnp.asarray(inertia, float), jnp.asarray(theta0, float), jnp.asarray(rate0, float),
                            axis=int(axis), n=int(round(t_end / dt)), dt=float(dt), smooth=bool(smooth))
    return np.asarray(ys), np.asarray(ch), jsf


@functools.partial(jax.jit, static_argnames=("axis", "n", "dt", "smooth"))
def _sim_jets(p, inertia, theta0, rate0, *, axis, n, dt, smooth):
    e_ax = jnp.zeros(3).at[axis].set(1.0)

    def inputs(y):
        return J.JetsInputs(-y[0] * e_ax, -y[1] * e_ax)

    def body(c, _):
        y, js = c

        def f(yy):
            d, o = J.jets_derivative(0.0, js, p, inputs(yy), smooth)
            return jnp.array([yy[1], o["torque_on_station_s"][axis] / inertia]), (d, o)

        yn, (d, o) = rk4(f, y, dt)
        # impulse/propellant rates are constant over an exact-form step (latched firing): Euler is exact there
        js = _add(js, d, dt) if not smooth else js
        if not smooth:
            js = J.jets_discrete_update(js, p, inputs(yn), dt)
        return (yn, js), (yn, o["channels"][2 * axis] - o["channels"][2 * axis + 1])

    (yf, jsf), (ys, ch) = jax.lax.scan(body, (jnp.stack([theta0, rate0]), J.jets_initial_state()), None, length=n)
    return ys, ch, jsf


def jets_limit_cycle(dt=0.01, axis=1, min_on=1.0, n_periods=2.2):
    """16-jet RCS pitch limit cycle vs the phase-plane closed form. Returns (sim dict, closed-form dict)."""
    p = J.rcs16_params(min_on_time=min_on)
    inertia = float(I_BASE[axis])
    tau = np.cross(np.asarray(p.positions - p.cg_s[None, :]), np.asarray(p.directions * p.thrust[:, None]))
    torque = float((np.asarray(p.channel_map).T @ tau)[2 * axis, axis])
    rate_a = 0.5 * torque * min_on / inertia
    cf = J.limit_cycle_closed_form(torque, inertia, float(p.k1[axis]), float(p.k2[axis]), float(p.e_db[axis]),
                                   min_on, rate_a)
    ys, ch, jsf = simulate_jets_axis(p, axis, inertia, 0.0, rate_a, n_periods * cf["period"], dt)
    starts = np.flatnonzero((ch[1:] != 0) & (ch[:-1] == 0)) * dt
    n_pulses = len(starts)
    sim = dict(period=2 * float(np.mean(np.diff(starts))), theta_max=float(ys[:, 0].max()),
               theta_min=float(ys[:, 0].min()), propellant=float(jsf.propellant), n_pulses=n_pulses,
               prop_expected=n_pulses * 2 * float(p.thrust[0]) * min_on / (float(p.isp) * J.G0), torque=torque)
    return sim, cf


# ------------------------------------------------------------------------------------------------ OCS rig
def simulate_ocs_bb(p: O.OCSBangBangParams, inertia, command_rate, t_end, dt, smooth=False, switch_override=None,
                    y0=(0.0, 0.0)):
    """Drive on a fixed base (driver + rigid array inertia [kg m^2]) following ``theta_c = command_rate t``.
    ``switch_override`` (float) holds the exact-form switch latch at that value (stick/slip tests)."""

    def g(z):
        t, y, s = z
        th, w = y
        d, o = O.ocs_bb_derivative(t, s, p, O.OCSInputs(command_rate * t - th, w), smooth)
        acc = jnp.where(o["locked"] > 0.5, 0.0, o["drive_torque"] / inertia)
        return (jnp.ones(()), jnp.array([w, acc]), d), o

    def body(c, k):
        y, s = c
        t = k * dt
        (_, yn, sn), o = rk4(g, (t, y, s), dt)
        if not smooth:
            sn = O.ocs_bb_discrete_update(sn, p, O.OCSInputs(command_rate * (t + dt) - yn[0], yn[1], inertia), dt)
            if switch_override is not None:
                sn = eqx_replace(sn, u=switch_override)
            yn = jnp.where(sn.stuck > 0.5, yn.at[1].set(0.0), yn)
        return (yn, sn), dict(y=yn, u=o["switch"], torque=o["drive_torque"], tm=o["motor_torque"],
                              stuck=sn.stuck, v=sn.v_gen)

    s0 = O.ocs_bb_initial_state()
    if switch_override is not None:
        s0 = eqx_replace(s0, u=switch_override)
    n = int(round(t_end / dt))
    _, h = jax.lax.scan(body, (jnp.asarray(y0, float), s0), jnp.arange(n, dtype=float))
    return jax.tree.map(np.asarray, h)


ARRAY_INERTIA = 77000.0 * 1.3558179483314004  # 3.2.1 line 379, 77,000 slug ft^2 -> kg m^2
ORBIT_RATE = 2 * np.pi / 6000.0  # 100 min orbit, 3.2.1 line 375


def ocs_limit_cycle(dt=0.005, t_end=480.0):
    p = O.OCSBangBangParams()
    h = simulate_ocs_bb(p, ARRAY_INERTIA, ORBIT_RATE, t_end, dt)
    u = h["u"]
    starts = np.flatnonzero((u[1:] > 0.5) & (u[:-1] <= 0.5)) * dt
    e = ORBIT_RATE * (np.arange(len(u)) + 1) * dt - h["y"][:, 0]
    period_cf, t_on_cf = O.limit_cycle_closed_form(float(p.deadband), ORBIT_RATE, float(O.running_rate(p)))
    ons = np.flatnonzero((u[1:] <= 0.5) & (u[:-1] > 0.5)) * dt
    t_on = float(np.mean(ons[-2:] - starts[-2:])) if len(ons) >= 2 else np.nan
    return dict(period=float(np.mean(np.diff(starts))), e_max=float(e[len(e) // 3:].max()), t_on=t_on,
                period_cf=float(period_cf), t_on_cf=float(t_on_cf), deadband=float(p.deadband))


def ocs_stick_slip(dt=1e-4):
    """Switch held on from rest: breakaway when the generator-driven motor torque passes 1250 ft-lb; then the
    switch is held off: the drive decelerates and re-sticks. Returns measured and closed-form times."""
    p = O.OCSBangBangParams()
    h_on = simulate_ocs_bb(p, ARRAY_INERTIA, 0.0, 0.06, dt, switch_override=1.0)
    i_break = int(np.argmax(h_on["stuck"] < 0.5))
    tm_break = float(h_on["tm"][i_break])
    v_break = p.coulomb / (p.gear_ratio * p.motor_gain)
    t_break_cf = float(-p.tau_gen * np.log(1.0 - v_break / (p.amp_a * p.scale_g)))
    torque_while_stuck = float(np.max(np.abs(h_on["torque"][: max(i_break - 1, 1)])))
    return dict(t_break=(i_break + 1) * dt, t_break_cf=t_break_cf, tm_break=tm_break, coulomb=float(p.coulomb),
                torque_while_stuck=torque_while_stuck)


def ocs_restick(dt=1e-3):
    """Slipping at the running rate with the switch off: re-sticks when the rate reaches zero and stays stuck."""
    p = O.OCSBangBangParams()
    # start running at the steady rate with generator at A G (state after a long on-period), then switch off
    h = simulate_ocs_bb(p, ARRAY_INERTIA, 0.0, 2.0, dt, switch_override=0.0, y0=(0.0, float(O.running_rate(p))))
    return h


def ocs_rms_error(tau_gen, t_end=60.0, dt=0.005):
    """RMS drive error [rad] of the smooth bang-bang OCS following orbital rate vs generator time constant."""
    p = eqx_replace(O.OCSBangBangParams(), tau_gen=tau_gen)

    def g(z):
        t, y, s = z
        d, o = O.ocs_bb_derivative(t, s, p, O.OCSInputs(ORBIT_RATE * t - y[0], y[1]), True)
        return (jnp.ones(()), jnp.array([y[1], o["drive_torque"] / ARRAY_INERTIA]), d), None

    def body(c, k):
        (t, y, s), _ = rk4(g, c, dt)
        return (t, y, s), ORBIT_RATE * t - y[0]

    c0 = (jnp.zeros(()), jnp.array([-0.02, 0.0]), O.ocs_bb_initial_state(0.0))
    _, e = jax.lax.scan(body, c0, jnp.arange(int(t_end / dt)))
    return jnp.sqrt(jnp.mean(e**2))


# ------------------------------------------------------------------------------------------------ wobble rig
def simulate_wobble(p: W.WobbleParams, w0, inertia, t_end, dt=0.005, active=True, use_inertia=True):
    """Rigid spinning station + wobble damper. Returns dict of histories (per step end).

    Compiled once per (number of steps, dt, use_inertia): the parameters (``active=False`` sets the gimbal
    servo gain ``k_lag`` to 0), initial rates and inertia are traced."""
    if not active:
        p = eqx_replace(p, k_lag=0.0)
    h = _sim_wobble(p, jnp.asarray(w0, float), jnp.asarray(inertia, float), n=int(round(t_end / dt)), dt=float(dt),
                    use_inertia=bool(use_inertia))
    return jax.tree.map(np.asarray, h)


@functools.partial(jax.jit, static_argnames=("n", "dt", "use_inertia"))
def _sim_wobble(p, w0, inertia, *, n, dt, use_inertia):
    i_in = jnp.diag(inertia) if use_inertia else None

    def f(y):
        q, w, ws = y
        d, o = W.wobble_derivative(0.0, ws, p, W.WobbleInputs(w, i_in))
        wd = (o["torque_on_station_s"] - jnp.cross(w, inertia * w)) / inertia
        return (0.5 * quat_mul(q, jnp.concatenate([jnp.zeros(1), w])), wd, d), o

    def body(y, _):
        yn, o = rk4(f, y, dt)
        q, w, ws = yn
        yn = (q / jnp.linalg.norm(q), w, ws)
        hs = W.wobble_momentum_s(ws, p)
        nut = jnp.array([w[1] + hs[1] / (inertia[1] - inertia[0]), w[2] + hs[2] / (inertia[2] - inertia[0])])
        return yn, dict(w=w, L_i=dcm_is(q) @ (inertia * w + hs), nutation=jnp.linalg.norm(nut))

    y0 = (jnp.array([1.0, 0, 0, 0]), w0, W.wobble_initial_state(-np.pi / 2))
    _, h = jax.lax.scan(body, y0, None, length=n)
    return h


# ------------------------------------------------------------------------------------------------ cases
def _le(case, name, value, limit, unit):
    """Row for an inequality ``value <= limit`` (reference = the limit; rel_err = relative exceedance, tol 0)."""
    return Row(case, f"{name} <= limit [{unit}]", float(value), float(limit), 0.0,
               rel_err=max(0.0, float(value) - limit) / abs(limit))


def _ge(case, name, value, limit, unit):
    """Row for ``value >= limit`` (reference = the limit; rel_err = relative shortfall, tol 0)."""
    return Row(case, f"{name} >= limit [{unit}]", float(value), float(limit), 0.0,
               rel_err=max(0.0, limit - float(value)) / abs(limit))


@register("cmg-momentum", "3PM CMG absorbs a station rate disturbance; I w + H_cmg conserved (no external torque): "
                          "rigid test stand and the full system (station + arrays + CMG rotors, phase1-cmg3pm)",
          expected_s=48)
def case_cmg_momentum(reduced: bool = False):
    """The same in both sizes: 30 s of the test stand (a compiled program shared with ``acs-rigid-requirements``)
    and 60 s of phase1-cmg3pm (the program of ``actuators-requirements``' phase1-cmg3pm run and of
    tests/test_sim_actuators.py's momentum test, one xdist group: 30 s until issue 10); compilation, not the
    steps, is most of its time."""
    w0 = np.array([1e-4, 2e-4, -1.5e-4])
    t_end = 30.0
    h = simulate_station_cmg(C.CMG3PMParams(), w0, t_end=t_end)
    l0 = np.asarray(h["L0_i"])
    drift = float(np.max(np.abs(np.asarray(h["L_i"]) - l0)))
    w_end = float(np.linalg.norm(h["w"][-1]))
    return [
        Row("cmg-momentum", "max |L_i(t) - L_i(0)| / |L_i(0)| [-]", drift / np.linalg.norm(l0), 0.0, 1e-8,
            scale=1.0),
        Row("cmg-momentum", f"|w({t_end:g} s)| / |w(0)| (disturbance absorbed) [-]", w_end / np.linalg.norm(w0),
            0.0, 1e-2, scale=1.0),
        Row("cmg-momentum", f"|H_cmg({t_end:g} s)| = |I w0| [N m s]", float(np.linalg.norm(h["H_s"][-1])),
            float(np.linalg.norm(np.asarray(I_BASE) * w0)), 1e-2),
    ] + _system_rows()


def _system_rows():
    from stariss_jax.verify.cases_actuators import cmg_momentum_system_rows

    return cmg_momentum_system_rows(t_end=60.0)


@register("cmg-loop", "linearised CMG attitude loop: 1.414 rad/s, zeta 0.707 (3.1.1) with documented gains",
          expected_s=8.2)
def case_cmg_loop(reduced: bool = False):
    """Eigen-analysis of the linearised loop: no size to reduce (``reduced`` runs the same)."""
    inertia = np.asarray(I_BASE)
    wn_a, z_a = dominant_modes(cmg_closed_loop_matrix(C.CMG3PMParams()))  # K_D = K_R = 2 I (defaults)
    kd, kr = cmg_gains_for()
    wn, z = dominant_modes(cmg_closed_loop_matrix(eqx_replace(C.CMG3PMParams(), k_attitude=kd, k_rate=kr)))
    rows = [
        Row("cmg-loop", "ideal loop sqrt(K_D/I) with K_D = 2 I [rad/s]", float(np.sqrt(2.0)), 1.414, 1e-3),
        Row("cmg-loop", "full CMG loop, K_D = K_R = 2 I: omega_n, 3-axis mean (torque-loop lag shifts it) [rad/s]",
            float(wn_a.mean()), 1.414, 0.1),
        Row("cmg-loop", "full CMG loop, K_D = K_R = 2 I: zeta [-]", float(z_a.mean()), 0.707, 0.02),
        Row("cmg-loop", "full CMG loop, placed gains: omega_n [rad/s]", float(wn.mean()), 1.414, 1e-3),
        Row("cmg-loop", "full CMG loop, placed gains: zeta [-]", float(z.mean()), 0.707, 1e-3),
    ]
    return rows


@register("cmg-hangup", "anti-hang-up null motion escapes the antiparallel singular state", expected_s=6.7)
def case_cmg_hangup(reduced: bool = False):
    """12 s in both sizes: the escape from the singular state takes ~10 s (singularity measure 0.29 at 8 s,
    0.63 at 10 s, 0.99 at 12 s), so a shorter run would not check it. Both runs share one compiled program."""
    m0, ty0 = cmg_hangup_run(0.0, dither=0.0)
    m1, ty1 = cmg_hangup_run(C.CMG3PMParams().k_ah)
    return [
        Row("cmg-hangup", "without T_AH: final singularity measure [-]", float(m0[-1]), 0.0, 1e-6, scale=1.0),
        Row("cmg-hangup", "without T_AH: delivered yaw torque at end [N m]", float(ty0[-1]), 0.0, 1e-6, scale=1.0),
        _ge("cmg-hangup", "with T_AH: final singularity measure (hang-up 0, nominal 2.25)", float(m1[-1]), 0.3, "-"),
        Row("cmg-hangup", "with T_AH: delivered yaw torque, mean of last 2 s [N m]", float(np.mean(ty1[-400:])),
            300.0, 0.01),
    ]


@register("rcs-limit-cycle", "16-jet RCS minimum-impulse limit cycle (pitch) vs phase-plane closed form",
          expected_s=5.4)
def case_rcs_limit_cycle(reduced: bool = False):
    """2.2 limit-cycle periods in both sizes: the period needs two pulse starts (a few seconds of CPU)."""
    sim, cf = jets_limit_cycle()
    return [
        Row("rcs-limit-cycle", "limit-cycle period [s]", sim["period"], cf["period"], 1e-3),
        Row("rcs-limit-cycle", "max attitude [rad]", sim["theta_max"], cf["theta_max"], 1e-3),
        Row("rcs-limit-cycle", "min attitude [rad]", sim["theta_min"], cf["theta_min"], 1e-3),
        Row("rcs-limit-cycle", "propellant used [kg]", sim["propellant"], sim["prop_expected"], 1e-6),
    ]


@register("ocs-gain", "continuous OCS: K_theta = 530 (Eq 3, 3.2.1, line 377) and 1 deg following error at orbital rate",
          expected_s=5.7)
def case_ocs_gain(reduced: bool = False):
    """Closed forms and one scipy integration (reduced: fewer samples of the same exact integration)."""
    k_theta = R.ocs_k_theta()
    # scipy lsim interpolates the input linearly between samples, which is exact for the ramp command: the
    # sample count does not change the result (only the 400 s horizon matters, for the transient to decay), so
    # the reduced size takes 4001 samples instead of 100001 with the same tolerance
    e_ss = R.ocs_following_error_sim(k_theta, n=4001 if reduced else 100001)
    return [
        # the report prints 530 (line 377, three digits: +-0.5); ours is the unrounded 530.4
        Row("ocs-gain", "K_theta = K_B K_G theta'/e_ss [V/rad] (report line 377)", k_theta, 530.0, 0.5 / 530.0),
        Row("ocs-gain", "Eq 4 gain K_G K_B / K_theta (erratum 16.68, printed 166.8) [s]", R.eq4_constant(k_theta),
            16.68, 1e-3),
        Row("ocs-gain", "closed-loop (Eq 1) steady ramp following error [deg]", float(np.rad2deg(e_ss)), 1.0, 1e-3),
    ]


@register("ocs-bang-bang", "bang-bang OCS limit cycle vs square-wave closed form; stick/slip at 1250 ft-lb",
          expected_s=6)
def case_ocs_bang_bang(reduced: bool = False):
    """Reduced: the limit cycle runs 300 s instead of 480 s (two switch-ons at ~83 s and ~228 s and their
    switch-offs instead of three; the period is then one interval instead of the mean of two, and the on-time
    the mean over the first two cycles instead of cycles 2-3). The first cycle starts from the same stuck,
    discharged state as the later ones, so the closed form applies to it too and the tolerances stay: they are
    set by the 5 ms step (one step = 3e-5 of the period), not by the number of cycles."""
    lc = ocs_limit_cycle(t_end=300.0 if reduced else 480.0)
    ss = ocs_stick_slip()
    rs = ocs_restick()
    i_stick = int(np.argmax(rs["stuck"] > 0.5))
    return [
        Row("ocs-bang-bang", "limit-cycle period [s]", lc["period"], lc["period_cf"], 5e-3),
        Row("ocs-bang-bang", "motor on-time per cycle [s]", lc["t_on"], lc["t_on_cf"], 1e-2),
        Row("ocs-bang-bang", "peak drive error = deadband [rad]", lc["e_max"], lc["deadband"], 5e-3),
        Row("ocs-bang-bang", "breakaway time, V(t) T_m = 1250 ft-lb [s]", ss["t_break"], ss["t_break_cf"], 1e-2),
        Row("ocs-bang-bang", "motor torque at breakaway (one step of rise = 0.7%) [N m]", ss["tm_break"],
            ss["coulomb"], 1e-2),
        Row("ocs-bang-bang", "drive torque while stuck [N m]", ss["torque_while_stuck"], 0.0, 1e-9, scale=1.0),
        Row("ocs-bang-bang", "re-sticks after switch-off and stays stuck [-]", float(rs["stuck"][-1]), 1.0, 0.0),
        Row("ocs-bang-bang", "drive rate after re-stick [rad/s]", float(np.max(np.abs(rs["y"][i_stick:, 1]))), 0.0,
            1e-12, scale=1.0),
    ]


@register("wobble-damper", "wobble damper removes nutation of a spinning station; momentum conserved", expected_s=5.5)
def case_wobble(reduced: bool = False):
    """Reduced: 30 s instead of 60 s. The nutation has fallen to 3e-3 of its initial value by 30 s (7e-6 at
    40-60 s), inside the same 0.02 bound; the undamped run's last 10 s and the momentum bound (round-off over
    the steps) are horizon-independent checks."""
    inertia = np.array([1.56e7, 3.0e7, 4.5e7]) * 0.1129848290276167  # Fig 2-5 artificial-G station
    w0 = np.array([0.4, 4e-3, 0.0])
    t_end = 30.0 if reduced else 60.0
    h = simulate_wobble(W.WobbleParams(), w0, inertia, t_end)
    h_off = simulate_wobble(W.WobbleParams(), w0, inertia, t_end, active=False)
    l0 = h["L_i"][0]
    n0 = float(h["nutation"][0])
    return [
        Row("wobble-damper", f"nutation about the tilted-spin equilibrium after {t_end:g} s / initial [-]",
            float(h["nutation"][-1]) / n0, 0.0, 0.02, scale=1.0),
        _ge("wobble-damper", "undamped (gimbal servo off): nutation in the last 10 s / initial",
            float(np.max(h_off["nutation"][-2000:]) / n0), 0.5, "-"),
        Row("wobble-damper", "max |L_i(t) - L_i(0)| / |L_i| [-]",
            float(np.max(np.abs(h["L_i"] - l0)) / np.linalg.norm(l0)), 0.0, 1e-8, scale=1.0),
    ]


@register("acs-rigid-requirements",
          "rigid baseline station: CMG and RCS against the 3.1 requirements (+-0.25 deg, 0.05 deg/s)", expected_s=9.7)
def case_acs_rigid_requirements(reduced: bool = False):
    """Rigid Fig 2-4 station (no arrays: the flexible closed loop needs the simulator core). The 3.1.1 loop
    (K_D = K_R = 2 I) saturates the CMG momentum for a 0.2-deg error; a 0.2 rad/s loop meets the requirement.
    The 16-jet RCS with the 0.5-deg deadband limit-cycles at +-0.48 deg (meets the +-1 deg docking
    requirement only); a 0.2-deg deadband meets +-0.25 deg.

    The same in both sizes: the 30 s settling row needs the 30 s, and the CMG test stand's program is shared
    with ``cmg-momentum``, the jets' with ``rcs-limit-cycle``."""
    inertia = np.asarray(I_BASE)
    phi0, w0 = np.deg2rad([0.2, 0.2, 0.2]), np.deg2rad([0.01, -0.01, 0.01])
    wn = 0.2
    p_ok = C.CMG3PMParams(k_attitude=wn**2 * inertia, k_rate=2 * 0.707 * wn * inertia)
    h_ok = simulate_station_cmg(p_ok, w0, phi0=phi0, t_end=30.0)
    h_hi = simulate_station_cmg(C.CMG3PMParams(), w0, phi0=phi0, t_end=30.0)
    phi, w = np.rad2deg(np.abs(h_ok["phi"])), np.rad2deg(np.abs(h_ok["w"]))
    sim, _ = jets_limit_cycle()
    amp = np.rad2deg(max(sim["theta_max"], -sim["theta_min"]))
    sim2, cf2 = jets_limit_cycle_deadband(np.deg2rad(0.2))
    amp2 = np.rad2deg(max(sim2["theta_max"], -sim2["theta_min"]))
    c = "acs-rigid-requirements"
    return [
        _le(c, "CMG, omega_n 0.2 rad/s: peak |phi| from 0.2 deg", float(phi.max()), 0.25, "deg"),
        _le(c, "CMG, omega_n 0.2 rad/s: peak |w|", float(w.max()), 0.05, "deg/s"),
        _le(c, "CMG, omega_n 0.2 rad/s: |phi| after 30 s", float(phi[-1].max()), 0.01, "deg"),
        _ge(c, "CMG, K_D = K_R = 2 I (3.1.1 loop): peak momentum / 3h (it saturates)", float(np.max(h_hi["sat"])),
            0.99, "-"),
        _le(c, "RCS, 0.5-deg deadband: limit-cycle amplitude (docking +-1 deg met)", float(amp), 1.0, "deg"),
        _ge(c, "RCS, 0.5-deg deadband: limit-cycle amplitude (+-0.25 deg NOT met)", float(amp), 0.25, "deg"),
        _le(c, "RCS, 0.2-deg deadband: limit-cycle amplitude", float(amp2), 0.25, "deg"),
        _le(c, "RCS, 0.2-deg deadband: limit-cycle rate", float(np.rad2deg(cf2["rate_a"])), 0.05, "deg/s"),
    ]


def jets_limit_cycle_deadband(phi_db, axis=1, min_on=1.0, dt=0.01):
    """As :func:`jets_limit_cycle` with the deadband edge at ``phi_db`` [rad] of attitude (``E_DB = K1 K2 phi_db``)."""
    p0 = J.rcs16_params(min_on_time=min_on)
    e_db = float(p0.k1[axis] * p0.k2[axis]) * phi_db
    p = eqx_replace(p0, e_db=np.full(3, e_db))
    inertia = float(I_BASE[axis])
    tau = np.cross(np.asarray(p.positions - p.cg_s[None, :]), np.asarray(p.directions * p.thrust[:, None]))
    torque = float((np.asarray(p.channel_map).T @ tau)[2 * axis, axis])
    rate_a = 0.5 * torque * min_on / inertia
    cf = J.limit_cycle_closed_form(torque, inertia, float(p.k1[axis]), float(p.k2[axis]), e_db, min_on, rate_a)
    ys, ch, _ = simulate_jets_axis(p, axis, inertia, 0.0, rate_a, 2.2 * cf["period"], dt)
    return dict(theta_max=float(ys[:, 0].max()), theta_min=float(ys[:, 0].min())), cf
