"""GE three-parallel-mount (3PM) CMG array: gimbal dynamics, friction, steering, anti-hang-up (report 4.1.5.3.1).

Frames (report lines 1619-1640 and 1853):
  * station ``s``: X roll, Y pitch, Z yaw.
  * outer-gimbal base ``G`` (fixed in the station): ``v_G = P v_s`` with ``P = [[0,1,0],[0,0,1],[1,0,0]]``, so the
    three parallel outer-gimbal axes ``Z_G`` lie along station roll (minimum-inertia axis, line 1613).
  * gimbal ``I_i`` of CMG i (after its outer rotation): ``v_I = R3(theta_i) v_G``, ``R3`` as printed at line 1632,
    ``theta_i = alpha_i + delta_i``, ``delta = 0/120/240 deg``. Inner gimbal axis = ``x_I``; wheel momentum
    ``h_I = h (0, cos gamma, sin gamma)`` (line 1649).  Station components: ``v_s = P^T R3(theta)^T v_I`` (the
    report's line 1886 gives only ``R3^T``; the ``P^T`` permutation is the erratum).

Dynamics (derived; they reproduce lines 1727-1775 with the errata signs): with ``Omega = R3 P w_s`` and
``I_Go(g) = J_Go + J_Gi(z) cos^2 g + J_Gi(y) sin^2 g`` (line 1759),
  ``J_i gamma'' = T_M1 + h (alpha' + Omega_z) cos g - h Omega_y sin g + I_Go'(g) alpha'^2 / 2 + friction``
  ``I_Go alpha'' = T_M2 - h (gamma' + Omega_x) cos g - I_Go'(g) gamma' alpha' + friction``
Device momentum (relative part; the gimbals' rigid-body inertia is in the station inertia):
  ``H_dev = sum_i P^T R3^T [h (0, cg, sg) + J_i gamma' e_x + alpha' ((J_y - J_z) sg cg e_y + I_Go e_z)]``
and the torque on the station is ``-(dH_dev/dt|_s + w_s x H_dev)`` (``dH/dt|_s`` by a jvp of the momentum along the
state derivative), so that ``I w + H_dev`` is conserved exactly
(Newton's third law).  The ``J w'`` coupling of the gimbal equations is neglected (as in the report, line 1745).

Motor laws (lines 1779-1785) with decoupling terms; steering (lines 1840-1852) derived from momentum geometry:
roll ``gamma'_p = -T_zc / (3 h cos gamma_i)`` (as printed), planar ``alpha'_p = A^+ T_xy`` with
``A = h [cos g cos th; cos g sin th]`` and a singularity-robust inverse ``A^T (A A^T + eps h^2 I)^-1`` (equal to
Fig 3-1's transpose law with GCX = GCY = 3/2 at the nominal spacing).  The torque-command integrator (line 1840)
gets a loop gain ``k_torque_loop`` [1/s] (the printed integral has no gain and no consistent unit).
Anti-hang-up (designed, Fig 3-1 missing): (1) singularity-robust inverse with an off-diagonal dither, active only
near singular states (Wie, "Singularity escape/avoidance steering logic for control moment gyro systems", J. Guid.
Control Dyn. 28(5), 2005), which escapes the antiparallel hang-up where every gradient of a symmetric singularity
measure vanishes; (2) gradient-projection null motion (Liegeois, IEEE Trans. SMC 7(12), 1977; Kurokawa, J. Guid.
Control Dyn. 30(5), 2007) of a spreading vector ``d_i = -sum_j sin(alpha_i - alpha_j)/3`` that re-spreads the outer
gimbals toward the nominal 120-deg skew without changing H to first order. See docs/control.md.
"""

from __future__ import annotations

from typing import NamedTuple

import equinox as eqx
import jax
import jax.numpy as jnp

from stariss_jax.control import smooth as sm
from stariss_jax.params_spec import param
from stariss_jax.control.constants import param_defaults, value

FT_LB = 1.3558179483314004  # N m per ft-lb
SLUG_FT2 = 1.3558179483314004  # kg m^2 per slug ft^2
#: station -> outer-gimbal-base permutation, line 1619 / 1853
P_GS = jnp.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
#: baseline zero-G station principal inertia [kg m^2], Fig 2-4 (lines 200-204), read as lb-in-s^2
#: (data/control/constants.toml, station.inertia_zero_g)
BASELINE_INERTIA_T = value("station", "inertia_zero_g")
BASELINE_INERTIA = jnp.array(BASELINE_INERTIA_T)
#: defaults of the fields below that the constants file declares (report values and documented assumptions)
_D = param_defaults("cmg3pm")


