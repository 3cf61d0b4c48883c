"""Element matrices against closed forms and the corrected Fig 5-4 matrices (NASA CR-112145 lines 3898-3911)."""

import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.structures import elements as el


def _rot(a, b, c):
    ca, sa, cb, sb, cc, sc = np.cos(a), np.sin(a), np.cos(b), np.sin(b), np.cos(c), np.sin(c)
    Rz = np.array([[ca, -sa, 0], [sa, ca, 0], [0, 0, 1]])
    Ry = np.array([[cb, 0, sb], [0, 1, 0], [-sb, 0, cb]])
    Rx = np.array([[1, 0, 0], [0, cc, -sc], [0, sc, cc]])
    return Rz @ Ry @ Rx


def test_fig_5_4b_corrected_printed_pattern():
    """2EI/l^3 [6; 3l 2l^2; -6 -3l 6; 3l l^2 -3l 2l^2] and P/5 [6/l; 1/2 2l/3; -6/l -1/2 6/l; 1/2 -l/6 -1/2 2l/3]
    (Fig 5-4b with the errata's (3,2) -> -3l and geometric (4,2) -> -l/6)."""
    EI, l, P = 3.7, 1.9, 11.0
    printed_k = 2 * EI / l**3 * np.array(
        [[6, 3 * l, -6, 3 * l], [3 * l, 2 * l**2, -3 * l, l**2], [-6, -3 * l, 6, -3 * l], [3 * l, l**2, -3 * l, 2 * l**2]]
    )
    printed_g = P / 5 * np.array(
        [[6 / l, 1 / 2, -6 / l, 1 / 2], [1 / 2, 2 * l / 3, -1 / 2, -l / 6], [-6 / l, -1 / 2, 6 / l, -1 / 2],
         [1 / 2, -l / 6, -1 / 2, 2 * l / 3]]
    )
    np.testing.assert_allclose(el.bending_stiffness_2d(EI, l), printed_k, rtol=1e-14)
    np.testing.assert_allclose(el.geometric_stiffness_2d(P, l), printed_g, rtol=1e-14)


def test_geometric_stiffness_buckling_load():
    """A pinned-pinned column buckles at pi^2 EI / L^2 (compression enters as -P, errata); 16 elements: 1e-4."""
    EI, L, ne = 2.0, 3.0, 16
    l = L / ne
    n = 2 * (ne + 1)
    K = np.zeros((n, n))
    G = np.zeros((n, n))
    for e in range(ne):
        i = slice(2 * e, 2 * e + 4)
        K[i, i] += np.asarray(el.bending_stiffness_2d(EI, l))
        G[i, i] += np.asarray(el.geometric_stiffness_2d(1.0, l))
    keep = [k for k in range(n) if k not in (0, n - 2)]
    import scipy.linalg as sl

    mu = sl.eigh(G[np.ix_(keep, keep)], K[np.ix_(keep, keep)], eigvals_only=True)  # G v = mu K v
    p_cr = 1.0 / np.max(mu)  # compression P enters as -P: (K - P G) v = 0  <=>  G v = (1/P) K v
    assert abs(p_cr / (np.pi**2 * EI / L**2) - 1) < 1e-4


def test_beam3d_rigid_motions_and_rotation_invariance():
    """Rigid translations/rotations cost no energy; the element is frame independent (K' = R K R^T)."""
    x1, x2 = jnp.array([0.1, -0.2, 0.3]), jnp.array([1.3, 0.4, -0.5])
    ref = jnp.array([0.0, 0.0, 1.0])
    args = (5e3, 7.0, 3.0, 2.0, 400.0, 300.0)
    K = np.asarray(el.beam3d_stiffness(x1, x2, ref, *args))
    Kg = np.asarray(el.beam3d_geometric_stiffness(x1, x2, ref, 9.0))
    assert np.allclose(K, K.T) and np.allclose(Kg, Kg.T)
    # rigid body vectors of the two nodes
    R6 = []
    for k in range(3):
        e = np.eye(3)[k]
        R6.append(np.r_[e, 0, 0, 0, e, 0, 0, 0])
        R6.append(np.r_[np.cross(e, x1), e, np.cross(e, x2), e])
    R6 = np.array(R6).T
    assert np.max(np.abs(K @ R6)) < 1e-9 * np.max(np.abs(K))
    # geometric stiffness: only rigid translations are exact nulls (rotation of a loaded member is not)
    assert np.max(np.abs(Kg @ R6[:, ::2])) < 1e-12 * np.max(np.abs(Kg))
    R = _rot(0.3, -0.7, 1.1)
    K2 = np.asarray(el.beam3d_stiffness(jnp.asarray(R @ x1), jnp.asarray(R @ x2), jnp.asarray(R @ ref), *args))
    T = np.kron(np.eye(4), R)
    np.testing.assert_allclose(K2, T @ K @ T.T, atol=1e-9 * np.max(np.abs(K)))


