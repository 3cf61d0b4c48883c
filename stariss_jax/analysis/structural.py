"""Structural design variables: member properties of the rebuilt Phase I rollup FE model (boom bending stiffness
EI, boom torsional stiffness GJ, membrane strip tension) mapped, differentiably, to the flexible arrays' modal data
and from there into the simulation.

The map ``z -> (shapes, frequency)`` repeats, in JAX, the construction of ``data/arrays/phase1-rebuilt/modes.npz``
(``studies/build_phase1_rebuilt_modes.py``; sources and assumptions: ``data/arrays/phase1-rebuilt/README.md``):
the four half-wing models of ``data/structures/phase1-rollup/`` (out-of-plane / in-plane, symmetric /
antisymmetric) are solved by :func:`stariss_jax.structures.modal.modal_analysis` (mass whitening and
:func:`~stariss_jax.structures.modal.eigh_safe`, whose derivative drops the intra-cluster terms), the 12 modes of
Table 5-5 are picked by family and mode number, mirrored to the full wing (plane nodes once, with twice the half
model's mass), rotated into the driver frame and normalised to unit translational generalised mass. At ``z = 0``
it reproduces the stored modal data (``tests/test_structural_design.py``).

Design variables ``z`` (3,), log scales of the case's values (STYLE.md: positive quantities in log space):

* ``z[0]``: boom bending stiffness, ``EIy`` and ``EIz`` of every boom element (X2 = 0) times ``exp(z[0])``;
* ``z[1]``: boom torsional stiffness ``GJ`` times ``exp(z[1])``;
* ``z[2]``: membrane strip tension ``tension_per_width`` times ``exp(z[2])`` (the strips' only out-of-plane
  stiffness; the in-plane models carry the strips as plane-stress triangles without tension stiffening, line 3907,
  so the tension moves the out-of-plane modes only).

The masses are kept (a stiffer boom would also be heavier: see the mass model of ``array-stiffness``).

Clusters: the picked modes are isolated in their half-wing spectra (relative eigenvalue gaps to their neighbours
>= :data:`MIN_GAP` and far above the cluster tolerance :data:`CLUSTER_RTOL` at the nominal design, checked by
:func:`load_rollup_model`; :meth:`RollupModel.gaps` lists them), so their eigenvectors and
eigenvalues are differentiable and the cluster rule of ``eigh_safe`` only removes terms of *other*, clustered
modes (the rollup's repeated string modes), which do not enter: for an isolated mode ``k`` the derivative
``dv_k = sum_{j != k} v_j (v_j^T dA v_k) / (l_k - l_j)`` has no term of a pair inside a cluster.
"""

from __future__ import annotations

import csv
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.structures import assembly as asm
from stariss_jax.structures import io, modal

DATA = Path(__file__).resolve().parents[2] / "data" / "structures" / "phase1-rollup"
FAMILIES = (("out-of-plane", "symmetric"), ("out-of-plane", "antisymmetric"), ("in-plane", "symmetric"),
            ("in-plane", "antisymmetric"))
FILES = ("out_of_plane_symmetric", "out_of_plane_antisymmetric", "in_plane_symmetric", "in_plane_antisymmetric")
VARIABLES = ("boom EI", "boom GJ", "strip tension")
#: structure frame (X1, X2, X3) -> driver frame (X_A, Y_A, Z_A), as studies/build_phase1_rebuilt_modes.py
C_AS = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 0.0]])
MIRROR = np.array([1.0, -1.0, 1.0])
MIN_GAP = 1e-3
#: ``eigh_safe``'s cluster tolerance, relative to the largest eigenvalue of a half-wing model. Its default 1e-8 is
#: too coarse here: the whitened matrices span 1e-1..5e9 rad^2/s^2 (the stiff axial modes), so 1e-8 x 2e7 = 0.2
#: would lump the low bending modes (eigenvalues 0.08..4, gaps 3e-3..) into one "cluster" and drop their mutual
#: eigenvector terms (seen: a derivative of the smooth peak root moment with the wrong sign). 1e-12 x 2e7 = 2e-5
#: still lumps the repeated string modes (gaps 7e-8..3e-7, identical strips) and is far below the picked modes'
#: gaps (checked by :func:`load_rollup_model`).
CLUSTER_RTOL = 1e-12


