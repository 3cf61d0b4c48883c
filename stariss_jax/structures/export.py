"""Modal data for the simulation (issue 3) and the ``modes.json`` / ``modes.npz`` writer.

The simulation's flexible appendage (NASA CR-112145 section 4.1.4, lines 1090-1539) describes an array by
mass points ``m_k`` at positions ``r_k`` (appendage frame) and cantilever mode shapes ``phi_k`` (3 x N
translations) with frequencies and damping. :func:`appendage_modal_data` turns a cantilevered
:class:`~stariss_jax.structures.assembly.Structure`'s :class:`~stariss_jax.structures.modal.ModalResult`
into exactly that.

What is dropped (state it where the data are used): node rotations and rotary inertias (the report's
appendage uses translational mass points only, as Table 5-1's node weights), the off-diagonal coupling of
a consistent mass matrix (node masses are its row-sum lumping), and massless nodes (they carry no inertial
load). Consequently the point-mass generalized mass ``sum_k m_k |phi_k|^2`` of each mode may differ from
1 (it is exactly 1 for a lumped model without rotary inertia); it is returned so a consumer can
renormalise, and ``mass_fraction_retained`` reports it.
"""

from __future__ import annotations

from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.outputs import write_json_atomic, write_npz_atomic
from stariss_jax.structures import assembly as asm
from stariss_jax.structures import modal

__all__ = ["AppendageModes", "appendage_modal_data", "write_modes"]

SCHEMA = "stariss-jax/modes/1"


class AppendageModes(eqx.Module):
    """Cantilever modal data of an appendage in the form the simulation consumes.

    Attributes:
        masses: (n,) mass points [kg].
        positions: (n, 3) positions [m] in the appendage (structure) frame.
        shapes: (n, 3, N) translational mode shapes at the mass points, per unit modal coordinate
            (mass-normalised on the full model) [m/sqrt(kg)].
        omega: (N,) circular frequencies [rad/s].
        damping: (N,) modal damping ratios [-].
        generalized_mass: (N,) ``sum_k m_k |phi_k|^2`` of the point-mass model [-] (1 if nothing dropped).
        node_ids: static labels of the mass points.
    """

    masses: jax.Array
    positions: jax.Array
    shapes: jax.Array
    omega: jax.Array
    damping: jax.Array
    generalized_mass: jax.Array
    node_ids: tuple = eqx.field(static=True)


def appendage_modal_data(s: "asm.Structure", res: "modal.ModalResult", modes=None, damping=0.0,
                         min_mass=0.0, origin=None) -> AppendageModes:
    """Mass points and cantilever mode shapes of ``s`` for the simulation (see module docstring).

    Args:
        s: cantilevered structure (its root fixed: rigid-body modes would not be cantilever modes).
        res: ``modal.modal_analysis(s)``.
        modes: indices of the modes to keep (default all in ``res``), e.g. from :func:`modal.select_modes`.
        damping: scalar or (N,) modal damping ratio.
        min_mass: nodes with lumped mass <= this [kg] are left out (massless nodes always are).
        origin: optional (3,) point [m] subtracted from the positions (e.g. the hinge/attachment point when
            the simulation's appendage frame has its origin there); default: positions as in the structure
            frame. Axes are not rotated: build the structure in the appendage frame's axes.

    Returns:
        :class:`AppendageModes` (differentiable in the member properties through ``res``).
    """
    m, _ = asm.node_lumped_masses(s)
    keep = np.nonzero(np.asarray(m) > max(min_mass, 0.0))[0]
    modes = np.arange(res.omega2.shape[0]) if modes is None else np.asarray(modes, dtype=int)
    full = res.full_shapes[:, modes].reshape(s.n_nodes, 6, len(modes))
    shapes = full[keep, :3, :]
    mk = m[keep]
    gm = jnp.einsum("k,kin,kin->n", mk, shapes, shapes)
    ids = tuple(s.node_ids[k] for k in keep) if s.node_ids else tuple(int(k) for k in keep)
    pos = s.nodes[keep] if origin is None else s.nodes[keep] - jnp.asarray(origin, dtype=float)
    return AppendageModes(masses=mk, positions=pos, shapes=shapes, omega=res.omega[modes],
                          damping=jnp.broadcast_to(jnp.asarray(damping, dtype=float), (len(modes),)),
                          generalized_mass=gm, node_ids=ids)


