"""Steady-spin root loads of the REBUILT artificial-G array in Phase III against an FE static solve (issue 12).

``tests/test_phase3_loads.py`` checks the Phase III steady-spin root load of a flexible appendage on a 5-element
beam; this case does it on the array the ``phase3-baseline`` case carries (``data/structures/artificial-g-array``:
beams, 16 pre-tensioned string segments with beads, two guy wires; root node 26 clamped), loaded, moded and
pre-stressed exactly as :func:`stariss_jax.sim.phase3.load_phase3_case` does it
(:func:`~stariss_jax.sim.phase3.appendage_from_structure`, :func:`~stariss_jax.sim.phase3.geometric_basis_node`).

The system (station axes, X = spin axis): a RIGID station (one node mass with a diagonal inertia, no modes) at
the origin, carrying the array and its mirror image (the array turned 180 deg about X). The array keeps its
phase3-baseline attachment where it matters for the load: its frame (structure Z = spin axis -> station X,
``phase3.Z_TO_X``; array plane = spin plane) and its root's position relative to the spin axis, which passes
through the phase3-baseline spin point (the undeformed station + array mass centre, 25.1 m inboard of the root,
``cases_phase3_complex._array_spin_point``, [C1]). The pair keeps X a principal axis and the system mass centre on
X whatever the deflection, so the steady spin about X is an exact equilibrium and the FE problem of one array is
the cantilever spinning about a FIXED axis through that point (the baseline's single array on its flexible
station has the same pre-stress point, but its mass centre moves with the deflection: not an exact FE problem).

The reference (NumPy on the matrices the structures API assembles, as the beam test): the linear static solve
``(K_e + K_c + B) u = f_c`` over all free DOFs (rotations included, no condensation), ``K_e`` =
``assembly.assemble(s)``'s stiffness (with the boom's beam-column pre-load and the strings' pre-tension: the
stiffness the modes are computed with), ``K_c = m W W`` (``gyroscopic.structure_spin_matrices``), ``B`` the
geometric stiffness of the linear centrifugal pre-stress (``gyroscopic.centrifugal_prestress``), ``f_c = -m W W
(x - p)``. The root load is the resultant of the nodal inertial loads on the deflected points, ``F = sum m_k W W
(x_k + u_k - p)``, ``M = sum (x_k + u_k) x m_k W W (x_k + u_k - p)`` about the root (carrier -> array, node
frame). Note: the FE model has constraints besides the clamp at node 26 (node 22's ``y``, the ``ry`` of the
support nodes 13-20); they are constraints to the carrier in the cantilever model (its modes vanish there), so
the Phase III "root" load is the resultant of all of them, and so is this sum.

Strings and guy wires (both ``assembly.Rods``): linear two-way rods, NOT tension-only. The strings carry their
340 lb pre-tension as a lateral stiffness ``T/l`` inside ``K_e``, the guy wires none (a tension-compression member
at 0.5 EA, the report's own assumption, line 4768). In ``B`` every rod's centrifugal axial force change is
followed linearly, strings included. The reference uses the same ``K_e`` and ``B``, so it treats them
identically; the rows (e) re-derive the rod and beam axial forces of ``B`` with NumPy and record their signs.

:func:`prestress_divergence` gives the spin rate at which ``K_e + K_c + B`` stops being positive definite (9.2
rpm about this point) and the members responsible: docs/phase3-complex.md, "spin-trend-stiffening".
"""

from __future__ import annotations

import numpy as np

from stariss_jax.verify.registry import Row, register

CID = "phase3-rebuilt-loads"
RPM = 2 * np.pi / 60
#: 180 deg about station X: the mirror array
R2 = np.diag([1.0, -1.0, -1.0])


def _setup():
    """(structure, all-mode ModalResult, spin point p (3,) [m] array structure axes, frame R (3, 3) structure ->
    station axes, geometric basis (2, 6, N, N) of both arrays on all modes). Cached on the function."""
    if getattr(_setup, "cache", None) is not None:
        return _setup.cache
    import jax.numpy as jnp

    from stariss_jax.paths import data_dir
    from stariss_jax.sim import phase3 as p3
    from stariss_jax.verify.cases_phase3_complex import _array_spin_point

    _, res, s = p3.appendage_from_structure(data_dir() / "structures/artificial-g-array/model.toml", None,
                                            np.eye(3))
    p = _array_spin_point(s)
    R = np.asarray(p3.Z_TO_X)
    basis = jnp.stack([p3.geometric_basis_node(s, res, F @ R, p) for F in (np.eye(3), R2)])
    _setup.cache = (s, res, p, R, basis)
    return _setup.cache


