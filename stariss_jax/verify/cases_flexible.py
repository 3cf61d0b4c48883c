"""Verification cases of the flexible-array model (issue 3; report 6.1.1-6.1.2, lines 4944-4985).

``table-6-1``: a free-free uniform beam as two cantilevers (analytic modes at 25 lumped points each) on a rigid
centre, through OUR modal reduction and coupled mechanics (:func:`stariss_jax.sim.dynamics.mechanics` with the
hybrid array model, drivers locked): coupled frequencies against Table 6-1 and the continuous beam, coupled shapes
against the exact free-free shapes. ``free-free-step``: the quarter-span shear under a unit step force at the
centre against a direct (scipy) time integration of a separately built fine FE model of the whole beam.
``rigid-appendage-step``: root force and moment of rigid arrays on a rigid station under a step force against the
closed-form rigid-body result.

The planar configuration (module constants below): station reference point = station CG = both hinges = both
driver CGs = both array roots (all offsets zero); drivers at zero angles and locked; array ``J`` runs along
``+Z_A`` of its driver frame and deflects along ``Y_A``. Driver 2 is mirrored (``D_2 = diag(-1, 1, -1)``), so
array 1 runs along ``+Z_s`` and array 2 along ``-Z_s``, both deflecting along ``Y_s``: the two cantilevers form one
straight beam of length ``2 l`` through the station, symmetric modes have ``eta_1 = eta_2``. The step force acts
on the station reference point along ``Y_s`` (``q_app[1]``).
"""

from __future__ import annotations

import numpy as np

from stariss_jax.verify.registry import Row, register, table_6_1

# uniform beam, SI (ratios are invariant): half-length (cantilever) l, mass per length, bending stiffness
L_HALF, M_LEN, EI = 1.0, 1.0, 1.0
N_POINTS = 25            # mass points per cantilever (report, line 4967)
EPS_CENTRE = 1e-6        # centre (station + drivers) mass/inertia beyond the lumped root mass, / (beam mass)
W_FF1 = (4.730040745 / (2 * L_HALF)) ** 2 * np.sqrt(EI / M_LEN)   # first free-free frequency, length 2l [rad/s]

_TABLE_6_1 = table_6_1()  # data/verification/table_6_1.csv (lines 4951-4963)


def planar_beam(n_modes, *, centre_eps=EPS_CENTRE):
    """``(params, config, data)`` of the planar two-cantilever beam (module docstring), hybrid arrays.

    The centre body (station + the two drivers) carries the two clamped root half-segments of the lumped beam
    (``2 x m h / 2``, part of the beam's own mass) plus ``centre_eps`` times the beam mass; its rotary inertia is
    ``centre_eps m (2 l)^2`` about every axis (the continuous beam has none at the centre).
    """
    import equinox as eqx
    import jax.numpy as jnp

    from stariss_jax.bodies import beam_modes, rigid
    from stariss_jax.sim.case import load_case

    base = load_case("phase1-free-flexible")
    arrays, data = beam_modes.uniform_beam_arrays(n_modes, n_points=N_POINTS, length=L_HALF,
                                                  mass_per_length=M_LEN, EI=EI, axis=2, deflection=1)
    m_beam = 2 * M_LEN * L_HALF
    eps_m = centre_eps * m_beam
    eps_I = centre_eps * m_beam * (2 * L_HALF) ** 2
    station = rigid.StationParams(mass=jnp.asarray(2 * data["root_mass"] + eps_m / 3), inertia=eps_I / 3 * jnp.eye(3),
                                  cg=jnp.zeros(3))
    drivers = rigid.DriverParams(mass=jnp.full(2, eps_m / 3),
                                 inertia=jnp.broadcast_to(eps_I / 3 * jnp.eye(3), (2, 3, 3)),
                                 hinge=jnp.zeros((2, 3)), cg=jnp.zeros((2, 3)), root=jnp.zeros((2, 3)),
                                 gear_ratio=jnp.ones(2))
    p = eqx.tree_at(lambda q: (q.station, q.drivers, q.arrays), base.params, (station, drivers, arrays))
    p = eqx.tree_at(lambda q: q.initial.driver_angles, p, jnp.zeros((2, 2)))
    config = base.config.replace(array_model="hybrid", controller="none", ocs="none",
                                 locks=((True, True), (True, True)), drivers_start_on_sun=False,
                                 orbit_model="circular")
    data = dict(data, centre_mass=float(station.mass) + 2 * eps_m / 3)
    return p, config, data


def _state(params, config, eta, eta_dot):
    import jax.numpy as jnp

    from stariss_jax.sim.actuators import initial_actuator_state
    from stariss_jax.sim.model import State

    z2 = jnp.zeros((2, 2))
    return State(r_i=jnp.zeros(3), q_is=jnp.array([1.0, 0, 0, 0]), v_s=jnp.zeros(3), w_s=jnp.zeros(3),
                 theta=params.initial.driver_angles, u=z2, eta=eta, eta_dot=eta_dot, syn=jnp.zeros((2, 0)),
                 syn_dot=jnp.zeros((2, 0)), act=initial_actuator_state(params, config))


# ------------------------------------------------------------------------------------------------- table-6-1
_LIN_CACHE: dict = {}