def _table_5_5():
    path = DATA / "table_5_5_interaction_modes.csv"
    return [r for r in csv.reader(line for line in path.open() if not line.startswith("#"))][1:]


class RollupModel(eqx.Module):
    """The four half-wing FE models and the construction of the full-wing modal data (module docstring).

    ``modal_data(z)`` -> ``(shapes (n, 3, 12) [m per unit modal coordinate], frequency (12,) [rad/s])`` in the
    order of the stored modal data (ascending nominal frequency); positions and masses are those of the stored
    data (``point_position``, ``point_mass``).
    """

    structures: tuple
    point_mass: jax.Array
    picks: tuple = eqx.field(static=True)  # (family index, mode index) per output mode, stored order
    off: tuple = eqx.field(static=True)  # off-plane node indices (mirrored)
    boom: tuple = eqx.field(static=True)  # per family: boom element indices
    n_modes_solved: int = eqx.field(static=True)

    def _structure(self, f: int, z):
        s = self.structures[f]
        b = s.beams
        mask = np.zeros(len(b.conn), dtype=bool)
        mask[list(self.boom[f])] = True
        ei = jnp.where(mask, jnp.exp(z[0]), 1.0)
        gj = jnp.where(mask, jnp.exp(z[1]), 1.0)
        beams = eqx.tree_at(lambda q: (q.EIy, q.EIz, q.GJ), b, (b.EIy * ei, b.EIz * ei, b.GJ * gj))
        s = eqx.tree_at(lambda q: q.beams, s, beams)
        if s.membranes is None:  # in plane: the strips are plane-stress triangles, no tension stiffening
            return s
        mem = eqx.tree_at(lambda q: q.tension_per_width, s.membranes, s.membranes.tension_per_width * jnp.exp(z[2]))
        return eqx.tree_at(lambda q: q.membranes, s, mem)

    def family_modes(self, z):
        """Per family ``(omega2 (M,), translations (n_half, 3, M))`` of the ``M`` lowest modes at design ``z``."""
        out = []
        for f in range(len(self.structures)):
            s = self._structure(f, z)
            res = modal.modal_analysis(s, n_modes=self.n_modes_solved, cluster_rtol=CLUSTER_RTOL)
            V = res.full_shapes.reshape(s.n_nodes, 6, -1)[:, :3, :]
            out.append((res.omega2, V))
        return out

    def gaps(self, z=None) -> np.ndarray:
        """Relative eigenvalue gap of every picked mode to its nearer neighbour, ``min |l_k - l_j| / l_k``."""
        z = jnp.zeros(3) if z is None else z
        fam = self.family_modes(z)
        out = []
        for f, k in self.picks:
            w2 = np.asarray(fam[f][0])
            others = np.delete(w2, k)
            out.append(float(np.min(np.abs(others - w2[k])) / w2[k]))
        return np.array(out)

    def modal_data(self, z):
        fam = self.family_modes(z)
        off = np.asarray(self.off)
        shapes, freq = [], []
        for f, k in self.picks:
            w2, V = fam[f]
            S = V[:, :, k]
            sgn = 1.0 if FAMILIES[f][1] == "symmetric" else -1.0
            full = jnp.concatenate([S, sgn * S[off] * MIRROR[None, :]])
            shapes.append(full)
            freq.append(jnp.sqrt(w2[k]))
        Phi = jnp.einsum("ab,kbn->kan", C_AS, jnp.stack(shapes, axis=-1))
        gm = jnp.einsum("k,kan,kan->n", self.point_mass, Phi, Phi)
        return Phi / jnp.sqrt(gm)[None, None, :], jnp.stack(freq)


