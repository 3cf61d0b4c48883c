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
