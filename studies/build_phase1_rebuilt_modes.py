"""Full-wing modal data of the Phase I rollup array from the rebuilt half-wing structure models.

Writes ``data/arrays/phase1-rebuilt/modes.npz`` (the simulation's flexible-array format, ``docs/flexible.md``)
from the four half-wing files of ``data/structures/phase1-rollup/`` (``out_of_plane_{symmetric,antisymmetric}``,
``in_plane_{symmetric,antisymmetric}.toml``), solved with the JAX FE API (``io.load_structure``,
``modal.modal_analysis``). Deterministic; rerun to regenerate. Sources and every assumption:
``data/arrays/phase1-rebuilt/README.md``. Line numbers refer to ``../shared/seed/NASA-CR-112145.txt``.

Construction:

* the 12 Table 5-5 modes (lines 4140-4158) are picked by family and mode number (mode k = the k-th lowest mode
  of its half-wing model, the numbering of Tables 5-2, 5-3, 5-4);
* the half wing (boom along X1, supports along X2 >= 0, normal X3, root/clamp at node 100) is mirrored across
  the boom centreline X2 = 0: node (x1, x2) -> (x1, -x2), displacement u -> s (u1, -u2, u3) with s = +1 for
  symmetric and s = -1 for antisymmetric modes (out of plane: u3 even / odd; in plane: symmetric = u1 even,
  u2 odd, antisymmetric = u1 odd, u2 even), so the mirrored field is the symmetric/antisymmetric continuation
  that the half model's boom boundary conditions stand for (lines 3854, 3868, 3907);
* nodes on the symmetry plane (boom nodes 91..99 and the root node 100, X2 = 0) appear once, with twice the
  half model's mass: the half model carries the full Table 5-1 boom weights at half the boom stiffness, i.e. it
  is exactly one half of a wing whose plane nodes weigh twice Table 5-1's. With that choice the mirrored shapes
  are eigenvectors of the full wing at the half model's frequencies, the full-wing mass is 2 x 1672.67 =
  3345.34 lb (Table 5-1 totals, README of phase1-rollup) and the participations equal the half model's;
* shapes keep the translations only (the simulation's mass points carry no rotary inertia, line 1098) and are
  renormalised to unit generalised mass on the full-wing point masses; the retained fraction is printed and
  stored;
* axes: X1 (boom, outward from the root) -> +Z_A, X2 (supports) -> +X_A, X3 (normal) -> +Y_A (a proper
  rotation), root node 100 at the origin.

Run: ``python studies/build_phase1_rebuilt_modes.py``. Checked by ``tests/test_flexible_rebuilt.py``.
"""

from __future__ import annotations

import csv
from pathlib import Path

import jax

jax.config.update("jax_enable_x64", True)

import numpy as np  # noqa: E402

from stariss_jax.structures import assembly as asm  # noqa: E402
from stariss_jax.structures import io, modal  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
STRUCT = ROOT / "data" / "structures" / "phase1-rollup"
OUT = ROOT / "data" / "arrays" / "phase1-rebuilt" / "modes.npz"
DAMPING = 0.005  # modal damping ratio of every mode, as the stand-in [A12] (no value in the report)
LB = 0.45359237  # kg per lbm
#: structure frame (X1, X2, X3) -> driver frame (X_A, Y_A, Z_A): rows are driver axes in structure components
C_AS = np.array([[0.0, 1.0, 0.0],   # X_A = X2 (supports)
                 [0.0, 0.0, 1.0],   # Y_A = X3 (normal)
                 [1.0, 0.0, 0.0]])  # Z_A = X1 (boom, outward)
MIRROR = np.array([1.0, -1.0, 1.0])
FILES = {("out-of-plane", "symmetric"): "out_of_plane_symmetric", ("out-of-plane", "antisymmetric"): "out_of_plane_antisymmetric",
         ("in-plane", "symmetric"): "in_plane_symmetric", ("in-plane", "antisymmetric"): "in_plane_antisymmetric"}


def table_5_5():
    path = STRUCT / "table_5_5_interaction_modes.csv"
    return [r for r in csv.reader(line for line in path.open() if not line.startswith("#"))][1:]


def half_wing(name):
    """(nodes (n,3) [m], masses (n,) [kg], shapes (n,3,N) translations, omega (N,), gm_full (N,), ids) of one file."""
    s, _ = io.load_structure(STRUCT / f"{name}.toml")
    res = modal.modal_analysis(s)
    m, _ = asm.node_lumped_masses(s)
    V = np.asarray(res.full_shapes).reshape(s.n_nodes, 6, -1)
    return (np.asarray(s.nodes), np.asarray(m), V[:, :3, :], np.asarray(res.omega),
            np.asarray(res.generalized_mass), tuple(s.node_ids))


def build():
    rows = table_5_5()
    base = None
    shapes, freq, labels, part_table, retained, half_gm_tr = [], [], [], [], [], []
    cache = {}
    for motion, sym, mode, f_hz, pct in rows:
        key = (motion, sym)
        if key not in cache:
            cache[key] = half_wing(FILES[key])
        X, m, S, w, gm, ids = cache[key]
        if base is None:
            base = (X, m, ids)
        assert np.allclose(X, base[0]) and np.allclose(m, base[1]) and ids == base[2], "files disagree on nodes"
        k = int(mode) - 1
        shapes.append(S[:, :, k])
        freq.append(w[k])
        labels.append(f"{motion} {sym} mode {mode}")
        part_table.append(float(pct))
        half_gm_tr.append(np.einsum("k,ka,ka->", m, S[:, :, k], S[:, :, k]) / gm[k])
    X, m, ids = base
    on_plane = np.abs(X[:, 1]) < 1e-9
    off = np.nonzero(~on_plane)[0]
    # full wing: half-wing nodes (plane nodes with twice the mass) + mirror images of the off-plane nodes
    pos_s = np.vstack([X, X[off] * MIRROR])
    mass = np.concatenate([np.where(on_plane, 2.0 * m, m), m[off]])
    full = []
    for (motion, sym), S in zip([tuple(label.split()[:2]) for label in labels], shapes):
        sgn = 1.0 if sym == "symmetric" else -1.0
        full.append(np.vstack([S, sgn * S[off] * MIRROR]))
    full = np.stack(full, axis=-1)  # (n_full, 3, 12) structure axes
    root = X[list(ids).index(100)]
    pos = (pos_s - root) @ C_AS.T
    full = np.einsum("ab,kbn->kan", C_AS, full)
    gm_tr = np.einsum("k,kan,kan->n", mass, full, full)
    full = full / np.sqrt(gm_tr)
    # full-wing generalised mass incl. rotary terms = 2 x the half model's (plane-node masses/inertias doubled)
    retained = np.array(half_gm_tr)
    order = np.argsort(freq)
    return {
        "point_position": pos, "point_mass": mass, "shapes": full[:, :, order],
        "frequency": np.array(freq)[order], "damping": np.full(len(freq), DAMPING),
        "labels": np.array(labels)[order], "participation_percent": np.array(part_table)[order],
        "mass_fraction_retained": retained[order],
        "node_ids": np.concatenate([np.asarray(ids), -np.asarray(ids)[off]]),
    }


def main():
    d = build()
    OUT.parent.mkdir(parents=True, exist_ok=True)
    np.savez(OUT, **d)
    m = d["point_mass"]
    print(f"wrote {OUT.relative_to(ROOT)}: {m.size} points, {d['frequency'].size} modes, "
          f"total {m.sum() / LB:.2f} lbm, mass fraction retained min {d['mass_fraction_retained'].min():.6f}")


if __name__ == "__main__":
    main()
