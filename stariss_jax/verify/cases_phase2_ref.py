"""Verification cases of the Phase II NumPy references (issue 11): the corrected 4.2.4 block twin
(:mod:`stariss_jax.reference.phase2_blocks`) against structures assembled in one piece.

- ``phase2-cms``: component-mode synthesis. A small 3-D station (free-free modes from the structures API) with two
  arrays on locked drivers and one fixed appendage (cantilever modes from the structures API) is linearised by the
  twin; its frequencies are compared with a free-free FE analysis of station + appendages assembled as one
  structure. Exact (round-off) with all modes, Rayleigh-Ritz (from above, converging) when truncated.
- ``tbeam-6-1-3``: the report's T-beam (6.1.3) as a Phase II model (:mod:`stariss_jax.reference.tbeam_phase2`):
  interaction force and moment histories against the direct FE transient of the whole T in physical coordinates
  (SciPy DOP853), at the report's two model sizes and with all modes, and with the NASTRAN three-point integrator
  (``integrate.three_point``) at ``dt = 0.05 s`` against its closed-form discrete response.

The references are independent of the twin: the one-piece FE (structures API eigen-solution), the direct transient
(SciPy integration of the physical model) and the second component-mode code of :mod:`.reference.tbeam`.
"""

from __future__ import annotations

import numpy as np

from stariss_jax.verify.registry import Row, register


# ----------------------------------------------------------------------------------------------- phase2-cms
def _modal(s):
    import equinox as eqx

    from stariss_jax.structures import modal

    return eqx.filter_jit(modal.modal_analysis)(s)


def _spec(X, conn, props, masses=None, fixed=()):
    """A structure spec (the dict form of :func:`stariss_jax.structures.io.load_spec`) of beams ``conn`` with
    per-element properties ``props`` (list of dicts), point masses ``(nodes, mass, inertia (n, 3))``, fixed nodes."""
    ne = len(conn)
    col = lambda k, default=0.0: np.array([p.get(k, default) for p in props], float)  # noqa: E731
    beams = {"conn": np.array(conn, int).reshape(ne, 2), "EA": col("EA"), "EIy": col("EI"), "EIz": col("EI"),
             "GJ": col("GJ"), "GAy": np.full(ne, np.inf), "GAz": np.full(ne, np.inf),
             "ref": np.array([p["ref"] for p in props], float), "mass_per_length": col("mu"),
             "polar_inertia_per_length": np.zeros(ne), "axial_force": np.zeros(ne)}
    out = {"nodes": np.asarray(X, float), "beams": beams, "lumped": True, "condense_massless": True,
           "links": [], "fixed": [(int(k), "all") for k in fixed], "active": {}, "node_ids": list(range(len(X)))}
    if masses is not None:
        nodes, m, J = masses
        out["masses"] = {"nodes": np.array(nodes, int), "mass": np.full(len(nodes), float(m)),
                         "inertia": np.array([np.diag(J)] * len(nodes), float)}
    return out