def load_rollup_model(n_modes_solved: int = 80) -> RollupModel:
    """The :class:`RollupModel` from ``data/structures/phase1-rollup`` (the ``n_modes_solved`` lowest modes of
    each half-wing model are kept; Table 5-5 picks modes up to number 62)."""
    structures = [io.load_structure(DATA / f"{name}.toml")[0] for name in FILES]
    X = np.asarray(structures[0].nodes)
    m, _ = asm.node_lumped_masses(structures[0])
    m = np.asarray(m)
    on_plane = np.abs(X[:, 1]) < 1e-9
    off = np.nonzero(~on_plane)[0]
    mass = np.concatenate([np.where(on_plane, 2.0 * m, m), m[off]])
    boom = []
    for s in structures:
        Xs = np.asarray(s.nodes)
        if not np.allclose(Xs, X):
            raise ValueError("the half-wing files disagree on the nodes")
        boom.append(tuple(i for i, (a, b) in enumerate(s.beams.conn)
                          if abs(Xs[a, 1]) < 1e-9 and abs(Xs[b, 1]) < 1e-9))
    rows = _table_5_5()
    fam_index = {fam: i for i, fam in enumerate(FAMILIES)}
    picks = [(fam_index[(motion, sym)], int(mode) - 1) for motion, sym, mode, _, _ in rows]
    if max(k for _, k in picks) >= n_modes_solved:
        raise ValueError(f"n_modes_solved = {n_modes_solved}: Table 5-5 needs mode {max(k for _, k in picks) + 1}")
    # stored order: ascending nominal frequency (the build script's)
    tmp = RollupModel(structures=tuple(structures), point_mass=jnp.asarray(mass), picks=tuple(picks),
                      off=tuple(int(i) for i in off), boom=tuple(boom), n_modes_solved=n_modes_solved)
    fam = tmp.family_modes(jnp.zeros(3))
    w = np.array([float(fam[f][0][k]) for f, k in picks])
    order = np.argsort(w)
    lam_max = []
    for s in structures:  # the largest eigenvalue of each family (the cluster tolerance's scale)
        K, M = asm.assemble(s)
        red = asm.reduction(s, K)
        lam_max.append(float(np.max(np.asarray(modal.solve_modes(asm.reduce_matrix(red, K),
                                                                  asm.reduce_matrix(red, M))[0]))))
    for (f, k) in picks:
        w2 = np.asarray(fam[f][0])
        gap = float(np.min(np.abs(np.delete(w2, k) - w2[k])))
        if gap <= 10 * CLUSTER_RTOL * lam_max[f] or gap <= MIN_GAP * w2[k]:
            raise ValueError(f"{FAMILIES[f]} mode {k + 1}: eigenvalue gap {gap:.3g} within the cluster tolerance "
                             "(its eigenvector derivative would not be defined)")
    return RollupModel(structures=tuple(structures), point_mass=jnp.asarray(mass),
                       picks=tuple(picks[i] for i in order), off=tuple(int(i) for i in off), boom=tuple(boom),
                       n_modes_solved=n_modes_solved)


def with_structural_design(params, model: RollupModel, z):
    """``params`` with both arrays' shapes and frequencies from the design ``z`` (3,) (both arrays alike)."""
    Phi, w = model.modal_data(z)
    arrays = params.arrays
    if arrays.shapes.shape[1:] != Phi.shape:
        raise ValueError(f"field 'arrays.shapes': the case's modal data {arrays.shapes.shape[1:]} is not the rebuilt "
                         f"Phase I rollup's {Phi.shape} (use a case with arrays/phase1-rebuilt/modes.npz)")
    return eqx.tree_at(lambda p: (p.arrays.shapes, p.arrays.frequency), params,
                       (jnp.stack([Phi, Phi]), jnp.stack([w, w])))


