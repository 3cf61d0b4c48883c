"""Write the report's structures as structure files (TOML) from the transcribed tables in ``data/structures``.

Each builder reads the CSVs of one folder (report units), lays out nodes and elements as documented in that
folder's README ("Model files" section), and returns the TOML content as a dict whose dimensional values carry
the report's units (``"1489e6 lb*in^2"``, ``{value = [...], unit = "in"}``). ``main()`` writes them to
``data/structures/<folder>/<case>.toml`` (generated files: edit this script, not the TOML). Read them with
``stariss_jax.structures.io.load_structure`` or ``stariss-jax modes FILE.toml``.

Run: ``python studies/build_structure_models.py``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from stariss_jax.data_tables import load_table

G_IN = 386.088  # in/s^2, the report's g (mass = weight / g)
DATA = Path(__file__).resolve().parents[1] / "data" / "structures"


# --------------------------------------------------------------------------------------------------- TOML out
def _val(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, (float, np.floating)):
        return repr(float(v))
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, dict):
        return "{" + ", ".join(f"{k} = {_val(x)}" for k, x in v.items()) + "}"
    if isinstance(v, np.ndarray):
        v = v.tolist()
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_val(x) for x in v) + "]"
    raise TypeError(type(v))


def to_toml(d: dict, header: str = "") -> str:
    """Minimal TOML writer: top-level scalars, tables and arrays of tables (lists of dicts)."""
    out = [("# " + line).rstrip() for line in header.strip().splitlines()] + [""] if header else []
    for k, v in d.items():
        if not isinstance(v, dict) and not (isinstance(v, list) and v and isinstance(v[0], dict)):
            out.append(f"{k} = {_val(v)}")
    for k, v in d.items():
        if isinstance(v, dict):
            out += ["", f"[{k}]"] + [f"{kk} = {_val(vv)}" for kk, vv in v.items()]
        elif isinstance(v, list) and v and isinstance(v[0], dict):
            for t in v:
                out += ["", f"[[{k}]]"]
                for kk, vv in t.items():
                    if kk.startswith("#"):
                        out.append(f"# {vv}")
                    else:
                        out.append(f"{kk} = {_val(vv)}")
    return "\n".join(out) + "\n"


def _q(x, unit):
    return {"value": np.round(np.asarray(x, float), 10).tolist() if np.ndim(x) else float(x), "unit": unit}


# ------------------------------------------------------------------------------------------ Phase I rollup
#: y of the 10 strip edge lines of the Phase I half wing (line j = 0 outermost .. 9 next to the boom) [in]
PHASE1_LINES_Y = np.array([387.0, 315.0, 309.0, 237.0, 231.0, 159.0, 153.0, 81.0, 75.0, 3.0])
#: X of the 9 stations (i = 0 outer support .. 8 inner support); boom root (node 100) at X = 0 [in]
PHASE1_STATIONS_X = 1104.0 - 132.0 * np.arange(9)


def phase1_out_of_plane(symmetric: bool, boom_factor: float = 0.5) -> dict:
    """Phase I half wing, out of plane (section 5.1.1.1; README of ``phase1-rollup``, "Model files").

    Node ids are Table 5-1's: 9j + i + 1 on strip edge line j at station i, 91 + i on the boom, 100 the root.
    """
    w = load_table("phase1-rollup/table_5_1_nodal_weights").printed["weight"]
    mem = load_table("phase1-rollup/member_properties").printed
    memb = load_table("phase1-rollup/membrane_properties").printed
    ids, xyz = [], []
    for j in range(10):
        for i in range(9):
            ids.append(9 * j + i + 1)
            xyz.append([PHASE1_STATIONS_X[i], PHASE1_LINES_Y[j], 0.0])
    for i in range(9):
        ids.append(91 + i)
        xyz.append([PHASE1_STATIONS_X[i], 0.0, 0.0])
    ids.append(100)
    xyz.append([0.0, 0.0, 0.0])
    nid = lambda j, i: 9 * j + i + 1  # noqa: E731
    membranes = [[nid(2 * s, i), nid(2 * s, i + 1), nid(2 * s + 1, i + 1), nid(2 * s + 1, i)]
                 for s in range(5) for i in range(8)]
    sup = []
    for i, name in ((0, "outer support"), (8, "inner support")):
        chain = [91 + i] + [nid(j, i) for j in range(9, -1, -1)]
        sup.append({"#": f"{name} (X = {PHASE1_STATIONS_X[i]:.0f} in): beam along X2 from the boom to line 0;"
                         " EIz = EI_x1 (out of plane), EIy = EI_x3 (in plane); GJ not printed (0: its DOF is"
                         " not active)",
                    "nodes": [[a, b] for a, b in zip(chain[:-1], chain[1:])],
                    "EA": f"{mem['AE'][1]:g} lb", "EIz": f"{mem['EI_x1'][1]:g} lb*in^2",
                    "EIy": f"{mem['EI_x3'][1]:g} lb*in^2", "GJ": "0 lb*in^2", "ref": [0, 0, 1]})
    chain = [100] + [91 + i for i in range(8, -1, -1)]
    f = boom_factor
    p_comp = 5 * memb["tension_per_width"][0] / 12.0 * 72.0  # 5 strips x 12 lb per half wing
    boom = {"#": f"boom along X1, {f} x the full-boom properties (half model); EIz = EI_x2 (out of plane, ref z ->"
                 f" local y = Z), EIy = EI_x3; beam-column compression {p_comp:g} lb outboard of the inner support",
            "nodes": [[a, b] for a, b in zip(chain[:-1], chain[1:])],
            "EA": f"{f * mem['AE'][0]:g} lb", "EIz": f"{f * mem['EI_x2'][0]:g} lb*in^2",
            "EIy": f"{f * mem['EI_x3'][0]:g} lb*in^2", "GJ": f"{f * mem['GJ'][0]:g} lb*in^2", "ref": [0, 0, 1],
            "axial_force": _q([0.0] + [-p_comp] * 8, "lb")}
    strip_nodes = [nid(j, i) for j in range(10) for i in range(1, 8)]
    sup_nodes = [nid(j, i) for j in range(10) for i in (0, 8)]
    d = {
        "title": f"Phase I LMSC rollup array, half wing, out-of-plane {'symmetric' if symmetric else 'antisymmetric'}"
                 " (NASA CR-112145 5.1.1, Table 5-1)",
        "model": {"mass": "lumped", "condense_massless": True},
        "nodes": {"ids": ids, "xyz": _q(xyz, "in")},
        "membranes": [{"#": "Fig 5-4a with the factor l2; T = 2 lb/ft of width along the strips (line 3833)",
                       "nodes": membranes, "tension_per_width": f"{memb['tension_per_width'][0]:g} lb/ft"}],
        "beams": sup + [boom],
        "masses": [{"#": "Table 5-1 weights / 386.088 in/s^2 (translations; only the out-of-plane one is active)",
                    "nodes": list(range(1, 101)), "mass": _q(w / G_IN, "lb-s^2/in")}],
        "boundary": {
            "fixed": [{"node": 100, "dofs": "all"}],
            "active": [{"nodes": strip_nodes, "dofs": "z"}, {"nodes": sup_nodes, "dofs": "z rx"},
                       {"nodes": list(range(91, 100)), "dofs": "z ry" if symmetric else "rx"}],
        },
        "modes": {"n_modes": 80, "participation_point": _q([0.0, 0.0, 0.0], "in")},
    }
    return d


def phase1_in_plane(symmetric: bool, boom_factor: float = 0.5) -> dict:
    """Phase I half wing, in plane (section 5.1.1.2; README of ``phase1-rollup``, "Model files").

    The out-of-plane file's nodes, masses and beams, with the in-plane properties: strips as constant-strain
    plane-stress triangles (two per 132 x 72 in rectangle; Kapton t, E, nu of lines 3909-3913; membrane tension
    effect left out as the report found it negligible, line 3907), supports and boom in-plane bending
    ``EIy = EI_x3`` and axial ``EA``; boom clamped at node 100. Symmetric: boom nodes move along X1 only;
    antisymmetric: along X2 and about X3 (line 3907). Port of ``studies/rebuild_structures.phase1_in_plane``.
    """
    d = phase1_out_of_plane(symmetric, boom_factor)
    memb = load_table("phase1-rollup/membrane_properties").printed
    mem = load_table("phase1-rollup/member_properties").printed
    nid = lambda j, i: 9 * j + i + 1  # noqa: E731
    tris = []
    for s in range(5):
        for i in range(8):
            q = [nid(2 * s, i), nid(2 * s, i + 1), nid(2 * s + 1, i + 1), nid(2 * s + 1, i)]
            tris += [[q[0], q[1], q[2]], [q[0], q[2], q[3]]]
    del d["membranes"]
    d["triangles"] = [{"#": "Kapton strips as plane-stress constant-strain triangles (Reference 5.1), two per 132 x 72 in"
                            " rectangle; t, E, nu of lines 3909-3913; no tension stiffening (line 3907)",
                       "nodes": tris, "E": f"{memb['youngs_modulus'][0]:g} lb/in^2", "nu": float(memb["poisson"][0]),
                       "thickness": f"{memb['thickness'][0]:g} in"}]
    boom = d["beams"][-1]
    boom["#"] = (f"boom along X1, {boom_factor} x the full-boom properties (half model); in plane: EIy = EI_x3, EA;"
                 " no beam-column load (its in-plane effect is below 1e-4, and the NumPy rebuild has none)")
    del boom["axial_force"]
    for b in d["beams"][:-1]:
        b["#"] = b["#"].split(":")[0] + ": in plane EIy = EI_x3 and EA (Table below Figure 5-1); EIz, GJ unused"
    d["title"] = (f"Phase I LMSC rollup array, half wing, in-plane {'symmetric' if symmetric else 'antisymmetric'}"
                  " (NASA CR-112145 5.1.1.2, Table 5-1)")
    d["masses"][0]["#"] = "Table 5-1 weights / 386.088 in/s^2 (translations; the in-plane ones are active)"
    strip_nodes = [nid(j, i) for j in range(10) for i in range(1, 8)]
    sup_nodes = [nid(j, i) for j in range(10) for i in (0, 8)]
    d["boundary"]["active"] = [{"nodes": strip_nodes, "dofs": "x y"}, {"nodes": sup_nodes, "dofs": "x y rz"},
                               {"nodes": list(range(91, 100)), "dofs": "x" if symmetric else "y rz"}]
    d["modes"] = {"n_modes": 60, "participation_point": _q([0.0, 0.0, 0.0], "in")}
    del mem
    return d


# ------------------------------------------------------------------------------------- zero-G LMSC rollup
#: boundary cases of the half-wing models (mirror plane Y = 0 through the boom centreline): active DOFs of
#: (boom nodes, support nodes, strip beads); see the README of ``lmsc-zero-g-array``
ARRAY_CASES = {
    "in_plane_antisymmetric": ("y rz", "x y rz", "y"),
    "in_plane_symmetric": ("x", "x y rz", "y"),
    "out_of_plane_symmetric": ("z ry", "z rx ry", "z"),
    "out_of_plane_antisymmetric": ("rx", "z rx ry", "z"),
}


def _member(mem, name, key):
    rows = [k for k, m in enumerate(mem["member"]) if m == name]
    return [mem.printed[key][k] for k in rows]


def lmsc_zero_g(case: str, boom_factor: float = 0.5, boom_gj: float = 1.0e8) -> dict:
    """Zero-G LMSC rollup array, half wing (section 5.2.3, Tables 5-18, 5-19; README "Model files").

    Node ids are Table 5-19's (1..43, 43 the root); node 44 is the added massless inner-support extremity
    (48, 369) in, the guy wire's anchor. ``boom_gj`` [lb-in^2] (not printed) is calibrated on the first
    out-of-plane antisymmetric mode (Table 5-20, 0.0640 Hz).
    """
    nodes = load_table("lmsc-zero-g-array/table_5_19_nodes").printed
    mem = load_table("lmsc-zero-g-array/table_5_18_members")
    ten = load_table("lmsc-zero-g-array/tensions").printed
    X, Y, W = nodes["X"], nodes["Y"], nodes["weight"]
    ids = [int(n) for n in nodes["node"]] + [44]
    xyz = np.c_[X, Y, nodes["Z"]].tolist() + [[48.0, 369.0, 0.0]]
    at = {(float(x), float(y)): int(n) for n, x, y in zip(nodes["node"], X, Y)}
    at[(48.0, 369.0)] = 44
    xb = sorted({float(x) for x, y in zip(X, Y) if y == 0})  # 0, 48, 216, ..., 1056
    lines = sorted({float(y) for y in Y if y > 0})
    boom_chain = [at[(x, 0.0)] for x in xb]
    (ae_b,), (ei_b,) = _member(mem, "extendible boom (full)", "AE"), _member(mem, "extendible boom (full)", "EI_y")
    f = boom_factor
    t = float(ten["strip_tension"][0])
    boom = {"#": f"extendible boom along X, {f} x Table 5-18 (half model); EIy = EIz = EI_y = EI_z; GJ not printed:"
                 f" {boom_gj:g} lb-in^2 calibrated (README); beam-column compression 5 x {t:g} lb outboard of X = 48",
            "nodes": [[a, b] for a, b in zip(boom_chain[:-1], boom_chain[1:])],
            "EA": f"{f * ae_b:g} lb", "EIy": f"{f * ei_b:g} lb*in^2", "EIz": f"{f * ei_b:g} lb*in^2",
            "GJ": f"{f * boom_gj:g} lb*in^2", "ref": [0, 0, 1],
            "axial_force": _q([0.0] + [-5 * t] * (len(boom_chain) - 2), "lb")}
    beams = [boom]
    ae_o, ei_xo, ei_zo = (_member(mem, "outer support", k) for k in ("AE", "EI_x", "EI_z"))
    gj_o = _member(mem, "outer support", "GJ")[0]
    ae_i, ei_xi, ei_zi, gj_i = (_member(mem, "inner support", k)[0] for k in ("AE", "EI_x", "EI_z", "GJ"))
    for xs, name in ((1056.0, "outer"), (48.0, "inner")):
        ys = [0.0] + lines + ([369.0] if name == "inner" else [])
        chain = [at[(xs, y)] for y in ys]
        conn = [[a, b] for a, b in zip(chain[:-1], chain[1:])]
        if name == "outer":  # Table 5-18: stiffer for Y < 72 (the first element, Y 0..59)
            ae = [ae_o[0]] + [ae_o[1]] * (len(conn) - 1)
            eiz = [ei_zo[0]] + [ei_zo[1]] * (len(conn) - 1)
            eix, gj = ei_xo[0], gj_o
        else:
            ae, eiz, eix, gj = [ae_i] * len(conn), [ei_zi] * len(conn), ei_xi, gj_i
        beams.append({"#": f"{name} support along Y at X = {xs:g} in: EIz = EI_x (out of plane), EIy = EI_z (in plane)",
                      "nodes": conn, "EA": _q(ae, "lb"), "EIz": f"{eix:g} lb*in^2", "EIy": _q(eiz, "lb*in^2"),
                      "GJ": f"{gj:g} lb*in^2", "ref": [0, 0, 1]})
    strings, beads, end_beads = [], [], []
    for y in lines:
        xs = sorted(float(x) for x, yy in zip(X, Y) if yy == y)
        chain = [at[(x, y)] for x in xs]
        strings += [[a, b] for a, b in zip(chain[:-1], chain[1:])]
        beads += chain[1:-1]
        end_beads.append(chain[1])
    guy = ae_g = _member(mem, "guy wire", "AE")[0]
    d = {
        "title": f"Zero-G LMSC rollup array, half wing, {case.replace('_', ' ')} (NASA CR-112145 5.2.3,"
                 " Tables 5-18, 5-19)",
        "model": {"mass": "lumped", "condense_massless": True},
        "nodes": {"ids": ids, "xyz": _q(xyz, "in")},
        "beams": beams,
        "strings": [{"#": f"membrane strips as strings: lateral stiffness from the tension {t:g} lb only (line 4768);"
                          " no axial stiffness (bead X motion not modelled)",
                     "nodes": strings, "tension": f"{t:g} lb"},
                    {"#": f"guy wire, boom tip to the inner-support extremity (assumed (48, 369) in), tension-compression"
                          f" bar at {ten['guy_wire_stiffness_factor'][0]:g} x AE (line 4768); pretension unknown: 0",
                     "nodes": [[at[(1056.0, 0.0)], 44]], "EA": f"{ten['guy_wire_stiffness_factor'][0] * ae_g:g} lb"}],
        "springs": [{"#": "Table 5-18 'membrane strip 3.33 lb/in': out-of-plane spring on the inner end bead of each"
                          " strip (identified from Tables A-5/A-6, README)",
                     "nodes": [[b, "ground"] for b in end_beads], "translation": {"value": [0.0, 0.0, 3.33],
                                                                                  "unit": "lb/in"}}],
        "masses": [{"#": "Table 5-19 weights / 386.088 in/s^2 (boom weights are half the actual: half model)",
                    "nodes": [int(n) for n in nodes["node"]], "mass": _q(W / G_IN, "lb-s^2/in")}],
        "boundary": {"fixed": [{"node": 43, "dofs": "all"}], "active": []},
        "modes": {"n_modes": 50, "participation_point": _q([0.0, 0.0, 0.0], "in")},
    }
    del guy
    b_act, s_act, d_act = ARRAY_CASES[case]
    sup_nodes = sorted({n for c in beams[1:] for e in c["nodes"] for n in e} - set(boom_chain))
    d["boundary"]["active"] = [{"nodes": boom_chain[1:], "dofs": b_act}, {"nodes": sup_nodes, "dofs": s_act},
                               {"nodes": beads, "dofs": d_act}]
    if "out_of_plane" not in case:
        d["springs"] = []
        del d["springs"]
    return d


# ------------------------------------------------------------------------------------ artificial-G array
#: calibrated full-boom torsional stiffness of the LMSC extendible boom [lb-in^2] (Table 5-18 leaves GJ blank):
#: the zero-G out-of-plane antisymmetric mode 1 = 0.0640 Hz (Table 5-20 / A-6) with the half model's GJ/2
BOOM_GJ = 2.84e6
#: estimated axial stiffness of one Kapton strip [lb]: E t w = 450 000 psi x 0.004 in x 72 in (Phase I film
#: properties, lines 3909-3913, and the 72 in strip width); only the beads' X motion depends on it
STRIP_EA = 450000.0 * 0.004 * 72.0


def artificial_g_array(strip_ea: float = STRIP_EA) -> dict:
    """Artificial-G LMSC array, whole wing, both sides of the boom (section 5.2.4, Tables A-14, A-15).

    Node ids are Table A-14's (26 the root). Member properties of the zero-G array (Table 5-18, full boom),
    4 strips at 340 lb (tensions.csv), active DOFs as counted by Table A-15 (README "Model files").
    """
    nodes = load_table("artificial-g-array/table_a_14_nodes").printed
    a15 = load_table("artificial-g-array/table_a_15_model_data").printed
    mem = load_table("lmsc-zero-g-array/table_5_18_members")
    ten = load_table("artificial-g-array/tensions").printed
    fac = load_table("lmsc-zero-g-array/tensions").printed["guy_wire_stiffness_factor"][0]
    X, Y = nodes["X"], nodes["Y"]
    ids = [int(n) for n in nodes["node"]]
    at = {(float(x), float(y)): int(n) for n, x, y in zip(nodes["node"], X, Y)}
    t = float(ten["strip_tension"][0])
    (ae_b,), (ei_b,) = _member(mem, "extendible boom (full)", "AE"), _member(mem, "extendible boom (full)", "EI_y")
    xb = sorted({float(x) for x, y in zip(X, Y) if y == 0})
    bc = [at[(x, 0.0)] for x in xb]
    boom = {"#": f"extendible boom along X (full, Table 5-18); GJ {BOOM_GJ:g} lb-in^2 calibrated on the zero-G array;"
                 f" beam-column compression 4 x {t:g} lb outboard of X = 48 (boom entered with the beam-column"
                 " effect, line 4847)",
            "nodes": [[a, b] for a, b in zip(bc[:-1], bc[1:])], "EA": f"{ae_b:g} lb", "EIy": f"{ei_b:g} lb*in^2",
            "EIz": f"{ei_b:g} lb*in^2", "GJ": f"{BOOM_GJ:g} lb*in^2", "ref": [0, 0, 1],
            "axial_force": _q([0.0] + [-4 * t] * (len(bc) - 2), "lb")}
    ae_o, ei_zo = _member(mem, "outer support", "AE"), _member(mem, "outer support", "EI_z")
    ei_x, gj = _member(mem, "outer support", "EI_x")[0], _member(mem, "outer support", "GJ")[0]
    ae_i, ei_zi = _member(mem, "inner support", "AE")[0], _member(mem, "inner support", "EI_z")[0]
    beams = [boom]
    for xs, name in ((1056.0, "outer"), (48.0, "inner")):
        for sgn in (1.0, -1.0):
            ys = [0.0, 58.5, 130.5] + ([369.0] if name == "inner" else [])
            chain = [at[(xs, sgn * y)] for y in ys]
            conn = [[a, b] for a, b in zip(chain[:-1], chain[1:])]
            if name == "outer":  # Table 5-18: the outer support is stiffer for |Y| < 72 (first element)
                ae, eiz = [ae_o[0]] + [ae_o[1]] * (len(conn) - 1), [ei_zo[0]] + [ei_zo[1]] * (len(conn) - 1)
            else:
                ae, eiz = [ae_i] * len(conn), [ei_zi] * len(conn)
            beams.append({"#": f"{name} support at X = {xs:g} in, {'+' if sgn > 0 else '-'}Y side (Table 5-18)",
                          "nodes": conn, "EA": _q(ae, "lb"), "EIz": f"{ei_x:g} lb*in^2", "EIy": _q(eiz, "lb*in^2"),
                          "GJ": f"{gj:g} lb*in^2", "ref": [0, 0, 1]})
    strings, beads = [], []
    for y in (-130.5, -58.5, 58.5, 130.5):
        chain = [at[(x, y)] for x in (48.0, 300.0, 552.0, 804.0, 1056.0)]
        strings += [[a, b] for a, b in zip(chain[:-1], chain[1:])]
        beads += chain[1:-1]
    dofs = {3: "x y z", 5: "x y z rx rz", 6: "all"}
    act: dict = {}
    for n, nd in zip(a15["node"].astype(int), a15["n_dof"].astype(int)):
        if nd:
            act.setdefault(dofs[nd] if n != 22 else "x z rx ry rz", []).append(int(n))
    d = {
        "title": "Artificial-G LMSC rollup array, one wing (NASA CR-112145 5.2.4, Tables A-14, A-15)",
        "model": {"mass": "lumped", "condense_massless": True},
        "nodes": {"ids": ids, "xyz": _q(np.c_[X, Y, nodes["Z"]], "in")},
        "beams": beams,
        "strings": [{"#": f"4 strips at the spin tension {t:g} lb (held for all spin rates, line 4917), 3 beads each;"
                          f" axial stiffness estimated {strip_ea:g} lb (E t w of the Phase I film, README)",
                     "nodes": strings, "tension": f"{t:g} lb", "EA": f"{strip_ea:g} lb"},
                    {"#": f"guy wires boom tip -> both inner-support extremities, {fac:g} x AE (as line 4768)",
                     "nodes": [[21, 22], [21, 23]], "EA": f"{fac * _member(mem, 'guy wire', 'AE')[0]:g} lb"}],
        "masses": [{"#": "Table A-14 masses (lb-s^2/in), translations",
                    "nodes": ids, "mass": _q(nodes["mass"], "lb-s^2/in")}],
        "boundary": {"fixed": [{"node": 26, "dofs": "all"}],
                     "active": [{"nodes": v, "dofs": k} for k, v in act.items()]},
        "spin": {"axis": [0.0, 0.0, 1.0], "point": _q([0.0, 0.0, 0.0], "in"), "prestress": False,
                 "rotational_centrifugal": False},
        "modes": {"n_modes": 50, "participation_point": _q([0.0, 0.0, 0.0], "in")},
    }
    return d


# --------------------------------------------------------------------------------------------- NAR station
#: calibrated bending rigidity of every module beam (core and the eight common modules) [lb-in^2]: NAR's
#: Figure 5-48 is missing; fitted with NAR_GJ_CORE so that modes 8/9 (mean 2.27809 Hz) and 7 (1.557577 Hz,
#: Table 5-15) are reproduced (README "Model files", calibration)
NAR_EI_MODULE = 9.4964e11
#: calibrated factor on the thin-shell torsional rigidity of the core-module beams (mode 7, ring torsion)
NAR_GJ_CORE = 0.53920
#: equivalent thin-walled cylinder of the modules: aluminium E, G [lb/in^2] and radius [in] (14 ft diameter,
#: assumption); with EI = E pi r^3 t they give EA = 2 E pi r t, GJ = 2 G pi r^3 t, shear area GA = G pi r t
SHELL_E, SHELL_G, SHELL_R = 1.0e7, 3.85e6, 84.0


def _shell(ei: float, gj_factor: float = 1.0) -> dict:
    t = ei / (SHELL_E * np.pi * SHELL_R**3)
    ga = SHELL_G * np.pi * SHELL_R * t
    return {"EA": f"{2 * SHELL_E * np.pi * SHELL_R * t:.6g} lb", "EIy": f"{ei:.6g} lb*in^2",
            "EIz": f"{ei:.6g} lb*in^2", "GJ": f"{gj_factor * 2 * SHELL_G * np.pi * SHELL_R**3 * t:.6g} lb*in^2",
            "GAy": f"{ga:.6g} lb", "GAz": f"{ga:.6g} lb"}


def _power_boom(chain, what) -> dict:
    pb = load_table("nar-zero-g-station/power_boom_rigidities").printed
    return {"#": f"{what}: Figure 5-48 EI = {pb['EI'][0]:g} lb-in^2 (both planes), GJ = {pb['GJ'][0]:g} lb-in^2,"
                 f" shear AG = {pb['AG'][0]:g} lb; EA not printed (1e12 lb, axially rigid: assumption)",
            "nodes": [[a, b] for a, b in zip(chain[:-1], chain[1:])], "EA": "1e12 lb",
            "EIy": f"{pb['EI'][0]:g} lb*in^2", "EIz": f"{pb['EI'][0]:g} lb*in^2", "GJ": f"{pb['GJ'][0]:g} lb*in^2",
            "GAy": f"{pb['AG'][0]:g} lb", "GAz": f"{pb['AG'][0]:g} lb", "ref": [0, 0, 1]}


def nar_zero_g_station(ei_module: float = NAR_EI_MODULE, gj_core: float = NAR_GJ_CORE) -> dict:
    """Zero-G NAR modular station, free-free (section 5.2.1, Table 5-14, Figure 5-48; README "Model files").

    Node ids are Table 5-14's. Core axis 24-22-21-23-27-31-35-39 (X = 0..480 in), power boom 39-43-47, eight
    arms (one common module each) from the ring nodes 21 (X = 120) and 31 (X = 360) through the massless
    docking-port nodes at 72 in to the module nodes at 132, 252, 372, 492 in.
    """
    n = load_table("nar-zero-g-station/table_5_14_nodes").printed
    ids = [int(k) for k in n["node"]]
    xyz = np.c_[n["X"], n["Y"], n["Z"]]
    at = {tuple(p): i for i, p in zip(ids, xyz.tolist())}
    core = [24, 22, 21, 23, 27, 31, 35, 39]
    beams = [{"#": f"core module axis, thin-shell beam: EI {ei_module:.6g} lb-in^2 (calibrated), GJ x {gj_core:g}"
                   " (calibrated), EA and GA from the same shell (README)",
              "nodes": [[a, b] for a, b in zip(core[:-1], core[1:])], "ref": [0, 0, 1], **_shell(ei_module, gj_core)},
             _power_boom([39, 43, 47], "power boom")]
    arms = []
    for x, ring in ((120.0, 21), (360.0, 31)):
        for ax, name in ((1, "Y"), (2, "Z")):
            for sg in (1.0, -1.0):
                ch = [ring]
                for r in (72.0, 132.0, 252.0, 372.0, 492.0):
                    p = [x, 0.0, 0.0]
                    p[ax] = sg * r
                    ch.append(at[tuple(p)])
                arms += [[a, b] for a, b in zip(ch[:-1], ch[1:])]
    beams.append({"#": "eight arms (docking port + common module), the same thin-shell beam as the core (GJ x 1)",
                  "nodes": arms, "ref": [1, 0, 0], **_shell(ei_module)})
    return {
        "title": "Zero-G NAR modular space station, free-free (NASA CR-112145 5.2.1, Table 5-14, Figure 5-48)",
        "model": {"mass": "lumped", "condense_massless": True},
        "nodes": {"ids": ids, "xyz": _q(xyz, "in")},
        "beams": beams,
        "masses": [{"#": "Table 5-14 masses (translations); module torsion inertias not printed: none",
                    "nodes": ids, "mass": _q(n["mass"], "lb-s^2/in")}],
        "modes": {"n_modes": 50, "participation_point": _q([0.0, 0.0, 0.0], "in")},
    }


# ------------------------------------------------------------------------------------ artificial-G station
#: calibrated bending rigidity of the artificial-G power and extended booms [lb-in^2] (thin-shell ratios for
#: EA, GJ, GA): the text says only that they differ from Figure 5-48 (line 4587); fitted to A-8 mode 7
AG_EI_BOOM = 1.97459e11


def artificial_g_station(ei_module: float = NAR_EI_MODULE, gj_core: float = NAR_GJ_CORE,
                         ei_boom: float = AG_EI_BOOM) -> dict:
    """Artificial-G station, free-free (section 5.2.2, Tables A-9, A-10; README "Model files").

    Node ids are Table A-9's. Modules and core "similar to the zero-G modules" (line 4587): the NAR calibration
    is reused unchanged. Power boom 14-15-16 and extended boom 16-17: "except for the power boom and extended
    boom" (line 4587), so not Figure 5-48's; one thin-shell beam ``ei_boom`` calibrated on A-8 mode 7.
    """
    n = load_table("artificial-g-station/table_a_9_nodes").printed
    a10 = load_table("artificial-g-station/table_a_10_model_data").printed
    ids = [int(k) for k in n["node"]]
    core = [11, 10, 9, 12, 13, 14]
    arms = [[9, 7], [7, 5], [5, 3], [3, 1], [9, 8], [8, 6], [6, 4], [4, 2]]
    inertia = np.nan_to_num(np.c_[a10["I_x"], a10["I_y"], a10["I_z"]])
    massed = [i for i, m in zip(ids, n["mass"]) if m > 0]
    keep = [k for k, m in enumerate(n["mass"]) if m > 0]
    return {
        "title": "Artificial-G space station, free-free (NASA CR-112145 5.2.2, Tables A-9, A-10)",
        "model": {"mass": "lumped", "condense_massless": True},
        "nodes": {"ids": ids, "xyz": _q(np.c_[n["X"], n["Y"], n["Z"]], "in")},
        "beams": [{"#": "core axis X = 0..480 in, the NAR core beam (calibrated there, used unchanged)",
                   "nodes": [[a, b] for a, b in zip(core[:-1], core[1:])], "ref": [0, 0, 1],
                   **_shell(ei_module, gj_core)},
                  {"#": "two common modules along +-Y from node 9 through the docking ports 7/8 (NAR arm beam)",
                   "nodes": arms, "ref": [1, 0, 0], **_shell(ei_module)},
                  {"#": f"power boom 14-15-16 and extended boom 16-17 (not Figure 5-48's, line 4587): thin-shell"
                        f" beam EI {ei_boom:.6g} lb-in^2 calibrated on A-8 mode 7 (README)",
                   "nodes": [[14, 15], [15, 16], [16, 17]], "ref": [0, 0, 1], **_shell(ei_boom)}],
        "masses": [{"#": "Table A-9 masses and Table A-10 inertias (I_y of the modules about their axis Y,"
                         " I_x of the core/boom nodes about X; '--' = 0)",
                    "nodes": massed, "mass": _q(n["mass"][keep], "lb-s^2/in"),
                    "inertia": _q(inertia[keep], "lb-s^2-in")}],
        "spin": {"axis": [0.0, 0.0, 1.0], "point": _q([0.0, 0.0, 0.0], "in"), "prestress": False,
                 "rotational_centrifugal": False},
        "modes": {"n_modes": 50, "participation_point": _q([0.0, 0.0, 0.0], "in")},
    }



# --------------------------------------------------------------------------------------- Boeing foldout
#: calibrated overall dimensions of the foldout wing (Figures 5-30/5-33 missing) [in]: total length of the six
#: main panels along the wing (bay lengths in the ratio of the panel weights, Table 5-7) fitted to Table 5-8
#: mode 1 (0.0344 Hz); panel width (all 30 panels equally wide, "varying lengths", line 4199) fitted to Table
#: 5-9 mode 1 (0.1184 Hz). See data/structures/boeing-foldout/README.md, "Model files".
FOLDOUT_LENGTH = 1371.054
FOLDOUT_WIDTH = 98.6324
#: the four symmetry cases of the half wing: active DOFs of the nodes on the symmetry line Y = 0 (centre spar)
#: and of all other nodes
FOLDOUT_CASES = {
    "out_of_plane_symmetric": ("z ry", "z rx ry"),
    "out_of_plane_antisymmetric": ("rx", "z rx ry"),
    "in_plane_symmetric": ("x", "x y rz"),
    "in_plane_antisymmetric": ("y rz", "x y rz"),
}


def foldout_layout(length: float = FOLDOUT_LENGTH, width: float = FOLDOUT_WIDTH):
    """Node layout and beams of the Boeing foldout half wing (section 5.1.2.1; README "Model files").

    X along the wing from the tunnel attachment (X = 0, main panel 1) to the tip (main panel 6), Y across from
    the centre longitudinal spar (Y = 0, symmetry line) through the main half panel (0..w/2), subpanel B
    (w/2..3w/2) and subpanel A (3w/2..5w/2); Z normal. Every panel: rectangular frame, lateral and longitudinal
    spar through the centre, X diagonals corner-centre (nodes at corners, mid-edges and centre). Node ids:
    Table 5-7's where the report gives a mass (reconstructed from the weights, README), 98 the root node on
    the symmetry line, 101.. for the massless mid-edge nodes (our numbering).

    Returns ``(ids, xyz [in], beams: list of (id_i, id_j, member, factor), masses: {id: lb})``; ``member`` is a
    Figure 5-32 row, ``factor`` multiplies its stiffness (0.5 on the symmetry line).
    """
    w7 = load_table("boeing-foldout/table_5_7_nodal_weights").printed
    weight = dict(zip(w7["node"].astype(int), w7["weight"]))
    # panel weight of each bay from its subpanel centre (1/4 of the panel): bays from the root (panel 1) out
    wb = np.array([4 * weight[16 * r + 8] for r in range(5, -1, -1)])
    xs = np.r_[0.0, np.cumsum(wb / wb.sum() * length)]
    w = width
    ys = {"sym": 0.0, "mb": w / 2, "b": w, "ba": 1.5 * w, "a": 2 * w, "out": 2.5 * w}
    pos: dict = {}
    ids: dict = {}
    nxt = [101]

    def node(key, x, y, rid=None):
        if key not in ids:
            if rid is None:
                rid, nxt[0] = nxt[0], nxt[0] + 1
            ids[key], pos[key] = rid, (x, y)
        return ids[key]

    # report node ids (bay r = 0 at the tip .. 5 at the root; b = 5 - r our index from the root)
    for r in range(6):
        b = 5 - r
        tip, root = b + 1, b  # bay boundary index of the tip-side and root-side end of bay b
        xm = 0.5 * (xs[b] + xs[b + 1])
        if r == 0:
            node(("h", tip, "mb"), xs[tip], ys["mb"], 5)
            node(("s", b, tip, "out"), xs[tip], ys["out"], 1)
            node(("s", b, tip, "ba"), xs[tip], ys["ba"], 3)
        else:
            node(("s", b, tip, "out"), xs[tip], ys["out"], 16 * r + 3)
            node(("s", b, tip, "ba"), xs[tip], ys["ba"], 16 * r + 5)
        node(("m", b, "a"), xm, ys["a"], 16 * r + 8)
        node(("m", b, "b"), xm, ys["b"], 16 * r + 10)
        node(("m", b, "sym"), xm, ys["sym"], 16 * r + 12)
        node(("s", b, root, "out"), xs[root], ys["out"], 16 * r + 13)
        node(("s", b, root, "ba"), xs[root], ys["ba"], 16 * r + 15)
        node(("h", root, "mb"), xs[root], ys["mb"], 16 * r + 17)
    node(("h", 0, "sym"), 0.0, 0.0, 98)
    beams = []

    def nd(b, k, yk):
        """Node at bay boundary k of bay b (shared by the main panels for y <= w/2, per bay outboard)."""
        return node(("h", k, yk) if yk in ("sym", "mb") else ("s", b, k, yk), xs[k], ys[yk])

    def mid(b, yk):
        return node(("m", b, yk), 0.5 * (xs[b] + xs[b + 1]), ys[yk])

    for b in range(6):
        for y0, yc, y1 in (("sym", "sym", "mb"), ("mb", "b", "ba"), ("ba", "a", "out")):
            main = y0 == "sym"
            c = mid(b, yc)
            corners = [nd(b, k, y) for k in (b, b + 1) for y in (y0, y1)]
            if main:  # main half panel: centre on the symmetry line
                for k in (b, b + 1):
                    beams.append((nd(b, k, "sym"), nd(b, k, "mb"), "spars and end frames", 1.0))  # end frame
                beams += [(nd(b, b, "sym"), c, "spars and end frames", 0.5),  # centre spar, half stiffness
                          (c, nd(b, b + 1, "sym"), "spars and end frames", 0.5),
                          (c, mid(b, "mb"), "spars and end frames", 1.0)]  # lateral spar (half)
                beams += [(nd(b, b, y1), mid(b, y1), "spars and end frames", 1.0),  # outer side frame
                          (mid(b, y1), nd(b, b + 1, y1), "spars and end frames", 1.0)]
            else:
                for k in (b, b + 1):  # end frames through the mid-end nodes; longitudinal spar
                    e = node(("s", b, k, yc), xs[k], ys[yc])
                    beams += [(nd(b, k, y0), e, "spars and end frames", 1.0),
                              (e, nd(b, k, y1), "spars and end frames", 1.0),
                              (e, c, "spars and end frames", 1.0)]
                for y in (y0, y1):  # side frames (merged with the neighbour's on a hinge line) and lateral spar
                    beams += [(nd(b, b, y), mid(b, y), "spars and end frames", 1.0),
                              (mid(b, y), nd(b, b + 1, y), "spars and end frames", 1.0),
                              (mid(b, y), c, "spars and end frames", 1.0)]
            for cn in corners:
                if pos[[k for k, v in ids.items() if v == cn][0]][1] > 0.0:
                    beams.append((c, cn, "diagonals", 1.0))
    keys = sorted(ids, key=lambda k: ids[k])
    out_ids = [ids[k] for k in keys]
    xyz = [[pos[k][0], pos[k][1], 0.0] for k in keys]
    return out_ids, xyz, beams, weight


def boeing_foldout(case: str, length: float = FOLDOUT_LENGTH, width: float = FOLDOUT_WIDTH) -> dict:
    """Boeing foldout panel array, half wing, one symmetry case (section 5.1.2; README "Model files")."""
    ids, xyz, beams, weight = foldout_layout(length, width)
    mp = load_table("boeing-foldout/figure_5_32_member_properties")
    props = {m: {k: mp.printed[k][i] for k in mp.printed} for i, m in enumerate(mp["member"])}
    groups = []
    for (member, fac) in sorted({(m, f) for _, _, m, f in beams}):
        p = props[member]
        conn = [[i, j] for i, j, m, f in beams if m == member and f == fac]
        groups.append({"#": f"Figure 5-32 {member}{' (centre spar on the symmetry line: half stiffness)' if fac != 1 else ''}:"
                            " EIz = E I_x1 (out of plane, ref z -> local y = Z), EIy = E I_x3 (in plane), GJ = G J",
                       "nodes": conn, "EA": f"{fac * p['E'] * p['A']:g} lb", "EIz": f"{fac * p['E'] * p['I_x1']:g} lb*in^2",
                       "EIy": f"{fac * p['E'] * p['I_x3']:g} lb*in^2", "GJ": f"{fac * p['G'] * p['J']:g} lb*in^2",
                       "ref": [0, 0, 1]})
    sym_nodes = [i for i, p in zip(ids, xyz) if p[1] == 0.0 and i != 98]
    other = [i for i, p in zip(ids, xyz) if p[1] != 0.0 and i != 97]
    s_act, o_act = FOLDOUT_CASES[case]
    massed = sorted(weight)
    return {
        "title": f"Boeing foldout panel array, half wing, {case.replace('_', ' ')} (NASA CR-112145 5.1.2,"
                 " Table 5-7, Figure 5-32; geometry reconstructed, README)",
        "model": {"mass": "lumped", "condense_massless": True},
        "nodes": {"ids": ids, "xyz": _q(xyz, "in")},
        "beams": groups,
        "masses": [{"#": "Table 5-7 weights / 386.088 in/s^2 (translations only)",
                    "nodes": massed, "mass": _q(np.array([weight[k] for k in massed]) / G_IN, "lb-s^2/in")}],
        "boundary": {"fixed": [{"nodes": [97, 98], "dofs": "all"}],
                     "active": [{"nodes": sym_nodes, "dofs": s_act}, {"nodes": other, "dofs": o_act}]},
        "modes": {"n_modes": 60, "participation_point": _q([0.0, 0.0, 0.0], "in")},
    }


def foldout_frequencies(case: str, length: float, width: float) -> np.ndarray:
    """Frequencies [Hz] of one case through the SciPy reference (used by the calibration)."""
    import tomllib

    from stariss_jax.reference import structures_ref as ref
    from stariss_jax.structures import io

    spec = io.spec_from_dict(tomllib.loads(to_toml(boeing_foldout(case, length, width))))
    return ref.modes_ref(spec)[0] / (2 * np.pi)


def calibrate_foldout(f_sym1: float = 0.0344, f_anti1: float = 0.1184, iters: int = 8):
    """Fit (length, width) [in] to Table 5-8 mode 1 and Table 5-9 mode 1 by Newton on log-log sensitivities."""
    x = np.log([FOLDOUT_LENGTH, FOLDOUT_WIDTH])
    target = np.log([f_sym1, f_anti1])
    for _ in range(iters):
        g = lambda x_: np.log([foldout_frequencies("out_of_plane_symmetric", *np.exp(x_))[0],  # noqa: E731
                               foldout_frequencies("out_of_plane_antisymmetric", *np.exp(x_))[0]])
        f0 = g(x)
        J = np.column_stack([(g(x + h) - f0) / 1e-4 for h in np.eye(2) * 1e-4])
        x = x - np.linalg.solve(J, f0 - target)
        if np.max(np.abs(f0 - target)) < 1e-7:
            break
    return np.exp(x)


BUILDERS = {
    ("phase1-rollup", "out_of_plane_symmetric"): lambda: phase1_out_of_plane(True),
    ("phase1-rollup", "out_of_plane_antisymmetric"): lambda: phase1_out_of_plane(False),
    ("phase1-rollup", "in_plane_symmetric"): lambda: phase1_in_plane(True),
    ("phase1-rollup", "in_plane_antisymmetric"): lambda: phase1_in_plane(False),
    **{("lmsc-zero-g-array", c): (lambda c=c: lmsc_zero_g(c, boom_gj=BOOM_GJ)) for c in ARRAY_CASES},
    ("artificial-g-array", "model"): artificial_g_array,
    ("nar-zero-g-station", "model"): nar_zero_g_station,
    ("artificial-g-station", "model"): artificial_g_station,
    **{("boeing-foldout", c): (lambda c=c: boeing_foldout(c)) for c in FOLDOUT_CASES},
}

HEADER = """Generated by studies/build_structure_models.py from the CSVs of this folder (do not edit by hand).
Sources, layout and every assumption: README.md of this folder, section "Model files". Units as in the report."""


def main(only=None) -> list[Path]:
    written = []
    for (folder, case), build in BUILDERS.items():
        if only and folder not in only:
            continue
        path = DATA / folder / f"{case}.toml"
        path.write_text(to_toml(build(), HEADER))
        written.append(path)
    return written


if __name__ == "__main__":
    import sys

    for p in main(sys.argv[1:] or None):
        print(p)
