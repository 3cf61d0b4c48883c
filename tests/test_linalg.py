"""The small SPD solve of the multibody core (:func:`stariss_jax.linalg.spd_solve`) and its custom derivative rule.

Independent references: NumPy's LAPACK solve for values, the closed-form derivative of a linear solve
(``x' = M^-1 (b' - M' x)``) written here in NumPy, and central differences. Tolerances: the test matrices span six
decades of diagonal scale (as the mass matrices do: kg, kg m, kg m^2) with condition numbers ~1e6-1e8, so
relative agreement of 1e-9 in values and derivatives is round-off times the condition number with margin; the
central differences (relative step 1e-6) are good to ~1e-7.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from stariss_jax.linalg import spd_solve


def _spd(n, seed):
    rng = np.random.default_rng(seed)
    A = rng.standard_normal((n, n))
    D = np.diag(10.0 ** rng.uniform(-3, 3, n))  # mixed units, like a mass matrix
    return D @ (A @ A.T + n * np.eye(n)) @ D, rng.standard_normal(n)


@pytest.mark.parametrize("n", [1, 3, 10, 22])
def test_values_match_numpy(n):
    M, b = _spd(n, n)
    x = np.asarray(jax.jit(spd_solve)(M, b))
    ref = np.linalg.solve(M, b)
    assert np.linalg.norm(x - ref) / np.linalg.norm(ref) < 1e-9


def test_forward_and_reverse_derivatives_match_the_closed_form_and_central_differences():
    n = 10
    M, b = _spd(n, 7)
    rng = np.random.default_rng(8)
    dM = rng.standard_normal((n, n)) * np.sqrt(np.outer(np.diag(M), np.diag(M))) * 1e-2
    dM = dM + dM.T
    db = rng.standard_normal(n)
    x = np.linalg.solve(M, b)
    closed = np.linalg.solve(M, db - dM @ x)
    _, jvp = jax.jvp(spd_solve, (M, b), (dM, db))
    assert np.linalg.norm(np.asarray(jvp) - closed) / np.linalg.norm(closed) < 1e-9
    h = 1e-6
    fd = (np.linalg.solve(M + h * dM, b + h * db) - np.linalg.solve(M - h * dM, b - h * db)) / (2 * h)
    assert np.linalg.norm(np.asarray(jvp) - fd) / np.linalg.norm(fd) < 1e-6
    # reverse mode: <c, x'> = <M_bar, dM> + <b_bar, db> for the cotangent c
    c = rng.standard_normal(n)
    gM, gb = jax.grad(lambda M_, b_: jnp.dot(c, spd_solve(M_, b_)), argnums=(0, 1))(M, b)
    lhs = float(np.sum(np.asarray(gM) * dM) + np.dot(np.asarray(gb), db))
    assert abs(lhs - c @ closed) < 1e-9 * abs(c @ closed) + 1e-12
    # the adjoint is the closed form b_bar = M^-T c, M_bar = -b_bar x^T
    bbar = np.linalg.solve(M.T, c)
    assert np.allclose(np.asarray(gb), bbar, rtol=1e-9, atol=0)
    assert np.allclose(np.asarray(gM), -np.outer(bbar, x), rtol=1e-8, atol=1e-12 * np.abs(np.outer(bbar, x)).max())


def test_vmap_and_second_derivatives():
    n = 5
    Ms, bs = zip(*[_spd(n, s) for s in range(4)])
    Ms, bs = np.stack(Ms), np.stack(bs)
    xs = np.asarray(jax.vmap(spd_solve)(Ms, bs))
    for k in range(4):
        assert np.allclose(xs[k], np.linalg.solve(Ms[k], bs[k]), rtol=1e-9)
    # second derivative along a scalar path t -> (M + t dM): d2x/dt2 = 2 M^-1 dM M^-1 dM x
    M, b = Ms[0], bs[0]
    dM = np.diag(np.diag(M)) * 0.1
    f = lambda t: spd_solve(M + t * dM, b)
    d2 = np.asarray(jax.jacfwd(jax.jacrev(f))(0.0))
    Mi = np.linalg.inv(M)
    ref = 2 * Mi @ dM @ Mi @ dM @ np.linalg.solve(M, b)
    assert np.linalg.norm(d2 - ref) / np.linalg.norm(ref) < 1e-8


def test_not_positive_definite_gives_nan_and_nan_derivatives():
    M = np.array([[1.0, 2.0], [2.0, 1.0]])  # eigenvalues 3 and -1
    b = np.ones(2)
    assert np.all(np.isnan(np.asarray(spd_solve(M, b))))
    _, t = jax.jvp(spd_solve, (M, b), (np.eye(2), b))
    assert np.all(np.isnan(np.asarray(t)))