def _f(x):
    return jnp.asarray(x, dtype=float)


class CMG3PMParams(eqx.Module):
    """Tunable constants of the 3PM CMG array (SI). Report values where it gives them, else documented assumptions
    (data/control/constants.toml).

    Fields (shape, unit): h () N m s wheel momentum; j_inner () kg m^2 inner gimbal (+ wheel) about its axis (J_Gi);
    j_outer () kg m^2 outer gimbal alone about its axis (J_Go); j_inner_y, j_inner_z () kg m^2 inner gimbal (+ wheel)
    about its transverse axes, giving I_Go(gamma) of line 1759;
    k_m1, k_m2 () N m s/rad inner/outer motor rate gains (K_M1, K_M2, line 1787); k_attitude, k_rate (3,) K_D
    [N m/rad], K_R [N m s/rad] per station axis (line 1853); k_torque_loop () 1/s torque-integrator gain;
    k_antiwindup () 1/s its back-calculation; k_p () 1/s inner distribution (line 1850); k_ah () 1/s null-motion
    anti-hang-up; eps_sr () [-] SR-inverse damping / h^2, mu_sr () [-] its decay with the singularity measure,
    sr_dither () [-] and sr_dither_freq () rad/s the off-diagonal dither; rate_max_inner/outer () rad/s gimbal-rate
    command limits; gamma_max () rad inner gimbal limit; k_limit () 1/s approach rate to the limit;
    t_stick_*/t_run_* () N m stiction / running friction; skew (3,) rad delta_i; desat_band () [-] momentum (in
    units of h) above which the jets unload; k_desat () 1/s unloading gain; smooth forms: sharpness_fric s/rad,
    v_stribeck rad/s, sharpness_rate s/rad (rate limiters).
    """

    h: jnp.ndarray = param(
        "N*m*s", (), "wheel momentum of each CMG", positive=True,
        converter=_f, default=_D["h"],
    )
    j_inner: jnp.ndarray = param(
        "kg*m^2", (), "inner gimbal (+ wheel) inertia about its axis, J_Gi", positive=True,
        converter=_f, default=_D["j_inner"],
    )
    j_outer: jnp.ndarray = param(
        "kg*m^2", (), "outer gimbal inertia about its axis, J_Go", positive=True,
        converter=_f, default=_D["j_outer"],
    )
    j_inner_y: jnp.ndarray = param(
        "kg*m^2", (), "inner gimbal (+ wheel) inertia about its transverse y axis (I_Go(gamma), line 1759)",
        positive=True,
        converter=_f, default=_D["j_inner_y"],
    )
    j_inner_z: jnp.ndarray = param(
        "kg*m^2", (), "inner gimbal (+ wheel) inertia about its transverse z axis (I_Go(gamma), line 1759)",
        positive=True,
        converter=_f, default=_D["j_inner_z"],
    )
    k_m1: jnp.ndarray = param(
        "N*m*s/rad", (), "inner gimbal motor rate gain K_M1 (line 1787)", positive=True,
        converter=_f, default=_D["k_m1"],
    )
    k_m2: jnp.ndarray = param(
        "N*m*s/rad", (), "outer gimbal motor rate gain K_M2 (line 1787)", positive=True,
        converter=_f, default=_D["k_m2"],
    )
    k_attitude: jnp.ndarray = param(
        "N*m/rad", (3,), "attitude gain K_D per station axis (line 1853); set from acs.k_attitude * I_kk at run time",
        source="derived",
        converter=_f, default=tuple(2.0 * x for x in BASELINE_INERTIA_T),
    )
    k_rate: jnp.ndarray = param(
        "N*m*s/rad", (3,), "rate gain K_R per station axis (line 1853); set from acs.k_rate * I_kk at run time",
        source="derived",
        converter=_f, default=tuple(2.0 * x for x in BASELINE_INERTIA_T),
    )
    k_torque_loop: jnp.ndarray = param(
        "1/s", (), "torque-command integrator loop gain (line 1840)", positive=True,
        converter=_f, default=_D["k_torque_loop"],
    )
    k_antiwindup: jnp.ndarray = param(
        "1/s", (), "back-calculation gain of the torque integrator",
        converter=_f, default=_D["k_antiwindup"],
    )
    k_p: jnp.ndarray = param("1/s", (), "inner gimbal distribution gain (line 1850)", converter=_f, default=_D["k_p"])
    k_ah: jnp.ndarray = param("1/s", (), "null-motion anti-hang-up gain", converter=_f, default=_D["k_ah"])
    eps_sr: jnp.ndarray = param(
        "1", (), "singularity-robust inverse damping, in units of h^2",
        converter=_f, default=_D["eps_sr"],
    )
    mu_sr: jnp.ndarray = param(
        "1", (), "decay of the SR damping with the singularity measure",
        converter=_f, default=_D["mu_sr"],
    )
    sr_dither: jnp.ndarray = param(
        "1", (), "off-diagonal dither amplitude of the SR inverse",
        converter=_f, default=_D["sr_dither"],
    )
    sr_dither_freq: jnp.ndarray = param("rad/s", (), "off-diagonal dither frequency", converter=_f, default=_D["sr_dither_freq"])
    rate_max_inner: jnp.ndarray = param(
        "rad/s", (), "inner gimbal-rate command limit", positive=True,
        converter=_f, default=_D["rate_max_inner"],
    )
    rate_max_outer: jnp.ndarray = param(
        "rad/s", (), "outer gimbal-rate command limit", positive=True,
        converter=_f, default=_D["rate_max_outer"],
    )
    gamma_max: jnp.ndarray = param(
        "rad", (), "inner gimbal angle limit", positive=True,
        converter=_f, default=_D["gamma_max"],
    )
    k_limit: jnp.ndarray = param(
        "1/s", (), "approach rate to the inner gimbal limit", positive=True,
        converter=_f, default=_D["k_limit"],
    )
    t_stick_inner: jnp.ndarray = param("N*m", (), "inner gimbal stiction torque", converter=_f, default=_D["t_stick_inner"])
    t_run_inner: jnp.ndarray = param(
        "N*m", (), "inner gimbal running friction torque",
        converter=_f, default=_D["t_run_inner"],
    )
    t_stick_outer: jnp.ndarray = param("N*m", (), "outer gimbal stiction torque", converter=_f, default=_D["t_stick_outer"])
    t_run_outer: jnp.ndarray = param(
        "N*m", (), "outer gimbal running friction torque",
        converter=_f, default=_D["t_run_outer"],
    )
    skew: jnp.ndarray = param(
        "rad", (3,), "outer gimbal skew angles delta_i",
        converter=_f, default=_D["skew"],
    )
    desat_band: jnp.ndarray = param(
        "1", (), "momentum (in units of h) above which the jets unload the CMGs",
        converter=_f, default=_D["desat_band"],
    )
    k_desat: jnp.ndarray = param("1/s", (), "momentum unloading gain", converter=_f, default=_D["k_desat"])
    sharpness_fric: jnp.ndarray = param(
        "s/rad", (), "friction sign sharpness of the smooth form", positive=True,
        converter=_f, default=200.0,
    )
    v_stribeck: jnp.ndarray = param(
        "rad/s", (), "Stribeck velocity of the smooth friction", positive=True,
        converter=_f, default=0.01,
    )
    sharpness_rate: jnp.ndarray = param(
        "s/rad", (), "rate-limiter sharpness of the smooth form", positive=True,
        converter=_f, default=200.0,
    )