def cms_example(n_station=6, n_app=4):
    """The CMS test structure as structure specs: ``combined`` (station + two arrays + one fixed appendage, free-free)
    and the components ``station`` (free-free) and ``apps`` (three cantilevers clamped at their attachment node).

    Station: a kinked boom of ``n_station`` nodes (x 0..12 m, z = 0.5 sin(k)), beams EA 1e7 N, EI 2e5 N m^2, GJ
    1.5e5 N m^2, 20 kg/m, plus 300 kg and inertia diag(40, 50, 60) kg m^2 at every node (every station DOF has mass,
    so its free-free modes span all of them). Arrays: 6 m beams along +Y and -Y from node 1 (``n_app`` elements,
    4 kg/m, EI 3e3 N m^2, EA 1e6 N, GJ 2e3 N m^2); fixed appendage: a 4 m beam along +Z at the last node (same
    properties). Lumped mass; no rotary inertia on the appendages (their rotations are condensed)."""
    ks = np.arange(n_station)
    Xs = np.c_[np.linspace(0.0, 12.0, n_station), np.zeros(n_station), 0.5 * np.sin(ks)]
    sp = dict(EA=1e7, EI=2e5, GJ=1.5e5, mu=20.0, ref=(0.0, 1.0, 0.0))
    ap = dict(EA=1e6, EI=3e3, GJ=2e3, mu=4.0, ref=(1.0, 0.0, 0.0))
    pm = (list(range(n_station)), 300.0, (40.0, 50.0, 60.0))
    a_node, f_node = 1, n_station - 1
    geo = [(a_node, np.array([0.0, 6.0, 0.0])), (a_node, np.array([0.0, -6.0, 0.0])), (f_node, np.array([0.0, 0.0, 4.0]))]
    conn_s = [(i, i + 1) for i in range(n_station - 1)]
    X_all, conn_all, props = [Xs], list(conn_s), [sp] * len(conn_s)
    apps = []
    o = n_station
    for node, vec in geo:
        Xa = Xs[node] + np.linspace(0.0, 1.0, n_app + 1)[1:, None] * vec[None]
        X_all.append(Xa)
        ids = [node] + list(range(o, o + n_app))
        conn_all += [(ids[k], ids[k + 1]) for k in range(n_app)]
        props += [ap] * n_app
        o += n_app
        Xc = np.vstack([Xs[node][None], Xa])
        apps.append(dict(node=node, X=Xc, spec=_spec(Xc, [(k, k + 1) for k in range(n_app)], [ap] * n_app, fixed=[0])))
    return {"combined": _spec(np.vstack(X_all), conn_all, props, masses=pm),
            "station": _spec(Xs, conn_s, [sp] * len(conn_s), masses=pm), "apps": apps, "Xs": Xs, "array_node": a_node}


def cms_components(ex):
    """All component modes of :func:`cms_example`, from the NumPy/SciPy reference assembly
    (:mod:`stariss_jax.reference.structures_ref`, independent of the structures API that solves the one-piece
    structure): the station's free-free modes with its node masses and inertias, each appendage's cantilever modes
    with its node masses (the clamped base node included: its half elements move rigidly with the node)."""
    from stariss_jax.reference import structures_ref as sref

    st = ex["station"]
    w, shapes = sref.modes_ref(st)
    _, M = sref.assemble_ref(st)
    n = len(st["nodes"])
    blocks = M.reshape(n, 6, n, 6)
    m = blocks[np.arange(n), 0, np.arange(n), 0]
    J = blocks[np.arange(n), 3:, np.arange(n), 3:]
    out = {"station": (w, shapes.reshape(n, 6, -1), m, J), "apps": []}
    for a in ex["apps"]:
        wa, sh = sref.modes_ref(a["spec"])
        _, Ma = sref.assemble_ref(a["spec"])
        out["apps"].append((a["X"] - a["X"][0], np.diag(Ma)[0::6], sh.reshape(len(a["X"]), 6, -1)[:, :3, :], wa))
    return out


