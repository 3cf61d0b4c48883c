"""Gradients of modal quantities with respect to member properties and spin rate, against finite
differences and closed forms, including repeated eigenvalues (clusters)."""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.structures import assembly as asm
from stariss_jax.structures import examples as ex
from stariss_jax.structures import gyroscopic as gy
from stariss_jax.structures import modal
from tests.helpers import central_difference


def _set(s, where, value):
    return eqx.tree_at(where, s, value)


def test_frequency_gradient_wrt_EI_and_mass_closed_form_and_fd():
    """w ~ sqrt(EI / m): dw1/dEI = w1/(2 EI) and dw1/dm = -w1/(2 m) (uniform scaling), and FD agree to 1e-7."""
    s = ex.table_6_2_cantilever()  # planar x-z bending; ref = z so local y = global z: EIz resists it
    EI0 = float(s.beams.EIz[0])
    m0 = np.asarray(s.masses.mass)

    @jax.jit
    def w1(EI, scale):
        s2 = _set(_set(s, lambda t: t.beams.EIz, jnp.full(4, EI)), lambda t: t.masses.mass, m0 * scale)
        return modal.modal_analysis(s2).omega[0]

    g_EI, g_m = jax.grad(w1, argnums=(0, 1))(EI0, 1.0)
    w = float(w1(EI0, 1.0))
    assert abs(g_EI / (w / (2 * EI0)) - 1) < 1e-9
    assert abs(g_m / (-w / 2) - 1) < 1e-9
    fd = central_difference(lambda e: w1(e, 1.0), EI0, 1e-4 * EI0)
    assert abs(g_EI / fd - 1) < 1e-7


def test_per_element_gradient_matches_fd():
    """Sensitivity of w2 to each element's EI (a design study stiffening one boom segment) vs FD, 1e-6."""
    s = ex.table_6_2_cantilever()
    EI = np.asarray(s.beams.EIz)

    @jax.jit
    def w2(e):
        return modal.modal_analysis(_set(s, lambda t: t.beams.EIz, e)).omega[1]

    g = np.asarray(jax.grad(w2)(jnp.asarray(EI)))
    for k in range(4):
        def f(x, k=k):
            return w2(jnp.asarray(EI).at[k].set(x))
        fd = central_difference(f, EI[k], 1e-4 * EI[k])
        assert abs(g[k] / fd - 1) < 1e-6
    # root segments dominate bending strain energy of mode 2 less than for mode 1, but all are positive
    assert np.all(g > 0)


def test_cluster_sum_gradient_is_exact_where_plain_eigh_fails():
    """The 3-D cantilever has identical bending frequencies in the two planes (a cluster). The sum of the
    cluster's eigenvalues is smooth; its gradient w.r.t. EIy (which splits the cluster) must equal the FD
    of the sum. Individual members are not differentiable: the plain ``jnp.linalg.eigh`` gives non-finite
    or wrong values there, eigh_safe gives the finite Hellmann-Feynman value of an arbitrary basis."""
    s = ex.table_6_2_cantilever(planar=False)
    EI = float(s.beams.EIy[0])

    def lam(e):
        return modal.modal_analysis(_set(s, lambda t: t.beams.EIy, jnp.full(4, e))).omega2

    res = lam(EI)
    assert abs(res[1] / res[0] - 1) < 1e-10  # a genuine cluster
    cl = jax.jit(lambda e: jnp.sum(lam(e)[:2]))
    g = float(jax.grad(cl)(EI))
    fd = central_difference(cl, EI, 1e-5 * EI)
    assert np.isfinite(g) and abs(g / fd - 1) < 1e-6
    # exact: only the x-z plane mode depends on EIy, and w^2 is proportional to EI
    assert abs(g / (float(res[0]) / EI) - 1) < 1e-8


def test_response_gradients_through_cluster():
    """Tip response ``R = sum_k phi_k^2 / (w_k^2 - s)`` of the 3-D cantilever whose modes come in pairs.

    - A change that keeps the symmetry behind the cluster (EIy = EIz = e) leaves the cluster degenerate;
      the modal-sum gradient is exact (matches FD and the direct solve, 1e-6).
    - A symmetry-breaking change (EIy alone) splits the cluster: the modal sum of *individual* modes is then
      not covered by the cluster rule (documented in modal.py); the direct response
      (``modal.direct_response``) is exact, and the cluster projector's tip entry is exact.
    """
    s = ex.table_6_2_cantilever(planar=False)
    EI = float(s.beams.EIy[0])
    tip_y = 4 * 6 + 1  # global y = local -z: bending about local y (EIy)
    shift = 20.0**2

    def modal_R(s2):
        r = modal.modal_analysis(s2)
        phi = r.full_shapes[tip_y]
        return jnp.sum(phi**2 / (r.omega2 - shift))

    both = jax.jit(lambda e: modal_R(_set(_set(s, lambda t: t.beams.EIy, jnp.full(4, e)),
                                            lambda t: t.beams.EIz, jnp.full(4, e))))
    g = float(jax.grad(both)(EI))
    fd = central_difference(both, EI, 1e-5 * EI)
    assert abs(g / fd - 1) < 1e-6

    f = jnp.zeros(s.n_full).at[tip_y].set(1.0)
    direct = jax.jit(lambda e: modal.direct_response(_set(s, lambda t: t.beams.EIy, jnp.full(4, e)),
                                                     jnp.sqrt(shift), f)[tip_y])
    assert abs(float(direct(EI)) / float(both(EI)) - 1) < 1e-9  # (K - w^2 M)^-1 = sum phi phi^T/(w_k^2 - w^2)
    gd = float(jax.grad(direct)(EI))
    fdd = central_difference(direct, EI, 1e-5 * EI)
    assert abs(gd / fdd - 1) < 1e-6

    def proj(e):  # root element only: a uniform EI change would leave the shapes unchanged
        r = modal.modal_analysis(_set(s, lambda t: t.beams.EIy, jnp.full(4, EI).at[0].set(e)))
        return r.full_shapes[tip_y, 0] ** 2 + r.full_shapes[tip_y, 1] ** 2  # first cluster's projector

    pj = jax.jit(proj)
    gp = float(jax.grad(pj)(EI))
    fdp = central_difference(pj, EI, 1e-5 * EI)
    assert abs(gp / fdp - 1) < 1e-5
    # static flexibility of the 4-element Euler-Bernoulli model equals L^3/(3EI) exactly
    r = modal.modal_analysis(s)
    flex = float(jnp.sum(r.full_shapes[tip_y] ** 2 / r.omega2))
    L = 40 * ex.IN
    assert abs(flex / (L**3 / (3 * EI)) - 1) < 1e-9