def linearised(n_modes):
    """Linearisation of :func:`mechanics` (hybrid arrays, drivers locked) of the planar beam at rest.

    At ``nu = 0``, ``eta' = 0`` the accelerations are ``acc = [nu'; eta''] = A_eta eta + A_q q_app + O(eta^2)``
    (the velocity products vanish at rest; the array inertia follows the deformation only at second order).
    ``A_q`` is exact (``q_app`` enters linearly); ``A_eta`` is a central difference with step ``1e-5`` per unit
    modal coordinate (tip deflection 2e-5 l), whose error is O(step^2), below 1e-8 relative. (``jax.jacfwd`` of the
    whole of ``mechanics`` gives the same to round-off but takes ~8x longer to compile.) ``prepare`` (the modal
    integrals) is traced inside the one ``jit`` per ``n_modes``.

    Returns dict: ``A_eta`` (10 + 2N + 12, 2N), ``A_q`` (10 + 2N + 12, 10) (rows: ``nu'``, ``eta''``, then the
    linearised ``root_force`` (2, 3) and ``root_moment`` (2, 3) outputs), ``params``, ``config``, ``data``.
    """
    if n_modes in _LIN_CACHE:
        return _LIN_CACHE[n_modes]
    import jax
    import jax.numpy as jnp

    from stariss_jax.sim.dynamics import mechanics, prepare

    p, config, data = planar_beam(n_modes)
    N = n_modes

    def acc(params, eta_flat, q):
        prep = prepare(params, config)
        st = _state(params, config, eta_flat.reshape(2, N), jnp.zeros((2, N)))
        out = mechanics(st, params, config, prep, jnp.zeros(10), q)
        return jnp.concatenate([out["nu_dot"], out["eta_ddot"].reshape(-1), out["root_force"].reshape(-1),
                                out["root_moment"].reshape(-1)])

    f = jax.jit(acc)
    z_e, z_q = jnp.zeros(2 * N), jnp.zeros(10)
    a0 = np.asarray(f(p, z_e, z_q))
    h = 1e-5
    I_e, I_q = np.eye(2 * N), np.eye(10)
    A_eta = np.stack([(np.asarray(f(p, h * I_e[i], z_q)) - np.asarray(f(p, -h * I_e[i], z_q))) / (2 * h)
                      for i in range(2 * N)], axis=1)
    A_q = np.stack([np.asarray(f(p, z_e, I_q[i])) - a0 for i in range(10)], axis=1)
    res = dict(A_eta=A_eta, A_q=A_q, params=p, config=config, data=data)
    _LIN_CACHE[n_modes] = res
    return res


def coupled_modes(n_modes):
    """Coupled modes of the planar beam from :func:`linearised`.

    The rigid coordinates carry no stiffness, so ``x'' = [[0, A_re], [0, A_ee]] x`` with ``x = (rigid
    displacements (10), eta (2N))``: the elastic frequencies are ``sqrt(-eig(A_ee))`` and a mode's rigid
    displacement is ``X_r = -A_re X_e / w^2``.

    Returns dict: ``omega`` (2N,) [rad/s] ascending, ``symmetric`` (2N,) bool (``eta_1 = eta_2``),
    ``deflection`` (2N, 2n+1) transverse (``Y_s``) displacement at [array-2 points tip->root, centre, array-1
    points root->tip], ``s`` (2n+1,) position along the beam from the array-2 tip [m], ``mass`` (2n+1,) the
    lumped masses [kg].
    """
    lin = linearised(n_modes)
    N = n_modes
    A_re, A_ee = lin["A_eta"][:10], lin["A_eta"][10 : 10 + 2 * N]
    lam, X = np.linalg.eig(A_ee)
    lam, X = lam.real, X.real
    order = np.argsort(-lam)
    lam, X = lam[order], X[:, order]
    omega = np.sqrt(-lam)
    Xr = A_re @ X / lam
    data = lin["data"]
    pos, shp = data["point_position"], data["shapes"]
    defl, sym = [], []
    for k in range(2 * N):
        e = X[:, k].reshape(2, N)
        rows = [_transverse(pos, shp, J, Xr[0:3, k], Xr[3:6, k], e[J]) for J in range(2)]
        defl.append(np.r_[rows[1][::-1], Xr[1, k], rows[0]])
        sym.append(abs(e[0] - e[1]).max() < 1e-6 * abs(e).max())
    s = np.r_[L_HALF - pos[::-1, 2], L_HALF, L_HALF + pos[:, 2]]
    mass = np.r_[data["point_mass"][::-1], data["centre_mass"], data["point_mass"]]
    return dict(omega=omega, symmetric=np.array(sym), deflection=np.array(defl), s=s, mass=mass)


def _transverse(pos, shp, J, t, th, eta):
    """``Y_s`` displacement (or acceleration) of array ``J``'s points for centre translation ``t`` (3,),
    rotation ``th`` (3,) (station axes) and modal coordinates ``eta`` (N,), drivers at zero angles."""
    C_sJ = np.eye(3) if J == 0 else np.diag([-1.0, 1.0, -1.0])  # C_sJ = D_J^T at zero angles
    p_s = pos @ C_sJ.T
    u = t[None, :] + np.cross(th[None, :], p_s) + np.einsum("ab,kbi,i->ka", C_sJ, shp, eta)
    return u[:, 1]


