"""Constant-strain plane-stress triangle (section 5.1.1.2's "triangular plate elements which resist in-plane
forces only"): closed forms (rigid-body modes, patch test, exact plane-stress energy, pre-stress energy),
the SciPy reference twin, gradients against finite differences, and a cantilevered strip whose in-plane
frequencies converge to beam and rod theory."""

from functools import lru_cache

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from stariss_jax.reference import structures_ref as ref
from stariss_jax.structures import assembly as asm
from stariss_jax.structures import elements as el
from stariss_jax.structures import modal

E, NU, T = 7.0e10, 0.3, 2.0e-3
TRI = np.array([[0.3, -0.2, 0.1], [1.4, 0.1, 0.5], [0.2, 0.9, 0.8]])  # a skew triangle in 3-D


def _plane_axes(P):
    e1 = (P[1] - P[0]) / np.linalg.norm(P[1] - P[0])
    n = np.cross(P[1] - P[0], P[2] - P[0])
    n /= np.linalg.norm(n)
    return e1, np.cross(n, e1), n


def _rigid(P):
    """(9, 6) linearised rigid-body motions of the three nodes (3 translations, 3 rotations about the origin)."""
    R = np.zeros((9, 6))
    for a, p in enumerate(P):
        R[3 * a:3 * a + 3, :3] = np.eye(3)
        R[3 * a:3 * a + 3, 3:] = -np.array([[0, -p[2], p[1]], [p[2], 0, -p[0]], [-p[1], p[0], 0]])
    return R


def test_rigid_body_motions_carry_no_strain_energy():
    K = np.asarray(el.cst_stiffness(jnp.asarray(TRI), E, NU, T))
    R = _rigid(TRI)
    assert np.max(np.abs(R.T @ K @ R)) < 1e-9 * np.max(np.abs(K))
    # and the element has exactly 6 zero-energy modes on 9 DOFs: 3 strains + nothing normal to the plane
    lam = np.linalg.eigvalsh(K)
    assert np.sum(lam > 1e-9 * lam.max()) == 3


@pytest.mark.parametrize("eps", [(1e-3, 0.0, 0.0), (2e-4, -5e-4, 3e-4)])
def test_uniform_strain_gives_the_exact_plane_stress_energy(eps):
    """u = eps11 x1 + g12/2 x2, v = g12/2 x1 + eps22 x2 in the element plane: U = 1/2 A t eps^T D eps."""
    e1, e2, _ = _plane_axes(TRI)
    x, y = (TRI - TRI[0]) @ e1, (TRI - TRI[0]) @ e2
    exx, eyy, gxy = eps
    u = np.concatenate([(exx * xi + 0.5 * gxy * yi) * e1 + (0.5 * gxy * xi + eyy * yi) * e2 for xi, yi in zip(x, y)])
    K = np.asarray(el.cst_stiffness(jnp.asarray(TRI), E, NU, T))
    A = 0.5 * np.linalg.norm(np.cross(TRI[1] - TRI[0], TRI[2] - TRI[0]))
    D = E / (1 - NU**2) * np.array([[1, NU, 0], [NU, 1, 0], [0, 0, (1 - NU) / 2]])
    e = np.array(eps)
    np.testing.assert_allclose(0.5 * u @ K @ u, 0.5 * A * T * e @ D @ e, rtol=1e-12)


def test_patch_of_distorted_triangles_reproduces_a_linear_field_exactly():
    """Patch test: four triangles around a displaced interior node; a linear displacement field imposed on the
    boundary nodes leaves the interior node at its linear-field value (zero residual force) and gives the
    exact energy of the uniform strain."""
    X = np.array([[0, 0, 0], [2, 0, 0], [2, 1.5, 0], [0, 1.5, 0], [1.3, 0.4, 0.0]])
    tris = [(0, 1, 4), (1, 2, 4), (2, 3, 4), (3, 0, 4)]
    K = np.zeros((15, 15))
    for t in tris:
        d = np.array([3 * a + k for a in t for k in range(3)])
        K[np.ix_(d, d)] += np.asarray(el.cst_stiffness(jnp.asarray(X[list(t)]), E, NU, T))
    exx, eyy, gxy = 3e-4, -1e-4, 2e-4
    u = np.concatenate([[exx * p[0] + 0.5 * gxy * p[1], 0.5 * gxy * p[0] + eyy * p[1], 0.0] for p in X])
    f = K @ u
    assert np.max(np.abs(f[12:14])) < 1e-9 * np.max(np.abs(f))  # interior node in equilibrium
    D = E / (1 - NU**2) * np.array([[1, NU, 0], [NU, 1, 0], [0, 0, (1 - NU) / 2]])
    e = np.array([exx, eyy, gxy])
    np.testing.assert_allclose(0.5 * u @ K @ u, 0.5 * 3.0 * T * e @ D @ e, rtol=1e-12)


def test_prestress_energy_of_a_linear_field():
    """Geometric stiffness: U = 1/2 A N_ij w,i w,j for w = a . x (any component), zero for translations."""
    N = np.array([120.0, 40.0, -15.0])  # N11, N22, N12 [N/m]
    Kg = np.asarray(el.cst_geometric_stiffness(jnp.asarray(TRI), jnp.asarray(N)))
    e1, e2, n = _plane_axes(TRI)
    a = np.array([0.3, -0.7])
    w = np.concatenate([(a[0] * (p - TRI[0]) @ e1 + a[1] * (p - TRI[0]) @ e2) * n for p in TRI])
    A = 0.5 * np.linalg.norm(np.cross(TRI[1] - TRI[0], TRI[2] - TRI[0]))
    S = np.array([[N[0], N[2]], [N[2], N[1]]])
    np.testing.assert_allclose(0.5 * w @ Kg @ w, 0.5 * A * a @ S @ a, rtol=1e-12)
    R = _rigid(TRI)[:, :3]
    assert np.max(np.abs(Kg @ R)) < 1e-12 * np.max(np.abs(Kg))


