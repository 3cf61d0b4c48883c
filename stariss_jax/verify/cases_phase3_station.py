"""Verification case of the station's own spin pre-stress (structures/free_prestress.py; issue 12, Phase III)."""

from __future__ import annotations

import numpy as np

from stariss_jax.verify.registry import Row, register


def _skew(v):
    return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])


@register("station-prestress", "Free-free spin pre-stress by inertia relief vs the outboard-sum closed form, Euler's "
          "torque-free acceleration and support independence", expected_s=17)
def case_station_prestress(reduced: bool = False) -> list[Row]:
    """The inertia-relief pre-stress of a free-free spinning structure (:mod:`stariss_jax.structures.free_prestress`).

    (a) A free-free beam of lumped masses (``2k`` elements) along X spinning at 0.5 rad/s about Z through its
    centre, with attached masses at a radial offset beyond both tips: each element's axial force against
    ``Omega^2 sum m_j |x_j|`` over the masses outboard of it (NumPy, by hand), 1e-10 relative (round-off of a
    bordered solve). (b) A spatial 5-node frame with an attached offset mass with inertia, spinning about a NON-
    principal axis through an arbitrary point: the rigid angular acceleration of the relief against Euler's
    torque-free ``-I_c^-1 (w x I_c w)`` (NumPy inertia), 1e-10 relative; the element forces with the bordered
    solve against those with node 0 clamped, 1e-9 of the largest (the two displacements differ by a rigid
    motion). Reduced: k = 3 instead of 6 beam elements per half (the same comparisons; the closed form holds for
    any k).
    """
    import equinox as eqx
    import jax.numpy as jnp

    from stariss_jax.structures import assembly as asm
    from stariss_jax.structures import free_prestress as fp

    cid = "station-prestress"
    rows = []
    k, L, O, d, ma = (3 if reduced else 6), 10.0, 0.5, 1.5, 3.0
    x = np.linspace(-L, L, 2 * k + 1)
    m = 5.0 + 0.3 * np.abs(x)
    X = np.stack([x, 0 * x, 0 * x], 1)
    J = np.stack([0.2 + 0 * x, 0 * x, 0 * x], 1)
    s = asm.make_structure(X, beams=asm.Beams([(i, i + 1) for i in range(2 * k)], EA=1e7, EIy=1e4, EIz=1e4, GJ=1e4,
                                              ref=(0.0, 0.0, 1.0)),
                           masses=asm.PointMasses(range(2 * k + 1), m, inertia=J))
    att = fp.AttachedMasses.of([2 * k, 0], [ma, ma], [[L + d, 0.0, 0.0], [-L - d, 0.0, 0.0]])
    pre = eqx.filter_jit(fp.free_centrifugal_prestress)
    F = np.asarray(pre(s, jnp.array([0.0, 0.0, O]), jnp.zeros(3), att)[1]["beams"])
    ref = []
    for i in range(2 * k):
        a, b = x[i], x[i + 1]
        out = (x >= b) if a >= 0 else (x <= a)
        ref.append(O**2 * (np.sum(m[out] * np.abs(x[out])) + ma * (L + d)))
    ref = np.asarray(ref)
    rows.append(Row(cid, f"free-free beam ({2 * k} elements): max rel error of the axial forces vs Omega^2 sum m x "
                         "outboard", float(np.max(np.abs(F - ref) / ref)), 0.0, 1e-10, scale=1.0))

    Xf = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [2.0, 1.5, 0.0], [0.0, 1.5, 0.5], [1.0, 0.7, 2.0]])
    mf = np.array([10.0, 7.0, 12.0, 5.0, 8.0])
    Jf = np.zeros((5, 3, 3))
    Jf[1] = [[2.0, 0.3, 0.0], [0.3, 1.0, 0.1], [0.0, 0.1, 1.5]]
    y, my, Jy = np.array([1.5, 0.4, 2.8]), 4.0, np.diag([0.7, 0.2, 0.4])
    sf = asm.make_structure(Xf, beams=asm.Beams([(0, 1), (1, 2), (2, 3), (3, 0), (0, 4), (2, 4), (1, 4)], EA=2e6,
                                                EIy=2e4, EIz=3e4, GJ=1e4, ref=(0.3, 0.2, 1.0)),
                            masses=asm.PointMasses(range(5), mf, inertia=Jf))
    attf = fp.AttachedMasses.of([4], [my], [y], Jy[None])
    w, p = np.array([0.3, -0.2, 0.5]), np.array([0.1, 0.2, -0.3])
    _, F0, ex = pre(sf, jnp.asarray(w), jnp.asarray(p), attf)
    _, F1, _ = eqx.filter_jit(fp.free_centrifugal_prestress)(sf, jnp.asarray(w), jnp.asarray(p), attf, 0)
    mb, xb, Jb = np.append(mf, my), np.vstack([Xf, y]), np.concatenate([Jf, Jy[None]])
    c = (mb[:, None] * xb).sum(0) / mb.sum()
    Ic = sum(mk * (dk @ dk * np.eye(3) - np.outer(dk, dk)) for mk, dk in zip(mb, xb - c)) + Jb.sum(0)
    alpha = -np.linalg.solve(Ic, np.cross(w, Ic @ w))
    acc = np.asarray(ex["acc"])
    rows.append(Row(cid, "non-principal spin: |alpha - Euler's -I^-1 (w x I w)| / |alpha| [-]",
                    float(np.linalg.norm(acc[3:] - alpha) / np.linalg.norm(alpha)), 0.0, 1e-10, scale=1.0))
    fb, fs = np.asarray(F0["beams"]), np.asarray(F1["beams"])
    rows.append(Row(cid, "element forces: bordered solve vs node 0 clamped, max diff / max force [-]",
                    float(np.max(np.abs(fb - fs)) / np.max(np.abs(fb))), 0.0, 1e-9, scale=1.0))
    return rows
