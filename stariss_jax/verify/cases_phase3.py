"""Verification cases of the Phase III spinning station (sim/phase3.py, report 4.3; issue 12)."""

from __future__ import annotations

import numpy as np

from stariss_jax.verify.registry import Row, register

RPM = 2 * np.pi / 60


def _station_inertia():
    """Inertia of the artificial-G node masses about their mass centre, station axes (X = structure Z), NumPy."""
    from stariss_jax.paths import data_dir

    with np.load(data_dir() / "stations/artificial-g/modes.npz") as d:
        m, q, J = d["node_mass"], d["node_xyz"], d["node_inertia"]
    P = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    q, J = q @ P.T, np.einsum("ab,kbc,dc->kad", P, J, P)
    r = q - (m[:, None] * q).sum(0) / m.sum()
    return sum(mk * (rk @ rk * np.eye(3) - np.outer(rk, rk)) for mk, rk in zip(m, r)) + J.sum(0)


@register("phase3-euler", "Phase III rigid spinner (phase3-rigid) vs Euler's equations (scipy DOP853); angular "
          "momentum drift", expected_s=60.0)
def case_phase3_euler(reduced: bool = False) -> list[Row]:
    import jax
    from scipy.integrate import solve_ivp

    from stariss_jax.sim import phase3 as p3

    _, params, config, _ = p3.load_phase3_case("phase3-rigid")
    cfg = config.replace(n_steps=1000 if reduced else 6000, save_every=100)
    ts, ys, ch = jax.jit(lambda p: p3.simulate(p, cfg))(params)
    I = _station_inertia()
    w0 = np.asarray(ys.w_s[0])
    sol = solve_ivp(lambda t, w: np.linalg.solve(I, -np.cross(w, I @ w)), (0, float(ts[-1])), w0, method="DOP853",
                    rtol=1e-12, atol=1e-15, t_eval=np.asarray(ts))
    err = float(np.max(np.abs(np.asarray(ys.w_s) - sol.y.T)))
    H = np.asarray(ch["angular_momentum"])
    drift = float(np.max(np.linalg.norm(H - H[0], axis=1)) / np.linalg.norm(H[0]))
    wn = float(np.linalg.norm(w0))
    return [Row("phase3-euler", f"max |w - w_Euler| over {float(ts[-1]):g} s [rad/s]", err, 0.0, 1e-9, scale=wn),
            Row("phase3-euler", "relative angular-momentum drift [-]", drift, 0.0, 1e-10, scale=1.0)]


#: ``phase3-gradients``: the objectives (Phase III summary keys) and the parameters (public paths).
GRADIENT_OBJECTIVES = ("peak_root_moment_Nm", "final_coning_angle_deg")
GRADIENT_PARAMETERS = ("initial.spin_rate", "fixed_flex.stiffness_scale", "wobble.k_lag")
#: relative round-off bound of one objective evaluation (the difference quotient's round-off term)
EPS_F = 1e-12


@register("phase3-gradients", "Phase III gradients of peak root moment and coning angle w.r.t. spin rate, "
          "appendage stiffness and wobble-damper gain vs central differences", expected_s=60.0)
def case_phase3_gradients(reduced: bool = False) -> list[Row]:
    """Forward-mode gradients (``jax.jvp`` through :func:`stariss_jax.sim.phase3.simulate` and its summary, the
    steady-spin Newton start included) of the peak array root moment and the coning angle at the end of the run
    (its maximum is the start's, which the damper gain does not reach) with respect
    to the spin rate, the array's ``stiffness_scale`` and the wobble damper's steering gain ``k_lag``, against
    central differences with ``h = 2e-4 x`` (issue 12, "gradients ... agree with central differences").

    Model: ``phase3-free`` (4 + 4 modes) with the wobble damper in the loop at ``eps_rate = 1 rad/s`` [C8], a
    2 s run (1 s reduced), outputs every 0.1 s. Tolerance as ``phase2-gradients`` (the same derivation):
    ``|J - D| <= 3 (h^2 / 6 |f'''| + EPS_F |f| / h)`` with ``f'''`` from the +-2h points, each entry on the scale
    of its objective's largest entry; the bound must be below 1e-5 of that scale (a sharp check) and no entry may
    be zero. The objectives are maxima over the saved samples: smooth while the maximising sample does not
    change within +-2h (a change would show as a large ``f'''`` and fail the sharpness row)."""
    from stariss_jax.verify.gradient_check import gradient_rows, jvp_and_differences

    with_x, config, x0 = gradient_model(reduced)
    f0, J, F, h = jvp_and_differences(gradient_objective(with_x, config), x0)
    return gradient_rows("phase3-gradients", GRADIENT_OBJECTIVES, GRADIENT_PARAMETERS, f0, J, F, h, EPS_F, 1e-14)


