"""Rebuild the zero-G LMSC rollup array's in-plane antisymmetric modes and compare them with Table A-3.

Provisional study: the finite-element API of ``stariss_jax.structures`` is not on its branch yet, so this script
assembles a small NumPy model directly from the transcribed tables in ``data/structures/lmsc-zero-g-array``.
Replace the assembly by the structures API (and a ``model.toml``) once it exists; the comparison stays.

Model (half wing, one side of the extendible boom; NASA CR-112145 section 5.2.3, Tables 5-18, 5-19):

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

Run: ``python studies/rebuild_structures.py`` (prints a Markdown table, writes studies/out/rebuild_lmsc_in_plane.md).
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
    return text


if __name__ == "__main__":
    print(main())