# -------------------------------------------------------------------------------------------- free-free-step
T1 = 2 * np.pi / W_FF1            # period of the first free-free symmetric mode [s]
N_SAMPLES = 2001
QUARTER = 0.5 * L_HALF             # quarter span of the whole beam = mid-span of each cantilever [m from root]


def step_shear_modal(n_modes, t, force=1.0):
    """Quarter-span shear of our N-mode model under a step force ``force`` [N] on the centre along ``Y_s``.

    Linear response of :func:`linearised` (exact in time, modal superposition of ``A_ee``): ``eta'' = A_ee eta
    + b_e F`` from rest. Shear recovery: the sum of the inertial forces ``m_k a_k`` (``Y_s``) of the mass points
    outboard of the quarter-span section, i.e. the transverse force the inboard beam exerts on the outboard part
    (no external force acts outboard). The point acceleration is ``a_root + alpha x r_k + Phi_k eta''``
    (velocity products vanish in the linear response). Returns dict: ``V`` (2, n_t) [N] for arrays 1, 2 (equal
    by symmetry), ``R`` (2, n_t) the same sum over all points, ``R_mech`` (2, n_t) the ``root_force`` (``Y_A``)
    output of :func:`mechanics`, ``a_centre`` (n_t,) the centre acceleration (``Y_s``) [m/s^2].
    """
    lin = linearised(n_modes)
    N = n_modes
    ne = 10 + 2 * N
    A_re, A_ee, A_R = lin["A_eta"][:10], lin["A_eta"][10:ne], lin["A_eta"][ne : ne + 3]
    b = lin["A_q"][:, 1] * force
    lam, X = np.linalg.eig(A_ee)
    lam, X = lam.real, X.real
    c = np.linalg.solve(X, b[10:ne])
    w2 = -lam
    t = np.asarray(t)
    z = c[:, None] * (1.0 - np.cos(np.sqrt(w2)[:, None] * t[None, :])) / w2[:, None]
    eta = X @ z
    eta_dd = A_ee @ eta + b[10:ne, None]
    nu_dd = A_re @ eta + b[:10, None]
    R_mech = (lin["A_eta"][ne : ne + 6] @ eta + b[ne : ne + 6, None]).reshape(2, 3, -1)[:, 1]  # root_force Y_A
    d = lin["data"]
    pos, shp, m = d["point_position"], d["shapes"], d["point_mass"]
    out = pos[:, 2] > QUARTER
    V, R = np.zeros((2, t.size)), np.zeros((2, t.size))
    for i in range(t.size):
        e = eta_dd[:, i].reshape(2, N)
        for J in range(2):
            a = _transverse(pos, shp, J, nu_dd[0:3, i], nu_dd[3:6, i], e[J])
            V[J, i] = np.sum(m[out] * a[out])
            R[J, i] = np.sum(m * a)
    return dict(V=V, R=R, R_mech=R_mech, a_centre=nu_dd[1])


def fe_free_free_beam(n_half=75):
    """Lumped-mass Euler-Bernoulli FE model of the whole free-free beam (length 2 l), plain NumPy.

    ``2 n_half`` equal Hermite-cubic elements, transverse displacement ``w`` and rotation per node; lumped nodal
    masses ``m h`` (``m h / 2`` at the two free ends), no rotary inertia, so the massless rotations are condensed
    statically (exact). ``n_half`` odd puts the quarter spans at element mid-points.

    Returns ``(K (n, n), m (n,), s (n,))``: condensed stiffness [N/m], nodal masses [kg], node positions from
    one free end [m]; the centre node is ``n_half``.
    """
    ne = 2 * n_half
    h = 2 * L_HALF / ne
    n = ne + 1
    k = EI / h**3 * np.array([[12, 6 * h, -12, 6 * h], [6 * h, 4 * h * h, -6 * h, 2 * h * h],
                              [-12, -6 * h, 12, -6 * h], [6 * h, 2 * h * h, -6 * h, 4 * h * h]])
    K = np.zeros((2 * n, 2 * n))
    for e in range(ne):
        idx = [2 * e, 2 * e + 1, 2 * e + 2, 2 * e + 3]
        K[np.ix_(idx, idx)] += k
    w, r = np.arange(0, 2 * n, 2), np.arange(1, 2 * n, 2)
    Kc = K[np.ix_(w, w)] - K[np.ix_(w, r)] @ np.linalg.solve(K[np.ix_(r, r)], K[np.ix_(r, w)])
    m = np.full(n, M_LEN * h)
    m[[0, -1]] *= 0.5
    return 0.5 * (Kc + Kc.T), m, np.linspace(0.0, 2 * L_HALF, n)


