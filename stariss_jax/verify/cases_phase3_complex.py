"""Verification cases of the complex-mode Phase III formulation (``multibody/complex_station.py``, issue 12).

- ``phase3-complex-convergence``: the truncated complex-mode model of a spinning free-free station with a flexible
  appendage against the full second-order model of the same structure (NumPy twin, exact matrix exponential) as
  modes are added; with every mode, the linearised system against the spinning FE model of the assembled structure.
- ``spin-frequencies``: the linearised spinning system of the rebuilt artificial-G station and array against the
  spin trends of Tables 5-17 and 5-22 and against the ``structures`` gyroscopic analysis of the same FE models.

References are independent of the code under test: the NumPy twin (``reference/phase3_complex.py``), SciPy's
``expm``/``eig``, the FE assembly of ``structures`` and the report's tables.
"""

from __future__ import annotations

import functools

import numpy as np

from stariss_jax.verify.registry import Row, register

#: Spin rate of the toy model [rad/s]
TOY_SPIN = 0.6
#: Station node carrying the appendage root
TOY_NODE = 4
#: Appendage frame (appendage x along station y: a 90 degree turn about z)
TOY_FRAME = ((0.0, -1.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0))


@functools.lru_cache(maxsize=2)
def toy_structures(n_app: int = 4):
    """A small spinning station with one flexible appendage, as three FE structures (lumped masses).

    Station: free-free frame in the x-y plane (a 5-node beam along x from -2 to 2 m plus two 1.5 m arms along +-y
    at the centre), every node with a point mass 0.5 kg and inertia diag(0.05, 0.06, 0.07) kg m^2 (so no DOF is
    massless and its free-free modes span every DOF). Appendage: a cantilever of ``n_app`` elements, 2 m long,
    along its own x, root at station node ``TOY_NODE`` (x = 2 m), turned by ``TOY_FRAME`` (along station +y).
    Combined: the same beams and masses in one free-free structure (the appendage root merged with the node).

    Returns ``(station, appendage, combined, root_point)`` (root in the appendage's own coordinates).
    """
    from stariss_jax.structures import assembly as asm

    Xs = np.array([[-2.0, 0, 0], [-1.0, 0, 0], [0.0, 0, 0], [1.0, 0, 0], [2.0, 0, 0], [0.0, 1.5, 0],
                   [0.0, -1.5, 0]])
    conn_s = [(0, 1), (1, 2), (2, 3), (3, 4), (2, 5), (2, 6)]
    bs = dict(EA=2e4, EIy=60.0, EIz=90.0, GJ=40.0, mass_per_length=1.5)
    pm = asm.PointMasses(range(len(Xs)), 0.5 * np.ones(len(Xs)), np.tile([0.05, 0.06, 0.07], (len(Xs), 1)))
    station = asm.make_structure(Xs, beams=asm.Beams(conn_s, ref=(0.0, 0.0, 1.0), **bs), masses=pm)
    L = 2.0
    Xa = np.zeros((n_app + 1, 3))
    Xa[:, 0] = np.linspace(0.0, L, n_app + 1)
    ba = dict(EA=1e4, EIy=3.0, EIz=5.0, GJ=2.0, mass_per_length=0.8)
    conn_a = [(i, i + 1) for i in range(n_app)]
    app = asm.make_structure(Xa, beams=asm.Beams(conn_a, ref=(0.0, 0.0, 1.0), **ba), fixed=[(0, "all")])
    C = np.array(TOY_FRAME)
    Xa_s = Xs[TOY_NODE][None] + Xa[1:] @ C.T
    Xc = np.vstack([Xs, Xa_s])
    idx = [TOY_NODE] + list(range(len(Xs), len(Xs) + n_app))
    conn_c = conn_s + [(idx[i], idx[i + 1]) for i in range(n_app)]
    ea = np.r_[np.full(len(conn_s), bs["EA"]), np.full(n_app, ba["EA"])]
    eiy = np.r_[np.full(len(conn_s), bs["EIy"]), np.full(n_app, ba["EIy"])]
    eiz = np.r_[np.full(len(conn_s), bs["EIz"]), np.full(n_app, ba["EIz"])]
    gj = np.r_[np.full(len(conn_s), bs["GJ"]), np.full(n_app, ba["GJ"])]
    mu = np.r_[np.full(len(conn_s), bs["mass_per_length"]), np.full(n_app, ba["mass_per_length"])]
    combined = asm.make_structure(Xc, beams=asm.Beams(conn_c, EA=ea, EIy=eiy, EIz=eiz, GJ=gj, mass_per_length=mu,
                                                      ref=(0.0, 0.0, 1.0)), masses=pm)
    return station, app, combined, np.zeros(3)


