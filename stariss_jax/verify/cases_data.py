"""Verification cases on the report's transcribed structural data (``data/structures``).

``string-clusters``: the zero-G rollup array's membrane strips behave as beaded strings. Each strip of Table 5-19
carries 5 interior masses of 32.3 lb, a = 168 in apart (X = 216 .. 888 in), between supports at X = 48 and
X = 1056 in, under the tension T = 2 x 5.1 + 12 = 22.2 lb of section 5.2.3 (line 4766). A fixed-fixed string of
n = 5 equal masses m at spacing a has the exact frequencies

    f_k = f_max sin(k pi / (2 (n + 1))),   f_max = 2 sqrt(T / (m a)) / (2 pi),   k = 1 .. n,

and the 5 strips of a half wing give clusters of (nearly) repeated frequencies in the in-plane Tables A-3
(antisymmetric: one mode of each cluster couples with the boom and leaves it) and A-4 (symmetric: the boom moves
axially only and all 5 modes stay in the cluster). Each row compares the closed form with the mean of one
cluster of the table. The closed form uses SI values from the data tables (weight / g0 for the mass).

Further cases, each documented in its function: ``string-clusters-artificial-g`` (Table A-13, 340 lb strips),
``string-clusters-out-of-plane`` (Tables A-5/A-6, strings plus Table 5-18's 3.33 lb/in end spring) and
``rollup-strip-modes`` (Phase I Tables 5-2/5-3: strip bending and torsion from the membrane element).
"""

from __future__ import annotations

import numpy as np

from stariss_jax.data_tables import load_table
from stariss_jax.units import parse_unit
from stariss_jax.verify.registry import Row, register

#: Modes of each string cluster k = 1..5 in Tables A-3 and A-4 (lines 5372-5480).
CLUSTERS = {
    "A-3": ("lmsc-zero-g-array/table_a_3_in_plane_antisymmetric", [range(2, 6), range(7, 11), range(12, 16),
                                                                   range(17, 21), range(22, 26)]),
    "A-4": ("lmsc-zero-g-array/table_a_4_in_plane_symmetric", [range(1, 6), range(6, 11), range(11, 16),
                                                              range(16, 21), range(21, 26)]),
}