@pytest.mark.parametrize("lumped", [True, False])
def test_element_equals_the_scipy_reference(lumped):
    N = np.array([50.0, -20.0, 10.0])
    K = np.asarray(el.cst_stiffness(jnp.asarray(TRI), E, NU, T) + el.cst_geometric_stiffness(jnp.asarray(TRI), N))
    M = np.asarray(el.cst_mass(jnp.asarray(TRI), 1.7, lumped))
    Kr, Mr = ref.cst_matrices_ref(TRI, E, NU, T, 1.7, N, lumped)
    np.testing.assert_allclose(K, Kr, rtol=1e-12, atol=1e-12 * np.abs(Kr).max())
    np.testing.assert_allclose(M, Mr, rtol=1e-13, atol=1e-15)
    A = 0.5 * np.linalg.norm(np.cross(TRI[1] - TRI[0], TRI[2] - TRI[0]))
    np.testing.assert_allclose(M[0::3, 0::3].sum(), 1.7 * A, rtol=1e-13)  # total mass on each axis


def test_gradients_against_finite_differences():
    """d/dx of the strain energy of a fixed displacement w.r.t. a node coordinate and E (closed form U/E)."""
    u = np.linspace(-1e-3, 2e-3, 9)

    def energy(P, E_):
        return 0.5 * u @ el.cst_stiffness(P, E_, NU, T) @ u

    P = jnp.asarray(TRI)
    gP, gE = jax.grad(energy, argnums=(0, 1))(P, E)
    np.testing.assert_allclose(gE, energy(P, E) / E, rtol=1e-12)
    h = 1e-6
    for (a, k) in ((2, 1), (1, 0), (0, 2)):
        dP = np.zeros((3, 3))
        dP[a, k] = h
        fd = (energy(P + dP, E) - energy(P - dP, E)) / (2 * h)
        np.testing.assert_allclose(gP[a, k], fd, rtol=1e-6)


# ------------------------------------------------------------------------- cantilevered strip, in plane
L_STRIP, H_STRIP, RHO = 2.0, 0.2, 2700.0


@lru_cache(maxsize=None)
def _strip_frequencies(nx: int, ny: int):
    """In-plane modes [Hz] of a strip L x h (x along the strip) of 2 nx ny CSTs, clamped at x = 0, consistent mass."""
    xs, ys = np.linspace(0, L_STRIP, nx + 1), np.linspace(0, H_STRIP, ny + 1)
    X = np.array([[x, y, 0.0] for x in xs for y in ys])
    nid = lambda i, j: i * (ny + 1) + j  # noqa: E731
    tris = []
    for i in range(nx):
        for j in range(ny):
            a, b, c, d = nid(i, j), nid(i + 1, j), nid(i + 1, j + 1), nid(i, j + 1)
            tris += [(a, b, c), (a, c, d)] if (i + j) % 2 == 0 else [(a, b, d), (b, c, d)]
    tri = asm.Triangles(tris, E=E, nu=NU, thickness=T, mass_per_area=RHO * T)
    s = asm.make_structure(X, triangles=tri, fixed=[(nid(0, j), "all") for j in range(ny + 1)],
                           active={k: "x y" for k in range(len(X))}, lumped=False)
    return np.asarray(modal.modal_analysis(s, n_modes=6).omega) / (2 * np.pi)


def test_cantilevered_strip_converges_to_beam_and_rod_theory():
    """First in-plane bending mode -> Euler-Bernoulli ``1.8751^2/(2 pi L^2) sqrt(EI/(rho A))`` (L/h = 10: the
    Timoshenko shear/rotary correction is -0.4 % here) and the first axial mode -> the rod's ``sqrt(E/rho)/(4 L)``.
    The CST is stiff in bending (constant strain through the depth): the bending error (85 %, 26 %, 6.6 % on
    10x1, 20x2, 40x4 cells) must fall at the element's second-order rate (error ratio 3-4.5 per halving of h)
    and its Richardson extrapolation must meet beam theory within 1 %; the axial mode within 0.5 %."""
    EI, m = E * T * H_STRIP**3 / 12, RHO * T * H_STRIP
    f_b = 1.875104**2 / (2 * np.pi * L_STRIP**2) * np.sqrt(EI / m)
    f_a = np.sqrt(E / RHO) / (4 * L_STRIP)
    errs = []
    for nx, ny in ((10, 1), (20, 2), (40, 4)):
        f = _strip_frequencies(nx, ny)
        errs.append(f[0] / f_b - 1)
    assert all(e > 0 for e in errs) and errs[0] > errs[1] > errs[2], errs
    assert 3.0 < errs[1] / errs[2] < 4.5 and 3.0 < errs[0] / errs[1] < 4.5, errs
    assert abs(errs[2] - (errs[1] - errs[2]) / 3) < 0.01, errs
    f = _strip_frequencies(40, 4)
    fa = f[np.argmin(np.abs(f / f_a - 1))]
    assert abs(fa / f_a - 1) < 5e-3, (fa, f_a)