def _boundary(s) -> str:
    if not s.fixed:
        return "free-free"
    fixed_nodes = {d // 6 for d in s.fixed}
    full = [n for n in fixed_nodes if all(6 * n + k in s.fixed for k in range(6))]
    return {0: "free-free", 1: "cantilever"}.get(len(full), "supported")


def write_modes(out_dir, s, res, *, title="", damping=0.0, participation_point=None, spin_results=None,
                source="") -> dict:
    """Write ``modes.json`` and ``modes.npz`` (schema in ``docs/structures.md``) into ``out_dir``.

    Args:
        s, res: structure and its real modes (zero spin).
        damping: modal damping ratio stored with the data.
        participation_point: (3,) [m] base point for participation (default: the first fixed node, else the
            mass centre).
        spin_results: optional list of ``(spin_rpm, GyroModes, T)`` with ``T`` the reduction matrix (6n, n_r).

    Returns:
        The JSON dict written.
    """
    out = Path(out_dir)
    m, J = eqx.filter_jit(asm.node_lumped_masses)(s)
    if participation_point is None:
        if s.fixed:
            participation_point = s.nodes[s.fixed[0] // 6]
        else:
            participation_point = jnp.sum(m[:, None] * s.nodes, 0) / jnp.sum(m)
    p = eqx.filter_jit(modal.participation)(s, res, jnp.asarray(participation_point, dtype=float))
    N = res.omega2.shape[0]
    cols = ["tx", "ty", "tz", "rx", "ry", "rz"]
    pct = np.asarray(p["percent"])
    tot = np.asarray(p["total"])
    pct = np.where(tot[None, :] > 0, pct, 0.0)
    app = appendage_modal_data(s, res, damping=damping)  # I/O path: eager is fine here (small)
    info = {
        "schema": SCHEMA,
        "title": title,
        "source": str(source),
        "units": {"frequencies_hz": "Hz", "omega": "rad/s", "positions": "m", "masses": "kg",
                  "shapes": "mass-normalised: u = shape * modal coordinate; translations m/sqrt(kg), rotations rad/(sqrt(kg) m)",
                  "effective_mass": "kg (translations), kg m^2 (rotations)"},
        "boundary": _boundary(s),
        "n_modes": int(N),
        "n_nodes": s.n_nodes,
        "node_ids": list(s.node_ids),
        "frequencies_hz": np.asarray(res.frequencies_hz),
        "omega_rad_s": np.asarray(res.omega),
        "generalized_mass": np.asarray(res.generalized_mass),
        "damping": np.asarray(app.damping),
        "participation": {
            "point_m": np.asarray(participation_point),
            "columns": cols,
            "percent": {c: pct[:, k] for k, c in enumerate(cols)},
            "effective_mass": {c: np.asarray(p["effective_mass"])[:, k] for k, c in enumerate(cols)},
            "total": {c: float(tot[k]) for k, c in enumerate(cols)},
        },
        "appendage": {"node_ids": list(app.node_ids), "point_mass_generalized_mass": np.asarray(app.generalized_mass),
                      "dropped": "rotations, rotary inertia, consistent-mass coupling, massless nodes"},
    }
    arrays = {
        "node_ids": np.asarray(s.node_ids),
        "node_xyz": np.asarray(s.nodes),
        "node_mass": np.asarray(m),
        "node_inertia": np.asarray(J),
        "shapes": np.asarray(res.full_shapes).reshape(s.n_nodes, 6, N),
        "omega": np.asarray(res.omega),
        "frequencies_hz": np.asarray(res.frequencies_hz),
        "generalized_mass": np.asarray(res.generalized_mass),
        "damping": np.asarray(app.damping),
        "appendage_node_ids": np.asarray(app.node_ids),
        "appendage_masses": np.asarray(app.masses),
        "appendage_positions": np.asarray(app.positions),
        "appendage_shapes": np.asarray(app.shapes),
    }
    if spin_results:
        info["spin"] = []
        nmin = min(g.omega.shape[0] for _, g, _ in spin_results)
        arrays["spin_rpm"] = np.array([r for r, _, _ in spin_results], dtype=float)
        arrays["spin_frequencies_hz"] = np.array([np.asarray(g.frequencies_hz)[:nmin] for _, g, _ in spin_results])
        arrays["spin_shapes"] = np.array(
            [np.asarray(T.astype(g.shapes.dtype) @ g.shapes[:, :nmin]).reshape(s.n_nodes, 6, nmin)
             for _, g, T in spin_results])
        for r, g, _ in spin_results:
            info["spin"].append({"spin_rpm": float(r), "frequencies_hz": np.asarray(g.frequencies_hz)[:nmin]})
    write_json_atomic(out / "modes.json", info)
    write_npz_atomic(out / "modes.npz", arrays)
    return info
