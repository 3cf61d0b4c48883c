"""Verification cases of the structural core (issue 4): ``stariss-jax verify table-6-2 ...``.

Every row compares a stariss-jax number with an independent one: the report's tables (NASA CR-112145, line
numbers cited), closed forms, a Rayleigh-Ritz solution written here in NumPy, or the SciPy reference
(:mod:`stariss_jax.reference.structures_ref`). Tolerances are stated per row and justified in the
comments (mostly: the number of printed digits).
"""

from __future__ import annotations

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from stariss_jax.verify.registry import Row, register, table_6_1

_BETA_CANT = np.array([1.875104069, 4.694091133, 7.854757438, 10.99554073, 14.13716839])
_BETA_FREE_SYM = np.array([4.730040745, 10.99560784, 17.27875966, 23.56194490, 29.84513021])


def _jit(f):
    return eqx.filter_jit(f)


# ---------------------------------------------------------------------------------------------- table-6-2
@register("table-6-2", "Table 6-2 cantilever: inferred 4-point model vs NASTRAN/Gupta; fine mesh vs continuous",
          expected_s=16)
def case_table_6_2(reduced: bool = False) -> list[Row]:
    """Table 6-2 (lines 5127-5153) frequencies and 4-point shapes; fine-mesh convergence to the continuous beam.

    The same in both sizes: small fixed models whose cost is compiling the eigen-solutions, not their size.
    """
    from stariss_jax.reference import structures_ref as ref
    from stariss_jax.structures import examples as ex
    from stariss_jax.structures import io as sio
    from stariss_jax.structures import modal

    cid = "table-6-2"
    rows = []
    s = ex.table_6_2_cantilever()
    res = _jit(modal.modal_analysis)(s)
    w = np.asarray(res.omega)
    for prog, tol in (("NASTRAN", 2e-6), ("GUPTA", 1e-3)):
        # NASTRAN printed to 7 digits (our model hits 1e-6); Gupta's mode 3 differs from NASTRAN by 7.5e-4
        for k, wr in enumerate(ex.TABLE_6_2["freq_rad_s"][prog]):
            rows.append(Row(cid, f"mode {k + 1} frequency vs {prog} [rad/s]", w[k], wr, tol))
    z = np.asarray(res.full_shapes).reshape(5, 6, -1)[1:, 2, :3]
    printed = np.array(ex.TABLE_6_2["shapes"]["NASTRAN"])
    for k in range(3):
        p = printed[k]
        j = int(np.argmax(np.abs(p)))
        v = z[:, k] / z[j, k] * p[j]
        err = np.abs(v - p)
        if k == 2:
            rows.append(Row(cid, "mode 3 point 2 shape vs NASTRAN 0.3389 (Gupta 0.3358; likely misprint)",
                            v[1], p[1], 2e-2))
            err[1] = 0.0
        rows.append(Row(cid, f"mode {k + 1} 4-point shape, max abs error vs NASTRAN [-]", float(err.max()), 0.0,
                        1.5e-4, scale=1.0))  # 4 printed decimals
    # the same model through the TOML file and the SciPy reference
    spec = sio.load_spec(_examples() / "table-6-2-cantilever.toml")
    w_ref, _ = ref.modes_ref(spec, 3)
    s2 = sio.structure_from_spec(spec)
    w_toml = np.asarray(_jit(modal.modal_analysis)(s2, 3).omega)
    for k in range(3):
        rows.append(Row(cid, f"mode {k + 1}: TOML model vs SciPy reference [rad/s]", w_toml[k], w_ref[k], 1e-10))
    # fine mesh (consistent mass, 32 elements) vs the continuous beam with the same EI, m and L = 40 in
    EI, m, L = 1e7 * ex.LBF * ex.IN**2, 0.01 * ex.LBF / ex.IN**2, 40 * ex.IN
    fine = ex.uniform_beam(32, L, EI, m, lumped=False, EA=1e6 * EI / L**2)
    wf = np.asarray(_jit(modal.modal_analysis)(fine, 8).omega)[::2]
    exact = _BETA_CANT**2 * np.sqrt(EI / (m * L**4))
    for k in range(3):
        rows.append(Row(cid, f"fine mesh mode {k + 1} vs continuous (b L)^2 sqrt(EI/mL^4) [rad/s]", wf[k],
                        exact[k], 1e-5))  # h^4 convergence: 2.5e-6 at mode 3
    return rows


