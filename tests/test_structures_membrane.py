"""The tensioned membrane strip of Fig 5-4a (Ross) with the factor l2: closed-form strip frequencies,
the consistent bilinear mass, the SciPy reference, and the gradient with respect to the tension.

A rectangular strip of length L (along the tension T per unit width) and width b, clamped along both short
edges and meshed with N elements along its length and one across, has two families of modes: bending (edges
in phase, w uniform across the width) and torsion (edges in antiphase, w linear across the width). The
continuum frequencies of both are those of a string, ``f_k = k/(2L) sqrt(T/mu)``.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from stariss_jax.reference import structures_ref as ref
from stariss_jax.structures import assembly as asm
from stariss_jax.structures import elements as el
from stariss_jax.structures import io, modal
from tests.helpers import central_difference

L, B, T, MU = 4.0, 0.5, 30.0, 0.2  # m, m, N/m, kg/m^2


def _strip(n, lumped, tension=T, mu=MU, z_only=True):
    """Strip along x in the x-y plane; nodes 0..n along y = 0 and n+1..2n+1 along y = B."""
    xs = np.linspace(0.0, L, n + 1)
    nodes = np.r_[np.c_[xs, 0 * xs, 0 * xs], np.c_[xs, 0 * xs + B, 0 * xs]]
    conn = [(i, i + 1, n + 2 + i, n + 1 + i) for i in range(n)]  # counter-clockwise, 1 -> 2 along x
    ends = [0, n, n + 1, 2 * n + 1]
    active = {k: "z" for k in range(2 * n + 2)} if z_only else None
    return asm.make_structure(nodes, membranes=asm.Membranes(conn, tension, mu), fixed=[(e, "all") for e in ends],
                              active=active, lumped=lumped)


def test_consistent_membrane_mass_is_the_bilinear_integral():
    """Element consistent mass = int N_a N_b dA (exact 2x2 Gauss in the NumPy reference), total mu A; 1e-14."""
    corners = jnp.array([[0.0, 0, 0], [2.0, 0, 0], [2.0, 0.5, 0], [0.0, 0.5, 0]])
    Mc = np.asarray(el.membrane_strip_mass(corners, 3.0, lumped=False))
    Ml = np.asarray(el.membrane_strip_mass(corners, 3.0, lumped=True))
    for Mx in (Mc, Ml):
        assert np.isclose(Mx[0::3, 0::3].sum(), 3.0 * 1.0, rtol=1e-14)  # total mass in one direction
    spec = {"nodes": np.asarray(corners), "lumped": False, "membranes": {"conn": [(0, 1, 2, 3)],
            "tension_per_width": np.array([1.0]), "mass_per_area": np.array([3.0])}}
    _, Mref = ref.assemble_ref(spec)
    tr = np.r_[[6 * k + d for k in range(4) for d in range(3)]]
    np.testing.assert_allclose(Mc, Mref[np.ix_(tr, tr)], rtol=1e-14, atol=1e-15)


@pytest.mark.parametrize("lumped", [True, False])
def test_strip_frequencies_equal_the_discrete_string_closed_form(lumped):
    """N = 8 elements. Lumped corner mass: a beaded string, w_k = (2/a) sqrt(T/mu) sin(k pi/2N) for bending and
    the same / sqrt(3) for torsion (edge masses, cross-width stiffness 1/3: what Tables 5-2/5-3 show).
    Consistent mass: both families equal the linear-element string, w_k^2 = 6T/(mu a^2) (1-cos t)/(2+cos t),
    t = k pi/N. Exact discrete closed forms: rtol 1e-10 (round-off of an 14-DOF eigenproblem)."""
    n = 8
    a = L / n
    w = np.sort(np.asarray(modal.modal_analysis(_strip(n, lumped)).omega))
    k = np.arange(1, n)
    if lumped:
        bend = 2 / a * np.sqrt(T / MU) * np.sin(k * np.pi / (2 * n))
        expect = np.sort(np.r_[bend, bend / np.sqrt(3)])
    else:
        t = k * np.pi / n
        s = np.sqrt(6 * T / (MU * a * a) * (1 - np.cos(t)) / (2 + np.cos(t)))
        expect = np.sort(np.r_[s, s])
    np.testing.assert_allclose(w, expect, rtol=1e-10)


def test_fine_strip_converges_to_the_continuum_membrane():
    """N = 40 consistent elements: the 3 lowest bending and torsion frequencies against k/(2L) sqrt(T/mu).
    Linear elements with consistent mass overestimate by (k pi/N)^2/24 (leading term): 2.6e-4 for k = 1 ..
    2.3e-3 for k = 3. Asserted: 0 < error < 1.05 x that estimate for every mode."""
    n = 40
    f = np.sort(np.asarray(modal.modal_analysis(_strip(n, False)).omega))[:6] / (2 * np.pi)
    exact = np.repeat(np.arange(1, 4) / (2 * L) * np.sqrt(T / MU), 2)
    bound = (np.repeat(np.arange(1, 4), 2) * np.pi / n) ** 2 / 24
    err = f / exact - 1
    assert np.all(err > 0) and np.all(err < 1.05 * bound)  # consistent mass: upper bounds (Rayleigh-Ritz)


def test_tension_gradient_of_cluster_sum_closed_form_and_fd():
    """w^2 is proportional to T: d(sum w^2)/dT = sum w^2 / T exactly. The bending/torsion pairs of the
    consistent strip are exact double eigenvalues, so the sum over all modes (a sum over whole clusters) is the
    well-defined quantity. Closed form 1e-10, central difference 1e-7."""
    s = _strip(6, False)

    def total(tension):
        s2 = eqx.tree_at(lambda t: t.membranes.tension_per_width, s, jnp.full(6, tension))
        return jnp.sum(modal.modal_analysis(s2).omega2)

    g = jax.grad(total)(T)
    assert np.isfinite(g)
    assert abs(g / (total(T) / T) - 1) < 1e-10
    assert abs(g / central_difference(total, T, 1e-3 * T) - 1) < 1e-7


def test_inclined_membrane_matches_the_scipy_reference():
    """A strip rotated out of the coordinate planes (all 3 translations free, so the in-plane motions are
    zero-frequency mechanisms of this out-of-plane element), consistent mass: JAX modes vs scipy.linalg.eigh of
    the independently assembled reference, 1e-10 on the 2(N-1) elastic modes."""
    n = 4
    s = _strip(n, False, z_only=False)
    R = np.array([[np.cos(0.3), 0, np.sin(0.3)], [0, 1, 0], [-np.sin(0.3), 0, np.cos(0.3)]]) @ \
        np.array([[1, 0, 0], [0, np.cos(0.7), -np.sin(0.7)], [0, np.sin(0.7), np.cos(0.7)]])
    nodes = np.asarray(s.nodes) @ R.T
    conn = [(i, i + 1, n + 2 + i, n + 1 + i) for i in range(n)]
    d = {"model": {"mass": "consistent"}, "nodes": {"xyz": {"value": nodes.tolist(), "unit": "m"}},
         "membranes": [{"nodes": [list(c) for c in conn], "tension_per_width": f"{T} N/m",
                        "mass_per_area": f"{MU} kg/m^2"}],
         "boundary": {"fixed": [{"node": e, "dofs": "all"} for e in (0, n, n + 1, 2 * n + 1)]}}
    spec = io.spec_from_dict(d)
    w = np.sort(np.asarray(modal.modal_analysis(io.structure_from_spec(spec)).omega))
    w_ref = np.sort(ref.modes_ref(spec)[0])
    assert len(w) == len(w_ref) == 6 * (n - 1)
    np.testing.assert_allclose(w[-2 * (n - 1):], w_ref[-2 * (n - 1):], rtol=1e-10)
    assert np.all(np.abs(w[:4 * (n - 1)]) < 1e-6 * w[-1]) and np.all(w_ref[:4 * (n - 1)] < 1e-6 * w[-1])
