"""The complex-mode Phase III form (``multibody/complex_station.py``) against its NumPy twin
(``reference/phase3_complex.py``), exact solutions and finite differences.

Cheap: synthetic modal data (random node masses, inertias and shapes; no FE solve), a handful of compiled shapes.
The FE-based checks (convergence to the assembled spinning FE, Tables 5-17/5-22) are the verify cases
``phase3-complex-convergence`` and ``spin-frequencies`` (run at reduced size by ``tests/test_verify_all.py``).
The twin and those references use the report's centrifugal convention (``centrifugal="report"``, passed explicitly);
the default ``"exact"`` is pinned by Euler's equations (tests/test_phase3_prestress.py) and the hybrid model
(``phase3-hybrid-complex``).
"""

import ast
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg as sla

from stariss_jax.multibody import complex_station as cs
from stariss_jax.reference import phase3_complex as ref

AXIS = np.array([0.0, 0.3, 1.0])
O0 = 0.8  # nominal spin [rad/s]
NM = (4, 2)  # retained complex modes (station, appendage): the random spectra have no clusters
#: the twin is the report's point-mass form (no node-inertia centrifugal terms, no pre-load through the second-order
#: kinematics): every comparison with it passes this convention explicitly (the default is "exact",
#: tests/test_phase3_prestress.py)
REPORT = "report"


def _data(seed=0, n=5, NS=6, pa=4, NF=3, cluster=False):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n, 3))
    m = rng.uniform(1, 2, n)
    J = np.array([np.diag(rng.uniform(0.1, 0.3, 3)) for _ in range(n)])
    S = rng.normal(size=(n, 6, NS))
    w = np.sort(rng.uniform(3, 10, NS))
    rho = rng.normal(size=(pa, 3))
    ma = rng.uniform(0.5, 1, pa)
    Sa = rng.normal(size=(pa, 3, NF))
    wa = np.sort(rng.uniform(2, 6, NF))
    if cluster:  # two identical, decoupled copies on coincident points: every appendage frequency doubly repeated
        rho, ma = np.vstack([rho, rho]), np.r_[ma, ma]
        Z = np.zeros_like(Sa)
        Sa = np.concatenate([np.concatenate([Sa, Z], 2), np.concatenate([Z, Sa], 2)], 0)
        wa = np.r_[wa, wa]
    C = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    return dict(x=x, m=m, J=J, S=S, w=w, rho=rho, ma=ma, Sa=Sa, wa=wa, C=C, node=2)


def _jax_params(d, nominal=O0, zs=0.02, za=0.01):
    st = cs.station_modal(d["x"], d["m"], d["J"], d["S"], d["w"], zs)
    ap = cs.appendage_modal(d["rho"], d["ma"], d["Sa"], d["wa"], d["node"], d["C"], za)
    return cs.ComplexStationParams(st, (ap,), jnp.asarray(AXIS), jnp.asarray(nominal))


def _twin(d, zs=0.02, za=0.01):
    return (ref.Station(d["x"], d["m"], d["J"], d["S"], d["w"], zs),
            [ref.Appendage(d["rho"], d["ma"], d["Sa"], d["wa"], d["node"], d["C"], za)])


D0 = _data()
P0 = _jax_params(D0)
T0 = _twin(D0)
# one compiled program per static signature, shared by the tests (eager JAX compiles every primitive separately)
_model = eqx.filter_jit(cs.complex_model)
_matrices = eqx.filter_jit(lambda *a, **k: (lambda m: (m.state_matrix(), m.Pq, m.Pv))(cs.complex_model(*a, **k)))


def _gauge(jm, Pq, Pv):
    """``Q`` with ``X_ref = Q X_jax``: both models' physical maps ``(Pq; Pv)`` agree up to the mode signs."""
    Pj = np.vstack([np.asarray(jm.Pq), np.asarray(jm.Pv)])
    return np.linalg.lstsq(np.vstack([Pq, Pv]), Pj, rcond=None)[0]


def test_reference_never_imports_jax():
    """The twin is NumPy/SciPy only (read from the source, so a lazy import counts too)."""
    path = Path(ref.__file__)
    mods = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.Import):
            mods.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module:
            mods.add(node.module)
    assert not any(m == "jax" or m.startswith("jax.") or m.startswith("equinox") or "stariss_jax" in m for m in mods)