def _station():
    """Rigid station: the artificial-G station's total mass [kg] and the diagonal of its inertia [kg m^2] about its
    mass centre (station axes); any value keeps the equilibrium exact (the pair's symmetry does it)."""
    from stariss_jax.paths import data_dir
    from stariss_jax.verify.cases_phase3 import _station_inertia

    with np.load(data_dir() / "stations/artificial-g/modes.npz") as d:
        m = float(d["node_mass"].sum())
    return m, np.diag(np.diag(_station_inertia()))


def _model(n_modes: int, omega: float, geometric: bool):
    """Phase III params/config of the rigid station + array + mirror array with the first ``n_modes`` cantilever
    modes per array, steady spin ``omega`` [rad/s] about X, pre-stress on or off."""
    import equinox as eqx
    import jax.numpy as jnp

    from stariss_jax.control import wobble as W
    from stariss_jax.multibody import modal_station as ms
    from stariss_jax.multibody.fixed import no_fixed_appendages
    from stariss_jax.sim import phase3 as p3
    from stariss_jax.structures import export

    s, res, p, R, basis = _setup()
    app = export.appendage_modal_data(s, res, modes=np.arange(n_modes))
    frames = (R, R2 @ R)
    r1 = R @ (-p)  # root from the station node (origin = spin point): the array's baseline radius
    ff = ms.copies_of_appendage(app, frames, (r1, R2 @ r1))
    m_st, J_st = _station()
    st = ms.rigid_one_node_station(m_st, J_st)
    params = p3.Phase3Params(station=st, fixed_flex=ff, fixed=no_fixed_appendages(), wobble=W.WobbleParams(),
                             initial=p3.Phase3Initial(jnp.asarray(omega), jnp.zeros(3)))
    config = p3.Phase3Config(fixed_flex_nodes=(0, 0), inertia_nodes=(0,), wobble_node=0, geometric_stiffness=True)
    g = basis[:, :, :n_modes, :n_modes]
    return eqx.tree_at(lambda q: q.geometric, params, g if geometric else 0.0 * g,
                       is_leaf=lambda v: v is None), config


def _start_fn():
    import equinox as eqx
    import jax.numpy as jnp

    from stariss_jax.sim import phase3 as p3

    if getattr(_start_fn, "fn", None) is None:
        @eqx.filter_jit
        def start(params, config):
            y0 = p3.initial_state(params, config)
            dy, ch = p3.evaluate(0.0, y0, params, config)
            return (jnp.max(jnp.abs(dy.w_s)), jnp.max(jnp.abs(dy.eta_f_dot)), ch["fixed_flex_root_force"],
                    ch["fixed_flex_root_moment"])

        _start_fn.fn = start
    return _start_fn.fn


def phase3_root_load(n_modes: int, omega: float, geometric: bool):
    """Phase III steady-spin start: ``(max |w_s'|, max |eta_f''|, F (2, 3) [N], M (2, 3) [N m])``, node frames."""
    params, config = _model(n_modes, omega, geometric)
    return tuple(np.asarray(v) for v in _start_fn()(params, config))


def fe_matrices(omega: float):
    """NumPy copies of the FE matrices at spin ``omega`` [rad/s] about structure Z through the spin point:
    ``dict(K, Kc, B, m, X, p, WW, forces)`` (full DOF order; ``forces``: the pre-stress' beam and rod axial
    forces [N])."""
    s, _, p, _, _ = _setup()
    w = np.array([0.0, 0.0, omega])
    Wm = np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])
    K, Kc, B, m, forces = (_fe_jit()(s, w, p))
    return dict(K=np.asarray(K), Kc=np.asarray(Kc), B=np.asarray(B), m=np.asarray(m), X=np.asarray(s.nodes), p=p,
                WW=Wm @ Wm, forces={k: np.asarray(v) for k, v in forces.items()})