def step_shear_fe(t, n_half=75, force=1.0, rtol=1e-10):
    """Quarter-span shear of the FE beam (:func:`fe_free_free_beam`) under the step ``force`` at the centre node.

    Direct time integration in physical coordinates, all modes: ``m w'' + K w = F e_c`` from rest by
    ``scipy.integrate.solve_ivp`` (DOP853). Shear = sum of ``m_i w_i''`` of the nodes outboard of each quarter
    span (``s < l/2`` and ``s > 3l/2``), the same recovery as :func:`step_shear_modal`. Returns ``V (2, n_t)``
    (index 0: the ``s > l`` half = array 1, index 1: the ``s < l`` half = array 2).
    """
    from scipy.integrate import solve_ivp

    K, m, s = fe_free_free_beam(n_half)
    n = m.size
    f = np.zeros(n)
    f[n_half] = force
    Minv_K = K / m[:, None]
    g = f / m

    def rhs(_, y):
        return np.concatenate([y[n:], g - Minv_K @ y[:n]])

    sol = solve_ivp(rhs, (0.0, float(t[-1])), np.zeros(2 * n), method="DOP853", t_eval=t, rtol=rtol,
                    atol=1e-12 * force / (M_LEN * EI))
    if not sol.success:  # pragma: no cover
        raise RuntimeError(sol.message)
    acc = g[:, None] - Minv_K @ sol.y[:n]
    V = np.stack([np.sum((m[:, None] * acc)[s > 2 * L_HALF - QUARTER], axis=0),
                  np.sum((m[:, None] * acc)[s < QUARTER], axis=0)])
    return V


def gaussian_lowpass(x, dt, sigma):
    """Gaussian smoothing (std ``sigma`` [s], gain ``exp(-w^2 sigma^2 / 2)``) of a signal sampled at ``dt``
    from t = 0, extended by zeros before t = 0 (the step starts at rest). Only samples at least ``4 sigma``
    before the end are unaffected by the end of the record."""
    k = np.arange(-int(5 * sigma / dt), int(5 * sigma / dt) + 1) * dt
    g = np.exp(-0.5 * (k / sigma) ** 2)
    g /= g.sum()
    pad = len(k) // 2
    return np.convolve(np.r_[np.zeros(pad), x], g, mode="same")[pad:]


def _rk4_scan(f, y0, dt, n_steps):
    """Classical RK4 of ``y' = f(y)`` (flat arrays) under ``lax.scan``; the four stages run in an inner scan so
    ``f`` is compiled once. Returns the states at steps 0..n_steps-1 and ``f`` at each of them (k1)."""
    import jax
    import jax.numpy as jnp

    a = jnp.array([0.0, 0.5, 0.5, 1.0])
    wts = jnp.array([1.0, 2.0, 2.0, 1.0]) / 6.0

    def step(y, _):
        def stage(carry, aw):
            k_prev, acc, first = carry
            k = f(y + aw[0] * dt * k_prev)
            first = jnp.where(aw[0] == 0.0, k, first)
            return (k, acc + aw[1] * k, first), None

        z = jnp.zeros_like(y)
        (_, acc, k1), _ = jax.lax.scan(stage, (z, z, z), jnp.stack([a, wts], axis=1))
        return y + dt * acc, (y, k1)

    _, (ys, ks) = jax.lax.scan(step, y0, None, length=n_steps)
    return ys, ks


def step_shear_rk4(n_modes, dt, n_steps, force=1.0):
    """The same step response through the full nonlinear :func:`mechanics` (hybrid arrays, all velocity
    products and deformation-dependent inertia kept) in our own RK4 loop over ``(nu, eta, eta')``.

    Returns ``(t, V (2, n_t))`` with the shear recovered as in :func:`step_shear_modal` from the full point
    acceleration ``a_root + alpha x rho + Om x (Om x rho) + 2 Om x Phi eta' + Phi eta''`` (station axes).
    """
    import jax
    import jax.numpy as jnp

    from stariss_jax.sim.dynamics import mechanics, prepare

    lin = linearised(n_modes)
    p, config, d = lin["params"], lin["config"], lin["data"]
    N = n_modes
    q = jnp.zeros(10).at[1].set(force)
    pos, shp, m = (jnp.asarray(d[k]) for k in ("point_position", "shapes", "point_mass"))
    out = np.asarray(d["point_position"][:, 2] > QUARTER)

    def run(params):
        prep = prepare(params, config)

        def unpack(y):
            return y[:10], y[10 : 10 + 2 * N].reshape(2, N), y[10 + 2 * N :].reshape(2, N)

        def f(y):
            nu, eta, eta_d = unpack(y)
            mech = mechanics(_state(params, config, eta, eta_d), params, config, prep, nu, q)
            return jnp.concatenate([mech["nu_dot"], eta_d.reshape(-1), mech["eta_ddot"].reshape(-1)])

        ys, ks = _rk4_scan(f, jnp.zeros(10 + 4 * N), dt, n_steps)

        def shear(y, k):
            nu, eta, eta_d = unpack(y)
            v, w = nu[0:3], nu[3:6]
            a0 = k[0:3] + jnp.cross(w, v)  # inertial acceleration of the root (= reference point), station axes
            al = k[3:6]
            eta_dd = k[10 + 2 * N :].reshape(2, N)
            Vs = []
            for J in range(2):
                C = jnp.asarray(np.eye(3) if J == 0 else np.diag([-1.0, 1.0, -1.0]))  # C_sJ at zero angles
                rho = (pos + jnp.einsum("kai,i->ka", shp, eta[J])) @ C.T
                acc = (a0[None] + jnp.cross(al[None], rho) + jnp.cross(w[None], jnp.cross(w[None], rho))
                       + 2 * jnp.cross(w[None], jnp.einsum("kai,i->ka", shp, eta_d[J]) @ C.T)
                       + jnp.einsum("kai,i->ka", shp, eta_dd[J]) @ C.T)
                Vs.append(jnp.sum(m[out] * acc[out, 1]))
            return jnp.stack(Vs)

        return jax.vmap(shear)(ys, ks)

    V = np.asarray(jax.jit(run)(p)).T
    return np.arange(n_steps) * dt, V


