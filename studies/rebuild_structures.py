"""Rebuild two of the report's rollup-array models from the transcribed data and compare with its tables.

Provisional study: the finite-element API of ``stariss_jax.structures`` was not on its branch during this work,
so the script assembles small NumPy models directly from ``data/structures``. Replace the assembly by the
structures API (and a ``model.toml`` per folder) once it exists; the comparisons stay.

1. Phase I LMSC rollup array, out of plane (NASA CR-112145 section 5.1.1, Tables 5-1..5-3, 5-5): see
   :func:`phase1_out_of_plane` and ``data/structures/phase1-rollup/README.md`` for the topology.
2. Zero-G LMSC rollup array, in-plane antisymmetric (section 5.2.3, Tables 5-18, 5-19, A-3): half wing, one side
   of the extendible boom:

- boom: Euler-Bernoulli beam along X with nodes at X = 0 (root, clamped), 48, 216, ..., 1056 in; in-plane
  bending EI_z of Table 5-18 halved (the half model carries half the boom, as its weights, Table 5-19 note);
  optional beam-column compression P by the strip tensions (5 x 22.2 lb per half wing between X = 48 and 1056);
- supports: rigid in their own plane; the inner (X = 48) and outer (X = 1056) support translate with the boom
  node in Y and rotate with it about Z; their nodal masses join the boom node (translation) and give it the rotary
  inertia sum m y^2;
- strips: 5 beaded strings (Y = 59 .. 347), 5 interior beads of Table 5-19 weight, lateral stiffness T / a
  (a = 168 in, T = 22.2 lb, line 4768 "lateral stiffness ... in terms of the tension force only"), ends on the
  supports; optional axial spring k_ax per strip between the two supports (Table 5-18 prints 3.33 lb/in for the
  membrane strip, meaning unknown);
- guy wire: bar from the boom tip (1056, 0) to the inner-support extremity (48, 369) (assumed end point), axial
  stiffness 0.5 AE / L with AE = 0.203e6 lb (half stiffness, line 4768).

Run: ``python studies/rebuild_structures.py`` (prints Markdown tables, writes them to ``studies/out/`` together
with the rebuilt Phase I interaction mode shapes, ``phase1_interaction_modes.csv``).
"""

from __future__ import annotations

import itertools
from pathlib import Path

import numpy as np
import scipy.linalg

from stariss_jax.data_tables import load_table

G_IN = 386.088  # in/s^2: report mass = weight / g


def _beam(ei: float, length: float, p_comp: float) -> np.ndarray:
    """Bending stiffness of a beam-column element (v1, th1, v2, th2), compression ``p_comp`` > 0 softens."""
    l = length
    k = ei / l**3 * np.array([[12, 6 * l, -12, 6 * l], [6 * l, 4 * l**2, -6 * l, 2 * l**2],
                              [-12, -6 * l, 12, -6 * l], [6 * l, 2 * l**2, -6 * l, 4 * l**2]])
    kg = p_comp / (30 * l) * np.array([[36, 3 * l, -36, 3 * l], [3 * l, 4 * l**2, -3 * l, -l**2],
                                       [-36, -3 * l, 36, -3 * l], [3 * l, -l**2, -3 * l, 4 * l**2]])
    return k - kg


#: y of the 10 strip edge lines of the Phase I half wing (line j = 0 outermost .. 9 next to the boom) [in]:
#: 5 strips of 72 in with 6 in gaps, 3 in from the boom centreline (inferred from Table 5-1, phase1-rollup README).
PHASE1_LINES_Y = np.array([387.0, 315.0, 309.0, 237.0, 231.0, 159.0, 153.0, 81.0, 75.0, 3.0])
#: X of the 9 stations (i = 0 outer support .. 8 inner support); boom root (node 100) at X = 0 [in].
PHASE1_STATIONS_X = 1104.0 - 132.0 * np.arange(9)


def _ross(tension_per_width: float, l1: float, l2: float) -> np.ndarray:
    """Figure 5-4a membrane element with the factor l2; nodes counter-clockwise (0,0), (l1,0), (l1,l2), (0,l2)."""
    k = np.array([[2, -2, -1, 1], [-2, 2, 1, -1], [-1, 1, 2, -2], [1, -1, -2, 2]], dtype=float)
    return tension_per_width * l2 / (6.0 * l1) * k