def _examples():
    from stariss_jax.paths import data_dir

    return data_dir() / "structures" / "examples"


# ------------------------------------------------------------------------------------------- table-6-1-fe
def table_6_1_fe(n_elements=20):
    """Table 6-1 (lines 4951-4963) recomputed from finite-element cantilever modes.

    A free-free uniform beam (length 2 l) is two cantilevers of length l on a zero-mass rigid centre; for
    symmetric motion the centre translates by ``y0`` and each half deflects by ``sum phi_k eta_k``:
    ``[[m_h, L^T], [L, I]] [y0, eta]'' + diag(0, w_k^2) [y0, eta] = 0`` with ``m_h`` the half-beam mass and
    ``L_k = phi_k^T M r`` its modal participation factors (both halves give the same equations).

    Returns dict: ``coupled`` {n: ratios (n,)}, ``cantilever`` (5,), ``free_free`` (5,) ratios to the exact
    first free-free symmetric frequency.
    """
    from stariss_jax.structures import assembly as asm
    from stariss_jax.structures import modal

    EI, m, l = 1.0, 1.0, 1.0
    X = np.zeros((n_elements + 1, 3))
    X[:, 0] = np.linspace(0, l, n_elements + 1)
    beams = asm.Beams([(i, i + 1) for i in range(n_elements)], EA=1e3, EIy=EI, EIz=EI, GJ=1.0, mass_per_length=m)
    active = {i: "z ry" for i in range(n_elements + 1)}
    half = asm.make_structure(X, beams=beams, fixed=[(0, "all")], active=active, lumped=False)
    res = _jit(modal.modal_analysis)(half, 6)
    p = _jit(modal.participation)(half, res)
    Lk = np.asarray(p["L"])[:, 2]
    mh = float(np.asarray(p["total"])[2])
    wk = np.asarray(res.omega)
    w_ff1 = _BETA_FREE_SYM[0] ** 2 / 4.0 * np.sqrt(EI / (m * l**4))  # length 2l: (b/2l)^2 -> b^2/4
    coupled = {}
    for n in range(1, 6):
        Mh = np.block([[np.array([[mh]]), Lk[None, :n]], [Lk[:n, None], np.eye(n)]])
        Kh = np.diag(np.r_[0.0, wk[:n] ** 2])
        import scipy.linalg as sl

        w2 = sl.eigh(Kh, Mh, eigvals_only=True)
        coupled[n] = np.sqrt(np.sort(w2)[1:]) / w_ff1
    # free-free FE beam of length 2l (symmetric modes are every other elastic mode)
    X2 = np.zeros((2 * n_elements + 1, 3))
    X2[:, 0] = np.linspace(0, 2 * l, 2 * n_elements + 1)
    beams2 = asm.Beams([(i, i + 1) for i in range(2 * n_elements)], EA=1e3, EIy=EI, EIz=EI, GJ=1.0,
                       mass_per_length=m)
    ff = asm.make_structure(X2, beams=beams2, active={i: "z ry" for i in range(2 * n_elements + 1)}, lumped=False)
    wff = np.asarray(_jit(modal.modal_analysis)(ff, 12).omega)[2:]  # two rigid-body modes (z, ry)
    return {"coupled": coupled, "cantilever": wk[:5] / w_ff1, "free_free": wff[0:10:2] / w_ff1,
            "half_mass": mh}


_TABLE_6_1 = table_6_1()  # data/verification/table_6_1.csv (lines 4951-4963)