@functools.lru_cache(maxsize=4)
def toy_params(station_damping=0.01, appendage_damping=0.01, n_app: int = 4):
    """:class:`.complex_station.ComplexStationParams` of :func:`toy_structures` (all modes; spin axis z, nominal
    spin ``TOY_SPIN``), and the structures."""
    import equinox as eqx

    from stariss_jax.multibody import complex_station as cs
    from stariss_jax.structures import modal

    station, app, combined, root = toy_structures(n_app)
    modes = eqx.filter_jit(modal.modal_analysis)
    p = cs.modal_data_from_structures(station, modes(station),
                                      [(app, modes(app), TOY_NODE, np.array(TOY_FRAME), root,
                                        appendage_damping)],
                                      nominal_spin=TOY_SPIN, station_damping=station_damping)
    return p, (station, app, combined)


def fe_free_spin(s, spin_rate, axis=(0.0, 0.0, 1.0), rotational_centrifugal=False):
    """Positive roots [rad/s] of a free-free FE structure spinning at ``spin_rate`` (``structures`` G, K_c on the
    reduced coordinates; SciPy general eigen-solver; the gyroscopic analysis of ``free_spin_frequencies`` with the
    axis and rate as arguments)."""
    import scipy.linalg as sla

    from stariss_jax.structures import assembly as asm
    from stariss_jax.structures import gyroscopic as gy

    import equinox as eqx
    import jax.numpy as jnp

    def mats(s, spin):
        K, M = asm.assemble(s)
        red = asm.reduction(s, K)
        G, Kc = gy.structure_spin_matrices(s, spin, rotational_centrifugal)
        return tuple(asm.reduce_matrix(red, A) for A in (M, G, K + Kc))

    Mr, Gr, Kr = (np.asarray(a) for a in eqx.filter_jit(mats)(s, jnp.asarray(spin_rate * np.asarray(axis, float))))
    n = len(Mr)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-np.linalg.solve(Mr, Kr), -np.linalg.solve(Mr, Gr)]])
    lam = sla.eigvals(A)
    return np.sort(lam.imag[lam.imag > 1e-6])


def _elastic_roots(S, w_min):
    lam = np.linalg.eigvals(np.asarray(S))
    w = np.sort(lam.imag[lam.imag > 0])
    return w[w > w_min]


def _step_response(A, b, ts):
    """Exact response of ``x' = A x + b`` from rest at times ``ts`` (augmented matrix exponential)."""
    import scipy.linalg as sla

    n = A.shape[0]
    Aa = np.zeros((n + 1, n + 1))
    Aa[:n, :n] = A
    Aa[:n, n] = b
    E1 = sla.expm(Aa * (ts[1] - ts[0]))
    x = np.zeros(n + 1)
    x[n] = 1.0
    out = []
    for _ in ts:
        out.append(x[:n].copy())
        x = E1 @ x
    return np.array(out)


def convergence_table(mode_counts, t_end=8.0, n_t=161):
    """Truncation error of the complex-mode model of :func:`toy_params` at constant spin (station frame locked to
    the steady spin, physical damping 1 %), step loads at the appendage tip and at a station arm tip.

    Returns ``(rows, n_all)``: ``rows`` of ``(N_S, N_F, error)`` with ``error`` the largest mass-norm difference
    of ``q(t)`` from the full second-order model (NumPy twin, all modes, exact ``expm``) over ``[0, t_end]``
    relative to the largest mass norm of the full response; ``n_all = (N_S, N_F)`` all modes.
    """
    import equinox as eqx
    import jax.numpy as jnp

    from stariss_jax.multibody import complex_station as cs
    from stariss_jax.reference import phase3_complex as ref
    from stariss_jax.structures.complex_modes import cluster_safe_count

    p, _ = toy_params()
    st, ap = _twin_components(p)
    M, G, C, K, sizes = ref.second_order(st, [ap], [0, 0, 1.0], TOY_SPIN, rigid=False)
    n_q = M.shape[0]
    tip = len(p.station.node_mass) + p.appendages[0].mass.shape[0] - 1
    f = np.asarray(eqx.filter_jit(lambda q: cs.node_force(q, tip, jnp.array([0.3, 1.0, 0.5]), rigid=False)
                                  + cs.node_force(q, 5, jnp.array([0.4, 0.0, -0.6]), rigid=False))(p))
    ts = np.linspace(0.0, t_end, n_t)
    A_full = ref.full_first_order(M, G, C, K)
    b_full = np.r_[np.zeros(n_q), np.linalg.solve(M, f)]
    x_full = _step_response(A_full, b_full, ts)[:, :n_q]
    nrm = lambda q: np.sqrt(np.einsum("ti,ij,tj->t", q, M, q))  # noqa: E731
    scale = nrm(x_full).max()
    forms = eqx.filter_jit(cs.component_forms)(p)
    w_s, w_f = (np.asarray(f.omega) for f in forms)

    @eqx.filter_jit
    def build(q, fm, n):  # one program per mode count (eager JAX would compile every primitive per shape)
        m = cs.complex_model(q, jnp.asarray(TOY_SPIN), n, rigid=False, damping="physical", forms=fm)
        return m.state_matrix(), m.input_matrix(), m.Pq

    rows = []
    for ns, nf in mode_counts:
        ns = cluster_safe_count(w_s, min(ns, len(w_s)))
        nf = cluster_safe_count(w_f, min(nf, len(w_f)))
        S, Bf, Pq = (np.asarray(a) for a in build(p, forms, (ns, nf)))
        X = _step_response(S, Bf @ f, ts)
        q = X @ Pq.T
        rows.append((ns, nf, float(nrm(q - x_full).max() / scale)))
    return rows, (len(w_s), len(w_f))