def test_identical_strings_cluster_tension_gradient():
    """Five identical pre-tensioned strings (the rollup array's repeated string modes, Tables 5-2/A-3):
    a 5-fold cluster per string mode. d(sum of the lowest cluster)/d(tension of string 0) equals FD, and the
    cluster sum's closed form (fixed-fixed string of 4 lumped masses, sum of 5 first eigenvalues) holds."""
    n_str, n_seg = 5, 5
    L, T, mu = 2.0, 30.0, 0.2
    nodes, conn = [], []
    for k in range(n_str):
        base = len(nodes)
        for j in range(n_seg + 1):
            nodes.append([j * L / n_seg, 0.5 * k, 0.0])
        conn += [(base + j, base + j + 1) for j in range(n_seg)]
    ends = [k * (n_seg + 1) for k in range(n_str)] + [k * (n_seg + 1) + n_seg for k in range(n_str)]
    rods = asm.Rods(conn, EA=0.0, tension=T, mass_per_length=mu)
    active = {i: "z" for i in range(len(nodes))}
    s = asm.make_structure(np.array(nodes), rods=rods, fixed=[(e, "all") for e in ends], active=active)

    def lam(t):
        return modal.modal_analysis(_set(s, lambda q: q.rods.tension, t)).omega2

    t0 = jnp.full(len(conn), T)
    w2 = np.asarray(lam(t0))
    assert np.ptp(w2[:5]) < 1e-9 * w2[0] and w2[5] > 1.5 * w2[0]
    # lumped string: w_k^2 = 4 T / (m h) sin^2(k pi / (2 N)), h = L/N, m = mu h
    h = L / n_seg
    exact1 = 4 * T / (mu * h * h) * np.sin(np.pi / (2 * n_seg)) ** 2
    assert abs(w2[0] / exact1 - 1) < 1e-12
    mask = np.zeros(len(conn))
    mask[:n_seg] = 1.0  # string 0's segments

    @jax.jit
    def cl(dt):
        return jnp.sum(lam(t0 + dt * jnp.asarray(mask))[:5])

    g = float(jax.grad(cl)(0.0))
    fd = central_difference(cl, 0.0, 1e-4 * T)
    assert np.isfinite(g) and abs(g / fd - 1) < 1e-6
    assert abs(g / (exact1 / T) - 1) < 1e-9  # only string 0's member of the cluster depends on it


def test_spin_rate_gradient_matches_closed_form():
    """Spinning anisotropic oscillator: w(Omega) from (a - w^2)(b - w^2) = 4 Omega^2 w^2 (a = wx^2 - O^2,
    b = wy^2 - O^2); dw/dOmega from the Hermitian complex-mode solver against the closed form's FD."""
    m = 2.0
    k = np.array([50.0, 80.0, 30.0, 5.0, 5.0, 5.0])
    s = asm.make_structure(np.zeros((1, 3)), masses=asm.PointMasses([0], m, 1.0),
                           springs=asm.Springs([(0, -1)], k))
    active_w = jax.jit(lambda om: gy.spinning_modal_analysis(
        _set(s, lambda q: q.masses.inertia, jnp.zeros((1, 3, 3)) + 1.0 * jnp.eye(3)[None]), om).omega)

    def exact(om):
        a, b = k[0] / m - om**2, k[1] / m - om**2
        B = a + b + 4 * om**2
        return np.sqrt([(B - np.sqrt(B * B - 4 * a * b)) / 2, (B + np.sqrt(B * B - 4 * a * b)) / 2])

    om = 1.3
    w = np.asarray(active_w(om))
    tr = np.sort(np.r_[exact(om), np.sqrt(k[2] / m)])
    # translational frequencies are among the six (three rotational ones come from the springs k[3:])
    for wt in tr:
        assert np.min(np.abs(w - wt)) < 1e-10 * wt
    idx = int(np.argmin(np.abs(w - exact(om)[0])))
    g = float(jax.grad(lambda o: active_w(o)[idx])(om))
    fd = (exact(om + 1e-6)[0] - exact(om - 1e-6)[0]) / 2e-6
    assert abs(g / fd - 1) < 1e-6
