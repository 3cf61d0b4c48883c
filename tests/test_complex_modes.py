"""Complex modes of a spinning modal system in real modal coordinates (structures/complex_modes.py; report 4.3.1).

References: SciPy's general eigen-solver on the first-order matrix built here from the same M, G, K (NumPy),
central differences for the spin-rate derivatives, and the physical state matrix for the W/V transformation.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg as sl

from stariss_jax.reference.structures_ref import gyroscopic_modes_ref
from stariss_jax.structures import complex_modes as cm
from tests.helpers import central_difference


def _spinning_system(n=5, seed=0):
    """Random modal system: M = I, G = O G1 (skew), K = diag(w0^2) + O^2 (Kg - Kc) (Kg, Kc symmetric PSD)."""
    rng = np.random.default_rng(seed)
    w0 = np.sort(rng.uniform(1.0, 6.0, n))
    A = rng.normal(size=(n, n))
    G1 = A - A.T
    B = rng.normal(size=(n, n)) * 0.3
    Kg = B @ B.T
    Kc = np.diag(rng.uniform(0.2, 1.0, n))

    def mats(O):
        return jnp.eye(n), O * jnp.asarray(G1), jnp.diag(jnp.asarray(w0**2)) + O**2 * jnp.asarray(Kg - Kc)

    return mats


def _scipy_freqs(M, G, K):
    # the NumPy/SciPy reference (section 4.3.1's pencil, no JAX)
    return gyroscopic_modes_ref(M, G, K)


def test_frequencies_match_scipy_and_transformations_are_exact():
    mats = _spinning_system()
    O = 0.8
    M, G, K = mats(O)
    f = cm.real_modal_form(M, G, K)
    # frequencies: Hermitian-form eigh vs SciPy's general eig of the first-order matrix: 1e-10 relative
    np.testing.assert_allclose(np.asarray(f.omega), _scipy_freqs(*(np.asarray(a) for a in (M, G, K))), rtol=1e-10)
    # with all modes kept W is square and E-orthonormal, and the real modal form reproduces the physical state
    # equation: W S W^T E = A and W V = [0; M^-1] (1e-10)
    W, E = np.asarray(f.W), np.asarray(f.E)
    np.testing.assert_allclose(W.T @ E @ W, np.eye(len(W)), atol=1e-10)
    A = np.asarray(cm.first_order_matrix(M, G, K))
    np.testing.assert_allclose(W @ np.asarray(f.state_matrix()) @ W.T @ E, A, atol=1e-10)
    b = np.vstack([np.zeros((5, 5)), np.eye(5)])
    np.testing.assert_allclose(W @ np.asarray(f.V), b, atol=1e-10)
    # physical damping projected on all modes: the same eigenvalues as the damped first-order matrix
    C = 0.05 * np.asarray(K) + 0.02 * np.eye(5)
    lam_z = np.sort_complex(np.linalg.eigvals(np.asarray(f.state_matrix(C=jnp.asarray(C)))))
    lam_x = np.sort_complex(sl.eig(np.asarray(cm.first_order_matrix(M, G, K, jnp.asarray(C))), right=False))
    np.testing.assert_allclose(lam_z, lam_x, atol=1e-10)
    # the report's modal damping (Eq 11): each decoupled pair has eigenvalues -zeta w +- i w sqrt(1 - zeta^2)
    lam_r = np.linalg.eigvals(np.asarray(f.state_matrix(zeta=0.03)))
    np.testing.assert_allclose(np.sort(lam_r.real), np.sort(np.r_[-0.03 * f.omega, -0.03 * f.omega]), atol=1e-12)


def test_spin_rate_derivatives_match_central_differences():
    # distinct frequencies: d w_k / d Omega (jax.jacfwd) vs central differences of the SciPy frequencies
    # (h = 1e-5: truncation 1e-10, round-off 1e-11 / h); tolerance 1e-6 relative
    mats = _spinning_system()
    O = 0.8
    jac = jax.jit(jax.jacfwd(lambda o: cm.real_modal_form(*mats(o)).omega))(O)  # jitted: one program each
    for k in range(5):
        fd = central_difference(lambda o: _scipy_freqs(*(np.asarray(a) for a in mats(o)))[k], O, 1e-5)
        assert float(jac[k]) == pytest.approx(fd, rel=1e-6, abs=1e-9)
    # a quantity of the truncated basis with the report's modal damping (Eq 11, phase-gauged): trace of the
    # static modal flexibility W S^-1 V over the lowest 3 modes; gradient vs central difference
    def flex(o):
        f = cm.real_modal_form(*mats(o), n_modes=3)
        return jnp.trace((f.W @ jnp.linalg.solve(f.state_matrix(zeta=0.1), f.V))[:5])

    g = float(jax.jit(jax.grad(flex))(O))
    flex_c = jax.jit(flex)
    assert g == pytest.approx(central_difference(lambda o: float(flex_c(o)), O, 1e-5), rel=1e-6)


def test_clustered_case_has_finite_gradients_of_invariants():
    # two identical decoupled copies of a spinning system: every frequency doubly repeated at every spin rate.
    # The eigenvector derivative formula has 1/(w_i - w_j) = 1/0 there; the cluster-safe JVP drops it. The
    # cluster sums of frequencies and the truncated response over whole clusters must have finite gradients equal to
    # central differences (of the single copy, doubled).
    single = _spinning_system(n=3, seed=1)

    def doubled(o):
        M, G, K = single(o)
        Z = jnp.zeros((3, 3))
        return tuple(jnp.block([[X, Z], [Z, X]]) for X in (M, G, K))

    O = 0.6
    w = np.asarray(cm.real_modal_form(*doubled(O)).omega)
    assert np.allclose(w[0::2], w[1::2], rtol=1e-12)  # clustered
    n_keep = cm.cluster_safe_count(w, 3)  # the cut at 3 splits the second cluster: keep 4
    assert n_keep == 4 and cm.cluster_safe_count(w, 3, direction="down") == 2

    def cluster_sum(o):
        return jnp.sum(cm.real_modal_form(*doubled(o), n_modes=n_keep).omega)

    g = jax.jit(jax.grad(cluster_sum))(O)
    assert np.isfinite(float(g))
    fd = 2 * central_difference(lambda o: float(np.sum(_scipy_freqs(*(np.asarray(a) for a in single(o)))[:2])), O,
                                1e-5)
    assert float(g) == pytest.approx(fd, rel=1e-6)

    def response(o):  # a projector over whole clusters: basis-invariant
        f = cm.real_modal_form(*doubled(o), n_modes=n_keep)
        S = f.state_matrix(zeta=0.05, damping_form="symmetric", C=0.02 * jnp.eye(6))  # both basis-invariant
        x = f.W @ jnp.linalg.solve(S, f.V @ jnp.ones(6))
        return jnp.sum(x[:6] ** 2)

    gr = jax.jit(jax.grad(response))(O)
    assert np.isfinite(float(gr))
    response_c = jax.jit(response)
    assert float(gr) == pytest.approx(central_difference(lambda o: float(response_c(o)), O, 1e-5), rel=1e-6)
    # and the gradient of everything is NaN-free, even per-mode quantities (defined, basis-dependent)
    jac_W = jax.jit(jax.jacfwd(lambda o: cm.real_modal_form(*doubled(o), n_modes=n_keep).W))(O)
    assert np.all(np.isfinite(np.asarray(jac_W)))


def test_spin_variation_term_eq_10a():
    # the corrected (10a): with all modes kept, S + dO X has the eigenvalues of the system at Omega + dO to first
    # order (the neglected terms are O(dO^2): G is linear in Omega, K quadratic); checked against SciPy at
    # Omega + dO for dO = 1e-3 and 2e-3 (error ratio 4 = second order) and better than the frozen modes (X = 0)
    mats = _spinning_system()
    O = 0.8
    M, G, K = mats(O)
    f = cm.real_modal_form(M, G, K)
    dG = jax.jacfwd(lambda o: mats(o)[1])(O)
    dK = jax.jacfwd(lambda o: mats(o)[2])(O)
    X = np.asarray(f.spin_variation_matrix(dG, dK))
    S = np.asarray(f.state_matrix())
    errs = []
    for dO in (1e-3, 2e-3):
        lam = np.linalg.eigvals(S + dO * X)
        w = np.sort(lam.imag[lam.imag > 0])
        ref = _scipy_freqs(*(np.asarray(a) for a in mats(O + dO)))
        errs.append(np.max(np.abs(w - ref)))
        assert errs[-1] < 1e-2 * np.max(np.abs(np.asarray(f.omega) - ref))  # vs frozen modes
    assert errs[1] / errs[0] == pytest.approx(4.0, rel=0.05)


def test_vmap_over_spin_rates_is_one_batch():
    # the spin rate is a traced leaf: one vmapped call over 0..12 rpm equals the separate calls (1e-12)
    mats = _spinning_system()
    rates = jnp.linspace(0.0, 1.2566, 4)
    batch = jax.vmap(lambda o: cm.real_modal_form(*mats(o)).omega)(rates)
    for k, o in enumerate(rates):
        np.testing.assert_allclose(np.asarray(batch[k]), np.asarray(cm.real_modal_form(*mats(o)).omega), rtol=1e-12)


def test_cluster_safe_count_input_check():
    with pytest.raises(ValueError, match="n_modes"):
        cm.cluster_safe_count(np.arange(1.0, 4.0), 0)