def phase1_out_of_plane(symmetric: bool, boom_factor: float = 0.5, p_comp: float | None = None):
    """Out-of-plane modes of the Phase I half wing (report units: lb, in, s).

    Model: Table 5-1 masses on w (X3) only; strips = Ross membrane elements (T = 2 lb/ft of width) between the two
    edge lines of each strip, 8 elements of 132 x 72 in; supports = beams along X2 at X = 48 (inner) and 1104 in
    (outer) with DOFs (w, theta_X1), EI_x1 = 160e6 lb-in^2, from the boom (y = 0) to y = 387 in; boom = beam along
    X1 clamped at X = 0 (node 100), with (w, theta_X2) and EI_x2 (symmetric case, beam-column compression
    ``p_comp``, default the half-wing strip tension 5 x 12 lb) or torsion theta_X1 with GJ (antisymmetric case,
    w = 0 on the boom). At y = 0 the support takes the boom's w (symmetric; its slope theta_X1 = 0 by symmetry)
    or the boom's twist as its theta_X1 (antisymmetric). ``boom_factor`` scales the boom stiffness: 0.5 (half a
    boom in the half model) reproduces the report; the boom weights of Table 5-1 are used as printed.

    Returns:
        (frequencies [Hz], mass-normalised-free eigenvectors on the massed DOFs, their masses [lb-s^2/in],
        DOF keys: ("w", line j, station i) or ("wb", station i) for boom translations).
    """
    w = load_table("phase1-rollup/table_5_1_nodal_weights").printed["weight"]
    mem = load_table("phase1-rollup/member_properties").printed
    memb = load_table("phase1-rollup/membrane_properties").printed
    tau = memb["tension_per_width"][0] / 12.0  # lb/in
    if p_comp is None:
        p_comp = 5 * tau * 72.0  # the 5 strips of a half wing, 12 lb each, compress the boom
    ei_boom, gj_boom, ei_sup = boom_factor * mem["EI_x2"][0], boom_factor * mem["GJ"][0], mem["EI_x1"][1]
    idx: dict = {}
    for j in range(10):
        for i in range(9):
            idx[("w", j, i)] = len(idx)
        for i in (0, 8):
            idx[("tx", j, i)] = len(idx)
    for i in range(9):
        for name in (("wb", "ty") if symmetric else ("tb",)):
            idx[(name, i)] = len(idx)
    n = len(idx)
    K = np.zeros((n, n))
    M = np.zeros(n)

    def add(ids, ke):
        for a, ia in enumerate(ids):
            for b, ib in enumerate(ids):
                if ia is not None and ib is not None:
                    K[ia, ib] += ke[a, b]

    km = _ross(tau, 132.0, 72.0)
    for s in range(5):
        ja, jb = 2 * s, 2 * s + 1
        for i in range(8):
            add([idx[("w", ja, i)], idx[("w", ja, i + 1)], idx[("w", jb, i + 1)], idx[("w", jb, i)]], km)
    for i in (0, 8):
        prev = [idx[("wb", i)], None] if symmetric else [None, idx[("tb", i)]]
        y_prev = 0.0
        for j in range(9, -1, -1):
            cur = [idx[("w", j, i)], idx[("tx", j, i)]]
            add(prev + cur, _beam(ei_sup, PHASE1_LINES_Y[j] - y_prev, 0.0))
            prev, y_prev = cur, PHASE1_LINES_Y[j]
    x_prev, prev = 0.0, None
    for i in range(8, -1, -1):
        l = PHASE1_STATIONS_X[i] - x_prev
        if symmetric:
            cur = [idx[("wb", i)], idx[("ty", i)]]
            add((prev or [None, None]) + cur, _beam(ei_boom, l, p_comp if x_prev > 0 else 0.0))
        else:
            cur = [idx[("tb", i)]]
            add((prev or [None]) + cur, gj_boom / l * np.array([[1.0, -1.0], [-1.0, 1.0]]))
        x_prev, prev = PHASE1_STATIONS_X[i], cur
    for j in range(10):
        for i in range(9):
            M[idx[("w", j, i)]] += w[9 * j + i] / G_IN  # node 9j + i + 1
    if symmetric:
        for i in range(9):
            M[idx[("wb", i)]] += w[90 + i] / G_IN  # boom node 91 + i
    a, b = M > 0, M == 0
    Kr = K[np.ix_(a, a)] - K[np.ix_(a, b)] @ np.linalg.solve(K[np.ix_(b, b)], K[np.ix_(b, a)])
    lam, vec = scipy.linalg.eigh(Kr, np.diag(M[a]))
    keys = [k for k, i in sorted(idx.items(), key=lambda kv: kv[1]) if a[i]]
    return np.sqrt(np.abs(lam)) / (2 * np.pi), vec, M[a], keys