class CMG3PMState(eqx.Module):
    """Integrated state. alpha, gamma (3,) rad outer/inner gimbal angles; alpha_dot, gamma_dot (3,) rad/s relative
    to the station; t_cmd_g (3,) N m torque-command integrator in frame G (T_xc, T_yc, T_zc, line 1840);
    stuck_outer, stuck_inner (3,) stiction latches in {0,1}, discrete (derivative 0), set by
    :func:`cmg3pm_discrete_update` only in the exact form."""

    alpha: jnp.ndarray
    alpha_dot: jnp.ndarray
    gamma: jnp.ndarray
    gamma_dot: jnp.ndarray
    t_cmd_g: jnp.ndarray
    stuck_outer: jnp.ndarray
    stuck_inner: jnp.ndarray


def cmg3pm_initial_state() -> CMG3PMState:
    """Nominal initial state: zero gimbal angles (net momentum zero, line 1716), nothing stuck."""
    z = jnp.zeros(3)
    return CMG3PMState(z, z, z, z, z, z, z)


class CMG3PMInputs(NamedTuple):
    """w_s (3,) rad/s station inertial rate, station frame; phi_s (3,) rad attitude error = commanded - actual
    (roll, pitch, yaw); rate_err_s (3,) rad/s rate error = commanded - actual (= -w_s for inertial hold);
    torque_cmd_s (3,) N m extra torque command added to the CMG law (default 0)."""

    w_s: jnp.ndarray
    phi_s: jnp.ndarray
    rate_err_s: jnp.ndarray
    torque_cmd_s: jnp.ndarray | float = 0.0


