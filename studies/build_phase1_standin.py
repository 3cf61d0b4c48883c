"""Build the Phase I flexible-array stand-in: mass points + 12 cantilever modes matching Table 5-5.

Writes ``data/arrays/phase1-standin/modes.npz`` (NumPy only, deterministic). The report gives the selected
modes' frequencies and participation factors (Table 5-5, lines 4140-4158) but no shapes (figures only), and the
rebuilt rollup model of issue 4 is not yet wired into the simulation. The stand-in:

* geometry and mass of the rigid plate of ``phase1-rigid`` [A5]: a W x L = 112.99 ft x 44.25 ft plate in the
  X_A-Z_A plane of the driver frame, root at z = 0, outward along +Z_A, normal Y_A, 3795 lbm; lumped into
  NX x NZ equal mass points at the cell centres;
* four families, told apart by direction and symmetry about the plate's centre line x = 0: out-of-plane (u_y)
  symmetric (participation = base translation along Y_A), out-of-plane antisymmetric (base rotation about the
  root axis Z_A: u_y = x), in-plane symmetric (u_z even, axial translation along Z_A), in-plane antisymmetric
  (u_x even, shear translation along X_A), as the participation definitions of 5.1.1.3 (lines 3922-3928, 4138);
* each family's shapes are mass-orthonormal combinations of clamped-root basis functions (uniform cantilever
  beam functions in z for the transverse families, clamped-free bar functions for the axial one, times even/odd
  polynomials in x), chosen by a Householder construction so that each mode's participation
  ``(sum m phi . r)^2 / (mu_n * total)`` equals Table 5-5 exactly; frequencies are Table 5-5's.

Modes from different families are mass-orthogonal by direction/parity, so the 12 shapes are mass-orthonormal.
Run: ``python studies/build_phase1_standin.py`` (rewrites the file; the test tests/test_flexible_standin.py checks
it against Table 5-5 and the rigid plate).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "data" / "arrays" / "phase1-standin" / "modes.npz"
FT, LBM = 0.3048, 0.45359237
W, L, MASS = 112.99 * FT, 44.25 * FT, 3795.0 * LBM
NX, NZ = 12, 6
DAMPING = 0.005  # modal damping ratio of every mode [-] (structural, no value in the report) [A12]


def beam_functions(z, n):
    """Uniform clamped-free beam mode functions at ``z / L`` (n functions, unnormalised)."""
    f = lambda x: np.cos(x) * np.cosh(x) + 1.0  # noqa: E731
    out = []
    for i in range(n):
        b = brentq(f, (i + 0.5) * np.pi - 0.6, (i + 0.5) * np.pi + 0.6)
        s = (np.cosh(b) + np.cos(b)) / (np.sinh(b) + np.sin(b))
        x = b * z
        out.append(np.cosh(x) - np.cos(x) - s * (np.sinh(x) - np.sin(x)))
    return np.array(out)


def bar_functions(z, n):
    """Clamped-free bar functions sin((2j - 1) pi z / 2) at ``z / L``."""
    return np.array([np.sin((2 * j + 1) * np.pi * z / 2.0) for j in range(n)])


def family_modes(basis, rigid, m, fractions):
    """Mass-orthonormal shapes (k, n3) with participations ``fractions`` (k,) in the span of ``basis`` (K, n3).

    ``rigid`` (n3,) is the rigid-body pattern whose participation is prescribed; ``m`` (n3,) the mass of each DOF.
    """
    G = basis * np.sqrt(m)  # mass-weighted: inner products become dot products
    Qb, _ = np.linalg.qr(G.T)  # orthonormal columns spanning the family
    r = rigid * np.sqrt(m)
    c = Qb.T @ r / np.sqrt(r @ r)  # participations of the orthonormal basis: |c|^2 <= 1
    t = np.sqrt(fractions) / np.linalg.norm(c)
    if t @ t >= 1.0:
        raise ValueError("basis too small for the requested participations")
    # orthonormal basis of R^K whose first vector is c / |c|
    K = len(c)
    V, _ = np.linalg.qr(np.column_stack([c, np.eye(K)[:, : K - 1]]))
    V[:, 0] *= np.sign(V[:, 0] @ c)
    # Householder reflection with first column x = (t, s, 0, ...): its first k rows are orthonormal with first
    # entries t
    x = np.zeros(K)
    x[: len(t)] = t
    x[len(t)] = np.sqrt(1.0 - t @ t)
    w = np.eye(K)[0] - x
    O = np.eye(K) - 2.0 * np.outer(w, w) / (w @ w)
    coeffs = O[: len(t)] @ V.T  # (k, K) in the orthonormal basis Qb
    shapes_w = (Qb @ coeffs.T).T
    return shapes_w / np.sqrt(m)


def main():
    table = ROOT / "data" / "structures" / "phase1-rollup" / "table_5_5_interaction_modes.csv"
    rows = [r for r in csv.reader(line for line in table.open() if not line.startswith("#"))][1:]
    xs = (np.arange(NX) + 0.5) / NX * W - W / 2
    zs = (np.arange(NZ) + 0.5) / NZ * L
    X, Z = [a.ravel() for a in np.meshgrid(xs, zs, indexing="ij")]
    n = X.size
    pts = np.column_stack([X, np.zeros(n), Z])
    pm = np.full(n, MASS / n)
    m3 = np.repeat(pm, 3)
    xi, zi = X / (W / 2), Z / L
    beam = beam_functions(zi, 6)
    bar = bar_functions(zi, 6)

    def field(values, comp):
        out = np.zeros((values.shape[0], n, 3))
        out[:, :, comp] = values
        return out.reshape(values.shape[0], 3 * n)

    even = [np.ones(n), xi**2, xi**4]
    odd = [xi, xi**3, xi**5]
    fam = {
        ("out-of-plane", "symmetric"): (field(np.array([b * g for b in beam for g in even]), 1), field(np.ones((1, n)), 1)[0]),
        ("out-of-plane", "antisymmetric"): (field(np.array([b * g for b in beam for g in odd]), 1), field(X[None], 1)[0]),
        ("in-plane", "symmetric"): (field(np.array([b * g for b in bar for g in even]), 2), field(np.ones((1, n)), 2)[0]),
        ("in-plane", "antisymmetric"): (field(np.array([b * g for b in beam for g in even]), 0), field(np.ones((1, n)), 0)[0]),
    }
    shapes, freq, labels, part = [], [], [], []
    for key, (basis, rigid) in fam.items():
        sel = [r for r in rows if (r[0], r[1]) == key]
        fr = np.array([float(r[4]) / 100.0 for r in sel])
        sh = family_modes(basis, rigid, m3, fr)
        for r, s in zip(sel, sh):
            shapes.append(s.reshape(n, 3))
            freq.append(2 * np.pi * float(r[3]))
            labels.append(f"{r[0]} {r[1]} mode {r[2]}")
            part.append(float(r[4]))
    order = np.argsort(freq)
    shapes = np.stack(shapes, axis=-1)[:, :, order]
    OUT.parent.mkdir(parents=True, exist_ok=True)
    np.savez(
        OUT,
        point_position=pts,
        point_mass=pm,
        shapes=shapes,
        frequency=np.array(freq)[order],
        damping=np.full(len(freq), DAMPING),
        labels=np.array(labels)[order],
        participation_percent=np.array(part)[order],
    )
    print(f"wrote {OUT.relative_to(ROOT)}: {n} points, {len(freq)} modes")


if __name__ == "__main__":
    main()