@register("table-6-1-fe", "Table 6-1 from FE cantilever modes + rigid centre (hybrid coordinates)", expected_s=12)
def case_table_6_1_fe(reduced: bool = False) -> list[Row]:
    """Table 6-1 ratios f_n / f_1,free-free from finite-element cantilever modes (20 consistent elements).

    The same in both sizes: small fixed models whose cost is compiling the eigen-solutions, not their size.
    """
    cid = "table-6-1-fe"
    r = table_6_1_fe()
    rows = [Row(cid, "half-beam mass r^T M r / (m l) [-]", r["half_mass"], 1.0, 1e-12)]
    for n, vals in _TABLE_6_1["coupled"].items():
        for k, v in enumerate(vals):
            # errata: an exact recomputation matches the coupled columns within 0.3%; target 0.5%
            rows.append(Row(cid, f"{n}-mode cantilever + rigid body, mode {k + 1} ratio", r["coupled"][n][k], v, 5e-3))
    for k, v in enumerate(_TABLE_6_1["free_free"]):
        rows.append(Row(cid, f"free-free FE beam, symmetric mode {k + 1} ratio", r["free_free"][k], v, 1e-3))
    for k, v in enumerate(_TABLE_6_1["cantilever"]):
        # the printed uncoupled column is 0.2-0.6% high (ERRATA.md); 0.7% covers it
        rows.append(Row(cid, f"uncoupled cantilever mode {k + 1} ratio (printed 0.2-0.6% high)",
                        r["cantilever"][k], v, 7e-3))
    return rows


# ------------------------------------------------------------------------------------------ gyro-matrices
def report_spin_bands(which: str, rotational_centrifugal=False):
    """Generate ``G[i, i+1]/Omega`` and ``K_c[i, i]/Omega^2`` in the report's DOF sequence and units.

    Args:
        which: ``"station"`` (Tables A-9/A-10 -> A-11/A-12) or ``"array"`` (A-14/A-15 -> A-16/A-17).

    Returns:
        ``(band, diag, G, Kc)``: per-DOF values (report units: lb-s/in, lb-s-in for rotations) and the full
        reduced matrices, spin about z at 1 rad/s.
    """
    from stariss_jax.structures import assembly as asm
    from stariss_jax.structures import examples as ex
    from stariss_jax.structures import gyroscopic as gy
    from stariss_jax.structures import report_data as rd

    if which == "station":
        ids = sorted(rd.A9)
        data = np.array([rd.A9[i] for i in ids])
        mass, X, Jx = data[:, 0], data[:, 1:4], data[:, 4]
        dofs = {i: asm.DOF_NAMES for i in ids}
    else:
        ids = sorted(rd.A14)
        data = np.array([rd.A14[i] for i in ids])
        mass, X, Jx = data[:, 0], data[:, 1:4], np.zeros(len(ids))
        dofs = rd.A15_DOFS
    lb_s2_in = ex.LBF * ex.IN  # lb-s^2-in -> kg m^2
    inertia = np.zeros((len(ids), 3, 3))
    inertia[:, 0, 0] = Jx * lb_s2_in
    s = asm.Structure(nodes=jnp.asarray(X * ex.IN),
                      masses=asm.PointMasses(list(range(len(ids))), mass * ex.LB_S2_PER_IN, inertia))
    G, Kc = gy.structure_spin_matrices(s, jnp.array([0.0, 0.0, 1.0]), rotational_centrifugal)
    seq = [6 * k + asm.DOF_NAMES.index(d) for k, i in enumerate(ids) for d in dofs[i]]
    scale = np.array([ex.LB_S2_PER_IN if (d % 6) < 3 else lb_s2_in for d in seq])  # report units per DOF
    Gs = np.asarray(G)[np.ix_(seq, seq)]
    Ks = np.asarray(Kc)[np.ix_(seq, seq)]
    band = np.r_[np.diag(Gs, 1) / scale[:-1], 0.0]
    diag = np.diag(Ks) / scale
    return band, diag, Gs, Ks


@register("gyro-matrices", "Coriolis/centrifugal matrices from Tables A-9/A-10, A-14/A-15 vs A-11/A-12, A-16/A-17",
          expected_s=10)
