"""Modal analysis against continuous-beam closed forms, free-free rigid-body mass properties, orthogonality and
participation (Table 6-2 of NASA CR-112145 is the verification case `table-6-2`)."""

import equinox as eqx
import numpy as np

from stariss_jax.structures import assembly as asm
from stariss_jax.structures import examples as ex
from stariss_jax.structures import modal

BETA_CANT = np.array([1.875104069, 4.694091133, 7.854757438, 10.99554073])  # cos b cosh b = -1
BETA_FREE = np.array([4.730040745, 7.853204624, 10.99560784])  # cos b cosh b = 1

modal_jit = eqx.filter_jit(modal.modal_analysis)
part_jit = eqx.filter_jit(modal.participation)


@eqx.filter_jit
def _reduced(s):
    K, M = asm.assemble(s)
    red = asm.reduction(s, K)
    return asm.reduce_matrix(red, K), asm.reduce_matrix(red, M)


# Table 6-2 itself (frequencies 2e-6, 4-point shapes 1.5e-4, TOML model vs SciPy, fine mesh vs continuous) is
# checked row by row by the verification case `table-6-2` (tests/test_structures_verify.py).


def test_cantilever_converges_to_continuous_beam():
    """Meshes converge to w_n = (b_n L)^2 sqrt(EI / (m L^4)) at the element's order, measured on mode 3 from
    6 to 12 elements: consistent mass h^4, lumped mass h^2 (tolerance 0.3 on the fitted order); 12
    consistent elements are within 2e-4 on the first three modes (1.2e-4 at mode 3). (The table-6-2 verification case
    converges 32 elements to 2.5e-6.)"""
    EI, m, L = 1e7 * ex.LBF * ex.IN**2, 0.01 * ex.LBF / ex.IN**2, 40 * ex.IN
    exact = BETA_CANT**2 * np.sqrt(EI / (m * L**4))
    for lumped, order in ((False, 4.0), (True, 2.0)):
        errs = []
        for ne in (6, 12):
            s = ex.uniform_beam(ne, L, EI, m, lumped=lumped, EA=1e6 * EI / L**2)
            w = np.asarray(modal_jit(s, n_modes=6).omega)[::2]  # the two bending planes give equal pairs
            errs.append(np.abs(w / exact[:3] - 1))
        errs = np.array(errs)
        rate = np.log2(errs[0, 2] / errs[1, 2])
        assert abs(rate - order) < 0.3, (lumped, rate)
        if not lumped:
            assert np.max(errs[-1]) < 2e-4


def test_free_free_rigid_modes_carry_total_mass_and_inertia():
    """Free-free beam: six zero eigenvalues whose effective masses sum (over the zero cluster) to the total
    mass and to the inertia about the CM; elastic modes at (b L)^2 sqrt(EI/(m L^4)), b L = 4.7300, 7.8532."""
    EI, m, L = 2.0, 0.5, 3.0
    s = ex.uniform_beam(24, L, EI, m, bc="free", lumped=False, axis=(1.0, 1.0, 0.0), ref=(0.0, 0.0, 1.0),
                        polar_inertia_per_length=0.01, origin=(0.3, -0.2, 0.1))
    res = modal_jit(s)
    w2 = np.asarray(res.omega2)
    scale = np.max(np.abs(w2))
    assert np.all(np.abs(w2[:6]) < 1e-9 * scale) and w2[6] > 1e6 * np.max(np.abs(w2[:6]))
    cm = np.asarray(s.nodes).mean(0)
    p = part_jit(s, res, point=cm)
    rigid = np.asarray(p["effective_mass"])[:6].sum(0)
    total_mass = m * L
    e = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    I_perp = m * L**3 / 12  # about an axis through the CM normal to the beam
    I_axis = 0.01 * L  # polar inertia about the beam axis (x-y components of it)
    I_ref = np.array([I_perp * (1 - e[0] ** 2) + I_axis * e[0] ** 2, I_perp * (1 - e[1] ** 2) + I_axis * e[1] ** 2,
                      I_perp])
    np.testing.assert_allclose(rigid[:3], total_mass, rtol=1e-10)
    np.testing.assert_allclose(np.asarray(p["total"])[:3], total_mass, rtol=1e-12)
    np.testing.assert_allclose(rigid[3:], I_ref, rtol=1e-9)
    elastic = np.unique(np.round(np.asarray(res.omega[6:]), 5))
    exact = BETA_FREE**2 * np.sqrt(EI / (m * L**4))
    np.testing.assert_allclose(elastic[:2], exact[:2], rtol=1e-5)


def test_orthogonality_and_effective_mass_completeness():
    """phi^T M phi = I, phi^T K phi = diag(w^2); a lumped cantilever's effective masses sum to the mass of its
    moving nodes (1e-10)."""
    s = ex.uniform_beam(10, 2.0, 3.0, 1.5, lumped=False)
    res = modal_jit(s)
    Kr, Mr = _reduced(s)
    P = np.asarray(res.shapes)
    np.testing.assert_allclose(P.T @ np.asarray(Mr) @ P, np.eye(P.shape[1]), atol=1e-10)
    D = P.T @ np.asarray(Kr) @ P
    np.testing.assert_allclose(D, np.diag(np.asarray(res.omega2)), atol=1e-8 * np.max(np.abs(D)))
    # lumped model: the clamped node's lumped mass never moves; all other mass is carried by the modes
    s = ex.uniform_beam(10, 2.0, 3.0, 1.5, lumped=True)
    res = modal_jit(s)
    p = part_jit(s, res)
    tot = np.asarray(p["total"])
    root = 1.5 * 0.2 / 2  # half an element at the root
    np.testing.assert_allclose(tot[:3], 3.0, rtol=1e-12)
    np.testing.assert_allclose(np.asarray(p["effective_mass"]).sum(0)[:3], tot[:3] - root, rtol=1e-10)


def test_selection_by_participation_and_cluster_sums():
    """Cantilever: the first bending pair carries 0.6131 of the beam mass as effective mass for base shear
    (continuous value 0.61307; 1e-3 at 20 elements). The two planes' identical modes form one
    cluster: the basis inside it is arbitrary (here the y/z split is 0.47/0.15), only the cluster sum is
    meaningful, which is what cluster_sums returns. Selection picks the bending modes."""
    s = ex.uniform_beam(20, 1.0, 1.0, 1.0, lumped=False)
    res = modal_jit(s, n_modes=12)
    p = part_jit(s, res)
    pct = np.asarray(p["percent"])
    lab = modal.cluster_labels(res.omega2)
    sums = np.asarray(modal.cluster_sums(p["effective_mass"], lab))
    assert abs(sums[0, 1] / 0.61307 - 1) < 1e-3 and abs(sums[0, 2] / 0.61307 - 1) < 1e-3
    sel = modal.select_modes(pct, threshold=10.0, columns=[1, 2])  # pairs: 61%, 19%, 6.5% of the mass
    assert set(sel) == {0, 1, 2, 3}
