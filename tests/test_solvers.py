"""The diffrax solvers behind ``simulate`` (adaptive explicit and implicit) agree with RK4, and gradients flow
through diffrax's checkpointed adjoint."""

import jax
import numpy as np
import pytest

from phase1_helpers import CONTROLLED_SETS, case
from stariss_jax.sim.model import get_path, set_path
from stariss_jax.sim.simulate import simulate

SHORT = dict(t_end=20.0, dt=0.05, save_every=100)


@pytest.mark.parametrize("solver", ["tsit5", "kvaerno5"])
def test_diffrax_solvers_agree_with_rk4(solver):
    # Controlled smooth case (proportional RCS + OCS). RK4 at 0.05 s has global error ~(dt/tau)^4 ~ 1e-8 for the
    # 1 s filters; the adaptive solvers run at rtol 1e-10. Agreement bound 1e-6 relative on the station rate.
    p, cfg = case("phase1-rigid", CONTROLLED_SETS, **SHORT)
    ref = simulate(p, cfg)
    sol = simulate(p, cfg.replace(solver=solver, rtol=1e-10, atol=1e-13))
    assert bool(sol.ok)
    w_ref, w = np.asarray(ref.states.w_s), np.asarray(sol.states.w_s)
    assert np.abs(w - w_ref).max() / np.abs(w_ref).max() < 1e-6


def test_gradient_through_diffrax_adjoint():
    # d(rms pointing error)/d(acs.k_rate) through Tsit5 + RecursiveCheckpointAdjoint vs central differences of
    # the same solver. Adaptive step selection makes the discrete map piecewise smooth; at rtol 1e-10 the FD
    # quotient with a 1e-3 relative step is converged to ~1e-6, hence the 1e-4 bound.
    p, cfg = case("phase1-rigid", CONTROLLED_SETS, **SHORT)
    cfg = cfg.replace(solver="tsit5", rtol=1e-10, atol=1e-13)
    path = "acs.k_rate"
    f = lambda x: simulate(set_path(p, path, x), cfg).summary["rms_pointing_error_deg"]  # noqa: E731
    x0 = get_path(p, path)
    g = float(jax.grad(f)(x0))
    h = 1e-3 * float(x0)
    fd = (float(f(x0 + h)) - float(f(x0 - h))) / (2 * h)
    assert abs(g - fd) <= 1e-4 * abs(fd), (g, fd)