W_FF5 = (29.84513021 / (2 * L_HALF)) ** 2 * np.sqrt(EI / M_LEN)  # 5th symmetric free-free frequency [rad/s]
SIGMA_LP = np.sqrt(2 * np.log(100.0)) / W_FF5  # Gaussian low-pass with gain 1e-2 at W_FF5 [s]


def free_free_step(n_half=51, modes=(1, 2, 3, 4, 5)):
    """Quarter-span shear of the N-mode model (N in ``modes``) vs the all-mode FE direct integration.

    Returns dict with ``t``, ``V`` {N: (2, n_t)}, ``R`` {N: the dict of :func:`step_shear_modal`}, ``V_fe``
    (2, n_t), ``V_fe_coarse`` (the 25-element-per-half FE), the low-passed RMS errors ``err`` {N} and ``err_raw`` {N} over the window
    ``[0, T1 / 2]`` (T1 the first free-free period) normalised by ``F / 4``, the mesh difference ``err_mesh``.
    """
    key = (n_half, tuple(modes))
    if key in _STEP_CACHE:
        return _STEP_CACHE[key]
    t = np.linspace(0.0, T1, N_SAMPLES)                # one fundamental period
    dt = t[1] - t[0]
    V_fe = step_shear_fe(t, n_half, rtol=1e-9)
    V_c = step_shear_fe(t, 25, rtol=1e-9)
    sel = t <= 0.5 * T1                                  # the comparison window: the first half period
    lp = lambda x: gaussian_lowpass(x, dt, SIGMA_LP)     # noqa: E731
    ref_lp = lp(V_fe[0])
    rms = lambda x: float(np.sqrt(np.mean(x[sel] ** 2)) / 0.25)  # noqa: E731
    V, R, err, err_raw = {}, {}, {}, {}
    for N in modes:
        R[N] = step_shear_modal(N, t)
        V[N] = R[N]["V"]
        err[N] = rms(lp(V[N][0]) - ref_lp)
        err_raw[N] = rms(V[N][0] - V_fe[0])
    res = dict(t=t, V=V, R=R, V_fe=V_fe, V_fe_coarse=V_c, err=err, err_raw=err_raw,
               err_mesh=rms(lp(V_c[0]) - ref_lp))
    _STEP_CACHE[key] = res
    return res


_STEP_CACHE: dict = {}


# -------------------------------------------------------------------------------------- rigid-appendage-step
def _rigid_bodies(params, theta):
    """NumPy: masses (5,), CG positions from the reference point (5, 3) and inertias about the CGs (5, 3, 3),
    station axes; plus ``C_Js`` (2, 3, 3) and the array CGs from their roots (2, 3) (driver axes)."""
    st, dr, ar = params.station, params.drivers, params.arrays
    D = [np.eye(3), np.diag([-1.0, 1.0, -1.0])]

    def R1(a):
        c, s = np.cos(a), np.sin(a)
        return np.array([[1, 0, 0], [0, c, s], [0, -s, c]])

    def R3(a):
        c, s = np.cos(a), np.sin(a)
        return np.array([[c, s, 0], [-s, c, 0], [0, 0, 1]])

    C = [D[J] @ R3(theta[J][1]) @ R1(theta[J][0]) for J in range(2)]  # C_Js = D_J R3(psi) R1(phi) (4.1.1.5)
    f = lambda x: np.asarray(x, float)  # noqa: E731
    m = np.r_[f(st.mass), f(dr.mass), f(ar.mass)]
    p = [f(st.cg)] + [f(dr.hinge[J]) + C[J].T @ f(dr.cg[J]) for J in range(2)] + [
        f(dr.hinge[J]) + C[J].T @ (f(dr.cg[J]) + f(dr.root[J]) + f(ar.cg[J])) for J in range(2)]
    I = [f(st.inertia)] + [C[J].T @ f(dr.inertia[J]) @ C[J] for J in range(2)] + [
        C[J].T @ f(ar.inertia[J]) @ C[J] for J in range(2)]
    return m, np.array(p), np.array(I), np.array(C), f(ar.cg)


