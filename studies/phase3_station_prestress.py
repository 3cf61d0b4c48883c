"""How much the station's own spin pre-stress moves phase3-baseline (issue 12; docs/phase3.md "Station pre-stress").

1. The station-mode frequencies of the linearised Phase III vector field (jacfwd about the steady-spin equilibrium,
   wobble damper off so the station and array modes are alone; quaternion and position left out: cyclic) at 0, 2,
   4, 8, 12 rpm, with the station pre-stress (``params.station_geometric``) and without it (None); the array's
   pre-stress is on in both.
2. The 4 rpm steady-spin start of phase3-baseline as loaded (wobble on): root force/moment and station modal
   coordinates with and without the station pre-stress.

Run: ``PYTHONPATH=. python studies/phase3_station_prestress.py`` (prints a table; ~2-4 min CPU). Not a test.
"""

from __future__ import annotations

import time

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

jax.config.update("jax_enable_x64", True)

from stariss_jax.sim import phase3 as p3  # noqa: E402

RPM = (0.0, 2.0, 4.0, 8.0, 12.0)


def _flat(y):
    parts = [y.v_s, y.w_s, y.eta_s, y.eta_s_dot, y.eta_f.reshape(-1), y.eta_f_dot.reshape(-1)]
    return jnp.concatenate(parts)


def main():
    t0 = time.time()
    name, params, config, _ = p3.load_phase3_case("phase3-baseline")
    print(f"loaded {name} in {time.time() - t0:.1f} s wall; station_geometric "
          f"{None if params.station_geometric is None else params.station_geometric.shape}")
    Kg = np.asarray(params.station_geometric)
    N = params.station.frequency.shape[0]
    mu = np.einsum("kan,kab,kbn->n", np.asarray(params.station.shapes[:, :3]),
                   np.asarray(params.station.node_mass)[:, None, None] * np.eye(3)[None],
                   np.asarray(params.station.shapes[:, :3]))
    mu = mu + np.einsum("kan,kab,kbn->n", np.asarray(params.station.shapes[:, 3:]),
                        np.asarray(params.station.node_inertia), np.asarray(params.station.shapes[:, 3:]))
    print("station modal masses (shapes as stored):", np.round(mu, 6))
    print("diag of station K_g per Omega^2 about X (per modal mass) [-]:", np.round(np.diag(Kg[0]) / mu, 5))
    cfg = config.replace(wobble=False)
    NF = params.fixed_flex.frequency.shape[1]
    nf = params.fixed_flex.frequency.shape[0]

    def jac(spin, sg):
        p = eqx.tree_at(lambda q: (q.initial.spin_rate, q.initial.transverse_rate, q.station_geometric), params,
                        (spin, jnp.zeros(3), sg), is_leaf=lambda v: v is None)
        prep = p3.prepare(p, cfg)
        y0 = p3.initial_state(p, cfg, prep)

        def f(x):
            y = eqx.tree_at(lambda s: (s.v_s, s.w_s, s.eta_s, s.eta_s_dot, s.eta_f, s.eta_f_dot), y0,
                            (x[0:3], x[3:6], x[6:6 + N], x[6 + N:6 + 2 * N],
                             x[6 + 2 * N:6 + 2 * N + nf * NF].reshape(nf, NF),
                             x[6 + 2 * N + nf * NF:].reshape(nf, NF)))
            return _flat(p3.derivative(0.0, y, p, cfg, prep))

        return jax.jacfwd(f)(_flat(y0))

    J = eqx.filter_jit(jac)
    out = {}
    for on in (True, False):
        sg = params.station_geometric if on else jnp.zeros_like(params.station_geometric)
        for r in RPM:
            t1 = time.time()
            A = np.asarray(J(jnp.asarray(r * 2 * np.pi / 60), sg))
            lam = np.linalg.eigvals(A)
            f = np.sort(np.abs(lam.imag[lam.imag > 0])) / (2 * np.pi)
            out[on, r] = f[f > 1.0][:N]
            print(f"prestress={on} {r:g} rpm: {time.time() - t1:.1f} s; station modes [Hz] "
                  f"{np.round(out[on, r][:6], 5)}")
    print("\n| mode | 0 rpm | " + " | ".join(f"{r:g} rpm without / with / change" for r in RPM[1:]) + " |")
    for k in range(N):
        row = [f"{out[False, 0.0][k]:.5f}"]
        for r in RPM[1:]:
            a, b = out[False, r][k], out[True, r][k]
            row.append(f"{a:.5f} / {b:.5f} / {100 * (b / a - 1):+.4f} %")
        print(f"| {k + 1} | " + " | ".join(row) + " |")

    # 4 rpm steady-spin start of the case as loaded (wobble on)
    def start(sg):
        p = eqx.tree_at(lambda q: (q.initial.transverse_rate, q.station_geometric), params, (jnp.zeros(3), sg),
                        is_leaf=lambda v: v is None)
        y0 = p3.initial_state(p, config)
        dy, ch = p3.evaluate(0.0, y0, p, config)
        return (y0.eta_s, y0.eta_f, ch["fixed_flex_root_force"], ch["fixed_flex_root_moment"], dy.eta_s_dot,
                dy.eta_f_dot)

    S = eqx.filter_jit(start)
    res = {on: [np.asarray(a) for a in S(params.station_geometric if on else
                                          jnp.zeros_like(params.station_geometric))] for on in (True, False)}
    for on in (True, False):
        es, ef, F, M, ds, df = res[on]
        print(f"\n4 rpm start, station prestress={on}: |root force| {np.linalg.norm(F[0]):.4f} N, |root moment| "
              f"{np.linalg.norm(M[0]):.4f} N m; F {np.round(F[0], 4)}, M {np.round(M[0], 4)}")
        print("  eta_s", np.array2string(es, precision=5), " eta_f", np.array2string(ef, precision=5))
        print(f"  residual modal accelerations {np.max(np.abs(ds)):.2e}, {np.max(np.abs(df)):.2e}")
    for k, lbl in ((2, "force"), (3, "moment")):
        a, b = res[False][k][0], res[True][k][0]
        print(f"root {lbl}: change of the norm {np.linalg.norm(b) - np.linalg.norm(a):+.5f}, |diff| "
              f"{np.linalg.norm(b - a):.5f} ({np.linalg.norm(b - a) / np.linalg.norm(a):.2e} relative)")
    print(f"total {time.time() - t0:.1f} s wall")


if __name__ == "__main__":
    main()