def string_parameters() -> dict[str, float]:
    """Tension T [N], bead mass m [kg], spacing a [m] and bead count n of one zero-G array strip.

    Read from ``tensions.csv`` (section 5.2.3) and ``table_5_19_nodes.csv`` (interior strip nodes: the nodes off
    the boom and off the supports, which all weigh 32.3 lb).
    """
    ten = load_table("lmsc-zero-g-array/tensions")
    nodes = load_table("lmsc-zero-g-array/table_5_19_nodes")
    x, y = nodes.printed["X"], nodes.printed["Y"]
    interior = (y > 0) & (x > x[y > 0].min()) & (x < x[y > 0].max())
    weights = nodes["weight"][interior]  # N
    if not np.allclose(weights, weights[0]):
        raise ValueError("interior strip nodes of Table 5-19 should all have the same weight")
    g0 = parse_unit("lb")[0] / parse_unit("lbm")[0]  # m/s^2: one pound-force per pound-mass (386.088 in/s^2)
    line = np.sort(nodes["X"][(y == y[interior][0])])
    spacing = np.diff(line)
    if not np.allclose(spacing, spacing[0]):
        raise ValueError("strip nodes of Table 5-19 should be evenly spaced")
    return {
        "T": float(ten["strip_tension"][0]),
        "m": float(weights[0] / g0),
        "a": float(spacing[0]),
        "n": int(interior.sum() // len(np.unique(y[interior]))),
    }


def string_frequencies(T: float, m: float, a: float, n: int) -> np.ndarray:
    """Exact frequencies [Hz] of a fixed-fixed string: ``n`` beads ``m`` [kg], spacing ``a`` [m], tension ``T`` [N].

    Any consistent unit system works (e.g. lb, lb-s^2/in, in).
    """
    k = np.arange(1, n + 1)
    f_max = 2.0 * np.sqrt(T / (m * a)) / (2.0 * np.pi)
    return f_max * np.sin(k * np.pi / (2.0 * (n + 1)))


@register("string-clusters", "zero-G rollup array string-mode clusters of Tables A-3/A-4 vs beaded-string closed form",
          expected_s=3.4)
def string_clusters(reduced: bool = False) -> list[Row]:
    """The same in both sizes (closed forms on the transcribed tables: nothing to reduce)."""
    p = string_parameters()
    f = string_frequencies(p["T"], p["m"], p["a"], p["n"])
    rows = []
    for tab, (name, clusters) in CLUSTERS.items():
        t = load_table(name)
        freq = dict(zip(t["mode"].astype(int), t["frequency"]))
        for k, modes in enumerate(clusters, start=1):
            ref = float(np.mean([freq[i] for i in modes]))
            rows.append(Row("string-clusters", f"Table {tab} cluster k={k} mean frequency [Hz]", float(f[k - 1]), ref,
                            tol=1e-3))
    return rows


@register("string-clusters-artificial-g",
          "artificial-G array string clusters of Table A-13 vs beaded-string closed form (T = 340 lb)", expected_s=3.3)
def string_clusters_artificial_g(reduced: bool = False) -> list[Row]:
    """Table A-13 clusters (modes 4-8, 12-16, 21-25) against 3 beads of Table A-14 at 252 in under 340 lb.

    The table sits uniformly 0.46 % below the closed form (data/structures/artificial-g-array/README.md); the
    tolerance 0.6 % accepts that offset and nothing larger.

    The same in both sizes (closed forms on the transcribed tables: nothing to reduce).
    """
    nodes = load_table("artificial-g-array/table_a_14_nodes")
    ten = load_table("artificial-g-array/tensions")
    x, y = nodes.printed["X"], nodes.printed["Y"]
    line = y == 130.5
    beads = line & (x > x[line].min()) & (x < x[line].max())
    m = nodes["mass"][beads]
    spacing = np.diff(np.sort(nodes["X"][line]))
    if not (np.allclose(m, m[0]) and np.allclose(spacing, spacing[0])):
        raise ValueError("strip line Y = 130.5 in of Table A-14 should carry equal, evenly spaced beads")
    f = string_frequencies(float(ten["strip_tension"][0]), float(m[0]), float(spacing[0]), int(beads.sum()))
    t = load_table("artificial-g-array/table_a_13_modes")
    freq = dict(zip(t["mode"].astype(int), t["frequency"]))
    rows = []
    for k, modes in enumerate((range(4, 9), range(12, 17), range(21, 26)), start=1):
        ref = float(np.mean([freq[i] for i in modes]))
        rows.append(Row("string-clusters-artificial-g", f"Table A-13 cluster k={k} mean frequency [Hz]",
                        float(f[k - 1]), ref, tol=6e-3))
    return rows


_ORDINAL = {"First": 1, "Second": 2, "Third": 3, "Fourth": 4, "Fifth": 5, "Sixth": 6}


@register("rollup-strip-modes",
          "Phase I rollup array strip torsion/bending clusters of Tables 5-2/5-3 vs beaded-strip closed form",
          expected_s=3.3)
def rollup_strip_modes(reduced: bool = False) -> list[Row]:
    """Phase I membrane strips as two beaded edge lines joined by Ross's consistent membrane element.

    Each strip (Table 5-1 layout, data/structures/phase1-rollup/README.md) has two edge lines of 7 interior
    nodes (11.63 lb) at a = 1056/8 = 132 in (assumption: 8 equal intervals) between the supports, and the
    membrane tension 2 lb/ft of width (line 3833) gives each edge line T = 2/12 lb/in x 36 in = 6 lb.
    Bending (edges in phase) is a beaded string: f_k = f_max sin(k pi/16), f_max = 2 sqrt(T/(m a))/(2 pi).
    Torsion (edges in antiphase): the consistent bilinear membrane element (Figure 5-4a with the factor l2)
    gives 1/3 of the in-phase stiffness, the lumped edge masses the same inertia, so f_k / sqrt(3).
    Each row compares one closed form with the median of the modes the report describes as that cluster.

    The same in both sizes (closed forms on the transcribed tables: nothing to reduce).
    """
    memb = load_table("phase1-rollup/membrane_properties").printed
    nodes = load_table("phase1-rollup/table_5_1_nodal_weights")
    tension_per_width = memb["tension_per_width"][0] / 12.0  # lb/in
    T = tension_per_width * 36.0  # lb per edge line (half of a 72 in strip)
    m = nodes.printed["weight"][1] / 386.088  # interior membrane node (node 2), lb-s^2/in
    a = 1056.0 / 8.0
    f_max = 2.0 * np.sqrt(T / (m * a)) / (2.0 * np.pi)
    rows = []
    for tab in ("table_5_2_out_of_plane_symmetric", "table_5_3_out_of_plane_antisymmetric"):
        t = load_table(f"phase1-rollup/{tab}")
        for desc in dict.fromkeys(t["description"]):
            words = desc.split()
            if "membrane" not in desc or words[0] not in _ORDINAL:
                continue
            k = _ORDINAL[words[0]]
            f = f_max * np.sin(k * np.pi / 16.0) / (np.sqrt(3.0) if words[1] == "torsion" else 1.0)
            ref = float(np.median(t["frequency"][t["description"] == desc]))
            rows.append(Row("rollup-strip-modes", f"{tab[:9]} {desc.lower()} median [Hz]", float(f), ref, tol=3e-3))
    return rows


def string_with_end_spring(T: float, m: float, a: float, n: int, k_end: float) -> np.ndarray:
    """Frequencies [Hz] of a fixed-fixed beaded string whose first bead also has a grounded spring ``k_end``."""
    K = np.diag(np.full(n, 2.0 * T / a)) - np.diag(np.full(n - 1, T / a), 1) - np.diag(np.full(n - 1, T / a), -1)
    K[0, 0] += k_end
    return np.sqrt(np.linalg.eigvalsh(K / m)) / (2.0 * np.pi)


@register("string-clusters-out-of-plane",
          "zero-G array out-of-plane string clusters (A-5/A-6) vs beaded string with the 3.33 lb/in end spring",
          expected_s=3.1)
def string_clusters_out_of_plane(reduced: bool = False) -> list[Row]:
    """Out-of-plane strip clusters of Tables A-5 and A-6 (lines 5482-5565).

    The same strings as ``string-clusters`` (T = 22.2 lb, 5 beads of 32.3 lb, a = 168 in) plus a grounded
    out-of-plane spring on one end bead, of the value Table 5-18 prints for the "Membrane Strip" (3.33 lb/in,
    line 4780). Where the spring sits is our inference (end bead; either end gives the same frequencies). Each
    row compares the closed form with the median of the table modes within 1 % (4 % for the fifth) of it.
    The four lower clusters agree to 0.05 %; the fifth (about 1.02 Hz) is 2.2 % below the model (a spring of
    3.18 lb/in would fit it), hence its wider tolerance.

    The same in both sizes (closed forms on the transcribed tables: nothing to reduce).
    """
    p = string_parameters()
    mem = load_table("lmsc-zero-g-array/table_5_18_members")
    k_end = float(mem["printed_stiffness"][list(mem["member"]).index("membrane strip")])  # N/m
    f = string_with_end_spring(p["T"], p["m"], p["a"], p["n"], k_end)
    rows = []
    for tab in ("table_a_5_out_of_plane_symmetric", "table_a_6_out_of_plane_antisymmetric"):
        t = load_table(f"lmsc-zero-g-array/{tab}")["frequency"]
        for k, fk in enumerate(f, start=1):
            near = t[np.abs(t / fk - 1.0) < (0.01 if k < len(f) else 0.04)]
            if len(near) < 4:
                raise ValueError(f"{tab}: no cluster of 4 modes near {fk:.4f} Hz")
            label = tab[6:9].upper().replace("_", "-")
            rows.append(Row("string-clusters-out-of-plane", f"Table {label} cluster k={k} median [Hz]",
                            float(fk), float(np.median(near)), tol=1e-3 if k < len(f) else 2.5e-2))
    return rows
