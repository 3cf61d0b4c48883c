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
    forms = eqx.filter_jit(lambda q: cs.component_forms(q, centrifugal="report"))(p)  # the twin's convention
    w_s, w_f = (np.asarray(f.omega) for f in forms)

    @eqx.filter_jit
    def build(q, fm, n):  # one program per mode count (eager JAX would compile every primitive per shape)
        m = cs.complex_model(q, jnp.asarray(TOY_SPIN), n, rigid=False, damping="physical", forms=fm,
                             centrifugal="report")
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

    Both parts use the report's centrifugal convention (``centrifugal="report"``: the linear FE and the twin have
    neither the node-inertia centrifugal terms nor the pre-load through second-order kinematics).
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
    # the report's point-mass centrifugal matrices: the convention of the linear FE free-spin analysis compared with
    matrix = eqx.filter_jit(lambda q, O: cs.complex_model(_undamped(eqx.tree_at(lambda x: x.nominal_spin, q, O)), O,
                                                          (NS, NF), rigid=True, centrifugal="report").state_matrix())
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
    no pre-stress, ``centrifugal="report"``: no rotational centrifugal terms and no pre-load, the report's
    convention, line 4714, and the FE's): (a) the first four elastic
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
        return cs.complex_model(q, O, (n,), rigid=True, centrifugal="report").state_matrix()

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
        return cs.complex_model(q, O, (0, NF), rigid=False, centrifugal="report").state_matrix()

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


# ------------------------------------------------------------------------------- hybrid vs complex-mode form
#: Spin rate of the hybrid comparison [rad/s] (period 10.5 s)
HYB_SPIN = 0.6


@functools.lru_cache(maxsize=2)
def hybrid_toy(n_station: int = 6, n_app: int = 4):
    """The same modal data for both Phase III formulations: the :func:`toy_structures` station (free-free, its
    ``n_station`` lowest elastic modes) carrying two identical radial cantilevers (4 massless beam elements, 2 m,
    0.4 kg point masses at the free nodes, ``n_app`` lowest modes) at nodes 4 (x = +2 m, along +x) and 0 (x = -2
    m, along -x); spin about structure z. The layout is symmetric: the mass centre is the station centre node
    (the origin), z is principal and the centrifugal load on every beam is axial, so the steady spin about z is an
    exact equilibrium and, with no axial mode retained, the static deflection is zero (both models linearise
    about the same undeformed state).

    Returns ``(cp, hp, fe)``: :class:`.complex_station.ComplexStationParams` (structure axes, nominal spin
    ``HYB_SPIN``), ``(station, fixed_flex)`` for :mod:`stariss_jax.sim.phase3` in station axes (structure z ->
    station X, ``phase3.Z_TO_X``), and the appendage FE data ``(structure, modes, frames, nodes)``."""
    import equinox as eqx
    import jax.numpy as jnp

    from stariss_jax.multibody import complex_station as cs
    from stariss_jax.multibody import modal_station as ms
    from stariss_jax.sim import phase3 as p3
    from stariss_jax.structures import assembly as asm
    from stariss_jax.structures import modal

    station = toy_structures()[0]
    n_el, L = 4, 2.0
    Xa = np.zeros((n_el + 1, 3))
    Xa[:, 0] = np.linspace(0.0, L, n_el + 1)
    app = asm.make_structure(Xa, beams=asm.Beams([(i, i + 1) for i in range(n_el)], EA=2e3, EIy=3.0, EIz=5.0,
                                                 GJ=2.0, ref=(0.0, 0.0, 1.0)),
                             masses=asm.PointMasses(range(1, n_el + 1), 0.4), fixed=[(0, "all")])
    mod = eqx.filter_jit(modal.modal_analysis, )
    rs, ra = mod(station, n_modes=6 + n_station), mod(app, n_modes=n_app)
    frames = (np.eye(3), np.diag([-1.0, -1.0, 1.0]))
    nodes = (4, 0)
    cp = cs.modal_data_from_structures(station, rs, [(app, ra, k, R, np.zeros(3), 0.0) for k, R in zip(nodes, frames)],
                                       nominal_spin=HYB_SPIN)
    P = np.asarray(p3.Z_TO_X)
    s = cp.station
    sh = np.asarray(s.shapes)
    stp = ms.StationModesParams(
        node_position=jnp.asarray(np.asarray(s.node_position) @ P.T), node_mass=s.node_mass,
        node_inertia=jnp.asarray(np.einsum("ab,kbc,dc->kad", P, np.asarray(s.node_inertia), P)),
        shapes=jnp.asarray(np.concatenate([np.einsum("ab,kbn->kan", P, sh[:, :3]),
                                           np.einsum("ab,kbn->kan", P, sh[:, 3:])], axis=1)),
        frequency=s.frequency, damping=s.damping, stiffness_scale=jnp.asarray(1.0))
    aps = cp.appendages
    ff = ms.FixedFlexParams(root=jnp.zeros((2, 3)),
                            point_position=jnp.stack([a.position @ (P @ a.frame).T for a in aps]),
                            point_mass=jnp.stack([a.mass for a in aps]),
                            shapes=jnp.stack([jnp.einsum("ab,kbn->kan", P @ a.frame, a.shapes) for a in aps]),
                            frequency=jnp.stack([a.frequency for a in aps]),
                            damping=jnp.stack([a.damping for a in aps]), stiffness_scale=jnp.asarray(1.0))
    return cp, (stp, ff), (app, ra, frames, nodes)


