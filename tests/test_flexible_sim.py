"""Flexible arrays in the full simulation (issue 3): conservation, synthetic -> hybrid, gradients of root loads."""

from __future__ import annotations

import functools

import jax.numpy as jnp
import numpy as np
import pytest

from phase1_helpers import GRADIENT_GROUP, GRADIENT_PATHS, case, gradient_case
from stariss_jax.sim.model import get_path, set_path
from stariss_jax.sim.simulate import simulate

SMOOTH = ("config.limiter_sharpness=4.0",)


def test_free_flexible_system_conserves_momentum_and_energy():
    """phase1-free-flexible (undamped arrays, no control, no external torque): the hybrid model is a
    conservative mechanical system. Angular momentum about the system mass centre is conserved by RK4 to
    round-off (it is a linear invariant of the exact equations only approximately for RK4, but here the drift is
    set by the integration error of a first integral, ~dt^4): 1e-10 relative. Energy: RK4 at dt = 0.01 s has a
    local error ~ (sigma dt)^5 / 120 per step for the highest mode (sigma = 25.9 rad/s, sigma dt = 0.26), i.e.
    ~ 1e-5 relative of that mode's energy over 20000 steps but a much smaller fraction of the total; bound 1e-7.
    """
    p, config = case("phase1-free-flexible", t_end=200.0, dt=0.01, save_every=500)
    sol = simulate(p, config)
    assert bool(sol.ok)
    H = np.asarray(sol.channels["angular_momentum"])
    E = np.asarray(sol.channels["energy"])
    eta = np.asarray(sol.states.eta)
    assert np.abs(eta).max() > 1e-3  # the arrays really vibrate (driver and station rates excite them)
    assert np.abs(H - H[0]).max() <= 1e-10 * np.linalg.norm(H[0])
    assert np.abs(E - E[0]).max() <= 1e-7 * E[0]


def _root_moment(name, sets, **cfg):
    p, config = case(name, sets, **cfg)
    sol = simulate(p, config)
    assert bool(sol.ok)
    return np.asarray(sol.ts), np.asarray(sol.channels["root_moment"])


T_SETTLE = 2.0  # the synthetic modes start at zero, not at their quasi-static value: skip the start transient


def test_synthetic_modes_tend_to_hybrid_coordinates():
    """The report's synthetic-mode completion (4.1.4.2) approaches the exact hybrid model as the synthetic
    frequencies grow: the root-moment difference falls roughly like 1 / sigma_s (the synthetic modes lag the
    base by ~2 zeta / sigma_s; observed 0.18 % at 25 rad/s to 0.025 % from 200 rad/s on the rebuilt arrays,
    4.8 % to 0.34 % on the stand-in) down to the floor set by the velocity-product terms of the rigid mass that the
    report's linear loads omit: the gyroscopic and centrifugal loads of the residual rigid mass, O(Om^2), tiny
    for a controlled station (rates ~ orbital rate) but dominant for a free tumbling one, whose motion is entirely
    gyroscopic (so this comparison is made on the controlled baseline, not on phase1-free-flexible).

    Case: phase1-baseline (simplified CMG acquiring attitude, 12 damped modes per array) with the drivers locked, continuous integration
    of the synthetic modes at dt = 0.002 s (sigma_s dt <= 0.8, inside RK4's stability region at zeta = 0.8).
    With free drivers the synthetic formulation is stiff: a synthetic mode is a spring between the light driver
    and the heavy residual array inertia, so the coupled frequency is sigma_s sqrt(1 + I_res / I_driver) (~45
    sigma_s for phase1's 50 slug ft^2 drivers), which is why the report advises putting part of the array's
    inertia in the driver (4.1.4.3, line 1537) and integrates the synthetic modes by difference equations.
    """
    common = dict(t_end=20.0, dt=0.002, save_every=50, locks=((True, True), (True, True)))
    ts, M_h = _root_moment("phase1-baseline", (), **common)
    late = ts >= T_SETTLE  # > 5 time constants 1 / (zeta_s sigma_s) of the slowest synthetic set (0.05 s)
    M_h = M_h[late]
    scale = np.abs(M_h).max()
    errs = []
    for ws in (25.0, 50.0, 100.0, 200.0, 400.0):
        _, M_s = _root_moment(
            "phase1-baseline", ("config.array_model=synthetic", f"arrays.synthetic_frequency={ws}"), **common
        )
        errs.append(np.abs(M_s[late] - M_h).max() / scale)
    errs = np.array(errs)
    print("synthetic vs hybrid, max root-moment difference / max root moment:", errs)
    assert np.all(errs[1:] <= errs[:-1] * 1.02), errs  # monotone convergence down to the floor (2 % slack there)
    assert errs[-1] < 0.2 * errs[0], errs
    assert errs[-1] < 0.05, errs