def _r3(theta):
    """R3(theta) of line 1632, batched: (3,) -> (3,3,3); v_I = R3 v_G."""
    c, s = jnp.cos(theta), jnp.sin(theta)
    z, o = jnp.zeros_like(c), jnp.ones_like(c)
    return jnp.stack([jnp.stack([c, s, z], -1), jnp.stack([-s, c, z], -1), jnp.stack([z, z, o], -1)], -2)


def _inv2(m):
    """Closed-form inverse of a 2x2 matrix (cheaper to trace and differentiate than a LU call)."""
    det = m[0, 0] * m[1, 1] - m[0, 1] * m[1, 0]
    return jnp.array([[m[1, 1], -m[0, 1]], [-m[1, 0], m[0, 0]]]) / det


def outer_axis_inertia(gamma, p):
    """``I_Go = J_Go + J_Gi(z) cos^2 g + J_Gi(y) sin^2 g`` (line 1759) and its derivative d/dgamma [kg m^2]."""
    c, s = jnp.cos(gamma), jnp.sin(gamma)
    i_go = p.j_outer + p.j_inner_z * c**2 + p.j_inner_y * s**2
    return i_go, 2.0 * (p.j_inner_y - p.j_inner_z) * s * c


def _momentum_gimbal_frames(state, p):
    """Wheel + gimbal relative momentum of each CMG in its gimbal frame I (3,3): the inner gimbal inertia
    ``J_y y_b y_b^T + J_z z_b z_b^T`` (body axes turned by gamma about x_I) adds a product term along y_I."""
    cg, sg = jnp.cos(state.gamma), jnp.sin(state.gamma)
    i_go, _ = outer_axis_inertia(state.gamma, p)
    ad = state.alpha_dot
    return jnp.stack([p.j_inner * state.gamma_dot, p.h * cg + (p.j_inner_y - p.j_inner_z) * sg * cg * ad,
                      p.h * sg + i_go * ad], -1)


def cmg3pm_momentum_s(state: CMG3PMState, p: CMG3PMParams):
    """Device angular momentum (wheels + gimbal relative rates) in station frame (3,) N m s."""
    r = _r3(state.alpha + p.skew)
    h_i = _momentum_gimbal_frames(state, p)
    h_g = jnp.einsum("nji,nj->ni", r, h_i)  # R3^T h_I
    return P_GS.T @ jnp.sum(h_g, 0)


def singularity_measure(state: CMG3PMState, p: CMG3PMParams):
    """Planar singularity measure ``det(A A^T)/h^4 = |r1 x r2|^2`` [-]: 0 at a hang-up, 2.25 at the nominal skew."""
    th = state.alpha + p.skew
    c = jnp.cos(state.gamma)
    r1, r2 = c * jnp.cos(th), c * jnp.sin(th)
    return jnp.sum(jnp.cross(r1, r2) ** 2)