def phase1_participation(symmetric: bool, vec: np.ndarray, mass: np.ndarray, keys: list) -> np.ndarray:
    """Percent participation of section 5.1.1.3 (lines 3922-3928) for every mode.

    Symmetric: (sum m_i phi_i)^2 / (R_n M) x 100 (base translation along X3). Antisymmetric:
    (sum m_i phi_i r_i)^2 / (R_n I_x1) x 100 with r_i the X2 distance (base rotation about X1).
    """
    r = np.ones(len(mass)) if symmetric else np.array([PHASE1_LINES_Y[k[1]] if k[0] == "w" else 0.0 for k in keys])
    gen = np.einsum("i,ij,ij->j", mass, vec, vec)
    return ((mass * r) @ vec) ** 2 / (gen * (mass * r * r).sum()) * 100.0


def phase1_comparison() -> tuple[str, list]:
    """Markdown table of the rebuilt Phase I out-of-plane modes against Tables 5-2, 5-3, 5-5."""
    sel = load_table("phase1-rollup/table_5_5_interaction_modes")
    lines = ["| case | mode | report [Hz] | rebuilt [Hz] | diff | report % | rebuilt % | description |",
             "|---|---|---|---|---|---|---|---|"]
    shapes = []
    for symmetric, tab, name in ((True, "table_5_2_out_of_plane_symmetric", "symmetric"),
                                 (False, "table_5_3_out_of_plane_antisymmetric", "antisymmetric")):
        f, vec, mass, keys = phase1_out_of_plane(symmetric)
        pf = phase1_participation(symmetric, vec, mass, keys)
        t = load_table(f"phase1-rollup/{tab}")
        desc = dict(zip(t["mode"].astype(int), t["description"]))
        rep = dict(zip(t["mode"].astype(int), t["frequency"]))
        m5 = (sel["motion"] == "out-of-plane") & (sel["symmetry"] == name)
        for k, fr, pr in zip(sel["mode"][m5].astype(int), sel["frequency"][m5], sel.printed["participation"][m5]):
            rep.setdefault(k, fr)
            desc.setdefault(k, "(beyond Table 5-2/5-3; in Table 5-5)")
        chosen = set(sel["mode"][m5].astype(int))
        p5 = dict(zip(sel["mode"][m5].astype(int), sel.printed["participation"][m5]))
        for k in sorted(rep):
            if k in chosen or "membrane" not in desc[k]:
                pr = p5.get(k)
                lines.append(f"| {name} | {k} | {rep[k]:.4f} | {f[k - 1]:.4f} | {f[k - 1] / rep[k] - 1:+.2%} | "
                             f"{'' if pr is None else pr} | {pf[k - 1]:.2f} | {desc[k]} |")
        for k in sorted(chosen):
            shapes.append((name, k, f[k - 1], vec[:, k - 1], keys))
        dev = max(abs(f[k - 1] / rep[k] - 1) for k in rep)
        lines.append(f"| {name} | all {len(rep)} | | | max {dev:.2%} | | | |")
    return "\n".join(lines), shapes


def _frame2d(ea: float, ei: float, p1, p2) -> np.ndarray:
    """In-plane frame element (u, v, theta_z at both ends) between points ``p1``, ``p2`` in global axes."""
    dxy = np.subtract(p2, p1)
    l = float(np.hypot(*dxy))
    c, s = dxy / l
    k = np.zeros((6, 6))
    k[np.ix_([0, 3], [0, 3])] = ea / l * np.array([[1.0, -1.0], [-1.0, 1.0]])
    k[np.ix_([1, 2, 4, 5], [1, 2, 4, 5])] = _beam(ei, l, 0.0)
    r = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])
    t = np.zeros((6, 6))
    t[:3, :3] = r
    t[3:, 3:] = r
    return t.T @ k @ t