class StructuralEvaluator(eqx.Module):
    """Smooth peaks of the load cases (:mod:`stariss_jax.analysis.design`) as functions of the member-property
    design ``z`` (3,) (:data:`VARIABLES`), with their forward-mode derivatives through the FE modal analysis and
    the whole simulation.

    ``evaluate(z)`` -> ``{"smooth": (2,), "jac": (2, 3), "peak": (L, 2), "ok": (L,)}``: smooth peak of root moment /
    ``moment_ref`` and pointing / ``pointing_ref`` over time, arrays and load cases (their LSE bound: design.py),
    the derivatives with respect to ``z``, and the sampled per-case peaks.
    """

    model: RollupModel
    evaluator: "object"  # stariss_jax.analysis.design.Evaluator (its load cases, config and aggregation)
    z_design: jax.Array  # (n,) the evaluator's design vector held fixed (e.g. ln of the stiffness scale)

    def _point(self, z):
        Phi, w = self.model.modal_data(z)
        ev = self.evaluator
        pb = eqx.tree_at(lambda p: (p.arrays.shapes, p.arrays.frequency), ev.params,
                         (jnp.broadcast_to(Phi, ev.params.arrays.shapes.shape),
                          jnp.broadcast_to(w, ev.params.arrays.frequency.shape)))
        return ev._point(self.z_design, pb)

    @eqx.filter_jit
    def _value_and_jac(self, z):
        def push(t):
            (c, aux), (dc, _) = jax.jvp(self._point, (z,), (t,))
            return c, aux, dc

        c, aux, dc = jax.vmap(push, out_axes=(None, None, -1))(jnp.eye(3, dtype=z.dtype))
        return c, dc, aux

    @eqx.filter_jit
    def _value(self, z):
        return self._point(z)

    def evaluate(self, z, derivatives: bool = True) -> dict:
        z = jnp.asarray(np.asarray(z, dtype=np.float64))
        if z.shape != (3,):
            raise ValueError(f"structural design: expected 3 log scales {VARIABLES}, got shape {z.shape}")
        if derivatives:
            c, dc, (per, peak, ok) = jax.device_get(self._value_and_jac(z))
        else:
            (c, (per, peak, ok)), dc = jax.device_get(self._value(z)), None
        return {"smooth": np.asarray(c), "jac": None if dc is None else np.asarray(dc), "per_case": np.asarray(per),
                "peak": np.asarray(peak), "ok": np.asarray(ok)}


def make_structural_evaluator(evaluator, model: RollupModel | None = None, z_design=None) -> StructuralEvaluator:
    """A :class:`StructuralEvaluator` on the load cases, configuration and aggregation of ``evaluator`` (an
    :class:`~stariss_jax.analysis.design.Evaluator` of a case whose arrays carry the rebuilt Phase I data), its
    own design vector held at ``z_design`` (n,) (default 0: the case's values; e.g. ``[ln s*, 0, 0]`` evaluates
    the member properties of a wing whose stiffness is scaled by ``s*``)."""
    model = load_rollup_model() if model is None else model
    n_pts = evaluator.params.arrays.shapes.shape[-3]
    if n_pts != model.point_mass.shape[0] or evaluator.params.arrays.shapes.shape[-1] != len(model.picks):
        raise ValueError(f"field 'arrays.modal_data': the case's arrays ({n_pts} points, "
                         f"{evaluator.params.arrays.shapes.shape[-1]} modes) are not the rebuilt Phase I rollup's "
                         f"({model.point_mass.shape[0]} points, {len(model.picks)} modes); use phase1-baseline")
    z_design = np.zeros(evaluator.n) if z_design is None else np.asarray(z_design, dtype=np.float64)
    if z_design.shape != (evaluator.n,):
        raise ValueError(f"z_design: expected shape ({evaluator.n},) for paths {evaluator.paths}, got {z_design.shape}")
    return StructuralEvaluator(model=model, evaluator=evaluator, z_design=jnp.asarray(z_design))