def cms_twin(ex, comps, n_station_modes, n_app_modes):
    """The twin (:class:`.reference.phase2_blocks.Phase2Blocks`) of :func:`cms_example` with the lowest
    ``n_station_modes`` elastic free-free station modes and ``n_app_modes`` cantilever modes per appendage
    (``comps`` from :func:`cms_components`); the two arrays ride massless, locked drivers (hinge at the node,
    driver axes = station axes for array 1, ``diag(-1, 1, -1)`` for array 2 by :data:`.reference.phase1.MIRROR`)."""
    from stariss_jax.reference.flex_points import FlexPoints
    from stariss_jax.reference.flex_station import FixedAppendage, StationModes
    from stariss_jax.reference.phase1 import Phase1Data, driver_C
    from stariss_jax.reference.phase2_blocks import Phase2Blocks

    w, shapes, m, J = comps["station"]
    el = np.arange(6, 6 + n_station_modes)
    station = StationModes(ex["Xs"], m, J, shapes[:, :, el], w[el], np.zeros(len(el)))
    comp = [(p, ma, sh[:, :, :n_app_modes], wa[:n_app_modes]) for p, ma, sh, wa in comps["apps"]]
    z3, z33 = np.zeros((2, 3)), np.zeros((2, 3, 3))
    h = np.stack([ex["Xs"][ex["array_node"]]] * 2)
    d = Phase1Data(m0=1.0, I0=np.eye(3), r0=np.zeros(3), m_d=np.zeros(2), I_d=z33, h=h, r_d=z3, l=z3, KG=np.ones(2),
                   m_a=np.zeros(2), I_a=z33, c_a=z3, acs={}, ocs={}, orbit={}, sun={}, guidance={}, controller="none",
                   ocs_kind="none", locks=((True, True), (True, True)))
    C = [driver_C(np.zeros(2), J) for J in range(2)]
    pts = FlexPoints(position=np.stack([comp[J][0] @ C[J] for J in range(2)]), mass=np.stack([comp[J][1] for J in range(2)]),
                     shapes=np.stack([np.einsum("ba,kbi->kai", C[J], comp[J][2]) for J in range(2)]),
                     frequency=np.stack([comp[J][3] for J in range(2)]), damping=np.zeros((2, n_app_modes)),
                     stiffness_scale=1.0)
    a3 = ex["apps"][2]
    fixed = [FixedAppendage(node=a3["node"], base=a3["X"][0], frame=np.eye(3), position=comp[2][0], mass=comp[2][1],
                            shapes=comp[2][2], frequency=comp[2][3], damping=np.zeros(n_app_modes))]
    return Phase2Blocks(d, pts, station, [ex["array_node"]] * 2, fixed=fixed)


def cms_frequencies(tw):
    """Elastic frequencies [rad/s] of the twin's locked linear system (the six rigid modes dropped)."""
    import scipy.linalg as sl

    M, _, K, _ = tw.linear_system(np.zeros((2, 2)))
    w2 = sl.eigh(K, M, eigvals_only=True)
    return np.sqrt(np.clip(w2[6:], 0.0, None))


def cms_table(reduced=False, n_compare=8):
    """Convergence table of the CMS check: list of ``(N_s, N_app, twin frequencies, FE frequencies)``."""
    n_station, n_app = (4, 3) if reduced else (6, 4)
    ex = cms_example(n_station, n_app)
    from stariss_jax.structures import io

    w_fe = np.asarray(_modal(io.structure_from_spec(ex["combined"])).omega)[6:6 + n_compare]
    full_s, full_a = 6 * n_station - 6, 3 * n_app
    sizes = [(3, 1), (6, 2), (full_s, full_a)] if reduced else [(3, 1), (6, 2), (12, 4), (full_s, full_a)]
    comps = cms_components(ex)
    out = []
    for ns, na in sizes:
        tw = cms_twin(ex, comps, ns, na)
        out.append((ns, na, cms_frequencies(tw)[:n_compare], w_fe))
    return out


@register("phase2-cms", "Phase II block twin, locked, vs free-free FE of station + appendages as one structure "
          "(component-mode synthesis; exact with all modes)", expected_s=10.0)
def case_phase2_cms(reduced: bool = False) -> list[Row]:
    """Component-mode synthesis with the corrected 4.2.4 twin against a one-piece FE.

    The twin's locked linear system (station free-free elastic modes + cantilever modes at the nodes, rigid speeds,
    drivers locked) has the lowest 8 elastic frequencies of the station + two arrays + one fixed appendage assembled
    as one free-free structure (structures API). With all component modes kept the two are the same discrete model
    in other coordinates (the station's DOFs all carry mass; the appendages' massless rotations are condensed with
    the base clamped, which is their exact condensation given the base motion), so the tolerance is 1e-9 relative
    (two eigen-solutions of matrices with entries 1e-2..1e7). Truncated, the twin is a Rayleigh-Ritz model: its
    frequencies lie above the FE ones (tolerance 1e-10 on the violation) and the worst error must not grow as
    modes are added. Reduced: a 4-node station, 3-element appendages (same checks).
    """
    cid = "phase2-cms"
    rows = []
    table = cms_table(reduced)
    errs = []
    for ns, na, w, w_fe in table:
        w_fe = w_fe[:len(w)]  # the smallest size has fewer than 8 elastic modes
        err = np.max(np.abs(w - w_fe) / w_fe)
        errs.append(err)
        rows.append(Row(cid, f"Ritz bound, N_s = {ns}, N_app = {na}: max (FE - twin)/FE, lowest {len(w)} [-]",
                        max(0.0, float(np.max((w_fe - w) / w_fe))), 0.0, 1e-10, scale=1.0))
    ns, na, w, w_fe = table[-1]
    w_fe = w_fe[:len(w)]
    for k in range(len(w)):
        rows.append(Row(cid, f"all modes (N_s = {ns}, N_app = {na}): elastic mode {k + 1} frequency [rad/s]",
                        float(w[k]), float(w_fe[k]), 1e-9))
    for k in range(1, len(errs)):
        rows.append(Row(cid, f"error ratio, sizes {k + 1} / {k} (max rel. error of the lowest modes) [-]",
                        errs[k] / errs[k - 1], 0.0, 1.0, scale=1.0))
    return rows