@pytest.mark.parametrize("rigid", [False, True])
def test_derivative_matches_twin_at_random_states_vmapped_over_spin(rigid):
    """``X'`` of the JAX model against the twin at random states and forces, for three spin rates in one ``vmap``
    (nominal spin, above and below it: the Eq 10a variation terms), both damping forms and both variation forms.

    The twin's modes come from SciPy ``eig`` of the report's pencil with Eq 69/70's ``V``; the two states differ
    by the sign of each mode, so ``Q = argmin ||P_ref Q - P_jax||`` must be a signed identity (1e-10: checks the
    W normalisation and the phase gauge) and ``Q X'_jax = X'_ref`` to 1e-12 relative (round-off of two eigen-solvers
    on well-separated random spectra: ~1e-14 observed).
    """
    spins = np.array([O0, 1.1, 0.5])
    rng = np.random.default_rng(1)
    for damping, variation in (("modal", "exact"), ("physical", "report")):
        build = eqx.filter_jit(jax.vmap(lambda O: cs.complex_model(P0, O, NM, rigid=rigid, damping=damping,
                                                                   variation=variation, centrifugal=REPORT)))
        models = build(jnp.asarray(spins))
        for i, O in enumerate(spins):
            jm = jax.tree_util.tree_map(lambda a: a[i], models)
            C, A, B, comps, Pq, Pv = ref.first_order(*T0, AXIS, O, O0, NM, rigid=rigid, damping=damping,
                                                     variation=variation)
            Q = _gauge(jm, Pq, Pv)
            assert np.allclose(np.abs(Q), np.eye(len(Q)), atol=1e-10)
            assert np.allclose(np.abs(np.diag(Q)), 1.0, atol=1e-10)
            X = rng.normal(size=jm.n_state)
            f = rng.normal(size=jm.B.shape[1])
            ours = Q @ np.asarray(cs.derivative(jm, jnp.asarray(X), jnp.asarray(f)))
            theirs = np.linalg.solve(C, A @ (Q @ X) + B @ f)
            assert np.max(np.abs(ours - theirs)) <= 1e-12 * np.max(np.abs(theirs))


def test_short_run_matches_twin_exact_solution():
    """RK4 run (``simulate``, dt = 2 ms, 2 s, rigid rows on, Eq 11 damping, off-nominal spin) against the twin's
    exact ``expm`` solution of its own first-order model from the same (sign-mapped) initial state and a constant
    force. Tolerance 1e-8 of the peak: RK4's global error ~ T w^5 dt^4 / 120 with w <= 10 rad/s is ~3e-8 of the
    amplitude for the fastest mode, less in practice (~1e-10 observed)."""
    O = 1.0
    jm = _model(P0, jnp.asarray(O), NM, rigid=True, centrifugal=REPORT)
    C, A, B, _, Pq, Pv = ref.first_order(*T0, AXIS, O, O0, NM, rigid=True)
    Q = _gauge(jm, Pq, Pv)
    rng = np.random.default_rng(2)
    X0 = 0.1 * rng.normal(size=jm.n_state)
    f = rng.normal(size=jm.B.shape[1])
    run = eqx.filter_jit(lambda m, x0, f: cs.simulate(m, x0, 0.002, 10, 100, force=lambda t: f))
    ts, Xs = run(jm, jnp.asarray(X0), jnp.asarray(f))
    S, b = np.linalg.solve(C, A), np.linalg.solve(C, B @ f)
    n = len(S)
    Aa = np.zeros((n + 1, n + 1))
    Aa[:n, :n], Aa[:n, n] = S, b
    ref_x = np.array([(sla.expm(Aa * t) @ np.r_[Q @ X0, 1.0])[:n] for t in np.asarray(ts)])
    ours = np.asarray(Xs) @ Q.T
    assert np.max(np.abs(ours - ref_x)) <= 1e-8 * np.max(np.abs(ref_x))


def test_all_modes_is_exact_and_report_variation_is_first_order():
    """With every mode the complex-mode model is a similarity transform of the full second-order model (twin,
    physical assembly) at any spin: ``P S = A_full P`` (1e-11 relative). Eq (10a)'s first-order spin variation
    (``variation="report"``) then leaves an error O(dOmega^2): halving the offset from the nominal spin must divide
    it by 4 (0.1 tolerance on the ratio; exactly 4 because K is quadratic in Omega)."""
    nm = (D0["w"].size, D0["wa"].size)
    errs = []
    for dO, var in ((0.3, "exact"), (0.3, "report"), (0.15, "report")):
        O = O0 + dO
        S, Pq, Pv = _matrices(P0, jnp.asarray(O), nm, rigid=True, damping="physical", variation=var,
                              centrifugal=REPORT)
        M, G, Cp, K, _ = ref.second_order(*T0, AXIS, O, rigid=True)
        Af = ref.full_first_order(M, G, Cp, K)
        P = np.vstack([np.asarray(Pq), np.asarray(Pv)])
        errs.append(np.max(np.abs(P @ np.asarray(S) - Af @ P)) / np.max(np.abs(Af)))
    assert errs[0] < 1e-11
    assert errs[1] > 1e-6
    assert abs(errs[1] / errs[2] - 4.0) < 0.1


def test_report_modal_damping_is_viscous_modal_damping_without_spin():
    """Eq (11)'s ``-2 zeta |L|`` on the ``Z2`` rows equals the physical modal damping ``diag(2 zeta w)`` when the
    modes are real (no spin): the two damping forms give the same state matrix with all modes (1e-11)."""
    p = _jax_params(D0, nominal=0.0)
    nm = (D0["w"].size, D0["wa"].size)
    a = _matrices(p, jnp.asarray(0.0), nm, rigid=False, damping="modal")[0]
    b = _matrices(p, jnp.asarray(0.0), nm, rigid=False, damping="physical")[0]
    assert np.max(np.abs(np.asarray(a - b))) < 1e-11 * np.max(np.abs(np.asarray(b)))