@functools.lru_cache(maxsize=1)
def hybrid_toy_basis():
    """The node-frame geometric stiffness basis (F, 6, N, N) of :func:`hybrid_toy`'s appendages (spin axis through
    the origin, the system mass centre; :func:`.phase3.geometric_basis_node`)."""
    import jax.numpy as jnp

    from stariss_jax.sim import phase3 as p3

    cp, _, (app, ra, frames, nodes) = hybrid_toy()
    P = np.asarray(p3.Z_TO_X)
    x = np.asarray(cp.station.node_position)
    return jnp.stack([p3.geometric_basis_node(app, ra, P @ R, R.T @ (-x[k])) for R, k in zip(frames, nodes)])


def hybrid_comparison(mode_counts, t_end, eps, dt=0.01, save_every=10, geometric=False, model_kw=None):
    """Hybrid (``sim/phase3.py``, exact kinematics, nonlinear) against the complex-mode form (linear, rigid rows
    on, physical damping 0, its default ``centrifugal="exact"``; ``model_kw``: other keyword arguments of
    :func:`.complex_station.complex_model`, e.g. ``centrifugal="report"``) on :func:`hybrid_toy`, constant nominal
    spin ``HYB_SPIN``, disturbance: transverse rate ``eps (0, 1, 0.5)`` (station axes; structure (1, 0.5, 0)).

    The hybrid runs at ``+-eps`` and ``+-eps/2`` (one vmapped batch): its linear part is the central difference
    ``(h(eps) - h(-eps)) / 2`` (error O(eps^3)); the complex-mode model (RK4, same steps) is run per mode count.
    Compared: the station's transverse rate ``w_s - Omega X`` (complex: ``theta' + Omega n x theta``, rotated to
    station axes) and the appendage modal coordinates. ``geometric``: the appendages' spin pre-stress in BOTH
    models (hybrid ``K_g(w)`` with the current rate, complex ``Omega^2 B_1``; they agree to first order here as
    the static deflection is zero); else in neither.

    Returns a dict: ``rows`` ``(N_S, N_F, err_w, err_f)`` (max over time of the error / max of the hybrid linear
    response), ``remainder`` ``(r(eps), r(eps/2))`` of the nonlinear remainder ``|h(eps) - linear|`` relative to
    the linear response, for the rate and the modal coordinates, ``n_all``.
    """
    import equinox as eqx
    import jax
    import jax.numpy as jnp

    from stariss_jax.control import wobble as W
    from stariss_jax.multibody import complex_station as cs
    from stariss_jax.multibody.fixed import no_fixed_appendages
    from stariss_jax.sim import phase3 as p3
    from stariss_jax.structures.complex_modes import cluster_safe_count
    from jax.flatten_util import ravel_pytree

    cp, (stp, ff), _ = hybrid_toy()
    basis = hybrid_toy_basis() if geometric else None
    O = HYB_SPIN
    P = np.asarray(p3.Z_TO_X)
    n = max(save_every, int(round(t_end / dt)) // save_every * save_every)
    cfg = p3.Phase3Config(dt=dt, n_steps=n, save_every=save_every, fixed_flex_nodes=(4, 0),
                          inertia_nodes=tuple(range(stp.node_mass.shape[0])), wobble_node=2,
                          geometric_stiffness=geometric)
    d = np.array([0.0, 1.0, 0.5])

    prm = p3.Phase3Params(station=stp, fixed_flex=ff, fixed=no_fixed_appendages(), wobble=W.WobbleParams(),
                          initial=p3.Phase3Initial(jnp.asarray(O), jnp.zeros(3)), geometric=basis)
    # the steady spin is the undeformed state here (hybrid_toy): no Newton solve; its residual is checked
    es = np.array([0.0, eps, -eps, eps / 2, -eps / 2])
    nf_ = ff.frequency.shape
    y0 = [p3.Phase3State(q_is=jnp.array([1.0, 0.0, 0.0, 0.0]), r_i=jnp.zeros(3), v_s=jnp.zeros(3),
                         w_s=jnp.asarray(np.array([O, 0.0, 0.0]) + e * d), eta_s=jnp.zeros(stp.frequency.shape),
                         eta_s_dot=jnp.zeros(stp.frequency.shape), eta_f=jnp.zeros(nf_), eta_f_dot=jnp.zeros(nf_))
          for e in es]
    _, unravel = ravel_pytree(y0[0])
    Y = np.stack([np.asarray(ravel_pytree(y)[0]) for y in y0])
    n_t = n // save_every + 1
    rhs = jax.vmap(lambda y: ravel_pytree(p3.derivative(0.0, unravel(y), prm, cfg))[0])

    @jax.jit
    def integrate(Y):
        # RK4 with its four stages as a scan over one call of the vector field (compiling four inlined copies of
        # the hybrid model costs several times more than the run); (Y_k, k_prev) -> stage k
        cs_, ws_ = jnp.array([0.0, 0.5, 0.5, 1.0]), jnp.array([1.0, 2.0, 2.0, 1.0]) / 6.0

        def rk4(Y, _):
            def stage(carry, cw):
                k, acc = carry
                k = rhs(Y + dt * cw[0] * k)
                return (k, acc + cw[1] * k), None

            (_, acc), _ = jax.lax.scan(stage, (jnp.zeros_like(Y), jnp.zeros_like(Y)), jnp.stack([cs_, ws_], 1))
            return Y + dt * acc, None

        def save(Y, _):
            Y, _ = jax.lax.scan(rk4, Y, None, length=save_every)
            return Y, Y

        _, Ys = jax.lax.scan(save, Y, None, length=n // save_every)
        return rhs(Y), jnp.concatenate([Y[None], Ys])

    dY0, Ys = integrate(jnp.asarray(Y))
    # steady-spin residual of the undisturbed run: the accelerations (v_s', w_s' less nothing, eta'')
    r0 = unravel(dY0[0])
    residual = float(max(np.abs(np.asarray(r0.v_s)).max(), np.abs(np.asarray(r0.w_s)).max(),
                         np.abs(np.asarray(r0.eta_s_dot)).max(), np.abs(np.asarray(r0.eta_f_dot)).max()))
    out = np.swapaxes(np.asarray(Ys), 0, 1)  # (runs, t, n_y)
    ys = jax.vmap(jax.vmap(unravel))(jnp.asarray(out))  # (runs, t, ...)
    w = np.asarray(ys.w_s)[1:] - np.array([O, 0.0, 0.0])
    f = np.asarray(ys.eta_f).reshape(len(es), out.shape[1], -1)[1:]
    w1, f1 = (w[0] - w[1]) / 2, (f[0] - f[1]) / 2  # L eps + C eps^3
    w2, f2 = (w[2] - w[3]) / 2, (f[2] - f[3]) / 2  # L eps / 2 + C eps^3 / 8
    wl, fl = (8 * w2 - w1) / 3, (8 * f2 - f1) / 3  # Richardson: L eps + O(eps^5)
    sw, sf = np.abs(wl).max(), np.abs(fl).max()
    # nonlinear remainder h(e) - L e (even + odd parts), relative to |L e|: O(e) if the model is smooth
    remainder = ((np.abs(w[0] - wl).max() / sw, np.abs(w[2] - wl / 2).max() / (sw / 2)),
                 (np.abs(f[0] - fl).max() / sf, np.abs(f[2] - fl / 2).max() / (sf / 2)))
    if geometric:
        cp = eqx.tree_at(lambda q: [a.geometric for a in q.appendages], cp, [basis[i, 0] for i in range(2)])
    flags = dict(rigid=True, **(model_kw or {}))  # the default centrifugal="exact": pinned by this case
    N_S = cp.station.frequency.shape[0]

    @eqx.filter_jit
    def state(q, nm):
        m = cs.complex_model(q, O, nm, damping="physical", **flags)
        return m.state_matrix(), m.Pq, m.Pv, m.forms[0].omega, m.forms[1].omega

    N_F = cp.appendages[0].frequency.shape[0]
    S_all, Pq_all, Pv_all, w_s, w_f = state(cp, (N_S, N_F, N_F))  # the mode counts need the complex spectra
    om = [np.asarray(w_s), np.asarray(w_f)]
    rows = []
    for ns, nf in mode_counts:
        ns, nf = cluster_safe_count(om[0], min(ns, len(om[0]))), cluster_safe_count(om[1], min(nf, len(om[1])))
        full = (ns, nf) == (N_S, N_F)
        S, Pq, Pv = (np.asarray(a) for a in ((S_all, Pq_all, Pv_all) if full else state(cp, (ns, nf, nf))[:3]))
        hS = dt * S  # the RK4 step map of the linear system (RK4 of the linearised hybrid model in its coordinates)
        step = np.eye(len(S)) + hS @ (np.eye(len(S)) + hS @ (np.eye(len(S)) / 2 + hS @ (np.eye(len(S)) / 6
                                                                                          + hS / 24)))
        stepN = np.linalg.matrix_power(step, save_every)
        X = np.zeros(len(S))
        X[9:12] = P.T @ (eps * d)
        Xs = [X]
        for _ in range(n_t - 1):
            Xs.append(stepN @ Xs[-1])
        Xs = np.array(Xs)
        qq, vv = Xs @ Pq.T, Xs @ Pv.T
        wc = (vv[:, 3:6] + O * np.cross(np.array([0.0, 0.0, 1.0])[None], qq[:, 3:6])) @ P.T
        fc = qq[:, 6 + N_S:]
        rows.append((ns, nf, float(np.abs(wc - wl).max() / sw), float(np.abs(fc - fl).max() / sf)))
    return dict(rows=rows, remainder=remainder, n_all=(len(om[0]), len(om[1])), response=(sw, sf),
                residual=residual)


@register("phase3-hybrid-complex", "Complex-mode Phase III form (linear) vs the hybrid-coordinate model (exact "
          "kinematics) at constant spin, same modal data: convergence as modes are added, nonlinear remainder "
          "~ disturbance^2", expected_s=100)
def case_phase3_hybrid_complex(reduced: bool = False) -> list[Row]:
    """The two Phase III formulations on :func:`hybrid_toy` (same modal data), spin 0.6 rad/s, a transverse-rate
    disturbance of 1 % of the spin (:func:`hybrid_comparison`).

    Geometric (pre-stress) stiffening: in NEITHER model (hybrid ``geometric_stiffness=False``, complex ``B = 0``);
    the full run repeats the comparison with it in BOTH. The complex form is run with its DEFAULT
    ``centrifugal="exact"`` (node-inertia centrifugal terms and :func:`.complex_station.preload_stiffness`), so
    this case pins the default to the hybrid model: with ``centrifugal="report"`` (the report's point-mass
    matrices) the linearised rigid part lacks the centrifugal load's rotation stiffness and the station's
    transverse rate is off by 3.6x its peak over half a spin period (docs/phase3-complex.md, "Default convention
    (session 8)").

    Rows: (a) with every mode the complex form against the hybrid's linear part (Richardson extrapolation of its
    central differences at +-eps and +-eps/2, error O(eps^4)): station transverse rate to 1e-7 and appendage
    modal coordinates to 1e-5 of their peaks. RK4 with the same step in both: RK4's step map of a linear system
    is invariant under a linear change of coordinates, so the integration error cancels; what is left is the
    extrapolation remainder (larger for the appendage coordinates, whose response at eps is dominated by the
    quadratic part) and round-off; observed 8e-10 and 2e-7. (b) The nonlinear remainder ``h(eps) - L eps``
    relative to ``L eps`` halves when eps is halved (ratio 2 within 2 %: the remainder is quadratic in eps).
    (c) The steady spin is an equilibrium of the hybrid model (accelerations < 1e-12). Full only: (d) the error
    does not grow as modes are added (1+1 .. 6+4 modes) and (e) the same with the appendages' geometric stiffness
    in both models. Reduced: half a spin period, every mode only (full: three spin periods, four truncations).
    """
    cid = "phase3-hybrid-complex"
    cp, _, _ = hybrid_toy()
    NS, NF = cp.station.frequency.shape[0], cp.appendages[0].frequency.shape[0]
    period = 2 * np.pi / HYB_SPIN
    counts = ((NS, NF),) if reduced else ((1, 1), (2, 2), (4, 3), (NS, NF))
    rows = []
    for geometric in ((False,) if reduced else (False, True)):
        tag = "geometric stiffness in both" if geometric else "no geometric stiffness"
        r = hybrid_comparison(counts, t_end=(0.5 if reduced else 3.0) * period, eps=1e-2 * HYB_SPIN,
                              geometric=geometric)
        ns, nf, ew, ef = r["rows"][-1]
        rows.append(Row(cid, f"{tag}: all modes ({ns}+{nf}+{nf}), station transverse rate vs hybrid linear part "
                             "[rel]", ew, 0.0, 1e-7, scale=1.0))
        rows.append(Row(cid, f"{tag}: all modes, appendage modal coordinates vs hybrid linear part [rel]", ef, 0.0,
                        1e-5, scale=1.0))
        (rw1, rw2), (rf1, rf2) = r["remainder"]
        rows.append(Row(cid, f"{tag}: nonlinear remainder of the rate, eps / (eps/2) ratio [-]", rw1 / rw2, 2.0,
                        2e-2))
        rows.append(Row(cid, f"{tag}: nonlinear remainder of the modal coordinates, eps / (eps/2) ratio [-]",
                        rf1 / rf2, 2.0, 2e-2))
        rows.append(Row(cid, f"{tag}: steady-spin accelerations of the hybrid model [SI]", r["residual"], 0.0,
                        1e-12, scale=1.0))
        if not reduced:
            t = r["rows"]
            for a, b in zip(t[:-1], t[1:]):
                rows.append(Row(cid, f"{tag}: error does not grow from {a[0]}+{a[1]} to {b[0]}+{b[1]} modes "
                                     "(rate, modal coordinates)", float(b[2] <= a[2] * 1.001 and b[3] <= a[3] * 1.001),
                                1.0, 0.0))
    return rows


# ------------------------------------------------------------------------------------ spin-trend-stiffening
def _array_spin_point(sa):
    """The phase3-baseline array's spin point in array structure coordinates [m]: the undeformed mass centre of
    station (``data/stations/artificial-g/modes.npz`` node masses) + array (lumped masses), array root node 26 at
    station node 17, array axes = station data axes (data/cases/README.md Phase III [C1], [C2]). NumPy."""
    import equinox as eqx

    from stariss_jax.paths import data_dir
    from stariss_jax.structures import assembly as asm

    with np.load(data_dir() / "stations/artificial-g/modes.npz") as d:
        m_s, x_s, ids = d["node_mass"], d["node_xyz"], list(d["node_ids"])
    ma = np.asarray(eqx.filter_jit(asm.node_lumped_masses)(sa)[0])
    xa = np.asarray(sa.nodes)
    root = xa[list(sa.node_ids).index(26)]
    x17 = x_s[ids.index(17)]
    pts = np.concatenate([x_s, x17[None] + xa - root[None]])
    m = np.concatenate([m_s, ma])
    c = (m[:, None] * pts).sum(0) / m.sum()
    return c - x17 + root


@register("spin-trend-stiffening", "Table 5-22's in-plane trend f^2 = f0^2 - f_spin^2 of the rebuilt artificial-G "
          "array with geometric (pre-stress) stiffening off (the report) and on (ours), FE spinning analysis",
          expected_s=40)
def case_spin_trend_stiffening(reduced: bool = False) -> list[Row]:
    """How much the report's Table 5-22 trend changes with the pre-stress (issue 12).

    The rebuilt ``artificial-g-array`` (cantilever at node 26, all of its FE), spinning about structure Z through
    the phase3-baseline spin point (the undeformed system mass centre, 25.1 m inboard of the array root,
    :func:`_array_spin_point`), FE gyroscopic analysis :func:`.gyroscopic.spinning_modal_analysis` without and with
    ``prestress`` (the geometric stiffness of the linear static centrifugal pre-load) at 0, 4 (and 8, full) rpm.
    Rows: (a) off: the in-plane mode's ``(f0^2 - f^2) / f_spin^2`` at 4 rpm against the law ``f^2 = f0^2 -
    f_spin^2`` of Table 5-22 (ratio 1), 3 % (as ``spin-frequencies``: the mode is not purely in-plane); (b) on: the
    four lowest frequencies at the top rate against the modal model of ``structures.spin_stiffening``
    (:func:`.spin_stiffening.modal_spin_matrices` on every FE mode, ``diag(w0^2) + Omega^2 (K_c1 + B_1)`` and
    ``Omega G_1``, NumPy eig): 1e-4 (the FE condenses its massless DOFs with ``K_e + K_c + B``, the modes with
    ``K_e``: 4e-5 observed at 8 rpm, the same effect as in tests/test_phase3_loads.py; a check of the modal
    projection the Phase III models use, not of ``B`` itself, whose closed-form checks are
    ``centrifugal-stiffening``); (c) on: out-of-plane modes 1-2 stiffen (without it they are invariant to 1e-3,
    ``spin-frequencies``). At 12 rpm (Table 5-22's top rate) the rebuilt array with the pre-stress has no
    positive-definite ``K_e + K_c + B`` (docs/phase3-complex.md): not compared. The values are tabulated in
    docs/phase3-complex.md from ``case_spin_trend_stiffening.table``. Reduced: 0 and 4 rpm (full: also 8).
    """
    import equinox as eqx
    import jax
    import jax.numpy as jnp

    from stariss_jax.structures import gyroscopic as gy
    from stariss_jax.structures import spin_stiffening as sp

    cid = "spin-trend-stiffening"
    sa, resa = _rebuilt("artificial-g-array")
    pt = jnp.asarray(_array_spin_point(sa))
    rpm = np.array([0.0, 4.0] if reduced else [0.0, 4.0, 8.0])
    spins = np.asarray(gy.rpm_to_rad_s(rpm))

    @eqx.filter_jit
    def freqs(s, O, pre):
        return jax.vmap(lambda o: gy.spinning_modal_analysis(s, o, point=pt, prestress=pre, n_modes=4).omega)(O)

    f_off = np.asarray(freqs(sa, jnp.asarray(spins), False)) / (2 * np.pi)
    f_on = np.asarray(freqs(sa, jnp.asarray(spins), True)) / (2 * np.pi)
    msm = eqx.filter_jit(lambda s, r: sp.modal_spin_matrices(s, r, point=pt))(sa, resa)
    O = spins[-1]
    n = msm.omega2.shape[0]
    K = np.diag(np.asarray(msm.omega2)) + O**2 * np.asarray(msm.centrifugal + msm.geometric)
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-K, -O * np.asarray(msm.coriolis)]])
    lam = np.linalg.eigvals(A)
    f_modal = np.sort(lam.imag[lam.imag > 1e-9])[:4] / (2 * np.pi)
    k3, i4 = 2, 1  # the in-plane mode (mode 3, as spin-frequencies); 4 rpm
    f_spin2 = (rpm[i4] / 60.0) ** 2
    rows = [Row(cid, "stiffening off (report): in-plane mode 3 (f0^2 - f^2) / f_spin^2 at 4 rpm vs Table 5-22 law [-]",
                (f_off[0, k3] ** 2 - f_off[i4, k3] ** 2) / f_spin2, 1.0, 3e-2)]
    for k in range(4):
        rows.append(Row(cid, f"stiffening on: mode {k + 1} at {rpm[-1]:g} rpm vs all-mode modal model [Hz]",
                        f_on[-1, k], f_modal[k], 1e-4))
    for k in (0, 1):
        rows.append(Row(cid, f"stiffening on: out-of-plane mode {k + 1} stiffens, f({rpm[-1]:g} rpm) > f(0) [-]",
                        float(f_on[-1, k] > f_on[0, k] * (1 + 1e-6)), 1.0, 0.0))
    case_spin_trend_stiffening.table = dict(rpm=rpm, off=f_off, on=f_on)
    return rows