def _cst(e: float, nu: float, t: float, pts) -> np.ndarray:
    """Constant-strain triangle, plane stress (u, v at 3 nodes)."""
    (x1, y1), (x2, y2), (x3, y3) = pts
    area = 0.5 * ((x2 - x1) * (y3 - y1) - (x3 - x1) * (y2 - y1))
    b, c = [y2 - y3, y3 - y1, y1 - y2], [x3 - x2, x1 - x3, x2 - x1]
    bm = np.zeros((3, 6))
    for i in range(3):
        bm[0, 2 * i], bm[1, 2 * i + 1], bm[2, 2 * i], bm[2, 2 * i + 1] = b[i], c[i], c[i], b[i]
    bm /= 2 * area
    d = e / (1 - nu**2) * np.array([[1.0, nu, 0.0], [nu, 1.0, 0.0], [0.0, 0.0, (1 - nu) / 2]])
    return abs(area) * t * bm.T @ d @ bm


def phase1_in_plane(symmetric: bool, boom_factor: float = 0.5):
    """In-plane modes of the Phase I half wing (section 5.1.1.2; report units).

    Same nodes and Table 5-1 masses (on u = X1 and v = X2); strips as constant-strain triangles (two per
    132 x 72 in rectangle; t, E, nu of ``membrane_properties.csv``; no tension stiffening, as the report found it
    negligible); supports and boom as in-plane frames (AE, EI_x3 of ``member_properties.csv``), boom clamped at
    X = 0 and scaled by ``boom_factor`` (0.5, half a boom, as for the out-of-plane case). Symmetric: boom nodes
    move along X1 only; antisymmetric: boom nodes move along X2 and rotate about X3 (line 3907).

    Returns:
        (frequencies [Hz], eigenvectors on the massed DOFs, masses, keys ((node key, "u"|"v"))), node key
        ("n", line j, station i) or ("b", station i).
    """
    w = load_table("phase1-rollup/table_5_1_nodal_weights").printed["weight"]
    mem = load_table("phase1-rollup/member_properties").printed
    memb = load_table("phase1-rollup/membrane_properties").printed
    e, nu, t = memb["youngs_modulus"][0], memb["poisson"][0], memb["thickness"][0]
    pos = {("n", j, i): (PHASE1_STATIONS_X[i], PHASE1_LINES_Y[j]) for j in range(10) for i in range(9)}
    pos.update({("b", i): (PHASE1_STATIONS_X[i], 0.0) for i in range(9)})
    idx: dict = {}
    for key in pos:
        idx[(key, "u")], idx[(key, "v")] = len(idx), len(idx) + 1
    for key in [("n", j, i) for i in (0, 8) for j in range(10)] + [("b", i) for i in range(9)]:
        idx[(key, "r")] = len(idx)
    n = len(idx)
    K = np.zeros((n, n))
    M = np.zeros(n)
    for s in range(5):
        for i in range(8):
            q = [("n", 2 * s, i), ("n", 2 * s, i + 1), ("n", 2 * s + 1, i + 1), ("n", 2 * s + 1, i)]
            for tri in ((q[0], q[1], q[2]), (q[0], q[2], q[3])):
                ids = [idx[(k, c)] for k in tri for c in ("u", "v")]
                K[np.ix_(ids, ids)] += _cst(e, nu, t, [pos[k] for k in tri])
    for i in (0, 8):
        chain = [("b", i)] + [("n", j, i) for j in range(9, -1, -1)]
        for a, b in zip(chain[:-1], chain[1:]):
            ids = [idx[(k, c)] for k in (a, b) for c in ("u", "v", "r")]
            K[np.ix_(ids, ids)] += _frame2d(mem["AE"][1], mem["EI_x3"][1], pos[a], pos[b])
    prev, p_prev = None, (0.0, 0.0)
    for i in range(8, -1, -1):
        key = ("b", i)
        ke = _frame2d(boom_factor * mem["AE"][0], boom_factor * mem["EI_x3"][0], p_prev, pos[key])
        ids = [idx[(key, c)] for c in ("u", "v", "r")]
        if prev is None:  # root element: the root end is clamped
            K[np.ix_(ids, ids)] += ke[3:, 3:]
        else:
            ids = [idx[(prev, c)] for c in ("u", "v", "r")] + ids
            K[np.ix_(ids, ids)] += ke
        prev, p_prev = key, pos[key]
    for key in pos:
        node = 9 * key[1] + key[2] if key[0] == "n" else 90 + key[1]
        M[idx[(key, "u")]] += w[node] / G_IN
        M[idx[(key, "v")]] += w[node] / G_IN
    fixed = [idx[(("b", i), c)] for i in range(9) for c in (("v", "r") if symmetric else ("u",))]
    keep = np.setdiff1d(np.arange(n), fixed)
    K, M = K[np.ix_(keep, keep)], M[keep]
    a, b = M > 0, M == 0
    Kr = K[np.ix_(a, a)] - K[np.ix_(a, b)] @ np.linalg.solve(K[np.ix_(b, b)], K[np.ix_(b, a)])
    lam, vec = scipy.linalg.eigh(Kr, np.diag(M[a]))
    inv = {i: k for k, i in idx.items()}
    keys = [inv[i] for i in keep[a]]
    return np.sqrt(np.abs(lam)) / (2 * np.pi), vec, M[a], keys