def test_frequency_gradient_vs_central_difference():
    """d w_k / d Omega of the station's complex modes (modes recomputed at each spin, forward and reverse mode)
    against central differences of the twin's SciPy frequencies (h = 1e-5: truncation h^2 w''' ~ 1e-10, round-off
    eps w / h ~ 1e-10; tolerance 1e-7 relative to max |dw/dOmega|)."""
    def w_station(O):
        return cs.component_frequencies(P0, O, centrifugal=REPORT)[0]

    jac = np.asarray(jax.jit(jax.jacfwd(w_station))(jnp.asarray(O0)))
    g2 = float(jax.jit(jax.grad(lambda O: w_station(O)[1]))(jnp.asarray(O0)))

    def twin_w(O):
        M, G, _, K, sizes = ref.second_order(*T0, AXIS, O, rigid=False)
        b = slice(0, sizes[0])
        return ref.complex_modes(np.eye(sizes[0]), G[b, b], K[b, b])[0]

    h = 1e-5
    fd = (twin_w(O0 + h) - twin_w(O0 - h)) / (2 * h)
    assert np.all(np.abs(fd) > 1e-4)  # the spin really moves every mode
    assert np.max(np.abs(jac - fd)) < 1e-7 * np.max(np.abs(fd))
    assert abs(g2 - fd[1]) < 1e-7 * np.max(np.abs(fd))


def test_gradients_at_a_repeated_cluster():
    """An appendage made of two identical decoupled copies has every complex frequency doubly repeated. (a) The
    derivative of the cluster-invariant sum of the lowest cluster's squared frequencies is finite and equals twice
    the single copy's central difference (twin; 1e-6 relative: FD truncation). (b) A short-run output (the
    physical coordinates after a 1 s step load, RK4 2 ms; the model truncated at the cluster boundary, 2 clusters =
    4 appendage modes, modes recomputed at each spin) has a finite gradient equal to the central difference of the
    twin's exact ``expm`` solution (1e-5 relative: RK4 error of the run ~1e-9 over the FD step 1e-4, and FD
    truncation)."""
    dc = _data(seed=3, NF=3, cluster=True)
    pc = _jax_params(dc)
    tc = _twin(dc)
    w_app = np.asarray(eqx.filter_jit(lambda q, O: cs.component_frequencies(q, O, centrifugal=REPORT))(
        pc, jnp.asarray(O0))[1])
    assert abs(w_app[1] / w_app[0] - 1) < 1e-10  # a real cluster
    from stariss_jax.structures.complex_modes import cluster_safe_count
    assert cluster_safe_count(w_app, 3) == 4  # truncation moved to the boundary

    g = float(jax.jit(jax.grad(lambda O: jnp.sum(cs.component_frequencies(pc, O, centrifugal=REPORT)[1][:2] ** 2)))(
        jnp.asarray(O0)))
    ds = _data(seed=3, NF=3)

    def single(O):
        M, G, _, K, sizes = ref.second_order(*_twin(ds), AXIS, O, rigid=False)
        b = slice(sizes[0], sizes[0] + sizes[1])
        return ref.complex_modes(np.eye(sizes[1]), G[b, b], K[b, b])[0][0] ** 2

    h = 1e-5
    fd = 2 * (single(O0 + h) - single(O0 - h)) / (2 * h)
    assert np.isfinite(g) and abs(g - fd) < 1e-6 * abs(fd)

    nm = (3, 4)
    f = np.random.default_rng(4).normal(size=dc["w"].size + dc["wa"].size)

    def output(O):
        p = eqx.tree_at(lambda q: q.nominal_spin, pc, O)
        jm = cs.complex_model(p, O, nm, rigid=False, damping="physical", centrifugal=REPORT)
        _, Xs = cs.simulate(jm, jnp.zeros(jm.n_state), 0.002, 1, 500, force=lambda t: jnp.asarray(f))
        return jm.Pq @ Xs[-1]

    jac = np.asarray(eqx.filter_jit(jax.jacfwd(output))(jnp.asarray(O0)))

    def twin_out(O):
        C, A, B, _, Pq, _ = ref.first_order(*tc, AXIS, O, O, nm, rigid=False, damping="physical")
        S, b = np.linalg.solve(C, A), np.linalg.solve(C, B @ f)
        n = len(S)
        Aa = np.zeros((n + 1, n + 1))
        Aa[:n, :n], Aa[:n, n] = S, b
        return Pq @ (sla.expm(Aa) @ np.r_[np.zeros(n), 1.0])[:n]

    h = 1e-4
    fd = (twin_out(O0 + h) - twin_out(O0 - h)) / (2 * h)
    assert np.all(np.isfinite(jac))
    assert np.max(np.abs(jac - fd)) < 1e-5 * np.max(np.abs(fd))
