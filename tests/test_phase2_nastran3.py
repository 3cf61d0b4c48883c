"""Phase II with the station modes integrated by the report's NASTRAN three-point scheme (4.2.5.2), partitioned with
RK4 for the rest (``config.modal_solver = "nastran3"``, :func:`stariss_jax.sim.phase2.nastran3_step`).

References: RK4 on the whole system at the same small step (RK4's own error is O((omega dt)^4), far below the
three-point scheme's O((omega dt)^2)), and the scheme's closed-form frequency error
(:func:`stariss_jax.integrate.three_point.frequency_error`, itself checked against measured periods in
tests/test_three_point.py).
"""

import equinox as eqx
import jax
import numpy as np

from stariss_jax.integrate import three_point as tp
from stariss_jax.sim import phase2
from stariss_jax.sim.case import load_case


def test_nastran3_against_rk4_second_order_within_the_closed_form_phase_error():
    """``phase2-free`` (undamped station, 12 modes to 4.3 Hz; a flexible appendage fixed at node 3; free, nonzero
    rates) with rigid arrays, over 1 s. The station modal coordinates of the partitioned scheme at dt = 1 ms and
    2 ms against RK4 at 1 ms:

    - the difference is at most the closed-form phase error of the fastest mode over the run,
      ``max_k omega_k t |frequency_error(2 pi / (omega_k dt))|`` (times the coordinates' largest magnitude): a
      mode integrated with the scheme lags by exactly that phase, and the coupling adds O(dt^3) (docs/phase2.md);
    - the difference shrinks as dt^2 (the scheme's order; coupling error of higher order): ratio 4 within 15 %
      (measured 3.98 over 2 s);
    - momentum stays conserved: the scheme's corrector does not conserve momentum exactly (the station modes'
      load is taken at the predicted state), so the check is 1e-6 relative (measured 1.6e-8 at 1 ms over 2 s)."""
    _, P, C, _ = phase2.load_phase2_case("phase2-free")
    rig = load_case("phase1-rigid")
    P = eqx.tree_at(lambda x: x.base.arrays, P, rig.params.arrays)
    t_end = 1.0

    def cfg(solver, dt):
        base = C.base.replace(t_end=t_end, dt=dt, save_every=int(round(0.1 / dt)), array_model="rigid",
                              orbit_model="circular")
        return C.replace(base=base, modal_solver=solver)

    def run(solver, dt):
        _, ys, ch = jax.jit(lambda P: phase2.simulate(P, cfg(solver, dt)))(P)
        return np.asarray(ys.eta_s), np.asarray(ch["angular_momentum"])

    e_rk4, _ = run("rk4", 1e-3)
    e1, H1 = run("nastran3", 1e-3)
    e2, _ = run("nastran3", 2e-3)
    scale = np.max(np.abs(e_rk4))
    d1, d2 = np.max(np.abs(e1 - e_rk4)) / scale, np.max(np.abs(e2 - e_rk4)) / scale
    w = np.asarray(P.station.frequency)
    bound1 = np.max(w * t_end * np.abs(np.asarray(tp.frequency_error(2 * np.pi / (w * 1e-3)))))
    assert 0 < d1 <= bound1, (d1, bound1)
    assert abs(d2 / d1 / 4.0 - 1.0) < 0.15, (d1, d2)
    assert np.max(np.linalg.norm(H1 - H1[0], axis=1)) <= 1e-6 * np.linalg.norm(H1[0])
    assert scale > 1e-6  # the station did vibrate