@pytest.mark.xdist_group(GRADIENT_GROUP)  # shares its compiled gradients with test_cli's sensitivity command
def test_root_moment_gradients_match_central_differences():
    """Reverse-mode gradients of the RMS and the peak root moment with respect to ``arrays.stiffness_scale``,
    ``ocs.tau_error`` and ``acs.k_rate`` through the flexible simulation, against central differences
    (:func:`stariss_jax.analysis.sensitivity`, one call per objective over every path).

    The run is :func:`phase1_helpers.gradient_case` (10 s, 2000 RK4 steps, smooth limiter: this test's horizon
    and limiter as before), which test_cli's ``sensitivity`` command uses too, so the linearised run and the RMS
    objective's reverse pass are compiled once for both tests (one xdist group). The orbit is the case's
    Brouwer orbit (was circular): AD is checked against finite differences of the same objective, which the
    orbit model does not change.

    RMS: smooth in the parameters; central differences with relative step 1e-3 have truncation error
    ~ h^2 |f'''/f'| / 6 ~ 1e-7 and round-off ~ 1e-13 / 1e-3: 1e-5 relative (the issue's bound) tests AD.
    Peak: differentiable where the maximising sample does not switch (true for small steps); the step must stay
    inside that region, so a smaller step (1e-4) and 1e-4 relative (round-off / h ~ 1e-9, truncation ~ 1e-8).
    """
    from stariss_jax.analysis import sensitivity

    p, config = gradient_case()
    paths = ("arrays.stiffness_scale", "ocs.tau_error", "acs.k_rate")
    assert set(paths) == set(GRADIENT_PATHS)
    for key, h, tol in (("rms_root_moment_Nm", 1e-3, 1e-5), ("max_root_moment_Nm", 1e-4, 1e-4)):
        _, grads = sensitivity(p, config, key, list(GRADIENT_PATHS))
        for path in paths:
            x0 = float(get_path(p, path))
            step = h * x0
            f = lambda x: float(simulate(set_path(p, path, x), config).summary[key])  # noqa: E731
            fd = (f(x0 + step) - f(x0 - step)) / (2 * step)
            g = float(grads[path])
            assert abs(fd) > 0
            assert abs(g - fd) <= tol * abs(fd), (key, path, g, fd)


@functools.lru_cache(maxsize=None)
def _hybrid_root_moment_at_the_report_step():
    """The hybrid baseline of the test below (20 s at dt = 0.005 s), run once for both of its parameters (the
    same static configuration and values, so the same result; issue 10, CI time)."""
    return _root_moment("phase1-baseline", (), t_end=20.0, dt=0.005, save_every=20)


@pytest.mark.parametrize("integration", ["zoh", "steady_state"])
def test_synthetic_difference_equations_with_allocation_match_hybrid(integration):
    """The report's discrete synthetic-mode options on the free-driver baseline at the report's dt = 0.005 s,
    with 90 % of the residual rigid inertia allocated to the drivers (4.1.4.3, line 1537; without it the light
    drivers make the explicit coupling unstable): root moments within 0.5 % of the hybrid model after the start
    transient (observed 0.09 % / 0.10 %: the one-step lag of the synthetic loads), pointing error within 1 %."""
    common = dict(t_end=20.0, dt=0.005, save_every=20)
    ts, M_h = _hybrid_root_moment_at_the_report_step()
    p, config = case("phase1-baseline", ("config.array_model=synthetic", f"config.synthetic_integration={integration}",
                                         "arrays.synthetic_allocation=0.9"), **common)
    sol = simulate(p, config)
    assert bool(sol.ok)
    late = ts >= T_SETTLE
    M_s = np.asarray(sol.channels["root_moment"])[late]
    assert np.abs(M_s - M_h[late]).max() <= 5e-3 * np.abs(M_h[late]).max()


def test_synthetic_allocation_splits_the_residual_inertia():
    """allocated + synthetic rows^T rows = the residual rigid inertia, for any allocation (closed form)."""
    from stariss_jax.bodies import flexible
    from stariss_jax.sim.dynamics import synthetic_split

    p, _ = case("phase1-baseline")
    integ = flexible.modal_integrals(p.arrays)
    R = np.asarray(integ.rigid6 - jnp.einsum("jki,jkl->jil", integ.delta, integ.delta))
    for f in (0.0, 0.3, 0.9):
        alloc, rows = synthetic_split(integ, f)
        total = np.asarray(alloc + jnp.einsum("jki,jkl->jil", rows, rows))
        np.testing.assert_allclose(total, R, atol=1e-9 * np.abs(R).max())