def gradient_model(reduced: bool = False):
    """The model of ``phase3-gradients``: ``(with_x, config, x0)``. ``with_x(x)`` is ``phase3-free``'s parameters
    with the wobble damper's ``eps_rate = 1 rad/s`` and :data:`GRADIENT_PARAMETERS` set to ``x`` (3,) [rad/s, -,
    -]; ``config`` runs 2 s (1 s reduced) with outputs every 0.1 s; ``x0`` the case's values. Also used by
    ``studies/benchmarks/phase3_start_compile.py``."""
    import equinox as eqx
    import jax.numpy as jnp

    from stariss_jax.sim import phase3 as p3

    _, P, C, _ = p3.load_phase3_case("phase3-free")
    C = C.replace(wobble=True, n_steps=200 if reduced else 400, save_every=20)
    P = eqx.tree_at(lambda p: p.wobble.eps_rate, P, jnp.asarray(1.0))
    get = (lambda p: p.initial.spin_rate, lambda p: p.fixed_flex.stiffness_scale, lambda p: p.wobble.k_lag)
    x0 = jnp.stack([jnp.asarray(g(P), dtype=jnp.float64) for g in get])

    def with_x(x):
        return eqx.tree_at(lambda q: tuple(g(q) for g in get), P, tuple(x[i] for i in range(3)))

    return with_x, C, x0


def gradient_objective(with_x, config):
    """``x -> (peak root moment [N m], final coning angle [deg])`` (:data:`GRADIENT_OBJECTIVES`) of a run of
    :func:`gradient_model`'s model."""
    import jax.numpy as jnp

    from stariss_jax.sim import phase3 as p3

    def objective(x):
        ts, _, ch = p3.simulate(with_x(x), config)
        s = p3.summary(ts, ch)
        return jnp.stack([s[k] for k in GRADIENT_OBJECTIVES])

    return objective


@register("phase3-damper-decay", "Phase III rigid spinner with the wobble damper: the nutation mode decays at the "
          "rate of the damper's linear analysis (NumPy); falls at every sample; momentum conserved", expected_s=40.0)
def case_phase3_damper_decay(reduced: bool = False) -> list[Row]:
    """``phase3-rigid`` at 4 rpm with the wobble damper in its linear regime (``eps_rate = 1 rad/s`` [C8], exact
    rate limiter) and a 1e-4 rad/s transverse rate, 40 s (20 s reduced), outputs every 0.5 s.

    Reference: :func:`stariss_jax.reference.phase3_damper.damper_linearisation` (NumPy, written from the law's
    description, linearised about the tilted steady spin) with the station inertia from the raw data
    (:func:`_station_inertia`). The nutation pair's modal coordinate ``z = l^T (x - x0)`` (left eigenvector) of the
    simulated state must decay as ``exp(sigma t)``: the least-squares slope of ``log|z|`` matches ``sigma`` to 3 %
    (the nonlinear terms are O(1e-4) relative; the fit averages the residual wobble of the other modes), and
    ``|z|`` falls at every saved instant. The total angular momentum (station + wheel + gimbal) drifts by less than
    1e-10 relative (no external torque; RK4 truncation only). The energy is not monotone at every instant (the
    gimbal motor works both ways: docs/phase3.md, tests/test_phase3_energy.py)."""
    import equinox as eqx
    import jax
    import jax.numpy as jnp

    from stariss_jax.reference.phase3_damper import damper_linearisation, nutation_mode
    from stariss_jax.sim import phase3 as p3

    _, params, config, _ = p3.load_phase3_case("phase3-rigid")
    config = config.replace(wobble=True, smooth=False, n_steps=2000 if reduced else 4000, save_every=50)
    params = eqx.tree_at(lambda p: (p.wobble.eps_rate, p.initial.transverse_rate), params,
                         (jnp.asarray(1.0), jnp.asarray([0.0, 1e-4, 0.0])))
    ts, ys, ch = jax.jit(lambda p: p3.simulate(p, config))(params)
    wp = params.wobble
    A, x0 = damper_linearisation(_station_inertia(), float(wp.h), float(wp.j_gimbal), float(wp.k_motor),
                                 float(wp.k_lag), float(wp.eps_rate), float(params.initial.spin_rate))
    lam, l_k = nutation_mode(A)
    if not (abs(lam.imag) > 0.3 and lam.real < 0):  # the damped nutation pair, not another root
        raise AssertionError(f"phase3-damper-decay: the mode found ({lam}) is not the damped nutation pair")
    x = np.concatenate([np.asarray(ys.w_s), np.asarray(ys.wobble.alpha)[:, None],
                        np.asarray(ys.wobble.alpha_dot)[:, None]], axis=1)
    z = np.abs((x - x0[None]) @ l_k)
    slope = float(np.polyfit(np.asarray(ts), np.log(z), 1)[0])
    H = np.asarray(ch["angular_momentum"])
    drift = float(np.max(np.linalg.norm(H - H[0], axis=1)) / np.linalg.norm(H[0]))
    cid = "phase3-damper-decay"
    return [
        Row(cid, "decay rate of the nutation mode, log-slope of |l^T (x - x0)| [1/s]", slope, float(lam.real), 0.03),
        Row(cid, "saved instants at which the nutation mode's amplitude rises [count]",
            float(np.sum(np.diff(z) >= 0)), 0.0, 0.0, scale=1.0),
        Row(cid, "angular momentum drift (station + damper) / |H| [-]", drift, 0.0, 1e-10, scale=1.0),
    ]