def _twin_components(p):
    """The NumPy twin's data objects of the JAX parameters ``p`` (same arrays)."""
    from stariss_jax.reference import phase3_complex as ref

    s = p.station
    st = ref.Station(np.asarray(s.node_position), np.asarray(s.node_mass), np.asarray(s.node_inertia),
                     np.asarray(s.shapes), np.asarray(s.frequency), np.asarray(s.damping), np.asarray(s.geometric))
    a = p.appendages[0]
    ap = ref.Appendage(np.asarray(a.position), np.asarray(a.mass), np.asarray(a.shapes), np.asarray(a.frequency),
                       a.node, np.asarray(a.frame), np.asarray(a.damping), np.asarray(a.geometric))
    return st, ap


@register("phase3-complex-convergence", "Complex-mode Phase III form vs the full second-order model as modes are "
          "added (step response, constant spin); all modes vs the spinning FE of the assembled structure",
          expected_s=60)
def case_phase3_complex_convergence(reduced: bool = False) -> list[Row]:
    """Convergence of the complex-mode model (``multibody/complex_station.py``) on :func:`toy_structures`.

    (a) With every mode and the rigid rows, the elastic roots of the linearised spinning system (``C_m^-1 A``)
    against the FE of the assembled free-free structure spinning at the same rate (``structures`` G, K_c, SciPy
    eig; tolerance 1e-8: the component-mode synthesis is exact for lumped masses when every component DOF carries
    mass, round-off ~1e-10 observed). (b) The truncated model at constant spin against the full second-order
    model (NumPy twin, all modes, exact matrix exponential), step loads at the appendage tip and a station arm tip,
    1 % physical damping, 8 s: the relative error must fall as modes are added (each row below the previous one)
    and reach round-off (1e-9) with every mode. The truncation errors themselves are tabulated in
    docs/phase3-complex.md; they are not compared with stored values (those would be this code's own output).
    Reduced: (a) at one spin rate instead of two and two truncations instead of four (same tolerances).
    """
    import jax.numpy as jnp

    from stariss_jax.multibody import complex_station as cs

    cid = "phase3-complex-convergence"
    rows = []
    import equinox as eqx

    p, (station, app, combined) = toy_params()
    NS, NF = p.station.frequency.shape[0], p.appendages[0].frequency.shape[0]
    matrix = eqx.filter_jit(lambda q, O: cs.complex_model(_undamped(eqx.tree_at(lambda x: x.nominal_spin, q, O)), O,
                                                          (NS, NF), rigid=True).state_matrix())
    for O in ((TOY_SPIN,) if reduced else (TOY_SPIN, 1.0)):
        ours = _elastic_roots(matrix(p, jnp.asarray(O)), 1.5 * O)
        fe = fe_free_spin(combined, O)
        fe = fe[fe > 1.5 * O]
        for k in (0, 1, 2, len(fe) - 1):
            rows.append(Row(cid, f"all modes, elastic root {k + 1} at {O:g} rad/s vs assembled FE [rad/s]",
                            ours[k], fe[k], 1e-8))
    counts = ((2, 1), (8, 4), (NS, NF)) if reduced else ((2, 1), (4, 2), (8, 4), (16, 8), (NS, NF))
    table, _ = convergence_table(counts)
    for i, (ns, nf, err) in enumerate(table):
        if i + 1 < len(table):
            rows.append(Row(cid, f"N_S={ns}, N_F={nf}: step-response error falls when modes are added [-]",
                            float(table[i + 1][2] < err), 1.0, 0.0))
    rows.append(Row(cid, f"all modes (N_S={table[-1][0]}, N_F={table[-1][1]}): step-response error vs full "
                         "model [-]", table[-1][2], 0.0, 1e-9, scale=1.0))
    return rows