# ---------------------------------------------------------------------------------------------- tbeam-6-1-3
def tbeam_results(reduced=False):
    """Everything the ``tbeam-6-1-3`` case compares (also used by docs/phase2-references.md's table)."""
    import jax.numpy as jnp

    from stariss_jax.integrate import three_point as tp
    from stariss_jax.paths import data_dir
    from stariss_jax.reference import tbeam
    from stariss_jax.reference import tbeam_phase2 as tp2
    from stariss_jax.structures import io

    spec = io.load_spec(data_dir() / "structures" / "tbeam-6-1-3" / "model.toml")
    t_end, dt = (3.0, 0.05) if reduced else (10.0, 0.05)
    n = int(round(t_end / dt))
    t = np.linspace(0.0, t_end, n + 1)
    F = 10.0
    _, ud = tbeam.direct_transient(spec, 0, 0, F, t)
    shear_d, moment_d = tbeam.root_loads(spec, ud)
    out = {"t": t, "direct": (shear_d, moment_d), "sizes": {}}
    sizes = {"small": (0, 1, 1), "large": (10, 2, 11), "all": (38, 20, 39)}
    cm = None
    for name, (nc, na, ncm) in sizes.items():
        tw, info = tp2.tbeam_twin(spec, nc, na, cm=cm)
        cm = info["cm"]
        r = tp2.step_response(tw, info, 0, [F, 0.0, 0.0], t)
        entry = {"twin": r, "n": (nc, na)}
        if name != "all":
            cmt = tbeam.component_mode_transient(spec, 0, 0, F, t, ncm, na)
            entry["cms_tbeam"] = (cmt["shear_acc"], cmt["moment_acc"])
            entry["system"] = (tw, info) + tw.linear_system(np.zeros((2, 2)))
            entry["three_point_pred"] = tp2.three_point_step(tw, info, 0, [F, 0.0, 0.0], t)
        out["sizes"][name] = entry
    # the NASTRAN three-point scheme on both report sizes in one run (block-diagonal, one compiled program)
    import scipy.linalg as sl

    systems = [out["sizes"][k]["system"] for k in ("small", "large")]
    loads = [tw.applied(external=[(0, np.zeros(3), np.array([F, 0.0, 0.0]), np.zeros(3))])[keep]
             for tw, _, _, _, _, keep in systems]
    Mb, Cb, Kb = (sl.block_diag(*[sy[2 + k] for sy in systems]) for k in range(3))
    Pb = np.concatenate(loads)
    sol = tp.three_point_solve(jnp.asarray(Mb), jnp.asarray(Cb), jnp.asarray(Kb), jnp.zeros(len(Pb)),
                               jnp.zeros(len(Pb)), dt, n, force=jnp.tile(jnp.asarray(Pb), (n + 1, 1)))
    ab = np.asarray(sol.a)
    o = 0
    for k, (tw, info, _, _, _, keep) in zip(("small", "large"), systems):
        a = np.zeros((n + 1, tw.nz))
        a[:, keep] = ab[:, o:o + keep.sum()]
        o += keep.sum()
        out["sizes"][k]["three_point"] = tp2._root_loads(tw, info, a)
    return out