def case_gyro_matrices(reduced: bool = False) -> list[Row]:
    """G and K_c generated from node masses/inertias against the report's listings (spin about z).

    The same in both sizes: small fixed models whose cost is compiling the eigen-solutions, not their size.
    """
    from stariss_jax.reference import structures_ref as ref
    from stariss_jax.structures import report_data as rd

    cid = "gyro-matrices"
    rows = []
    for which, tG, tK, nG, nK in (("station", rd.A11_BAND, rd.A12_DIAG, "A-11", "A-12"),
                                   ("array", rd.A16_BAND, rd.A17_DIAG, "A-16", "A-17")):
        band, diag, Gs, Ks = report_spin_bands(which)
        for name, ours, tab in ((f"{nG} G[i,i+1]/Omega", band, tG), (f"{nK} Kc[i,i]/Omega^2", diag, tK)):
            tab = tab.copy()
            nz = tab != 0
            skip = np.zeros(len(tab), bool)
            if which == "station":
                # node 17 (last 6 DOFs): A-9 prints mass .01295 and A-10 inertia 10.282 where use
                # 0.01294 and 10.28432 -- the listings were computed from unrounded data
                skip[-6:] = True
                r17 = np.abs(ours[skip & nz] - tab[skip & nz]) / np.abs(tab[skip & nz])
                rows.append(Row(cid, f"{name}: node 17 (printed mass/inertia rounded differently)", float(r17.max()),
                                0.0, 1e-3, scale=1.0))
                if name.startswith("A-11"):
                    # DOF 79 (node 14 x-y) prints -25.49926; A-12 lists m14 = 12.79468 (A-9: 12.795), so 2m =
                    # 25.58936: a misprint in A-11, checked against 2 x A-12's value
                    rows.append(Row(cid, "A-11 DOF 79 (printed -25.49926, misprint) vs -2 x A-12's m14", ours[78],
                                    -2 * 12.79468, 1e-4))
                    skip[78] = True
                tol = 1e-4  # masses printed to 5 significant digits, listings to 7
            else:
                # A-14 prints 4 significant digits and not always rounded (0.14192 -> .1418, 0.78787 -> .7873)
                tol = 1e-3
            sel = nz & ~skip
            rel = np.abs(ours[sel] - tab[sel]) / np.abs(tab[sel])
            rows.append(Row(cid, f"{name}: max rel err over {int(sel.sum())} printed nonzeros", float(rel.max()), 0.0,
                            tol, scale=1.0))
            zero_scale = np.abs(tab).max()
            rows.append(Row(cid, f"{name}: max |ours| where printed 0 (rel. to max entry)",
                            float(np.abs(ours[~nz]).max() / zero_scale), 0.0, 1e-12, scale=1.0))
        rows.append(Row(cid, f"{which}: G skew-symmetry max|G + G^T|", float(np.abs(Gs + Gs.T).max()), 0.0, 1e-15,
                        scale=1.0))
    # the same generator in the NumPy reference, full rotational terms, an inclined spin axis
    rng = np.random.default_rng(1)
    m = rng.uniform(0.5, 2.0, 4)
    A = rng.normal(size=(4, 3, 3))
    J = np.einsum("nij,nkj->nik", A, A) + np.eye(3)
    spin = np.array([0.3, -0.5, 0.8])
    from stariss_jax.structures import gyroscopic as gy

    G, Kc = (np.asarray(a) for a in gy.spin_matrices(jnp.asarray(m), jnp.asarray(J), jnp.asarray(spin)))
    Gr, Kcr = ref.spin_matrices_ref(m, J, spin)
    rows.append(Row(cid, "general J, inclined spin: G vs NumPy reference (max abs)", float(np.abs(G - Gr).max()), 0.0,
                    1e-14, scale=1.0))
    rows.append(Row(cid, "general J, inclined spin: Kc vs NumPy reference (max abs)", float(np.abs(Kc - Kcr).max()),
                    0.0, 1e-14, scale=1.0))
    return rows