def cmg3pm_derivative(t, state: CMG3PMState, p: CMG3PMParams, inputs: CMG3PMInputs, smooth: bool = False):
    """Time derivative of the CMG state and its outputs.

    Args:
        t: time [s] (unused; autonomous).  state, p: see classes.  inputs: :class:`CMG3PMInputs`.
        smooth: use the smooth friction / limiter forms (for gradients) instead of the exact latched ones.
    Returns:
        (state_dot, outputs) with outputs a dict: ``torque_on_station_s`` (3,) N m, ``momentum_s`` (3,) N m s,
        ``torque_demand_s`` (3,) N m (the control law K_D phi + K_R rate_err + cmd), ``torque_cmd_s`` (3,) N m
        (integrator state in station frame), ``saturation`` () |H|/(3h), ``singularity`` () measure,
        ``rate_cmd_inner``/``outer`` (3,) rad/s commanded gimbal rates, ``motor_torque_inner``/``outer`` (3,) N m,
        ``applied_inner``/``outer`` (3,) N m motor + reaction torque about each gimbal axis (before friction).
    """
    h = p.h
    w_s = inputs.w_s
    th = state.alpha + p.skew
    r = _r3(th)
    cg, sg = jnp.cos(state.gamma), jnp.sin(state.gamma)
    ct, st = jnp.cos(th), jnp.sin(th)
    ad, gd = state.alpha_dot, state.gamma_dot
    om = jnp.einsum("nij,j->ni", r, P_GS @ w_s)  # Omega_i in gimbal frames (3,3)

    # control law (line 1853) in G frame, torque-command integrator (line 1840) with gain
    t_e_s = p.k_attitude * inputs.phi_s + p.k_rate * inputs.rate_err_s + inputs.torque_cmd_s
    t_e_g = P_GS @ t_e_s
    t_v_g = jnp.stack(
        [
            jnp.sum(h * (ad * cg * ct - gd * sg * st)),
            jnp.sum(h * (ad * cg * st + gd * sg * ct)),
            jnp.sum(-h * gd * cg),
        ]
    )
    t_cmd_dot = p.k_torque_loop * (t_e_g - t_v_g) - p.k_antiwindup * (state.t_cmd_g - t_v_g)
    tc = state.t_cmd_g

    # steering: roll through inner gimbals, planar through outer gimbals (SR inverse)
    cg_safe = jnp.maximum(cg, jnp.cos(p.gamma_max))
    gd_p = -tc[2] / (3.0 * h * cg_safe)
    a_mat = h * jnp.stack([cg * ct, cg * st])  # (2,3)
    # singularity-robust inverse with off-diagonal dither (Wie, J. Guid. Control Dyn. 28(5) 2005): near the
    # singular set it trades a small torque error for motion out of the singularity
    meas = jnp.sum(jnp.cross(cg * ct, cg * st) ** 2)
    lam = p.eps_sr * h**2 * jnp.exp(-p.mu_sr * meas)
    dith = p.sr_dither * jnp.sin(p.sr_dither_freq * t)
    e_mat = jnp.array([[1.0, dith], [dith, 1.0]])
    m_inv = _inv2(a_mat @ a_mat.T + lam * e_mat)
    pinv = a_mat.T @ m_inv
    ad_p = pinv @ tc[:2]
    # anti-hang-up: null-motion projection of the spreading vector
    d = -jnp.sum(jnp.sin(state.alpha[:, None] - state.alpha[None, :]), 1) / 3.0
    null_proj = jnp.eye(3) - pinv @ a_mat
    ad_p = ad_p + p.k_ah * (null_proj @ d)
    # inner-gimbal distribution law (line 1850)
    gamma_a = p.k_p * (jnp.mean(state.gamma) - state.gamma)

    ks = dict(smooth=smooth, sharpness=p.sharpness_rate)
    gd_c = sm.saturation(gd_p + gamma_a, p.rate_max_inner, **ks)
    ad_c = sm.saturation(ad_p, p.rate_max_outer, **ks)
    # inner-gimbal angle limit: rate envelope [-k(gmax+g), k(gmax-g)]
    hi = p.k_limit * (p.gamma_max - state.gamma)
    lo = -p.k_limit * (p.gamma_max + state.gamma)
    mid, half = 0.5 * (hi + lo), 0.5 * (hi - lo)
    gd_c = mid + sm.saturation(gd_c - mid, jnp.maximum(half, 0.0), **ks)

    # motor torque laws with decoupling (lines 1779-1785)
    t_m1 = p.k_m1 * (gd_c - gd) - h * ad * cg
    t_m2 = p.k_m2 * (ad_c - ad) + h * gd * cg
    # gyroscopic reactions (lines 1804-1809) and the relative-coordinate Lagrangian terms of
    # 1/2 J_i g'^2 + 1/2 I_Go(g) a'^2 (the w-coupled gimbal-inertia terms are dropped, as in the report)
    i_go, di_go = outer_axis_inertia(state.gamma, p)
    react1 = h * (ad + om[:, 2]) * cg - h * om[:, 1] * sg + 0.5 * di_go * ad**2
    react2 = -h * (gd + om[:, 0]) * cg - di_go * gd * ad
    kf = dict(smooth=smooth, sharpness=p.sharpness_fric, v_stribeck=p.v_stribeck)
    net1 = sm.friction_torque(gd, t_m1 + react1, p.t_stick_inner, p.t_run_inner, state.stuck_inner, **kf)
    net2 = sm.friction_torque(ad, t_m2 + react2, p.t_stick_outer, p.t_run_outer, state.stuck_outer, **kf)
    gdd = net1 / p.j_inner
    add = net2 / i_go

    # momentum and torque on the station: dH/dt|_s by forward-mode differentiation of the momentum along the
    # state derivative (exactly consistent with cmg3pm_momentum_s, whatever the inertia model)
    zero = jnp.zeros(3)
    dstate_kin = CMG3PMState(ad, add, gd, gdd, zero, zero, zero)
    h_s, hdot_s = jax.jvp(lambda st: cmg3pm_momentum_s(st, p), (state,), (dstate_kin,))
    torque_s = -(hdot_s + jnp.cross(w_s, h_s))

    zero = jnp.zeros(3)
    dstate = CMG3PMState(ad, add, gd, gdd, t_cmd_dot, zero, zero)
    outputs = dict(
        torque_on_station_s=torque_s,
        momentum_s=h_s,
        torque_demand_s=t_e_s,
        torque_cmd_s=P_GS.T @ tc,
        saturation=jnp.linalg.norm(h_s) / (3.0 * h),
        singularity=singularity_measure(state, p),
        rate_cmd_inner=gd_c,
        rate_cmd_outer=ad_c,
        motor_torque_inner=t_m1,
        motor_torque_outer=t_m2,
        applied_inner=t_m1 + react1,
        applied_outer=t_m2 + react2,
    )
    return dstate, outputs