def _fe_jit():
    """The structures API's K_e, K_c, B (with the pre-stress forces) and lumped masses, as one compiled program
    (eager, their many small operations cost seconds)."""
    if getattr(_fe_jit, "fn", None) is None:
        import equinox as eqx

        from stariss_jax.structures import assembly as asm
        from stariss_jax.structures import gyroscopic as gy

        @eqx.filter_jit
        def fe(s, w, p):
            B, forces = gy.centrifugal_prestress(s, w, p)
            return asm.assemble(s)[0], gy.structure_spin_matrices(s, w)[1], B, asm.node_lumped_masses(s)[0], forces

        _fe_jit.fn = fe
    return _fe_jit.fn


def fe_root_load(omega: float, geometric: bool, condensed: bool = False, mats=None):
    """NumPy static solve of the array spinning at ``omega`` [rad/s] (module docstring): root force and moment
    (carrier -> array) [N, N m], array structure axes. ``condensed``: solve in the structure's reduced
    coordinates ``u = T q`` (massless DOFs condensed with ``K_e``, ``assembly.reduction``), the space the
    all-mode modal model spans."""
    import jax.numpy as jnp

    from stariss_jax.reference.spin_static import centrifugal_static_root_load
    from stariss_jax.structures import assembly as asm

    s = _setup()[0]
    F = fe_matrices(omega) if mats is None else mats
    A = F["K"] + F["Kc"] + (F["B"] if geometric else 0.0)
    kw = ({"T": np.asarray(asm.reduction(s, jnp.asarray(F["K"])).T)} if condensed else
          {"free": np.array([i for i in range(6 * s.n_nodes) if i not in set(s.fixed)])})
    return centrifugal_static_root_load(A, F["m"], F["X"], F["p"], F["WW"], **kw)


def numpy_prestress_forces(mats):
    """Axial forces [N] of the linear centrifugal pre-stress recomputed with NumPy (free-DOF solve ``K_e u =
    f_c``, no condensation; ``EA/l e.(u_j - u_i)``): ``(beams (15,), rods (18,))``."""
    s = _setup()[0]
    f = np.zeros((s.n_nodes, 6))
    f[:, :3] = -mats["m"][:, None] * ((mats["X"] - mats["p"]) @ mats["WW"].T)
    free = np.array([i for i in range(6 * s.n_nodes) if i not in set(s.fixed)])
    u = np.zeros(6 * s.n_nodes)
    u[free] = np.linalg.solve(mats["K"][np.ix_(free, free)], f.reshape(-1)[free])
    U, X = u.reshape(-1, 6)[:, :3], mats["X"]

    def axial(conn, EA):
        i, j = (np.array(c) for c in zip(*conn))
        e = X[j] - X[i]
        l = np.linalg.norm(e, axis=1)
        return np.asarray(EA) / l * np.sum((U[j] - U[i]) * e, 1) / l

    return axial(s.beams.conn, s.beams.EA), axial(s.rods.conn, s.rods.EA)