# --------------------------------------------------------------------------------------------- spin-trend
def rotating_beam_ritz(lam, n_modes=10, n_quad=4001):
    """Rayleigh-Ritz flapwise frequencies of a uniform cantilever spinning about its root (hub radius 0),
    ``(EI w'')'' - (N w')' + m w'' = 0``, ``N = m Omega^2 (L^2 - x^2)/2``, with ``n_modes`` non-rotating
    cantilever modes as basis (NumPy, independent of the FE code). Returns dimensionless
    ``w sqrt(m L^4 / EI)`` (ascending) for ``lam = Omega sqrt(m L^4 / EI)``."""
    import scipy.linalg as sl
    from scipy.optimize import brentq

    betas = [brentq(lambda b: np.cos(b) * np.cosh(b) + 1, (k + 0.5) * np.pi - 1, (k + 0.5) * np.pi + 1)
             for k in range(n_modes)]
    x = np.linspace(0.0, 1.0, n_quad)
    wq = np.full(n_quad, x[1])
    wq[0] = wq[-1] = x[1] / 2
    F, D = [], []
    for b in betas:
        sg = (np.sinh(b) - np.sin(b)) / (np.cosh(b) + np.cos(b))
        F.append(np.cosh(b * x) - np.cos(b * x) - sg * (np.sinh(b * x) - np.sin(b * x)))
        D.append(b * (np.sinh(b * x) + np.sin(b * x) - sg * (np.cosh(b * x) - np.cos(b * x))))
    F, D = np.array(F), np.array(D)
    Mm = (F * wq) @ F.T
    K = np.diag(np.array(betas) ** 4 * np.diag(Mm)) + lam**2 * (D * ((1 - x**2) / 2 * wq)) @ D.T
    return np.sqrt(sl.eigh(K, Mm, eigvals_only=True))


def surrogate_spinning_array():
    """Planar surrogate of the artificial-G rollup array for the spin trend (not the report's model).

    Geometry and masses of Table A-14 (lines 6963-6996); boom along x through nodes 26 (root) - 24 - 27 -
    28 - 25 - 21 with the 5.1.1 boom properties (lines 3838-3840); inner (x = 48 in) and outer (x = 1056 in)
    support beams along y with the support properties; four strings at y = +-58.5, +-130.5 in through the
    x = 300, 552, 804 in nodes, 340 lb each (5.2.4, line 4847) held fixed, as the report did, with the axial
    stiffness of a 72 in Kapton strip. Node 22's y is
    restrained (A-17), node 23's far end too. Connectivity is an assumption (Fig 5-54 is missing).
    """
    from stariss_jax.structures import assembly as asm
    from stariss_jax.structures import examples as ex
    from stariss_jax.structures import report_data as rd

    ids = sorted(rd.A14)
    k = {i: n for n, i in enumerate(ids)}
    data = np.array([rd.A14[i] for i in ids])
    X = data[:, 1:4] * ex.IN
    lbin2 = ex.LBF * ex.IN**2
    boom = [(26, 24), (24, 27), (27, 28), (28, 25), (25, 21)]
    inner = [(22, 17), (17, 19), (19, 24), (24, 20), (20, 18), (18, 23)]
    outer = [(13, 15), (15, 21), (21, 16), (16, 14)]
    conn = [(k[a], k[b]) for a, b in boom + inner + outer]
    nb, ni = len(boom), len(inner) + len(outer)
    EA = np.r_[np.full(nb, 11.45e6), np.full(ni, 23.4e6)] * ex.LBF
    EIz = np.r_[np.full(nb, 1585e6), np.full(ni, 840e6)] * lbin2  # in-plane bending (local z = global z)
    EIy = np.r_[np.full(nb, 1489e6), np.full(ni, 160e6)] * lbin2  # out-of-plane bending
    GJ = np.r_[np.full(nb, 23.1e6), np.full(ni, 23.1e6)] * lbin2
    beams = asm.Beams(conn, EA=EA, EIy=EIy, EIz=EIz, GJ=GJ, ref=(0.0, 1.0, 0.0))
    beams = eqx.tree_at(lambda b: b.ref, beams, jnp.asarray(np.where(
        np.abs(X[[c[1] for c in conn], 1] - X[[c[0] for c in conn], 1])[:, None] > 0, [1.0, 0.0, 0.0],
        [0.0, 1.0, 0.0])))
    strings = []
    for y_nodes in ((17, 9, 1, 5, 13), (19, 11, 3, 7, 15), (20, 12, 4, 8, 16), (18, 10, 2, 6, 14)):
        strings += [(k[a], k[b]) for a, b in zip(y_nodes[:-1], y_nodes[1:])]
    # axial stiffness of a Kapton strip (5.1.1.2: t = 0.004 in, E = 450000 psi) about 72 in wide
    rods = asm.Rods(strings, EA=450000.0 * 0.004 * 72.0 * ex.LBF, tension=340.0 * ex.LBF)
    masses = asm.PointMasses(list(range(len(ids))), data[:, 0] * ex.LB_S2_PER_IN)
    fixed = [(k[26], "all"), (k[22], "y"), (k[23], "all")]
    return asm.make_structure(X, beams=beams, rods=rods, masses=masses, fixed=fixed, node_ids=tuple(ids))