def _undamped(p):
    import equinox as eqx
    import jax.numpy as jnp

    p = eqx.tree_at(lambda q: q.station.damping, p, jnp.zeros_like(p.station.damping))
    return eqx.tree_at(lambda q: q.appendages[0].damping, p, jnp.zeros_like(p.appendages[0].damping))


# ------------------------------------------------------------------------------------------- spin-frequencies
def _rebuilt(folder: str):
    import equinox as eqx

    from stariss_jax.paths import data_dir
    from stariss_jax.structures import io, modal

    s, _ = io.load_structure(data_dir() / "structures" / folder / "model.toml")
    return s, eqx.filter_jit(modal.modal_analysis)(s)


@register("spin-frequencies", "Linearised spinning system (complex-mode form) of the rebuilt artificial-G station "
          "and array vs Table 5-17/5-22 trends and the FE gyroscopic analysis", expected_s=65)
def case_spin_frequencies(reduced: bool = False) -> list[Row]:
    """Frequencies of the linearised spinning system ``C_m^-1 A`` of ``multibody/complex_station.py``.

    Station (rebuilt ``artificial-g-station``, free-free, every elastic mode, rigid rows on, spin about structure Z,
    no pre-stress, no rotational centrifugal terms: the report's convention, line 4714): (a) the first four elastic
    frequencies against the FE gyroscopic analysis of the same model
    (:func:`fe_free_spin`: the computation of :func:`.gyroscopic.free_spin_frequencies`, SciPy eig of the assembled
    G, K_c); 1e-8 (exact component-mode
    synthesis, round-off). (b) Trends against Table 5-17 (Gupta's 0/4/12 RPM): elastic mode 2 (out of the spin
    plane) invariant to 1e-4; mode 1 (in the plane) 4/0 and 12/0 RPM ratios 2.2929/2.2948 and 2.2851/2.2948,
    tolerance 1e-3 (ours -0.05 % and -0.44 % against -0.08 % and -0.42 %). Only ratios are compared: the rebuilt
    station is calibrated on mode 1 and its modes 3-4 are other shapes than the report's (5.3/6.2 Hz against
    8.42/8.68 Hz: docs/phase3-complex.md), so their trends are not compared. (c) A 12-mode truncation (cluster-safe)
    moves modes 1-2 by less than 1e-3 relative at 12 RPM (the rigid-elastic coupling is carried by the rigid rows).
    Array (rebuilt ``artificial-g-array``, cantilever at node 26, every mode, the station frame at steady spin): (d)
    modes 1-4 against :func:`.gyroscopic.spinning_modal_analysis` of the FE (1e-8); (e) Table 5-22 trends:
    out-of-plane modes 1-2 change by less than 1e-3 from 0 to 12 RPM (printed: 6e-4), and the in-plane mode's
    ``f0^2 - f^2`` at 12 RPM against Gupta's 0.3768^2 - 0.3185^2 = 0.0405 Hz^2 (mode 3), tolerance 3 %: the law
    ``f^2 = f0^2 - f_spin^2`` (0.04 Hz^2) holds for a purely in-plane mode; the rebuilt and the report's modes
    differ in frequency (0.285 against 0.377 Hz) but not in that trend. Reduced: 0, 4 and 12 RPM (full: also 8).
    """
    import equinox as eqx
    import jax
    import jax.numpy as jnp

    from stariss_jax.multibody import complex_station as cs
    from stariss_jax.structures import assembly as asm
    from stariss_jax.structures import gyroscopic as gy
    from stariss_jax.structures.complex_modes import cluster_safe_count

    cid = "spin-frequencies"
    rows = []
    rpm = np.array([0.0, 4.0, 12.0] if reduced else [0.0, 4.0, 8.0, 12.0])
    spins = np.asarray(gy.rpm_to_rad_s(rpm))
    i4, i12 = 1, len(rpm) - 1
    s, res = _rebuilt("artificial-g-station")
    p = cs.modal_data_from_structures(s, res)
    NS = p.station.frequency.shape[0]

    def station_matrix(O, n):
        q = eqx.tree_at(lambda x: x.nominal_spin, p, O)
        return cs.complex_model(q, O, (n,), rigid=True).state_matrix()

    S_all = np.asarray(eqx.filter_jit(jax.vmap(lambda O: station_matrix(O, NS)))(jnp.asarray(spins)))
    f = np.array([_elastic_roots(S, 2 * np.pi * 0.5)[:4] for S in S_all]) / (2 * np.pi)
    # the FE gyroscopic analysis of free_spin_frequencies (structures G, K_c, general eig), its FE set-up jitted
    fe = [fe_free_spin(s, O) for O in spins]
    fe = np.array([w[w > 2 * np.pi * 0.5][:4] for w in fe]) / (2 * np.pi)
    for k in range(4):
        for i in (0, i12):
            rows.append(Row(cid, f"station elastic mode {k + 1} at {rpm[i]:g} rpm vs FE gyroscopic analysis [Hz]",
                            f[i, k], fe[i, k], 1e-8))
    rows.append(Row(cid, "station elastic mode 2: rel change 0 -> 12 rpm (Table 5-17: < 1e-4)",
                    abs(f[i12, 1] / f[0, 1] - 1), 0.0, 1e-4, scale=1.0))
    rows.append(Row(cid, "station elastic mode 1: 4/0 rpm ratio vs Table 5-17 2.2929/2.2948", f[i4, 0] / f[0, 0],
                    2.2929 / 2.2948, 1e-3))
    rows.append(Row(cid, "station elastic mode 1: 12/0 rpm ratio vs Gupta 2.2851/2.2948 (12 rpm listing)",
                    f[i12, 0] / f[0, 0], 2.2851 / 2.2948, 1e-3))
    n12 = cluster_safe_count(np.asarray(res.omega)[6:], 12)
    S12 = np.asarray(eqx.filter_jit(lambda O: station_matrix(O, n12))(jnp.asarray(spins[i12])))
    f12 = _elastic_roots(S12, 2 * np.pi * 0.5)[:2] / (2 * np.pi)
    for k in range(2):
        rows.append(Row(cid, f"station {n12}-mode truncation, elastic mode {k + 1} at 12 rpm vs all modes [Hz]",
                        f12[k], f[i12, k], 1e-3))
    # array: cantilever appendage on a station frame held at steady spin (no station modes)
    sa, resa = _rebuilt("artificial-g-array")
    root = int(np.nonzero(np.array(sa.node_ids) == 26)[0][0])
    st0 = cs.station_modal(np.zeros((1, 3)), np.ones(1), np.zeros((1, 3, 3)), np.zeros((1, 6, 0)), np.zeros(0))
    ma = eqx.filter_jit(asm.node_lumped_masses)(sa)[0]
    ap = cs.appendage_modal(np.asarray(sa.nodes) - np.asarray(sa.nodes)[root][None], ma,
                            np.asarray(resa.full_shapes).reshape(sa.n_nodes, 6, -1)[:, :3],
                            np.asarray(resa.omega), 0)
    NF = ap.frequency.shape[0]

    def array_matrix(O):
        q = cs.ComplexStationParams(st0, (ap,), jnp.array([0.0, 0.0, 1.0]), O)
        return cs.complex_model(q, O, (0, NF), rigid=False).state_matrix()

    Sa = np.asarray(eqx.filter_jit(jax.vmap(array_matrix))(jnp.asarray(spins)))
    fa = np.array([_elastic_roots(S, 0.0)[:12] for S in Sa]) / (2 * np.pi)
    fea = np.asarray(eqx.filter_jit(lambda x, O: gy.spinning_modal_analysis(x, O, n_modes=4).omega)(
        sa, jnp.asarray(spins[i12]))) / (2 * np.pi)
    for k in range(4):
        rows.append(Row(cid, f"array mode {k + 1} at 12 rpm vs FE spinning_modal_analysis [Hz]", fa[i12, k], fea[k],
                        1e-8))
    rows.append(Row(cid, "array out-of-plane modes 1, 2: max rel change 0 -> 12 rpm (Table 5-22: 6e-4)",
                    float(np.max(np.abs(fa[i12, :2] / fa[0, :2] - 1))), 0.0, 1e-3, scale=1.0))
    rows.append(Row(cid, "array in-plane mode 3: f0^2 - f^2 at 12 rpm vs Gupta 0.3768^2 - 0.3185^2 [Hz^2]",
                    fa[0, 2] ** 2 - fa[i12, 2] ** 2, 0.3768**2 - 0.3185**2, 3e-2))
    return rows