def rigid_step_closed_form(params, theta, force, torque, t):
    """Closed-form root loads of rigid arrays on a rigid station (drivers locked: one rigid body) under a force
    ``force`` (3,) [N] on the reference point and a torque ``torque`` (3,) [N m], both fixed in station axes,
    starting from rest.

    The whole system is one rigid body of mass ``M``, CM ``c`` and central inertia ``I_c``. Its CM acceleration is
    ``F / M`` (station components, any time: the force turns with the body); ``I_c w' + w x I_c w = (0 - c) x F +
    T``. At rest (t = 0) ``w = 0``; for later ``t`` the caller must make the moment axis principal, then ``w' =
    const`` and ``w = w' t``. Array ``J`` (mass ``m_J``, CG ``p_J``) is loaded through its root by ``F_J = m_J a_J``,
    ``a_J = F / M + w' x (p_J - c) + w x (w x (p_J - c))``, and about its root by ``M_J = I_J w' + w x I_J w + c_J x
    F_J`` (driver axes; ``c_J`` the array CG from its root). Returns ``(F_J (2, 3), M_J (2, 3))`` in driver axes.
    """
    m, p, I, C, cg_a = _rigid_bodies(params, theta)
    Mtot = m.sum()
    c = (m[:, None] * p).sum(0) / Mtot
    d = p - c
    Ic = sum(I[b] + m[b] * (d[b] @ d[b] * np.eye(3) - np.outer(d[b], d[b])) for b in range(5))
    alpha = np.linalg.solve(Ic, np.cross(-c, force) + torque)
    w = alpha * t
    ha = Ic @ alpha
    if t > 0 and np.linalg.norm(np.cross(alpha, ha)) > 1e-12 * np.linalg.norm(ha) * np.linalg.norm(alpha):
        raise ValueError("closed form for t > 0 needs the moment axis to be principal")
    FJ, MJ = [], []
    for J in range(2):
        b = 3 + J
        a = force / Mtot + np.cross(alpha, d[b]) + np.cross(w, np.cross(w, d[b]))
        F = m[b] * (C[J] @ a)
        IJ = np.asarray(params.arrays.inertia[J], float)
        aJ, wJ = C[J] @ alpha, C[J] @ w
        FJ.append(F)
        MJ.append(IJ @ aJ + np.cross(wJ, IJ @ wJ) + np.cross(cg_a[J], F))
    return np.array(FJ), np.array(MJ)


def rigid_step_sim(params, config, force, torque, dt, n_steps):
    """Root loads from OUR rigid-array :func:`mechanics` in our RK4 loop over the speeds ``nu`` (drivers locked,
    angles fixed), the applied load through ``q_app``. Returns ``(F (n, 2, 3), M (n, 2, 3))`` at steps 0..n-1."""
    F, M = rigid_step_sims([params], config, [force], [torque], dt, n_steps)
    return F[0], M[0]


def rigid_step_sims(params_list, config, forces, torques, dt, n_steps):
    """:func:`rigid_step_sim` for several parameter sets and loads sharing one ``config`` (one compiled,
    vmapped program). Returns ``(F (b, n, 2, 3), M (b, n, 2, 3))``."""
    import jax
    import jax.numpy as jnp

    from stariss_jax.sim.dynamics import mechanics, prepare

    qs = jnp.stack([jnp.concatenate([jnp.asarray(f, float), jnp.asarray(t, float), jnp.zeros(4)])
                    for f, t in zip(forces, torques)])
    stacked = jax.tree.map(lambda *x: jnp.stack([jnp.asarray(v) for v in x]), *params_list)
    z2 = jnp.zeros((2, 2))

    def run(params, q):
        from stariss_jax.sim.actuators import initial_actuator_state
        from stariss_jax.sim.model import State

        prep = prepare(params, config)
        st = State(r_i=jnp.zeros(3), q_is=jnp.array([1.0, 0, 0, 0]), v_s=jnp.zeros(3), w_s=jnp.zeros(3),
                   theta=params.initial.driver_angles, u=z2, eta=jnp.zeros((2, 0)), eta_dot=jnp.zeros((2, 0)),
                   syn=jnp.zeros((2, 0)), syn_dot=jnp.zeros((2, 0)), act=initial_actuator_state(params, config))
        f = lambda nu: mechanics(st, params, config, prep, nu, q)  # noqa: E731
        ys, _ = _rk4_scan(lambda nu: f(nu)["nu_dot"], jnp.zeros(10), dt, n_steps)
        loads = jax.vmap(f)(ys)
        return loads["root_force"], loads["root_moment"]

    F, M = jax.jit(jax.vmap(run))(stacked, qs)
    return np.asarray(F), np.asarray(M)


def rigid_appendage_params(theta_deg=((0.0, 0.0), (0.0, 0.0)), station_cg=(2.0, 0.0, 0.0)):
    """phase1-rigid bodies (station, drivers, rigid arrays of Fig 2-1) with the station CG moved off the
    reference point (so the force at the reference point misses the system CM), drivers locked at ``theta``."""
    import equinox as eqx
    import jax.numpy as jnp

    from stariss_jax.sim.case import load_case

    c = load_case("phase1-rigid")
    p = eqx.tree_at(lambda q: (q.station.cg, q.initial.driver_angles), c.params,
                    (jnp.asarray(station_cg, float), jnp.deg2rad(jnp.asarray(theta_deg, float))))
    config = c.config.replace(controller="none", ocs="none", locks=((True, True), (True, True)),
                              drivers_start_on_sun=False, orbit_model="circular")
    return p, config


