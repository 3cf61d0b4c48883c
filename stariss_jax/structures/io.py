"""Structure TOML files: loading (units converted once, errors name the field) and the plain-data spec.

A structure file is read into a *spec*: a plain dict of NumPy arrays in SI with 0-based node indices, which
both :func:`structure_from_spec` (JAX model) and :mod:`stariss_jax.reference.structures_ref` (SciPy
reference) consume. Format (every dimensional number carries its unit, ``"<number> <unit>"`` or
``{value = number|array, unit = "..."}``; see ``docs/structures.md`` and ``data/structures/examples/``)::

    title = "..."
    [model]
    mass = "lumped"            # or "consistent"
    condense_massless = true
    [nodes]
    ids = [0, 1, 2]            # labels used everywhere below (report node numbers); default 0..n-1
    xyz = {value = [[0, 0, 0], [10, 0, 0], [20, 0, 0]], unit = "in"}
    [[beams]]                  # any number of groups; properties scalar or one per element
    nodes = [[0, 1], [1, 2]]
    EA = "1e9 lb"
    EIy = "1e7 lb*in^2"        # about local y; EIz about local z; GJ torsion
    EIz = "1e7 lb*in^2"
    GJ = "1e7 lb*in^2"
    ref = [0, 0, 1]            # orientation vector (local y in the plane of the axis and ref)
    mass_per_length = "0.01 lb-s^2/in^2"     # optional; also polar_inertia_per_length ("lb-s^2"),
    axial_force = "-50 lb"     # optional pre-load, tension positive; GAy/GAz optional shear stiffness "lb"
    [[rods]] / [[strings]]     # nodes, EA ("lb"), tension ("lb"), mass_per_length
    [[membranes]]              # nodes = [[n1, n2, n3, n4]], tension_per_width ("lb/in"), mass_per_area
    [[triangles]]              # plane-stress CST: nodes = [[n1, n2, n3]], E ("lb/in^2"), nu (bare number),
                               # thickness ("in"), mass_per_area, stress_resultant ("lb/in", 3: N11 N22 N12)
    [[masses]]                 # nodes, mass ("lb-s^2/in"), inertia ("lb-s^2-in": scalar, [3] or [3][3])
    [[springs]]                # nodes = [[i, j]] (j = "ground"), translation ("lb/in", 3), rotation ("lb*in/rad", 3)
    [[rigid_links]]            # master = id, slaves = [ids]
    [boundary]
    fixed = [{node = 0, dofs = "all"}]         # dofs: "all", "translations", "rotations" or "x y z rx ry rz"
    active = [{nodes = [1, 2], dofs = "z ry"}]  # restrict nodes to these DOFs
    [spin]                     # used by `stariss-jax modes --spin-rpm`
    axis = [0, 0, 1]
    point = {value = [0, 0, 0], unit = "in"}
    prestress = false
    rotational_centrifugal = true
    [modes]
    n_modes = 10
    damping = 0.005            # modal damping ratio for the simulation's modal data
    participation_point = {value = [0, 0, 0], unit = "in"}
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from stariss_jax.units import UnitError, quantity_to_si

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

__all__ = ["StructureFileError", "load_spec", "spec_from_dict", "structure_from_spec", "load_structure"]


class StructureFileError(ValueError):
    """A structure file with a missing, malformed or inconsistent field; the message names the field."""


_GROUPS = {
    # group: {field: (unit expression for the dimension, default or None = required, per-element shape)}
    "beams": {
        "EA": ("N", None, ()), "EIy": ("N*m^2", None, ()), "EIz": ("N*m^2", None, ()), "GJ": ("N*m^2", None, ()),
        "GAy": ("N", np.inf, ()), "GAz": ("N", np.inf, ()), "mass_per_length": ("kg/m", 0.0, ()),
        "polar_inertia_per_length": ("kg*m", 0.0, ()), "axial_force": ("N", 0.0, ()),
    },
    "rods": {"EA": ("N", 0.0, ()), "tension": ("N", 0.0, ()), "mass_per_length": ("kg/m", 0.0, ())},
    "membranes": {"tension_per_width": ("N/m", None, ()), "mass_per_area": ("kg/m^2", 0.0, ())},
    "triangles": {"E": ("N/m^2", None, ()), "nu": (None, None, ()), "thickness": ("m", None, ()),
                  "mass_per_area": ("kg/m^2", 0.0, ()), "stress_resultant": ("N/m", 0.0, (3,))},
}


def _q(value, field, expect, n=None, shape=()):
    try:
        a = quantity_to_si(value, field, expect)
    except UnitError as exc:
        raise StructureFileError(str(exc)) from exc
    if n is None:
        return a
    try:
        return np.broadcast_to(a, (n,) + shape).astype(float).copy()
    except ValueError as exc:
        raise StructureFileError(f"field '{field}': shape {a.shape} does not fit {n} elements of shape {shape}") from exc


def _ids_to_index(ids, id_map, field):
    out = []
    for v in np.ravel(ids).tolist() if not isinstance(ids, (int, str)) else [ids]:
        if v not in id_map:
            raise StructureFileError(f"field '{field}': unknown node id {v!r}")
        out.append(id_map[v])
    return out


def spec_from_dict(d: dict, source: str = "<dict>") -> dict:
    """Parse a structure description (the TOML dict) into the SI spec. See module docstring.

    Raises:
        StructureFileError: naming the offending field.
    """
    spec: dict = {"title": str(d.get("title", Path(source).stem)), "source": source}
    model = d.get("model", {})
    mass_kind = model.get("mass", "lumped")
    if mass_kind not in ("lumped", "consistent"):
        raise StructureFileError(f"field 'model.mass': '{mass_kind}' is not 'lumped' or 'consistent'")
    spec["lumped"] = mass_kind == "lumped"
    spec["condense_massless"] = bool(model.get("condense_massless", True))
    if "nodes" not in d or "xyz" not in d["nodes"]:
        raise StructureFileError("field 'nodes.xyz' is required (node positions with a unit)")
    X = _q(d["nodes"]["xyz"], "nodes.xyz", "m")
    if X.ndim != 2 or X.shape[1] != 3:
        raise StructureFileError(f"field 'nodes.xyz': expected a list of [x, y, z], got shape {X.shape}")
    n = X.shape[0]
    ids = list(d["nodes"].get("ids", range(n)))
    if len(ids) != n or len(set(ids)) != n:
        raise StructureFileError(f"field 'nodes.ids': need {n} distinct labels, got {len(ids)}")
    id_map = {v: k for k, v in enumerate(ids)}
    spec["nodes"], spec["node_ids"] = X, ids

    for grp, fields in _GROUPS.items():
        tables = list(d.get(grp, []))
        if grp == "rods":
            tables += list(d.get("strings", []))
        if not tables:
            spec[grp] = None
            continue
        acc: dict = {"conn": []}
        for t_i, t in enumerate(tables):
            where = f"{grp}[{t_i}]"
            if "nodes" not in t:
                raise StructureFileError(f"field '{where}.nodes' is required")
            k = {"membranes": 4, "triangles": 3}.get(grp, 2)
            conn = np.asarray(t["nodes"], dtype=object).reshape(-1, k) if np.size(t["nodes"]) % k == 0 else None
            if conn is None:
                raise StructureFileError(f"field '{where}.nodes': expected a list of {k}-node lists")
            conn = np.array([_ids_to_index(c, id_map, f"{where}.nodes") for c in conn.tolist()], dtype=int)
            ne = conn.shape[0]
            acc["conn"].append(conn)
            for f, (unit, default, shp) in fields.items():
                if f in t:
                    val = _q(t[f], f"{where}.{f}", unit, ne, shp)
                elif default is None:
                    raise StructureFileError(f"field '{where}.{f}' is required"
                                             + (f" (unit like '{unit}')" if unit else " (a bare number)"))
                else:
                    val = np.full((ne,) + shp, default, dtype=float)
                acc.setdefault(f, []).append(val)
            if grp == "beams":
                ref = np.broadcast_to(np.asarray(t.get("ref", [0.0, 0.0, 1.0]), dtype=float), (ne, 3))
                acc.setdefault("ref", []).append(ref.copy())
                e = X[conn[:, 1]] - X[conn[:, 0]]
                crs = np.linalg.norm(np.cross(e, ref), axis=1)
                if np.any(crs <= 1e-9 * np.linalg.norm(e, axis=1) * np.linalg.norm(ref, axis=1)):
                    raise StructureFileError(f"field '{where}.ref': parallel to an element axis")
        spec[grp] = {f: np.concatenate(v) for f, v in acc.items()}

    tables = list(d.get("masses", []))
    if tables:
        nodes, mass, inertia = [], [], []
        for t_i, t in enumerate(tables):
            where = f"masses[{t_i}]"
            idx = _ids_to_index(t.get("nodes", []), id_map, f"{where}.nodes")
            k = len(idx)
            nodes += idx
            mass.append(_q(t.get("mass", "0 kg"), f"{where}.mass", "kg", k))
            if "inertia" in t:
                I = _q(t["inertia"], f"{where}.inertia", "kg*m^2")
                if I.ndim == 0 or (I.ndim == 1 and I.shape[0] == k and k != 3):
                    I = np.broadcast_to(I, (k,))[:, None, None] * np.eye(3)
                elif I.shape == (3,):
                    I = np.broadcast_to(np.diag(I), (k, 3, 3))
                elif I.shape == (k, 3):
                    I = np.array([np.diag(r) for r in I])
                elif I.shape == (3, 3):
                    I = np.broadcast_to(I, (k, 3, 3))
                elif I.shape != (k, 3, 3):
                    raise StructureFileError(f"field '{where}.inertia': shape {I.shape} not understood")
            else:
                I = np.zeros((k, 3, 3))
            inertia.append(np.array(I, dtype=float))
        spec["masses"] = {"nodes": np.array(nodes, dtype=int), "mass": np.concatenate(mass),
                          "inertia": np.concatenate(inertia)}
    else:
        spec["masses"] = None

    tables = list(d.get("springs", []))
    if tables:
        conn, stiff = [], []
        for t_i, t in enumerate(tables):
            where = f"springs[{t_i}]"
            pairs = t.get("nodes")
            if pairs is None:
                raise StructureFileError(f"field '{where}.nodes' is required")
            for p in np.asarray(pairs, dtype=object).reshape(-1, 2).tolist():
                i = _ids_to_index(p[0], id_map, f"{where}.nodes")[0]
                j = -1 if p[1] == "ground" else _ids_to_index(p[1], id_map, f"{where}.nodes")[0]
                kt = _q(t.get("translation", "0 N/m"), f"{where}.translation", "N/m", 1, (3,))[0]
                kr = _q(t.get("rotation", "0 N*m/rad"), f"{where}.rotation", "N*m/rad", 1, (3,))[0]
                conn.append((i, j))
                stiff.append(np.r_[kt, kr])
        spec["springs"] = {"conn": np.array(conn, dtype=int), "stiffness": np.array(stiff)}
    else:
        spec["springs"] = None

    links = []
    for t_i, t in enumerate(d.get("rigid_links", [])):
        where = f"rigid_links[{t_i}]"
        if "master" not in t or "slaves" not in t:
            raise StructureFileError(f"fields '{where}.master' and '{where}.slaves' are required")
        m = _ids_to_index(t["master"], id_map, f"{where}.master")[0]
        links += [(m, s_) for s_ in _ids_to_index(t["slaves"], id_map, f"{where}.slaves")]
    spec["links"] = links

    bnd = d.get("boundary", {})
    fixed = []
    for t_i, t in enumerate(bnd.get("fixed", [])):
        where = f"boundary.fixed[{t_i}]"
        nodes_ = t.get("nodes", t.get("node"))
        if nodes_ is None:
            raise StructureFileError(f"field '{where}.node' is required")
        for i in _ids_to_index(nodes_, id_map, f"{where}.node"):
            fixed.append((i, t.get("dofs", "all")))
    active = {}
    for t_i, t in enumerate(bnd.get("active", [])):
        where = f"boundary.active[{t_i}]"
        for i in _ids_to_index(t.get("nodes", t.get("node", [])), id_map, f"{where}.nodes"):
            active[i] = t.get("dofs", "all")
    spec["fixed"], spec["active"] = fixed, active

    sp = d.get("spin", {})
    spec["spin"] = {
        "axis": np.asarray(sp.get("axis", [0.0, 0.0, 1.0]), dtype=float),
        "point": _q(sp["point"], "spin.point", "m") if "point" in sp else np.zeros(3),
        "prestress": bool(sp.get("prestress", False)),
        "rotational_centrifugal": bool(sp.get("rotational_centrifugal", True)),
    }
    md = d.get("modes", {})
    spec["modes"] = {
        "n_modes": int(md["n_modes"]) if "n_modes" in md else None,
        "damping": float(md.get("damping", 0.0)),
        "participation_point": (_q(md["participation_point"], "modes.participation_point", "m")
                                if "participation_point" in md else None),
    }
    return spec


def load_spec(path) -> dict:
    """Read a structure TOML file into the SI spec (see module docstring).

    Raises:
        FileNotFoundError; StructureFileError (malformed TOML or fields, naming the field).
    """
    path = Path(path)
    try:
        d = tomllib.loads(path.read_text())
    except tomllib.TOMLDecodeError as exc:
        raise StructureFileError(f"{path}: not valid TOML: {exc}") from exc
    return spec_from_dict(d, str(path))


def structure_from_spec(spec: dict):
    """Build the JAX :class:`assembly.Structure` from a spec (:func:`load_spec`)."""
    from stariss_jax.structures import assembly as asm

    def grp(name, cls, conn_key="conn", **ren):
        g = spec.get(name)
        if g is None:
            return None
        kw = {k: v for k, v in g.items() if k != conn_key}
        return cls([tuple(c) for c in g[conn_key].tolist()], **kw)

    masses = None
    if spec.get("masses") is not None:
        m = spec["masses"]
        masses = asm.PointMasses(m["nodes"].tolist(), m["mass"], m["inertia"])
    springs = None
    if spec.get("springs") is not None:
        springs = asm.Springs([tuple(c) for c in spec["springs"]["conn"].tolist()], spec["springs"]["stiffness"])
    return asm.make_structure(
        spec["nodes"], beams=grp("beams", asm.Beams), rods=grp("rods", asm.Rods),
        membranes=grp("membranes", asm.Membranes), triangles=grp("triangles", asm.Triangles), masses=masses, springs=springs, links=spec["links"],
        fixed=spec["fixed"], active=spec["active"], lumped=spec["lumped"],
        condense_massless=spec["condense_massless"], node_ids=spec["node_ids"])


def load_structure(path):
    """``(Structure, spec)`` from a structure TOML file."""
    spec = load_spec(path)
    return structure_from_spec(spec), spec