def prestress_divergence():
    """Where the pre-stressed FE stiffness of the array stops being positive definite (NumPy/SciPy).

    ``K_e + Omega^2 (K_c1 + B_1)`` on the free DOFs (statics: no condensation needed) is singular at the smallest
    ``Omega^2 = 1 / mu``, ``mu`` the largest eigenvalue of ``-(K_c1 + B_1) v = mu K_e v``. Returns a dict of the
    critical rates [rpm] with everything (``all``), ``K_c`` alone, ``B`` alone, ``K_c`` + beams' ``B``, ``K_c`` +
    beams' and guy wires' ``B`` (the strings' tension held, the report's convention), ``K_c`` + beams' and strings'
    ``B``; the rpm at which the first string segment goes slack (pre-tension + change = 0, ``slack_rpm``) and its
    node ids (``slack_segment``); and the full-DOF eigenvector of the singular direction (``mode``, (n, 6)) with
    the node ids of its largest translations (``mode_nodes``) and its energy split (``energy``: ``v^T A v`` of
    K_e, K_c, B of beams, strings, guy wires at the critical rate).
    """
    import scipy.linalg as sl

    from stariss_jax.structures import assembly as asm
    from stariss_jax.structures.spin_stiffening import string_slack_rates

    s = _setup()[0]
    mats = fe_matrices(1.0)
    free = np.array([i for i in range(6 * s.n_nodes) if i not in set(s.fixed)])
    Ff = lambda A: A[np.ix_(free, free)]  # noqa: E731
    tension = np.asarray(s.rods.tension)
    strings = tension > 0
    nb, nr = mats["forces"]["beams"], mats["forces"]["rods"]

    import equinox as eqx
    import jax.numpy as jnp

    geo = eqx.filter_jit(asm.geometric_stiffness)

    def Bof(beam, rod):
        return np.asarray(geo(s, jnp.asarray(beam), jnp.asarray(rod)))

    B_beam = Bof(nb, 0 * nr)
    B_str, B_guy = Bof(0 * nb, np.where(strings, nr, 0.0)), Bof(0 * nb, np.where(strings, 0.0, nr))
    K, Kc = mats["K"], mats["Kc"]

    def crit(A1, vec=False):
        mu, V = sl.eigh(-Ff(A1), Ff(K))
        k = int(np.argmax(mu))
        r = np.sqrt(1.0 / mu[k]) / RPM if mu[k] > 0 else np.inf
        return (r, V[:, k]) if vec else r

    out = {"all": crit(Kc + B_beam + B_str + B_guy), "Kc": crit(Kc), "B": crit(B_beam + B_str + B_guy),
           "Kc+B_beams": crit(Kc + B_beam), "Kc+B_beams+B_guys (strings held)": crit(Kc + B_beam + B_guy),
           "Kc+B_beams+B_strings": crit(Kc + B_beam + B_str)}
    r, v = crit(Kc + B_beam + B_str + B_guy, vec=True)
    u = np.zeros(6 * s.n_nodes)
    u[free] = v / np.max(np.abs(v))
    O2 = (r * RPM) ** 2
    out["energy"] = {k: float(O2 ** (k != "K_e") * u @ A @ u) for k, A in
                     (("K_e", K), ("K_c", Kc), ("B beams", B_beam), ("B strings", B_str), ("B guy wires", B_guy))}
    ids = np.asarray(s.node_ids)
    U = u.reshape(-1, 6)
    out["mode"] = U
    out["mode_nodes"] = tuple(int(i) for i in ids[np.argsort(-np.linalg.norm(U[:, :3], axis=1))[:4]])
    rates = string_slack_rates(tension, nr)  # the forces above are at 1 rad/s
    k = int(np.argmin(rates))
    out["slack_rpm"] = float(rates[k] / RPM)
    out["slack_segment"] = tuple(int(ids[i]) for i in s.rods.conn[k])
    return out


def _rel(a, b):
    return float(np.linalg.norm(np.asarray(a) - b) / np.linalg.norm(b))


@register(CID, "Steady-spin root force/moment of the rebuilt artificial-G array (phase3-baseline's array, frame "
          "and spin point) in Phase III vs a NumPy FE static solve (K_e + K_c + B) u = f_c, stiffening on/off",
          expected_s=140)