@register("spin-trend", "Spin-rate trends: Table 5-22 law, surrogate array, Southwell rotating beam, oscillator",
          expected_s=26)
def case_spin_trend(reduced: bool = False) -> list[Row]:
    """In-plane modes fall with spin and out-of-plane modes stay (Table 5-22); rotating beam; spinning oscillator.

    The same in both sizes: small fixed models whose cost is compiling the eigen-solutions, not their size.
    """
    from stariss_jax.structures import assembly as asm
    from stariss_jax.structures import examples as ex
    from stariss_jax.structures import gyroscopic as gy
    from stariss_jax.structures import report_data as rd

    cid = "spin-trend"
    rows = []
    t = rd.TABLE_5_22
    f_spin = np.array(t["rpm"]) / 60.0
    # (a) the report's own numbers: in-plane f^2 = f0^2 - f_spin^2 (centrifugal softening, weak Coriolis)
    for mode in (3, 11, 20, 28):
        f = np.array(t["in_plane"][mode])
        for j in (1, 2, 3):
            pred = np.sqrt(f[0] ** 2 - f_spin[j] ** 2)
            # 4 printed digits and a small Coriolis coupling: 0.3%
            rows.append(Row(cid, f"Table 5-22 in-plane mode {mode} at {t['rpm'][j]:g} rpm vs sqrt(f0^2 - fs^2)",
                            f[j], pred, 3e-3))
    oop = np.array(list(t["out_of_plane"].values()))
    rows.append(Row(cid, "Table 5-22 out-of-plane modes: max rel change 0-12 rpm", float(
        np.max(np.abs(oop / oop[:, :1] - 1))), 0.0, 2.5e-3, scale=1.0))  # mode 10: 0.5142 -> 0.5151
    # (b) our solver on the planar surrogate array, tension held fixed
    s = surrogate_spinning_array()
    om = jnp.asarray(np.array(t["rpm"]) * 2 * np.pi / 60.0)

    @eqx.filter_jit
    def spin_modes(s, o):
        g = gy.spinning_modal_analysis(s, o, rotational_centrifugal=True, n_modes=12)
        return g.omega, g.shapes

    K, M = asm.assemble(s)
    red = asm.reduction(s, K)
    zsel = np.array([d % 6 == 2 for d in red.dofs])
    out_f, in_f = [], []
    for o in om:
        w, q = spin_modes(s, o)
        q = np.asarray(q)
        frac = np.sum(np.abs(q[zsel]) ** 2, 0) / np.sum(np.abs(q) ** 2, 0)
        out_f.append(np.asarray(w)[frac > 0.5] / (2 * np.pi))
        in_f.append(np.asarray(w)[frac <= 0.5] / (2 * np.pi))
    n_o = min(len(a) for a in out_f)
    n_i = min(len(a) for a in in_f)
    out_f = np.array([a[:n_o] for a in out_f])
    in_f = np.array([a[:n_i] for a in in_f])
    rows.append(Row(cid, f"surrogate array: {n_o} out-of-plane modes, max rel change 0-12 rpm",
                    float(np.max(np.abs(out_f / out_f[:1] - 1))), 0.0, 1e-9, scale=1.0))
    rows.append(Row(cid, f"surrogate array: {n_i} in-plane modes all fall monotonically (1 = yes)",
                    float(np.all(np.diff(in_f, axis=0) < 0)), 1.0, 0.0))
    pred = np.sqrt(in_f[0, 0] ** 2 - f_spin[3] ** 2)
    # Coriolis coupling to other in-plane modes shifts the lowest one a little: 2%
    rows.append(Row(cid, f"surrogate array: lowest in-plane mode at 12 rpm vs sqrt(f0^2 - fs^2) "
                         f"(f0 = {in_f[0, 0]:.3f} Hz)", in_f[3, 0], pred, 2e-2))
    # (c) uniform cantilever spinning about its root (Southwell-type stiffening), 24 consistent elements
    beam = ex.uniform_beam(24, 1.0, 1.0, 1.0, lumped=False, EA=1e6)

    @eqx.filter_jit
    def beam_w(s, lam):
        return gy.spinning_modal_analysis(s, lam, prestress=True, n_modes=6).omega

    literature = {1.0: 3.6816, 12.0: 13.1702}  # Wright et al. (1982), Hodges & Rutkowski (1981) tables
    for lam in (1.0, 12.0):
        w = np.asarray(beam_w(beam, lam))
        rz = rotating_beam_ritz(lam)
        flap = w[np.argmin(np.abs(w - rz[0]))]
        rows.append(Row(cid, f"rotating cantilever lambda={lam:g}: flap mode 1 vs Rayleigh-Ritz", flap, rz[0], 1e-3))
        if lam in literature:
            rows.append(Row(cid, f"rotating cantilever lambda={lam:g}: flap mode 1 vs literature", flap,
                            literature[lam], 1e-3))
        chord = np.sort(w)[0]
        rows.append(Row(cid, f"rotating cantilever lambda={lam:g}: chordwise mode 1 vs sqrt(w_flap^2 - Omega^2)",
                        chord, np.sqrt(rz[0] ** 2 - lam**2), 2e-3))
        flap2 = w[np.argmin(np.abs(w - rz[1]))]
        rows.append(Row(cid, f"rotating cantilever lambda={lam:g}: flap mode 2 vs Rayleigh-Ritz", flap2, rz[1], 2e-3))
    # (d) spinning anisotropic oscillator: (a - w^2)(b - w^2) = 4 O^2 w^2, a = wx^2 - O^2, b = wy^2 - O^2
    m, kx, ky, kz, O = 2.0, 50.0, 80.0, 30.0, 1.7
    osc = asm.make_structure(np.zeros((1, 3)), masses=asm.PointMasses([0], m),
                             springs=asm.Springs([(0, -1)], [kx, ky, kz, 0, 0, 0]))
    w = np.sort(np.asarray(_jit(gy.spinning_modal_analysis)(osc, O).omega))
    a, b = kx / m - O**2, ky / m - O**2
    B = a + b + 4 * O**2
    ex_w = np.sort(np.sqrt([(B - np.sqrt(B * B - 4 * a * b)) / 2, (B + np.sqrt(B * B - 4 * a * b)) / 2, kz / m]))
    for j in range(3):
        rows.append(Row(cid, f"spinning oscillator frequency {j + 1} vs closed form [rad/s]", w[j], ex_w[j], 1e-12))
    return rows