def cmg3pm_discrete_update(state_old: CMG3PMState, state_new: CMG3PMState, p: CMG3PMParams, inputs: CMG3PMInputs,
                           dt):
    """Exact-form stiction latch, called once per fixed step after the step (inputs at the new state).

    ``dt`` [s] is the fixed step (Karnopp window ``dt T_run / J``). A gimbal whose relative rate crossed zero and whose applied torque is below stiction is latched stuck and its
    rate set to 0 (it then follows the body, line 1830); a stuck gimbal breaks away once ``|T| > T_stick``. Not
    used in the smooth form.
    """
    _, out = cmg3pm_derivative(0.0, state_new, p, inputs, smooth=False)
    si = sm.stick_latch(state_new.stuck_inner, state_old.gamma_dot, state_new.gamma_dot, out["applied_inner"],
                        p.t_stick_inner, v_window=dt * p.t_run_inner / p.j_inner)
    so = sm.stick_latch(state_new.stuck_outer, state_old.alpha_dot, state_new.alpha_dot, out["applied_outer"],
                        p.t_stick_outer, v_window=dt * p.t_run_outer / outer_axis_inertia(state_new.gamma, p)[0])
    new = eqx.tree_at(
        lambda s: (s.gamma_dot, s.alpha_dot, s.stuck_inner, s.stuck_outer),
        state_new,
        (jnp.where(si > 0.5, 0.0, state_new.gamma_dot), jnp.where(so > 0.5, 0.0, state_new.alpha_dot), si, so),
    )
    # the stick impulse: gimbal momentum removed by the latch goes into the station (conservation)
    impulse_s = cmg3pm_momentum_s(state_new, p) - cmg3pm_momentum_s(new, p)
    return new, impulse_s


def cmg3pm_desat_torque(momentum_s, p: CMG3PMParams, smooth: bool = False, sharpness=1.0):
    """Jet torque command that unloads the CMGs: ``-k_desat * deadband(H_s, desat_band * h)`` (3,) N m.

    Feed it to :class:`stariss_jax.control.jets.JetsInputs.torque_cmd_s`; the CMG attitude loop then absorbs the
    jet torque and its momentum decays (momentum desaturation, 3.1 line 250). ``sharpness`` in 1/(N m s).
    """
    return -p.k_desat * sm.deadband(momentum_s, p.desat_band * p.h, smooth=smooth, sharpness=sharpness)


#: Recommended integration of the full CMG loop (report: dt = 0.005 s needed, line 264): classical RK4 at
#: dt = 0.005 s; the fastest inner-loop eigenvalues (gimbal servos k_m/j = 50 1/s, residual nutation ~ h/sqrt(Ji Jo))
#: give |lambda| dt < 2.0, inside RK4's stability boundary 2.78 (tested in tests/test_control_cmg.py).
RECOMMENDED_DT = value("requirements", "cmg_integration_step")