def case_phase3_rebuilt_loads(reduced: bool = False) -> list[Row]:
    """Phase III root loads of the rebuilt array at the steady-spin start against the FE static solve.

    The model under test: ``phase3.initial_state`` (Newton on the modal accelerations) and the
    ``fixed_flex_root_force``/``_moment`` channels of ``phase3.evaluate`` at t = 0, for the system of the module
    docstring (rigid station, the array and its mirror image), stiffening (``Phase3Params.geometric``) on and off.

    Rows and tolerances (relative vector errors ``|a - b| / |b|`` of F and M, the larger of the two):
    (a) all 77 cantilever modes, stiffening OFF, against the free-DOF FE solve: 1e-9. With every mode the modal
        basis spans the FE model's condensed space (the 37 massless DOFs condensed with K_e) and the condensation
        is exact here: K_c acts only on the massed translations and the load only there, so the two solves are
        the same up to round-off of the eigen-solve (condition of K_e ~ 1e9) and three Newton steps.
    (b) all modes, stiffening ON, against the same FE solve in the condensed coordinates: 1e-9 (round-off again);
    (c) ... and against the free-DOF FE solve: B couples the massless DOFs (node 23's translations through its
        guy wire; the beam rotations), which the modal model carries only through K_e's condensation (the beam
        test's 1.6e-8). The residual is second order in that coupling (``|B_cc K_cc^-1| ~ Omega^2``): observed
        1.4e-9, 6.6e-8, 1.5e-6 at 2, 4, 8 rpm (~Omega^4-5): tolerance 1e-6 (rpm/4)^4, 15x above each.
    (d) the baseline's 10 modes: the truncation error of the Galerkin static solve (no static correction:
        the higher modes' quasi-static response to f_c is missing; the deflection's share of the load grows as
        Omega^2): stated bound 5e-2 (rpm/8)^2 (observed 7.7e-4, 5.2e-3, 3.6e-2 with stiffening at 2, 4, 8 rpm;
        2.4e-3 off at 4 rpm); it falls as modes are added (full: 10 -> 20 -> 40 -> 77, each truncation
        between clusters; at 4 rpm with stiffening 5.2e-3, 2.4e-3, 4.7e-6, 6.6e-8);
    (e) the start is an equilibrium (max |w_s'| < 1e-12 Omega^2, max |eta_f''| < 1e-9 /s^2); the mirror array's
        loads are R2 times the first's (1e-12 relative); stiffening changes the FE root moment by more than
        1e-4 relative (5.8e-4, 9.2e-3, 0.15 at 2, 4, 8 rpm: above every all-mode tolerance, so the rows tell on
        from off); NumPy re-derivation of the pre-stress' axial forces (free-DOF K_e u = f_c, EA/l elongation)
        against centrifugal_prestress's (1e-9 of the largest; observed 3e-12); the sign facts of the strings and
        guy wires at the rate: every string segment still in tension (pre-tension + change > 0) and the guy
        wires in compression (a tension-compression member, the report's assumption), in model and reference
        alike (the same K_e and B).
    (f) the divergence of the pre-stressed FE (:func:`prestress_divergence`): the critical rate of the all-mode
        modal stiffness ``diag(w0^2) + Omega^2 Phi^T (K_c1 + B_1) Phi`` (the modes condensed with K_e) against
        the free-DOF generalised eigenproblem, 1e-5 (observed 1e-7: the same condensation effect as (c));
        slack rate (8.59 rpm) < divergence rate (9.20 rpm) < 12 rpm; with the strings' tension held the rate
        is above 12 rpm (22.8); K_c alone diverges at the in-plane mode 3's frequency (17.09 rpm; 1e-9, observed
        4e-11: the array is planar, its in-plane and out-of-plane DOFs decouple and K_c = -Omega^2 M on the
        in-plane translations, so the critical Omega is that mode's frequency exactly).
    Reduced: 4 rpm, all modes only (rows a-c, e, f; one compiled Phase III start); full: 2, 4, 8 rpm, 10, 20,
    40 and 77 modes (rows a-f).
    """
    s, res, p, R, _ = _setup()
    n_all = int(res.omega2.shape[0])
    rpms = (4.0,) if reduced else (2.0, 4.0, 8.0)
    counts = (n_all,) if reduced else (10, 20, 40, n_all)
    w = np.asarray(res.omega)
    for n in counts[:-1]:  # each truncation keeps whole clusters (a cut cluster is an arbitrary subspace)
        assert w[n] / w[n - 1] - 1 > 1e-6, f"truncation at {n} modes cuts a cluster"
    rows = []
    for rpm in rpms:
        O = rpm * RPM
        mats = fe_matrices(O)
        tag = f"{rpm:g} rpm"
        ref = {g: fe_root_load(O, g, mats=mats)[:2] for g in (True, False)}
        ref_c = fe_root_load(O, True, condensed=True, mats=mats)[:2]
        # to node (station) axes
        ref = {g: (R @ F, R @ M) for g, (F, M) in ref.items()}
        ref_c = (R @ ref_c[0], R @ ref_c[1])
        errs = {}
        for n in counts:
            for g in (True, False):
                dws, deta, F, M = phase3_root_load(n, O, g)
                errs[n, g] = max(_rel(F[0], ref[g][0]), _rel(M[0], ref[g][1]))
                if n == n_all:
                    rows.append(Row(CID, f"{tag}, stiffening {'on' if g else 'off'}: steady-spin start is an "
                                         "equilibrium, max |w_s'| / Omega^2 [-]", float(dws) / O**2, 0.0, 1e-12,
                                    scale=1.0))
                    rows.append(Row(CID, f"{tag}, stiffening {'on' if g else 'off'}: max |eta_f''| [1/s^2]",
                                    float(deta), 0.0, 1e-9, scale=1.0))
                    rows.append(Row(CID, f"{tag}, stiffening {'on' if g else 'off'}: mirror array's loads = R2 x "
                                         "the array's [rel]",
                                    max(_rel(F[1], R2 @ F[0]), _rel(M[1], R2 @ M[0])), 0.0, 1e-12, scale=1.0))
                    if g:
                        errs["condensed"] = max(_rel(F[0], ref_c[0]), _rel(M[0], ref_c[1]))
        case_phase3_rebuilt_loads.errors = getattr(case_phase3_rebuilt_loads, "errors", {})
        case_phase3_rebuilt_loads.errors[rpm] = dict(errs)
        case_phase3_rebuilt_loads.loads = getattr(case_phase3_rebuilt_loads, "loads", {})
        case_phase3_rebuilt_loads.loads[rpm] = ref
        tol_c = 1e-6 * (rpm / 4.0) ** 4
        tol_10 = 5e-2 * (rpm / 8.0) ** 2
        rows += [
            Row(CID, f"{tag}, stiffening off, all {n_all} modes: root F, M vs free-DOF FE solve [rel]",
                errs[n_all, False], 0.0, 1e-9, scale=1.0),
            Row(CID, f"{tag}, stiffening on, all modes: root F, M vs condensed FE solve [rel]", errs["condensed"],
                0.0, 1e-9, scale=1.0),
            Row(CID, f"{tag}, stiffening on, all modes: root F, M vs free-DOF FE solve [rel]", errs[n_all, True],
                0.0, tol_c, scale=1.0),
            Row(CID, f"{tag}: stiffening changes the FE root moment by > 1e-4 [rel]",
                float(_rel(ref[True][1], ref[False][1]) > 1e-4), 1.0, 0.0),
        ]
        for g in ((True, False) if 10 in counts else ()):
            on = "on" if g else "off"
            rows.append(Row(CID, f"{tag}, stiffening {on}, 10 modes (baseline): truncation error of root F, M "
                                 "[rel]", errs[10, g], 0.0, tol_10, scale=1.0))
            rows.append(Row(CID, f"{tag}, stiffening {on}: truncation error falls with modes "
                                 f"({' -> '.join(str(n) for n in counts)})",
                            float(all(errs[a, g] > errs[b, g] for a, b in zip(counts[:-1], counts[1:]))), 1.0, 0.0))
        nb, nr = numpy_prestress_forces(mats)
        fb, fr = mats["forces"]["beams"], mats["forces"]["rods"]
        scale = max(np.max(np.abs(fb)), np.max(np.abs(fr)))
        rows.append(Row(CID, f"{tag}: pre-stress axial forces (beams, rods) vs NumPy free-DOF solve [rel to max]",
                        max(np.max(np.abs(nb - fb)), np.max(np.abs(nr - fr))) / scale, 0.0, 1e-9, scale=1.0))
        T0 = np.asarray(s.rods.tension)
        strings = T0 > 0
        rows.append(Row(CID, f"{tag}: every string segment stays in tension (pre-tension + change > 0)",
                        float(np.all(T0[strings] + fr[strings] > 0)), 1.0, 0.0))
        rows.append(Row(CID, f"{tag}: guy wires (no pre-tension) carry compression (tension-compression member)",
                        float(np.all(fr[~strings] < 0)), 1.0, 0.0))
    # (f) where the pre-stressed stiffness stops being positive definite (docs/phase3-complex.md)
    d = prestress_divergence()
    mats = fe_matrices(1.0)
    P = np.asarray(res.full_shapes)
    A1 = P.T @ (mats["Kc"] + mats["B"]) @ P
    dm = 1.0 / np.sqrt(np.asarray(res.omega2))  # diag(w0^2) + Omega^2 A1 singular at Omega^2 = 1 / max eig
    mu = np.linalg.eigvalsh(-(dm[:, None] * A1 * dm[None, :]))
    crit_modal = float(np.sqrt(1.0 / mu.max()) / RPM)
    case_phase3_rebuilt_loads.divergence = dict(d, modal_all=crit_modal)
    rows += [
        Row(CID, "divergence spin rate of K_e + K_c + B: all-mode modal stiffness vs free-DOF FE [rpm]", crit_modal,
            d["all"], 1e-5),
        Row(CID, "first string segment goes slack below the divergence rate, which is below 12 rpm",
            float(d["slack_rpm"] < d["all"] < 12.0), 1.0, 0.0),
        Row(CID, "the divergence is the strings' lost pre-tension: with their tension held it is above 12 rpm",
            float(d["Kc+B_beams+B_guys (strings held)"] > 12.0), 1.0, 0.0),
        Row(CID, "K_c alone diverges at the in-plane mode 3's frequency f0 (report law f^2 = f0^2 - f_spin^2) [rpm]",
            d["Kc"], float(np.asarray(res.omega)[2]) / RPM, 1e-9),
    ]
    return rows