def phase1_in_plane_participation(symmetric: bool, vec, mass, keys) -> np.ndarray:
    """Percent participation for base translation along X1 (symmetric, axial load) or X2 (antisymmetric, shear)."""
    r = np.array([1.0 if k[1] == ("u" if symmetric else "v") else 0.0 for k in keys])
    gen = np.einsum("i,ij,ij->j", mass, vec, vec)
    return ((mass * r) @ vec) ** 2 / (gen * (mass * r * r).sum()) * 100.0


def phase1_in_plane_comparison() -> tuple[str, list]:
    """Markdown table of the rebuilt in-plane modes against Tables 5-4 and 5-5."""
    t54 = load_table("phase1-rollup/table_5_4_in_plane")
    sel = load_table("phase1-rollup/table_5_5_interaction_modes")
    lines = ["| case | mode | Table 5-4 [Hz] | rebuilt [Hz] | diff | Table 5-5 % | rebuilt % |",
             "|---|---|---|---|---|---|---|"]
    shapes = []
    for symmetric, name in ((True, "symmetric"), (False, "antisymmetric")):
        f, vec, mass, keys = phase1_in_plane(symmetric)
        pf = phase1_in_plane_participation(symmetric, vec, mass, keys)
        m4 = t54["symmetry"] == name
        m5 = (sel["motion"] == "in-plane") & (sel["symmetry"] == name)
        p5 = dict(zip(sel["mode"][m5].astype(int), sel.printed["participation"][m5]))
        for k, fr in zip(t54["mode"][m4].astype(int), t54["frequency"][m4]):
            lines.append(f"| {name} | {k} | {fr:.4f} | {f[k - 1]:.4f} | {f[k - 1] / fr - 1:+.2%} | "
                         f"{p5.get(k, '')} | {pf[k - 1]:.2f} |")
            if k in p5:
                shapes.append((name, k, f[k - 1], vec[:, k - 1], keys))
        lines.append(f"| {name} | next | (none below 5 Hz) | {f[m4.sum()]:.4f} | | | |")
    return "\n".join(lines), shapes


