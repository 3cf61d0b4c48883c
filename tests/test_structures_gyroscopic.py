"""Complex (gyroscopic) modes: residual of the equation of motion, the report's D/E orthogonality (section
4.3.1 Eqs 3-7, D sign per ERRATA), agreement with the SciPy reference pencil, and dw/dOmega against FD."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.reference import structures_ref as ref
from stariss_jax.paths import data_dir
from stariss_jax.structures import assembly as asm
from stariss_jax.structures import gyroscopic as gy
from stariss_jax.structures import io as sio
from tests.helpers import central_difference

AXIS = np.array([0.3, -0.4, 0.87])


@eqx.filter_jit
def _matrices(s, om):
    spin = om * jnp.asarray(AXIS) / jnp.linalg.norm(jnp.asarray(AXIS))
    K, M = asm.assemble(s)
    G, Kc = gy.structure_spin_matrices(s, spin)
    red = asm.reduction(s, K + Kc)
    r = lambda A: asm.reduce_matrix(red, A)  # noqa: E731
    return r(M), r(G), r(K + Kc)


def test_complex_modes_residual_orthogonality_and_reference():
    spec = sio.load_spec(data_dir() / "structures" / "examples" / "prestressed-frame.toml")
    s = sio.structure_from_spec(spec)
    om = 3.0  # rad/s, well below divergence (lowest frequency ~10 rad/s)
    M, G, K = (np.asarray(a) for a in _matrices(s, om))
    g = eqx.filter_jit(gy.gyroscopic_modes)(jnp.asarray(M), jnp.asarray(G), jnp.asarray(K))
    w, q = np.asarray(g.omega), np.asarray(g.shapes)
    # (-w^2 M + i w G + K) q = 0, relative to |K q|
    for k in range(len(w)):
        res = (-w[k] ** 2 * M + 1j * w[k] * G + K) @ q[:, k]
        assert np.linalg.norm(res) < 1e-9 * np.linalg.norm(K @ q[:, k])
    # report 4.3.1: with U = [u', u], Phi^H D Phi and Phi^H E Phi are diagonal (D = [[0,-m],[m,G]])
    n = len(M)
    Z = np.zeros((n, n))
    D = np.block([[Z, -M], [M, G]])
    E = np.block([[M, Z], [Z, K]])
    U = np.vstack([1j * w * q, q])
    for A in (D, E):
        P = U.conj().T @ A @ U
        off = np.abs(P - np.diag(np.diag(P))).max()
        assert off < 1e-9 * np.abs(np.diag(P)).max()
    # normalisation w^2 q^H M q + q^H K q = 1
    nrm = np.einsum("in,ij,jn->n", q.conj(), M, q) * w**2 + np.einsum("in,ij,jn->n", q.conj(), K, q)
    np.testing.assert_allclose(nrm.real, 1.0, rtol=1e-10)
    # the SciPy reference: its own assembly, spin matrices and eig of the pencil
    Kf, Mf = ref.assemble_ref(spec)
    m_n, J_n = (np.asarray(a) for a in asm.node_lumped_masses(s))
    Gf, Kcf = ref.spin_matrices_ref(m_n, J_n, om * AXIS / np.linalg.norm(AXIS))
    Kr, Mr, T, dofs, Gr, Kcr = ref.reduce_ref(spec, Kf + Kcf, Mf, extra=(Gf, Kcf))
    w_ref = ref.gyroscopic_modes_ref(Mr, Gr, Kr)
    np.testing.assert_allclose(w, w_ref, rtol=1e-8)


def test_spin_rate_gradient_rotating_beam_fd():
    """d(w_flap)/d(lambda) of the rotating cantilever (pre-stress on) against FD, 1e-6."""
    from stariss_jax.structures import examples as ex

    beam = ex.uniform_beam(8, 1.0, 1.0, 1.0, lumped=False, EA=1e6)
    f = jax.jit(lambda lam: jnp.sort(gy.spinning_modal_analysis(beam, lam, prestress=True, n_modes=4).omega)[1])
    g = float(jax.grad(f)(2.0))
    fd = central_difference(f, 2.0, 1e-4)
    assert abs(g / fd - 1) < 1e-6