# ----------------------------------------------------------------------------------------- free-free-rigid
@register("free-free-rigid", "Free-free rigid-body modes carry total mass/inertia; orthogonality; SciPy reference",
          expected_s=14)
def case_free_free(reduced: bool = False) -> list[Row]:
    """A 3-D frame with beams, strings, a membrane, springs, a rigid link and point masses (free-free and
    cantilevered/pre-stressed), against element-data totals and the SciPy reference.

    The same in both sizes: small fixed models whose cost is compiling the eigen-solutions, not their size.
    """
    from stariss_jax.reference import structures_ref as ref
    from stariss_jax.structures import io as sio
    from stariss_jax.structures import modal

    import copy

    cid = "free-free-rigid"
    spec_c = sio.load_spec(_examples() / "prestressed-frame.toml")
    # free-free variant: no supports and no pre-stress (a pre-load that the structure does not equilibrate
    # itself gives rigid rotations stiffness, so the free-free check uses the unstressed frame)
    spec = copy.deepcopy(spec_c)
    spec["fixed"] = []
    spec["beams"]["axial_force"][:] = 0.0
    spec["rods"]["tension"][:] = 0.0
    spec["membranes"] = None
    s = sio.structure_from_spec(spec)
    res = _jit(modal.modal_analysis)(s)
    w2 = np.asarray(res.omega2)
    K_ref, M_ref = ref.assemble_ref(spec)
    # total mass from the element data directly; centre of mass and inertia from the reference mass matrix
    X = spec["nodes"]
    lengths = {g: np.linalg.norm(X[spec[g]["conn"][:, 1]] - X[spec[g]["conn"][:, 0]], axis=1) for g in ("beams", "rods")}
    total = float(sum((spec[g]["mass_per_length"] * lengths[g]).sum() for g in lengths) + spec["masses"]["mass"].sum())
    m_ref, cm, I_cm = ref.mass_properties_ref(spec)
    p = _jit(modal.participation)(s, res, jnp.asarray(cm))
    rigid = np.asarray(p["effective_mass"])[:6].sum(0)  # the zero cluster: basis-independent sum
    tot_ref = np.r_[np.full(3, m_ref), np.diag(I_cm)]
    rows = [Row(cid, "six rigid-body eigenvalues max|w^2| / w_7^2", float(np.abs(w2[:6]).max() / w2[6]), 0.0, 1e-9,
                scale=1.0)]
    rows.append(Row(cid, "reference mass matrix total vs element-data total mass [kg]", m_ref, total, 1e-12))
    for k, nm in enumerate(("mass x", "mass y", "mass z")):
        rows.append(Row(cid, f"rigid modes' effective {nm} vs element-data total mass [kg]", rigid[k], total, 1e-10))
    for k, nm in enumerate(("Ixx", "Iyy", "Izz")):
        rows.append(Row(cid, f"rigid modes' effective {nm} about CM vs reference r^T M r [kg m^2]", rigid[3 + k],
                        tot_ref[3 + k], 1e-9))
    _, M = (np.asarray(a) for a in _jit(_assemble)(s))
    P = np.asarray(res.full_shapes)
    orth = P.T @ M @ P
    rows.append(Row(cid, "orthogonality max|Phi^T M Phi - I| (full DOFs)", float(np.abs(orth - np.eye(len(orth))).max()),
                    0.0, 1e-9, scale=1.0))
    w_ref, _ = ref.modes_ref(spec)
    w = np.asarray(res.omega)
    for k in (6, 7, 8, 12, len(w) - 1):
        rows.append(Row(cid, f"free-free elastic mode {k + 1} vs SciPy reference [rad/s]", w[k], w_ref[k], 1e-9))
    # the cantilevered, pre-stressed frame (every element type incl. membrane, strings, beam-column load)
    sc = sio.structure_from_spec(spec_c)
    wc = np.asarray(_jit(modal.modal_analysis)(sc).omega)
    wc_ref, _ = ref.modes_ref(spec_c)
    for k in (0, 1, 2, 5, len(wc) - 1):
        rows.append(Row(cid, f"pre-stressed cantilevered frame mode {k + 1} vs SciPy reference [rad/s]", wc[k],
                        wc_ref[k], 1e-9))
    return rows


def _assemble(s):
    from stariss_jax.structures import assembly as asm

    return asm.assemble(s)