def in_plane_antisymmetric(p_comp: float = 0.0, k_axial: float = 0.0, guy: bool = True) -> np.ndarray:
    """Frequencies [Hz] of the half-wing in-plane antisymmetric model (report units inside: lb, in, s)."""
    nodes = load_table("lmsc-zero-g-array/table_5_19_nodes").printed
    mem = load_table("lmsc-zero-g-array/table_5_18_members")
    ten = load_table("lmsc-zero-g-array/tensions").printed
    x, y, w = nodes["X"], nodes["Y"], nodes["weight"]
    ei = 0.5 * mem.printed["EI_z"][list(mem["member"]).index("extendible boom (full)")]
    t = ten["strip_tension"][0]
    xb = np.unique(x[(y == 0) & (x > 0)])  # boom stations 48 .. 1056
    lines = np.unique(y[y > 0])
    beads = [np.sort(x[(y == yl) & (x > xb[0]) & (x < xb[-1])]) for yl in lines]
    nb, ns = len(xb), sum(len(b) for b in beads)
    n = 2 * nb + ns
    K = np.zeros((n, n))
    M = np.zeros(n)
    # boom elements: root (clamped) -> xb[0] -> ... ; dof 2i = v, 2i+1 = theta at xb[i]
    xs = np.concatenate([[0.0], xb])
    for e in range(nb):
        l = xs[e + 1] - xs[e]
        p = p_comp if xs[e] >= xb[0] else 0.0
        ke = _beam(ei, l, p)
        idx = [2 * (e - 1), 2 * (e - 1) + 1, 2 * e, 2 * e + 1] if e > 0 else [None, None, 0, 1]
        for a, b in itertools.product(range(4), range(4)):
            if idx[a] is not None and idx[b] is not None:
                K[idx[a], idx[b]] += ke[a, b]
    for i, xi in enumerate(xb):
        on = (x == xi) & (y == 0)
        M[2 * i] += w[on].sum() / G_IN
        if i in (0, nb - 1):  # supports ride on the first and last boom stations
            sup = (x == xi) & (y > 0)
            M[2 * i] += w[sup].sum() / G_IN
            M[2 * i + 1] += (w[sup] * y[sup] ** 2).sum() / G_IN
    # strings: lateral (Y) springs t / a between support - beads - support
    d = 2 * nb
    for yl, bx in zip(lines, beads):
        chain = [0] + list(range(d, d + len(bx))) + [2 * (nb - 1)]
        xc = np.concatenate([[xb[0]], bx, [xb[-1]]])
        for a, b, la in zip(chain[:-1], chain[1:], np.diff(xc)):
            k = t / la
            K[a, a] += k; K[b, b] += k; K[a, b] -= k; K[b, a] -= k
        for j, xj in enumerate(bx):
            M[d + j] = w[(x == xj) & (y == yl)][0] / G_IN
        if k_axial:  # strip axial spring: elongation = y (th_outer - th_inner) (support points move -th*y in X)
            g = np.zeros(n); g[1] = -yl; g[2 * (nb - 1) + 1] = yl
            K += k_axial * np.outer(g, g)
        d += len(bx)
    if guy:  # bar from tip (xb[-1], 0) to (xb[0], 369): elongation along e = (B - A)/L
        ymax = float(mem.printed["Y_to"][~np.isnan(mem.printed["Y_to"])].max())  # 369 in
        ae = 0.5 * mem.printed["AE"][list(mem["member"]).index("guy wire")]
        dx, dy = xb[0] - xb[-1], ymax
        L = np.hypot(dx, dy)
        ex, ey = dx / L, dy / L
        g = np.zeros(n)  # u_B = (-th_inner * ymax, v_inner), u_A = (0, v_tip)
        g[1] += ex * (-ymax); g[0] += ey; g[2 * (nb - 1)] -= ey
        K += ae / L * np.outer(g, g)
    # massless DOFs (interior boom rotations) are condensed out exactly (static condensation)
    a, b = M > 0, M == 0
    Kr = K[np.ix_(a, a)] - K[np.ix_(a, b)] @ np.linalg.solve(K[np.ix_(b, b)], K[np.ix_(b, a)])
    lam = scipy.linalg.eigh(Kr, np.diag(M[a]), eigvals_only=True)
    return np.sqrt(np.abs(lam)) / (2 * np.pi)


def coupled_modes(f: np.ndarray, cluster: np.ndarray, tol: float = 1e-6) -> np.ndarray:
    """The frequencies that are not (4-fold) string-cluster frequencies: the boom-coupled modes."""
    return np.array([fi for fi in f if np.min(np.abs(cluster - fi)) > tol * fi])


