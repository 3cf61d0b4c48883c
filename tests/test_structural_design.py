"""Structural design variables (stariss_jax/analysis/structural.py): member properties of the rebuilt Phase I
rollup FE model (boom EI, boom GJ, strip tension) -> FE modal analysis (cluster-safe eigen-derivatives) -> full-wing
modal data -> simulation -> smooth peaks, differentiated in forward mode and checked against central differences.

Kept small for CI: one load case (the OCS slew), a 1-s horizon (40 RK4 steps of 0.025 s), one design point."""

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def model():
    from stariss_jax.analysis.structural import load_rollup_model

    return load_rollup_model()


def test_rollup_model_at_the_nominal_design_reproduces_the_stored_modal_data(model):
    """At z = 0 the differentiable construction gives the modal data of data/arrays/phase1-rebuilt/modes.npz
    (written by studies/build_phase1_rebuilt_modes.py through NumPy-side mirroring and renormalisation of the same
    FE solves). Tolerances: the eigenvalues of the whitened half-wing matrices carry an absolute round-off of
    ~eps x lambda_max (2e7..5e9 rad^2/s^2), i.e. ~1e-8 relative on the low modes (measured 1.7e-8 on the
    frequencies and 4e-8 on the unit-mass shapes): 1e-6 for both. Shapes are compared up to sign (an eigenvector's
    sign is arbitrary and the simulation does not depend on it)."""
    import jax.numpy as jnp

    Phi, w = model.modal_data(jnp.zeros(3))
    d = np.load(ROOT / "data" / "arrays" / "phase1-rebuilt" / "modes.npz")
    np.testing.assert_allclose(np.asarray(w), d["frequency"], rtol=1e-6)
    S = np.asarray(Phi)
    sign = np.sign(np.einsum("kan,kan->n", S, d["shapes"]))
    np.testing.assert_allclose(S * sign, d["shapes"], atol=1e-6)
    np.testing.assert_allclose(np.asarray(model.point_mass), d["point_mass"], rtol=1e-12)
    assert np.all(model.gaps() > 1e-3)  # every picked mode is isolated in its half-wing spectrum


def test_member_property_gradients_through_modal_analysis_and_simulation_match_central_differences(model):
    """d(smooth peak root moment, smooth peak pointing)/d(ln boom EI, ln boom GJ, ln strip tension): forward mode
    through the FE modal analysis (eigh_safe) and the whole simulation, against central differences with step
    h = 1e-3 in the log scales. Tolerance 1e-3 normwise relative per objective: the eigenvalue round-off of
    ~1e-8 relative (previous test) divided by h gives ~1e-5, the truncation h^2 f''' / 6 ~1e-6 for these smooth
    peaks (beta ~ 200 over 11 samples), and the LSE's curvature at the 1-s peak is mild; measured 7e-5. With
    eigh_safe's default cluster tolerance (1e-8 of lambda_max) the low bending modes were lumped into one
    cluster and the boom-EI derivative came out with the wrong sign: the test guards that choice."""
    from stariss_jax.analysis.design import Aggregation, make_evaluator
    from stariss_jax.analysis.structural import make_structural_evaluator
    from stariss_jax.sim.case import load_case

    case = load_case("phase1-baseline")
    cfg = case.config.replace(t_end=1.0, dt=0.025, save_every=4, orbit_model="circular", limiter_sharpness=4.0)
    ev = make_evaluator(case.params, cfg, names=("ocs-slew",), agg=Aggregation(pointing_from=0.0), k=1)
    se = make_structural_evaluator(ev, model)
    r = se.evaluate(np.zeros(3))
    assert r["ok"].all() and np.all(np.isfinite(r["jac"]))
    h, e = 1e-3, np.eye(3)
    # the values of the same compiled program (forward mode carries the primal): no second compilation
    fd = np.stack([(se.evaluate(h * e[i])["smooth"] - se.evaluate(-h * e[i])["smooth"]) / (2 * h)
                   for i in range(3)], axis=1)
    for m in range(2):
        err = np.linalg.norm(r["jac"][m] - fd[m]) / np.linalg.norm(fd[m])
        assert err <= 1e-3, (m, r["jac"][m], fd[m], err)
    # every member property matters for the root moment (none of the gradients is structurally zero)
    assert np.all(np.abs(fd[0]) > 1e-4)