def test_beam3d_tip_flexibility_closed_forms():
    """Cantilever tip flexibilities: axial L/EA, bending L^3/(3EI) (+ L/kGA with shear), torsion L/GJ."""
    L = 2.0
    EA, EIy, EIz, GJ, GAy, GAz = 10.0, 3.0, 5.0, 7.0, 11.0, 13.0
    K = np.asarray(el.beam3d_stiffness(jnp.zeros(3), jnp.array([L, 0, 0]), jnp.array([0.0, 1.0, 0.0]), EA, EIy,
                                       EIz, GJ, GAy, GAz))
    F = np.linalg.inv(K[6:, 6:])
    assert np.isclose(F[0, 0], L / EA)
    assert np.isclose(F[1, 1], L**3 / (3 * EIz) + L / GAy)  # deflection y resists by bending about z
    assert np.isclose(F[2, 2], L**3 / (3 * EIy) + L / GAz)
    assert np.isclose(F[3, 3], L / GJ)
    assert np.isclose(F[5, 5], L / EIz) and np.isclose(F[4, 4], L / EIy)


def test_consistent_beam_mass_total_and_rigid_kinetic_energy():
    x1, x2 = jnp.zeros(3), jnp.array([0.0, 2.0, 0.0])
    M = np.asarray(el.beam3d_mass(x1, x2, jnp.array([1.0, 0, 0]), 3.0, 0.0, lumped=False))
    for k in range(3):
        r = np.r_[np.eye(3)[k], 0, 0, 0, np.eye(3)[k], 0, 0, 0]
        assert np.isclose(r @ M @ r, 6.0)
    # rotation about x through node 1: translation z = -y... inertia of a rod about its end m L^2 / 3
    e = np.array([1.0, 0, 0])
    r = np.r_[np.cross(e, x1), e, np.cross(e, x2), e]
    assert np.isclose(r @ M @ r, 6.0 * 4.0 / 3.0)


def test_string_lateral_stiffness_and_membrane_ross_pattern():
    K = np.asarray(el.rod_stiffness(jnp.zeros(3), jnp.array([2.0, 0, 0]), 100.0, 6.0))
    assert np.isclose(K[0, 0], 50.0) and np.isclose(K[1, 1], 3.0) and np.isclose(K[2, 5], -3.0)
    l1, l2, T = 2.0, 0.5, 3.0
    corners = jnp.array([[0, 0, 0], [l1, 0, 0], [l1, l2, 0], [0, l2, 0.0]])
    Km = np.asarray(el.membrane_strip_stiffness(corners, T))
    printed = np.array([[2, -2, -1, 1], [-2, 2, 1, -1], [-1, 1, 2, -2], [1, -1, -2, 2]])  # Fig 5-4a
    np.testing.assert_allclose(Km[2::3, 2::3], T * l2 / (6 * l1) * printed)
    assert np.allclose(np.delete(np.delete(Km, np.s_[2::3], 0), np.s_[2::3], 1), 0)
    # energy check against the continuum: w = x1/l1 (linear along the tension) -> U = T l2 / (2 l1)
    w = np.array([0.0, 1.0, 1.0, 0.0])
    assert np.isclose(0.5 * w @ Km[2::3, 2::3] @ w, T * l2 / (2 * l1))


def test_element_matrices_are_differentiable():
    g = jax.grad(lambda EI: el.beam3d_stiffness(jnp.zeros(3), jnp.array([1.0, 0, 0]), jnp.array([0, 0, 1.0]),
                                                1.0, EI, EI, 1.0)[2, 2])(2.0)
    assert np.isclose(g, 12.0)