def main() -> str:
    from stariss_jax.verify.cases_data import string_frequencies

    a3 = load_table("lmsc-zero-g-array/table_a_3_in_plane_antisymmetric").printed
    t520 = load_table("lmsc-zero-g-array/table_5_20_selected_modes")
    ref = a3["frequency"]
    ref_modes = [1, 6, 11, 16, 21, 26, 27, 28]
    # string closed form in report units (lb, in, s) for cluster identification
    clusters = string_frequencies(22.2, 32.3 / G_IN, 168.0, 5)
    variants = {
        "bare (no P, no guy, no k_ax)": dict(p_comp=0.0, k_axial=0.0, guy=False),
        "guy wire": dict(p_comp=0.0, k_axial=0.0, guy=True),
        "guy + P = 111 lb": dict(p_comp=111.0, k_axial=0.0, guy=True),
        "guy + P + k_ax = 3.33 lb/in": dict(p_comp=111.0, k_axial=3.33, guy=True),
    }
    rows = {name: coupled_modes(in_plane_antisymmetric(**kw), clusters)[: len(ref_modes)]
            for name, kw in variants.items()}
    m520 = (t520["direction"] == "in-plane") & (t520["type"] == "antisymmetric")
    f520 = dict(zip(t520["mode"][m520].astype(int), t520["frequency"][m520]))
    lines = ["| A-3 mode | A-3 [Hz] | Table 5-20 [Hz] | " + " | ".join(rows) + " |",
             "|---|---|---|" + "---|" * len(rows)]
    for i, k in enumerate(ref_modes):
        cells = [f"{rows[v][i]:.4f}" if i < len(rows[v]) else "-" for v in rows]
        lines.append(f"| {k} | {ref[k - 1]:.4f} | {f520.get(k, float('nan')):.3f} | " + " | ".join(cells) + " |")
    text = "\n".join(lines)
    out = Path(__file__).resolve().parent / "out"
    out.mkdir(exist_ok=True)
    (out / "rebuild_lmsc_in_plane.md").write_text(text + "\n")
    p1, shapes = phase1_comparison()
    (out / "rebuild_phase1_out_of_plane.md").write_text(p1 + "\n")
    p2, shapes_in = phase1_in_plane_comparison()
    (out / "rebuild_phase1_in_plane.md").write_text(p2 + "\n")
    with (out / "phase1_interaction_modes.csv").open("w") as fh:
        fh.write("# Rebuilt (not printed in the report) out-of-plane shapes of the Table 5-5 modes, Phase I half"
                 " wing.\n")
        fh.write("# Normalised to unit peak displacement. node = Table 5-1 node number. X, Y in in.\n")
        fh.write("symmetry [text],mode [-],frequency [Hz],node [-],X [in],Y [in],w [-]\n")
        for name, k, fk, v, keys in shapes:
            v = v / v[np.argmax(np.abs(v))]
            for key, vi in zip(keys, v):
                if key[0] == "w":
                    node, x_, y_ = 9 * key[1] + key[2] + 1, PHASE1_STATIONS_X[key[2]], PHASE1_LINES_Y[key[1]]
                else:
                    node, x_, y_ = 91 + key[1], PHASE1_STATIONS_X[key[1]], 0.0
                fh.write(f"{name},{k},{fk:.6f},{node},{x_},{y_},{vi:.6e}\n")
    with (out / "phase1_interaction_modes_in_plane.csv").open("w") as fh:
        fh.write("# Rebuilt (not printed in the report) in-plane shapes of the Table 5-5 modes, Phase I half wing.\n")
        fh.write("# Normalised to unit peak displacement component. node = Table 5-1 node number.\n")
        fh.write("symmetry [text],mode [-],frequency [Hz],node [-],X [in],Y [in],component [text],value [-]\n")
        for name, k, fk, v, keys in shapes_in:
            v = v / v[np.argmax(np.abs(v))]
            for (key, comp), vi in zip(keys, v):
                node = 9 * key[1] + key[2] + 1 if key[0] == "n" else 91 + key[1]
                x_, y_ = (PHASE1_STATIONS_X[key[2]], PHASE1_LINES_Y[key[1]]) if key[0] == "n" else \
                    (PHASE1_STATIONS_X[key[1]], 0.0)
                fh.write(f"{name},{k},{fk:.6f},{node},{x_},{y_},{comp},{vi:.6e}\n")
    return p1 + "\n\n" + p2 + "\n\n" + text


if __name__ == "__main__":
    print(main())
