"""Verification cases of the flexible-array model (issue 3): table-6-1, free-free-step, rigid-appendage-step.

The cases themselves compare against independent references (Table 6-1, closed forms, a NumPy FE beam integrated
by scipy); the finer assertions here check the references and the helper data.
"""

import numpy as np
import pytest

from stariss_jax.bodies import beam_modes as bm
from stariss_jax.verify import cases_flexible as cf
from stariss_jax.verify.registry import run_cases


def _check(rows):
    bad = [(r.quantity, r.ours, r.reference, r.rel_err, r.tol) for r in rows if not r.passed]
    assert not bad, bad


def test_beam_mode_data():
    d = bm.uniform_cantilever_points(5, n_points=25)
    m, Q = d["point_mass"], d["shapes"][:, 1, :]
    # lumped total = continuous mass minus the clamped root half-segment; outboard of l/2 exactly m l / 2
    assert np.isclose(m.sum() + d["root_mass"], 1.0)
    assert np.isclose(m[d["xi"] > 0.5].sum(), 0.5)
    np.testing.assert_allclose(Q.T @ (m[:, None] * Q), np.eye(5), atol=1e-12)  # generalised mass m l each
    # analytic shapes: int phi^2 = 1 and orthogonality (Gauss-Legendre, 200 nodes)
    x, w = np.polynomial.legendre.leggauss(200)
    x, w = 0.5 * (x + 1), 0.5 * w
    beta = bm.uniform_cantilever_modes(5)
    P = np.stack([bm.cantilever_shape(x, b) for b in beta], 1)
    np.testing.assert_allclose(P.T @ (w[:, None] * P), np.eye(5), atol=1e-8)
    # free-free symmetric shapes are symmetric about the centre, antisymmetric ones antisymmetric
    xs = np.linspace(0, 1, 11)
    for k, b in enumerate(bm.FREE_FREE_BETA[:4]):
        f = bm.free_free_shape(xs, b)
        np.testing.assert_allclose(f, (1 if k % 2 == 0 else -1) * f[::-1], atol=1e-7 * abs(f).max())


def test_fe_reference_integration_matches_modal_superposition():
    """The scipy direct integration of the FE beam equals its exact modal superposition (all modes)."""
    from scipy.linalg import eigh

    nh = 25
    t = np.linspace(0.0, 0.3, 301)
    V = cf.step_shear_fe(t, nh, rtol=1e-10)
    K, m, s = cf.fe_free_free_beam(nh)
    w2, P = eigh(K, np.diag(m))
    w2 = np.clip(w2, 0.0, None)
    g = P[nh, :]  # modal force of the unit step at the centre node (mass-normalised modes)
    # modal accelerations: rigid modes constant g, elastic g cos(w t)
    qdd = g[:, None] * np.where(w2[:, None] > 1e-8, np.cos(np.sqrt(w2)[:, None] * t[None]), 1.0)
    acc = P @ qdd
    V_ex = np.sum((m[:, None] * acc)[s < cf.QUARTER], axis=0)
    np.testing.assert_allclose(V[1], V_ex, atol=1e-7)
    np.testing.assert_allclose(V[0], V[1], atol=1e-9)


def test_table_6_1_case():
    _check(run_cases(["table-6-1"]))


def test_linearisation_matches_jacfwd_small():
    """The central-difference A_eta of :func:`cf.linearised` equals forward-mode AD of mechanics (N = 1)."""
    import jax
    import jax.numpy as jnp

    from stariss_jax.sim.dynamics import mechanics, prepare

    lin = cf.linearised(1)
    p, config = lin["params"], lin["config"]
    prep = prepare(p, config)

    def acc(e):
        out = mechanics(cf._state(p, config, e.reshape(2, 1), jnp.zeros((2, 1))), p, config, prep, jnp.zeros(10),
                        jnp.zeros(10))
        return jnp.concatenate([out["nu_dot"], out["eta_ddot"].reshape(-1)])

    J = np.asarray(jax.jit(jax.jacfwd(acc))(jnp.zeros(2)))  # one program, not ~500 eager ones
    np.testing.assert_allclose(lin["A_eta"][:12], J, rtol=1e-6, atol=1e-6 * abs(J).max())


def test_free_free_step_case():
    rows = run_cases(["free-free-step"])
    _check(rows)
    r = cf.free_free_step()  # cached: the rows above computed it
    errs = [r["err"][N] for N in range(1, 6)]
    assert all(b < a for a, b in zip(errs, errs[1:])), errs
    assert errs[-1] < 0.1 * errs[0]


def test_rigid_appendage_step_case():
    _check(run_cases(["rigid-appendage-step"]))


def test_rigid_closed_form_rejects_non_principal_axis():
    p, _ = cf.rigid_appendage_params(((20.0, 10.0), (-15.0, 5.0)))
    with pytest.raises(ValueError):
        cf.rigid_step_closed_form(p, np.deg2rad([[20.0, 10.0], [-15.0, 5.0]]), np.array([1e4, 2e4, -5e3]),
                                  np.array([3e4, -1e4, 2e4]), 1.0)