# ------------------------------------------------------------------------------------------------ registration
def _table_6_1_rows(cid="table-6-1", modes=(1, 2, 3, 4, 5)):
    from scipy.linalg import eigh

    from stariss_jax.bodies import beam_modes as bm
    from stariss_jax.bodies.flexible import uniform_cantilever_modes

    rows = []
    beta = uniform_cantilever_modes(5)
    sig = (np.cosh(beta) + np.cos(beta)) / (np.sinh(beta) + np.sin(beta))
    L_cont = 2 * sig / beta  # int_0^1 phi_k dxi of the normalised continuous cantilever modes (closed form)
    for N in modes:
        r = coupled_modes(N)
        ws = r["omega"][r["symmetric"]] / W_FF1
        wa = r["omega"][~r["symmetric"]] / W_FF1
        # continuous Rayleigh-Ritz of the same N cantilever modes (independent: closed-form integrals, NumPy)
        Mh = np.block([[np.ones((1, 1)), L_cont[None, :N]], [L_cont[:N, None], np.eye(N)]])
        w2c = eigh(np.diag(np.r_[0.0, beta[:N] ** 4]), Mh, eigvals_only=True)
        wc = np.sqrt(np.sort(w2c)[1:]) / (4.730040745**2 / 4)
        for k, v in enumerate(_TABLE_6_1["coupled"][N]):
            # errata: an exact recomputation matches the printed coupled columns within 0.3%; target 0.5%
            rows.append(Row(cid, f"{N}-mode cantilevers + rigid centre, symmetric mode {k + 1} ratio vs Table 6-1",
                            ws[k], v, 5e-3))
        for k in range(N):
            # lumping 25 points: mode 1 is 4e-4 low, others < 1e-4 (trapezoidal masses); 1e-3 bounds it
            rows.append(Row(cid, f"{N}-mode, symmetric mode {k + 1} ratio vs continuous-beam Ritz (same modes)",
                            ws[k], wc[k], 1e-3))
        for k in range(N):
            d = r["deflection"][r["symmetric"]][k]
            ex = bm.free_free_shape(r["s"] / (2 * L_HALF), bm.FREE_FREE_BETA[2 * k])
            m = r["mass"]
            mac = (d @ (m * ex)) ** 2 / ((d @ (m * d)) * (ex @ (m * ex)))
            # Ritz convergence: the highest retained modes are the poorest. Observed 1 - MAC: highest mode
            # 6e-4..3.5e-2, second highest 6e-6..2.6e-3, the rest <= 2.4e-4; bounds 5e-2 / 5e-3 / 5e-4
            tol = 5e-2 if k == N - 1 else (5e-3 if k == N - 2 else 5e-4)
            rows.append(Row(cid, f"{N}-mode, symmetric mode {k + 1} shape: mass-weighted MAC vs exact free-free",
                            mac, 1.0, tol))
        if N == 5:
            for k in range(3):  # antisymmetric (rotating centre) modes: not in Table 6-1; exact (beta_k / beta_1)^2
                ref = (bm.FREE_FREE_BETA[2 * k + 1] / bm.FREE_FREE_BETA[0]) ** 2
                rows.append(Row(cid, f"5-mode, antisymmetric mode {k + 1} ratio vs exact free-free", wa[k], ref, 5e-3))
    rows.append(Row(cid, "uncoupled cantilever mode 1 ratio (4 (b1 l)^2 / (b1 L)^2) vs Table 6-1 (printed 0.6% high)",
                    4 * beta[0] ** 2 / 4.730040745**2, 0.632, 7e-3))
    return rows


@register("table-6-1", "Table 6-1: free-free beam = 2 analytic cantilevers (25 points) + rigid centre via mechanics",
          expected_s=32)
def case_table_6_1(reduced: bool = False) -> list[Row]:
    """Table 6-1 (lines 4951-4963) through our modal integrals and hybrid mechanics (drivers locked).

    Reduced: the 1- and 5-mode models only (Table 6-1's first and last coupled columns, the 5-mode
    antisymmetric rows) instead of N = 1..5: each N compiles the mechanics once, which is the cost. The rows of
    each N are those of the full case with the same tolerances."""
    return _table_6_1_rows(modes=REDUCED_MODES if reduced else (1, 2, 3, 4, 5))


#: Mode counts of the reduced ``table-6-1`` and ``free-free-step`` (they share the linearisations).
REDUCED_MODES = (1, 5)


@register("free-free-step", "Step force at the beam centre: quarter-span shear, N = 1..5 modes vs all-mode FE",
          expected_s=56)
