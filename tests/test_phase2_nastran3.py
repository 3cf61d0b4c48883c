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

    # One compiled program per solver for both steps (CI time, docs/testing.md): dt and t_end are traced
    # (Config.split), the step count (1000) and the save stride (100) static. So the 2-ms run covers 2 s, and the
    # comparisons below read it at its saves within [0, t_end] (every 0.2 s); the steps up to t_end are the same
    # sequence as a 500-step run's (the circular orbit frame is sampled on the same grid, every 200 dt from 0).
    n_steps, save_every = 1000, 100

    def cfg(solver, dt):
        base = C.base.replace(t_end=n_steps * dt, dt=dt, save_every=save_every, array_model="rigid",
                              orbit_model="circular")
        return C.replace(base=base, modal_solver=solver)

    programs = {}

    def run(solver, dt):
        static, traced = cfg(solver, dt).base.split()
        if solver not in programs:
            programs[solver] = (static, jax.jit(lambda P, tr: phase2.simulate(P, C.replace(
                base=static.merge(tr), modal_solver=solver))))
        assert programs[solver][0] == static  # the same static half: no second compilation
        ts, ys, ch = programs[solver][1](P, traced)
        keep = np.asarray(ts) <= t_end * (1 + 1e-12)
        return np.asarray(ys.eta_s)[keep], np.asarray(ch["angular_momentum"])[keep]

    e_rk4, _ = run("rk4", 1e-3)
    e1, H1 = run("nastran3", 1e-3)
    e2, _ = run("nastran3", 2e-3)
    scale = np.max(np.abs(e_rk4))
    d1 = np.max(np.abs(e1 - e_rk4)) / scale
    # the 2-ms run is saved every 0.2 s: against the RK4 reference at the same instants, and its ratio to the
    # 1-ms difference at those instants (the phase error grows with t, so both maxima are at t_end anyway)
    d2 = np.max(np.abs(e2 - e_rk4[::2])) / scale
    d1_common = np.max(np.abs(e1[::2] - e_rk4[::2])) / scale
    w = np.asarray(P.station.frequency)
    bound1 = np.max(w * t_end * np.abs(np.asarray(tp.frequency_error(2 * np.pi / (w * 1e-3)))))
    assert 0 < d1 <= bound1, (d1, bound1)
    assert abs(d2 / d1_common / 4.0 - 1.0) < 0.15, (d1, d1_common, d2)
    assert np.max(np.linalg.norm(H1 - H1[0], axis=1)) <= 1e-6 * np.linalg.norm(H1[0])
    assert scale > 1e-6  # the station did vibrate