@register("tbeam-6-1-3", "T-beam of 6.1.3: Phase II block twin interaction loads vs direct FE transient (2 sizes + "
          "all modes) and the NASTRAN 3-point scheme at dt = 0.05 s", expected_s=17.0)
def case_tbeam_6_1_3(reduced: bool = False) -> list[Row]:
    """Interaction loads of the T-beam (report 6.1.3) from the corrected 4.2.4 twin.

    Assumptions (``data/structures/tbeam-6-1-3/README.md``): 10 kg/m beams, 10 m centre, two 5 m appendages at one
    end, 10 N step along the centre beam's axis at its free end, loads = shear and Z moment at the +Y appendage's
    root element. Checks:

    - all modes (38 elastic centre + 20 per appendage): root shear and moment against the direct transient of the
      whole T (DOP853, rtol 1e-10): 1e-6 of the peak moment (the transient's tolerance, as
      tests/test_tbeam_6_1_3.py; observed 1.1e-7 over 10 s) and 1e-5 of the peak shear (observed 2.6e-6 over 10 s,
      7e-7 over 3 s: the element-force shear of the direct solution is a small difference of large end forces, so
      its integration error is larger and grows with time);
    - the report's two sizes, small = rigid centre + 1 mode per appendage, large = 10 axial + 2 cantilever modes:
      against the independent scalar component-mode code ``reference.tbeam.component_mode_transient`` (same Ritz
      basis), 1e-8 of the peak; their distance from the direct transient is the truncation error (96 % and 38 % of
      the peak moment over 10 s, mostly phase), tabulated, and the large size's peak moment must be within 5 % of
      the direct transient's (observed 2.2 %);
    - the NASTRAN three-point integrator at dt = 0.05 s on the twin's dense (M, C, K), both sizes: recovered
      root moment against the scheme's closed-form discrete response (discrete frequency, acceleration amplitude
      ``1/(1 + x/3)``), 1e-8 of the peak at the interior samples.

    Reduced: 3 s instead of 10 s (same tolerances).
    """
    cid = "tbeam-6-1-3"
    res = tbeam_results(reduced)
    shear_d, moment_d = res["direct"]
    pm, ps = np.max(np.abs(moment_d)), np.max(np.abs(shear_d))
    rows = []
    r = res["sizes"]["all"]["twin"]
    rows.append(Row(cid, "all modes: max |root moment - direct FE| / peak [-]",
                    float(np.max(np.abs(r["moment"] - moment_d)) / pm), 0.0, 1e-6, scale=1.0))
    rows.append(Row(cid, "all modes: max |root shear - direct FE| / peak [-]",
                    float(np.max(np.abs(r["shear"] - shear_d)) / ps), 0.0, 1e-5, scale=1.0))
    for name in ("small", "large"):
        e = res["sizes"][name]
        r = e["twin"]
        s_c, m_c = e["cms_tbeam"]
        rows.append(Row(cid, f"{name} size {e['n']}: max |root moment - tbeam CMS| / peak [-]",
                        float(np.max(np.abs(r["moment"] - m_c)) / pm), 0.0, 1e-8, scale=1.0))
        rows.append(Row(cid, f"{name} size {e['n']}: max |root shear - tbeam CMS| / peak [-]",
                        float(np.max(np.abs(r["shear"] - s_c)) / ps), 0.0, 1e-8, scale=1.0))
        m3 = e["three_point"][1]
        rows.append(Row(cid, f"{name} size: three-point dt = 0.05 s root moment vs its closed form, / peak [-]",
                        float(np.max(np.abs(m3 - e["three_point_pred"]["moment"])[1:-1]) / pm), 0.0, 1e-8, scale=1.0))
    big = res["sizes"]["large"]["twin"]
    rows.append(Row(cid, "large size: peak root moment vs direct FE [N m]", float(np.max(np.abs(big["moment"]))),
                    float(pm), 0.05))
    return rows