def case_free_free_step(reduced: bool = False) -> list[Row]:
    """6.1.1 transient (lines 4966-4975): quarter-span shear vs a direct integration of a 102-element FE beam.

    Reduced: the 1- and 5-mode models instead of N = 1..5 (the improvement row then compares 5 modes with 1;
    the 5-mode bound, the FE references and the recovery rows are those of the full case), and the RK4 row
    runs the 5-mode model (already linearised) instead of the 3-mode one, at dt = 1.25e-4 s over the same half
    period: its difference from the linear solution is RK4 truncation, ~ (w_max dt)^4 with w_max ~ 220 rad/s
    for 5 modes (measured 1.5e-5 at dt = 5e-4, 9.4e-7 at 2.5e-4: dt^4), so the step is halved twice to stay
    well inside the same 1e-6 bound."""
    cid = "free-free-step"
    modes = REDUCED_MODES if reduced else (1, 2, 3, 4, 5)
    r = free_free_step(modes=modes)
    rows = []
    prev = None
    for N in modes:
        if prev is not None:
            # agreement improves as modes are added: the error may not exceed that with fewer modes
            rows.append(Row(cid, f"{N}-mode low-passed shear RMS error <= {prev}-mode error [F/4]", r["err"][N],
                            0.0, r["err"][prev], scale=1.0))
        prev = N
    # 5 modes: below the FE reference's own mesh sensitivity under the same filter (25 vs 51 elements per half)
    rows.append(Row(cid, "5-mode low-passed shear RMS error over [0, T1/2] [F/4]", r["err"][5], 0.0, 0.02, scale=1.0))
    rows.append(Row(cid, "FE mesh sensitivity (25 vs 51 elements per half), same filter [F/4]", r["err_mesh"], 0.0,
                    0.03, scale=1.0))
    for N in (1, 5):  # unfiltered: dominated by the all-mode reference's high-frequency content (informative)
        rows.append(Row(cid, f"{N}-mode raw shear RMS error (unfiltered; high modes of the FE dominate) [F/4]",
                        r["err_raw"][N], 0.0, 0.6, scale=1.0))
    m_c = linearised(5)["data"]["centre_mass"]
    for N in (1, 5):
        s = r["R"][N]
        # mechanics' root_force output = the sum of m a over all points of the array (kinematic recovery)
        rows.append(Row(cid, f"{N}-mode root_force output vs sum of point inertial forces, max abs [F]",
                        float(np.abs(s["R_mech"] - s["R"]).max()), 0.0, 1e-9, scale=1.0))
        # Newton on the centre body: R_1 + R_2 + m_c a_c = F (the step, 1 N)
        rows.append(Row(cid, f"{N}-mode centre balance R_1 + R_2 + m_c a_c - F, max abs [F]",
                        float(np.abs(s["R_mech"].sum(0) + m_c * s["a_centre"] - 1.0).max()), 0.0, 1e-9, scale=1.0))
    # the full nonlinear mechanics in our RK4 loop reproduces the linear modal response
    n_rk4, dt_rk4, steps_rk4 = (5, 1.25e-4, 4496) if reduced else (3, 5e-4, 1124)
    t, V = step_shear_rk4(n_rk4, dt_rk4, steps_rk4)
    Vl = step_shear_modal(n_rk4, t)["V"]
    rows.append(Row(cid, f"{n_rk4}-mode shear: RK4 over full mechanics vs linear modal solution, max abs [F]",
                    float(np.abs(V - Vl).max()), 0.0, 1e-6, scale=1.0))
    rows.append(Row(cid, "shear symmetry array 1 vs array 2 (5 modes), max abs [F]",
                    float(np.abs(r["V"][5][0] - r["V"][5][1]).max()), 0.0, 1e-10, scale=1.0))
    return rows


@register("rigid-appendage-step", "6.1.2: rigid arrays on a rigid station, step force: root loads vs closed form",
          expected_s=14)
def case_rigid_appendage_step(reduced: bool = False) -> list[Row]:
    """Root force/moment of locked rigid arrays under a step force off the CM vs the rigid-body closed form.

    The planar and the 3-D runs share one compiled (vmapped) program. Reduced: 10 s (1000 steps) instead of
    20 s, rows at 0, 5 and 10 s. The moment axis is principal, so the angular acceleration is constant and RK4
    reproduces the closed form to round-off, which accumulates with the steps: the same bounds hold with more
    margin on the shorter run."""
    cid = "rigid-appendage-step"
    rows = []
    p, c = rigid_appendage_params()
    F, T = np.array([0.0, 1e5, 0.0]), np.zeros(3)
    dt, n = 0.01, (1001 if reduced else 2001)
    p3, _ = rigid_appendage_params(((20.0, 10.0), (-15.0, 5.0)))  # the same config as the planar run
    F3, T3 = np.array([1e4, 2e4, -5e3]), np.array([3e4, -1e4, 2e4])
    Fb, Mb = rigid_step_sims([p, p3], c, [F, F3], [T, T3], dt, n)
    Fs, Ms, Fs3, Ms3 = Fb[0], Mb[0], Fb[1], Mb[1]
    th = np.asarray(p.initial.driver_angles)
    for i in (0, (n - 1) // 2, n - 1):
        Fc, Mc = rigid_step_closed_form(p, th, F, T, i * dt)
        for J in range(2):
            sF, sM = np.abs(Fc[J]).max(), np.abs(Mc[J]).max()
            rows.append(Row(cid, f"planar, t = {i * dt:g} s: array {J + 1} root force, max abs error / max |F_J|",
                            float(np.abs(Fs[i, J] - Fc[J]).max() / sF), 0.0, 1e-8, scale=1.0))
            rows.append(Row(cid, f"planar, t = {i * dt:g} s: array {J + 1} root moment, max abs error / max |M_J|",
                            float(np.abs(Ms[i, J] - Mc[J]).max() / sM), 0.0, 1e-8, scale=1.0))
    Fc, _ = rigid_step_closed_form(p, th, F, T, (n - 1) * dt)
    rows.append(Row(cid, f"planar, t = {(n - 1) * dt:g} s: array 1 centripetal root force X_A [N]", Fs[-1, 0, 0],
                    Fc[0, 0], 1e-7))
    Fc3, Mc3 = rigid_step_closed_form(p3, np.asarray(p3.initial.driver_angles), F3, T3, 0.0)
    for J in range(2):
        rows.append(Row(cid, f"3-D, drivers locked at (20,10)/(-15,5) deg, t = 0: array {J + 1} root force [rel]",
                        float(np.abs(Fs3[0, J] - Fc3[J]).max() / np.abs(Fc3[J]).max()), 0.0, 1e-10, scale=1.0))
        rows.append(Row(cid, f"3-D, t = 0: array {J + 1} root moment [rel]",
                        float(np.abs(Ms3[0, J] - Mc3[J]).max() / np.abs(Mc3[J]).max()), 0.0, 1e-10, scale=1.0))
    return rows
