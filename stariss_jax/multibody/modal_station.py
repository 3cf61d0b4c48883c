"""The modal (flexible) station: free-free modes of a station of node masses, node frames that carry drivers and
fixed appendages, and Kane's equations with the station's modal speeds in the core (report 4.2, Phase II).

The station (report 4.2.1, lines 2302-2483) is ``n`` node bodies: node ``k`` has mass ``m_k`` at the undeformed
position ``q_k`` (from the station reference point, station frame ``S``) and an inertia ``J_k`` about itself.
The elastic deflection is expanded in ``N`` free-free modes, ``u_k = Gamma'_k eta_s`` (translation, (3, N)) and
``theta_k = Gamma''_k eta_s`` (rotation, (3, N)): the six rows of node ``k`` of the ``(n, 6, N)`` shapes
written by ``stariss-jax modes`` (:func:`stariss_jax.structures.export.write_modes`). The rigid-body modes are
removed and the elastic ones must be mass-orthogonal to them (:func:`station_modes_from_arrays`), so that ``S``
is the station's floating reference frame.

Node frames
-----------
A node frame ``k`` has its origin at ``q_k + Gamma'_k eta_s`` (station components) and turns relative to ``S`` by
the small rotation ``theta_k``, applied exactly as the 1-2-3 sequence ``C_ks = C3(theta_3) C2(theta_2)
C1(theta_1)`` (station -> node; equal to ``E - theta~`` to first order, smooth at 0, and an exact rotation, so
that Kane's equations stay those of a mechanical system: energy and momentum are conserved exactly). Its
angular velocity relative to ``S`` is ``W(theta) theta'`` (node components), with ``W`` of
:func:`node_rotation`. Everything is linear in the speeds ``nu = (v_s, w_s, u_1 .. u_n, eta_s')``: the node
frame's partial angular velocities are ``[0, C_ks, 0, W Gamma''_k]``, its origin's ``[E, -o~, 0, Gamma'_k]``,
so every body hung on a node frame (a driver and its array, a fixed appendage, a node's own rotary inertia)
gets station-modal columns in its base map (:func:`stariss_jax.multibody.kinematics.point_maps` is unchanged).

Kane's equations
----------------
The node masses are one flexible body about the reference point (the same mass-point terms as a flexible
array, :func:`stariss_jax.bodies.flexible.appendage_terms_one`, with the free-free ``Gamma'`` as shapes): a
spatial inertia that follows the deflection, coupling columns ``[P; H(eta_s)]`` and the velocity-product terms.
Unlike an appendage's modes, the station's modal speeds are core speeds (the node frames' base maps depend on
them), so this body adds ``T~^T I~ T~`` with ``T~ = [T_0; E_s]`` to the core mass matrix directly. The node
inertias are rigid rows (mass 0) on their node frames. The modal stiffness and damping are
``s K = s diag(mu omega^2)`` and ``sqrt(s) diag(2 zeta omega mu)`` (``mu`` the full generalised masses, 1 for
mass-normalised shapes; ``s`` = ``stiffness_scale``). The mass matrix is symmetric by construction; the report's
printed 4.2.4 blocks are not used (see docs/phase2.md).
"""

from __future__ import annotations

from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.bodies import flexible
from stariss_jax.frames.rotations import skew
from stariss_jax.multibody import kane
from stariss_jax.multibody.kinematics import Frames, joint_dcms, point_maps
from stariss_jax.multibody.mechanics import FlexStack, RigidStack
from stariss_jax.multibody.system import REPORT_MIRRORS, System
from stariss_jax.params_spec import param


class StationModesParams(eqx.Module):
    """Free-free modal data of a flexible station (station frame, about its reference point), SI units.

    Attributes:
        node_position: undeformed node positions ``q_k`` from the station reference point [m], (n, 3).
        node_mass: node masses [kg], (n,).
        node_inertia: node inertias about the node, station frame [kg m^2], (n, 3, 3).
        shapes: elastic mode shapes, rows (tx, ty, tz, rx, ry, rz) of each node per unit modal coordinate
            [m, rad per unit], (n, 6, N) (N = 0 allowed: a rigid station made of node masses).
        frequency: elastic natural frequencies at ``stiffness_scale = 1`` [rad/s], (N,).
        damping: modal damping ratios [-], (N,).
        stiffness_scale: multiplies the station stiffness (frequencies ~ its square root, damping ratios kept).
    """

    node_position: jax.Array = param("m", ("n_nodes", 3), "station node positions from the reference point, "
                                     "station frame (from station.modal_data)", source="data")
    node_mass: jax.Array = param("kg", ("n_nodes",), "station node masses (from station.modal_data)",
                                 interval=(0.0, float("inf")), source="data")
    node_inertia: jax.Array = param("kg*m^2", ("n_nodes", 3, 3), "station node inertias about the nodes, station "
                                    "frame (from station.modal_data)", source="data")
    shapes: jax.Array = param("m", ("n_nodes", 6, "n_station_modes"), "free-free elastic mode shapes, 6 DOF per "
                              "node (translations m, rotations rad per unit modal coordinate)", source="data")
    frequency: jax.Array = param("rad/s", ("n_station_modes",), "station elastic frequencies at stiffness_scale "
                                 "= 1 (from station.modal_data)", positive=True, source="data")
    damping: jax.Array = param("1", ("n_station_modes",), "station modal damping ratios (left out: the modal "
                               "data file's, else 0)", interval=(0.0, float("inf")), broadcast=True,
                               case_default=0.0)
    stiffness_scale: jax.Array = param("1", (), "multiplies the station stiffness (frequencies ~ its square root)",
                                       positive=True, case_default=1.0)


# ---------------------------------------------------------------------------------------------- modal data (I/O)
def _rigid_basis(q):
    """Rigid-body motions of the nodes (n, 6, 6): columns translation x, y, z and rotation about the origin x, y,
    z; rows (translation, rotation) of each node."""
    n = q.shape[0]
    R = np.zeros((n, 6, 6))
    R[:, :3, :3] = np.eye(3)
    R[:, 3:, 3:] = np.eye(3)
    # rotation a about the origin moves node k by a x q_k = -q~ a
    R[:, 0, 4], R[:, 0, 5] = q[:, 2], -q[:, 1]
    R[:, 1, 3], R[:, 1, 5] = -q[:, 2], q[:, 0]
    R[:, 2, 3], R[:, 2, 4] = q[:, 1], -q[:, 0]
    return R


def _node_mass6(mass, inertia):
    """Lumped 6x6 node mass matrices (n, 6, 6): ``diag(m E, J)``."""
    n = mass.shape[0]
    M = np.zeros((n, 6, 6))
    M[:, :3, :3] = mass[:, None, None] * np.eye(3)
    M[:, 3:, 3:] = inertia
    return M


def station_modes_from_arrays(node_xyz, node_mass, node_inertia, shapes, omega, damping=0.0, *,
                              max_frequency_hz=None, n_modes=None, rigid_below_hz=0.01, reference="mass_centre",
                              orthogonality_tol=1e-6, field="station.modal_data") -> StationModesParams:
    """Station modal data from arrays of the ``modes.npz`` form: the rigid-body modes removed, the elastic modes
    checked, the reference point chosen.

    Args:
        node_xyz (n, 3) [m]; node_mass (n,) [kg]; node_inertia (n, 3, 3) [kg m^2]; shapes (n, 6, M) (all modes of
            the file, any normalisation); omega (M,) [rad/s]; damping: scalar or (M,) ratio.
        max_frequency_hz: keep the elastic modes up to this frequency; n_modes: keep at most this many (lowest);
            both ``None``: every elastic mode.
        rigid_below_hz: modes below this frequency are the rigid-body modes (removed).
        reference: ``"mass_centre"`` (the undeformed station mass centre becomes the reference point) or a (3,)
            point [m] in the file's coordinates.
        orthogonality_tol: largest normalised mass product ``|phi_i^T M r_j| / sqrt(mu_i (r_j^T M r_j))``
            allowed between a kept elastic mode and a rigid motion, or between two kept elastic modes.
        field: the name used in error messages.

    Raises:
        ValueError naming ``field`` and the offending entry: wrong shapes, non-finite values, negative masses,
        elastic modes not mass-orthogonal to the rigid motions or to each other.
    """
    q = np.asarray(node_xyz, dtype=float)
    m = np.asarray(node_mass, dtype=float)
    J = np.asarray(node_inertia, dtype=float)
    S = np.asarray(shapes, dtype=float)
    w = np.asarray(omega, dtype=float)
    n = q.shape[0] if q.ndim == 2 else -1
    for name, arr, shape in (("node_xyz", q, (n, 3)), ("node_mass", m, (n,)), ("node_inertia", J, (n, 3, 3)),
                             ("omega", w, (S.shape[-1] if S.ndim == 3 else -1,))):
        if arr.shape != shape or n < 1:
            raise ValueError(f"{field}: field '{name}' has shape {arr.shape}, expected {shape}")
    if S.ndim != 3 or S.shape[:2] != (n, 6):
        raise ValueError(f"{field}: field 'shapes' has shape {S.shape}, expected ({n}, 6, n_modes)")
    for name, arr in (("node_xyz", q), ("node_mass", m), ("node_inertia", J), ("shapes", S), ("omega", w)):
        if not np.all(np.isfinite(arr)):
            raise ValueError(f"{field}: field '{name}' has non-finite values")
    if np.any(m < 0):
        raise ValueError(f"{field}: field 'node_mass' has negative masses (node rows {np.nonzero(m < 0)[0]})")
    zeta = np.broadcast_to(np.asarray(damping, dtype=float), w.shape)
    elastic = np.nonzero(w > 2 * np.pi * rigid_below_hz)[0]
    elastic = elastic[np.argsort(w[elastic], kind="stable")]
    if max_frequency_hz is not None:
        elastic = elastic[w[elastic] <= 2 * np.pi * max_frequency_hz]
    if n_modes is not None:
        if n_modes > elastic.size:
            raise ValueError(f"{field}: n_modes = {n_modes} but the file has only {elastic.size} elastic modes "
                             "in the requested range")
        elastic = elastic[:n_modes]
    G = S[:, :, elastic]
    M6 = _node_mass6(m, J)
    R = _rigid_basis(q)
    mu = np.einsum("kan,kab,kbm->nm", G, M6, G)
    rr = np.einsum("kai,kab,kbi->i", R, M6, R)
    if G.shape[2]:
        d = np.sqrt(np.abs(np.diagonal(mu)))
        if np.any(d <= 0):
            raise ValueError(f"{field}: field 'shapes': elastic mode(s) {elastic[d <= 0]} carry no mass")
        c = np.einsum("kan,kab,kbi->ni", G, M6, R) / (d[:, None] * np.sqrt(np.maximum(rr, 1e-300))[None, :])
        c = np.where(rr[None, :] > 0, c, 0.0)
        if np.max(np.abs(c)) > orthogonality_tol:
            i, j = np.unravel_index(np.argmax(np.abs(c)), c.shape)
            motion = ["translation x", "translation y", "translation z", "rotation x", "rotation y",
                      "rotation z"][j]
            raise ValueError(f"{field}: field 'shapes': elastic mode {elastic[i]} (file column) is not "
                             f"mass-orthogonal to the rigid-body {motion} (normalised product {c[i, j]:.3e} > "
                             f"{orthogonality_tol:g}); give free-free modes of the same mass model")
        off = mu / (d[:, None] * d[None, :]) - np.eye(d.size)
        if np.max(np.abs(off)) > orthogonality_tol:
            i, j = np.unravel_index(np.argmax(np.abs(off)), off.shape)
            raise ValueError(f"{field}: field 'shapes': elastic modes {elastic[i]} and {elastic[j]} are not "
                             f"mass-orthogonal (normalised product {off[i, j]:.3e})")
    if isinstance(reference, str):
        if reference != "mass_centre":
            raise ValueError(f"{field}: reference = {reference!r}: expected 'mass_centre' or a point")
        ref = np.einsum("k,ka->a", m, q) / np.sum(m)
    else:
        ref = np.asarray(reference, dtype=float).reshape(3)
    return StationModesParams(
        node_position=jnp.asarray(q - ref), node_mass=jnp.asarray(m), node_inertia=jnp.asarray(J),
        shapes=jnp.asarray(G), frequency=jnp.asarray(w[elastic]), damping=jnp.asarray(zeta[elastic]),
        stiffness_scale=jnp.asarray(1.0))


def station_modes_from_file(path, damping=None, **kw) -> StationModesParams:
    """:func:`station_modes_from_arrays` of a ``modes.npz`` written by ``stariss-jax modes`` (keys
    ``node_xyz``, ``node_mass``, ``node_inertia``, ``shapes``, ``omega``, optionally ``damping``); ``damping``
    (scalar) overrides the file's."""
    path = Path(path)
    field = kw.pop("field", "station.modal_data")
    try:
        with np.load(path) as d:
            data = {k: d[k] for k in d.files}
    except (OSError, ValueError) as exc:
        raise ValueError(f"{field}: cannot read {path}: {exc}") from exc
    for key in ("node_xyz", "node_mass", "shapes", "omega"):
        if key not in data:
            raise ValueError(f"{field}: {path} has no field '{key}' (expected a modes.npz of 'stariss-jax modes')")
    J = data.get("node_inertia", np.zeros((data["node_xyz"].shape[0], 3, 3)))
    z = data.get("damping", 0.0) if damping is None else damping
    return station_modes_from_arrays(data["node_xyz"], data["node_mass"], J, data["shapes"], data["omega"], z,
                                     field=field, **kw)


def rigid_properties(st: StationModesParams):
    """Mass [kg], CG from the reference point [m] (3,) and inertia about the CG [kg m^2] (3, 3) of the undeformed
    station (node masses and inertias), station frame."""
    m, q = st.node_mass, st.node_position
    mass = jnp.sum(m)
    cg = jnp.einsum("k,ka->a", m, q) / mass
    d = q - cg[None, :]
    I = jnp.einsum("k,ka,kb->ab", m, d, d)
    return mass, cg, jnp.trace(I) * jnp.eye(3) - I + jnp.sum(st.node_inertia, axis=0)


# ---------------------------------------------------------------------------------------------- the station body
class StationBody(eqx.Module):
    """Parameter-only quantities of the station body (computed once per simulation, :func:`station_body`).

    Attributes:
        integrals: mass-point integrals of the node masses about the reference point
            (:class:`~stariss_jax.bodies.flexible.ModalIntegrals` of one body; ``stiffness``/``damping`` are the
            full modal stiffness ``mu omega^2`` and damping ``2 zeta omega mu``).
        stiffness_scale: ().
        node_position: (n, 3); G1, G2: translation and rotation shapes (n, 3, N).
    """

    integrals: flexible.ModalIntegrals
    stiffness_scale: jax.Array
    node_position: jax.Array
    G1: jax.Array
    G2: jax.Array


def station_body(st: StationModesParams) -> StationBody:
    """The station body of :class:`StationModesParams` (differentiable in every leaf)."""
    m, q = st.node_mass, st.node_position
    G1, G2 = st.shapes[:, :3, :], st.shapes[:, 3:, :]
    Z = jnp.concatenate([q[:, :, None], G1], axis=2)  # (n, 3, N+1)
    first = jnp.einsum("k,kai->ai", m, Z)
    second = jnp.einsum("k,kai,kbj->abij", m, Z, Z)
    modal_mass = jnp.einsum("aaij->ij", second[:, :, 1:, 1:])  # translational part (the core's modal block)
    mu = jnp.diagonal(modal_mass) + jnp.einsum("kan,kab,kbn->n", G2, st.node_inertia, G2)  # full generalised
    N = G1.shape[2]
    z6 = jnp.zeros((6, 6))
    integ = flexible.ModalIntegrals(
        mass=jnp.sum(m), first=first, second=second, modal_mass=modal_mass, modal_mass_inv=jnp.eye(N),
        stiffness=mu * st.frequency**2, damping=2.0 * st.damping * st.frequency * mu, delta=jnp.zeros((N, 6)),
        rigid6=z6, synthetic=z6, second_t=jnp.transpose(second, (2, 0, 1, 3)))
    return StationBody(integrals=integ, stiffness_scale=st.stiffness_scale, node_position=q, G1=G1, G2=G2)


# ------------------------------------------------------------------------------------ fixed flexible appendages
class FixedFlexParams(eqx.Module):
    """Flexible appendages fixed at station nodes (report 4.2.2): mass points with cantilever modes (stacked over
    ``F`` appendages; mass points padded with zero masses to a common count, the same mode count ``N_f``).

    Attributes:
        root: attachment point from its node, node frame [m], (F, 3).
        point_position: undeformed mass points from the attachment point, node frame [m], (F, n, 3).
        point_mass: [kg], (F, n); shapes: cantilever shapes (clamped at the attachment), node frame, (F, n, 3, N_f).
        frequency: [rad/s] (F, N_f); damping: ratios (F, N_f); stiffness_scale: () multiplies their stiffness.
    """

    root: jax.Array = param("m", ("n_fixed_flex", 3), "attachment points of the flexible fixed appendages from "
                            "their nodes, node frame")
    point_position: jax.Array = param("m", ("n_fixed_flex", "n_points", 3), "mass points from the attachment "
                                      "point, node frame (Phase II: from the appendage's modal_data file; Phase III: "
                                      "from its FE structure)", source="data")
    point_mass: jax.Array = param("kg", ("n_fixed_flex", "n_points"), "mass-point masses (zero: padding)",
                                  interval=(0.0, float("inf")), source="data")
    shapes: jax.Array = param("m", ("n_fixed_flex", "n_points", 3, "n_modes"), "cantilever mode shapes, node "
                              "frame (Phase II: from the modal_data file; Phase III: from the FE structure)",
                              source="data")
    frequency: jax.Array = param("rad/s", ("n_fixed_flex", "n_modes"), "cantilever frequencies at "
                                 "stiffness_scale = 1", positive=True, source="data")
    damping: jax.Array = param("1", ("n_fixed_flex", "n_modes"), "modal damping ratios (left out: Phase II's "
                               "modal data file's, else 0)", interval=(0.0, float("inf")), broadcast=True,
                               case_default=0.0)
    stiffness_scale: jax.Array = param("1", (), "multiplies the fixed appendages' stiffness", positive=True,
                                       case_default=1.0)


def copies_of_appendage(app, frames, roots, stiffness_scale=1.0) -> FixedFlexParams:
    """``F`` copies of one appendage's cantilever modal data, each turned into its node frame.

    Args:
        app: :class:`stariss_jax.structures.export.AppendageModes` in the appendage's structure axes
            (``positions`` (n, 3) [m], ``masses`` (n,) [kg], ``shapes`` (n, 3, N_f), ``omega`` (N_f,) [rad/s]).
        frames: F rotations (3, 3), appendage structure axes -> node frame.
        roots: F attachment points (3,) from their nodes, node frame [m].
        stiffness_scale: ``FixedFlexParams.stiffness_scale``.
    Returns: :class:`FixedFlexParams` with zero modal damping.
    """
    pos, sh, m = np.asarray(app.positions), np.asarray(app.shapes), np.asarray(app.masses)
    omega = np.asarray(app.omega)
    F = len(frames)
    return FixedFlexParams(
        root=jnp.asarray(np.stack([np.asarray(r, dtype=float) for r in roots])),
        point_position=jnp.asarray(np.stack([pos @ np.asarray(R).T for R in frames])),
        point_mass=jnp.asarray(np.stack([m] * F)),
        shapes=jnp.asarray(np.stack([np.einsum("ab,kbn->kan", np.asarray(R), sh) for R in frames])),
        frequency=jnp.asarray(np.stack([omega] * F)), damping=jnp.zeros((F, omega.shape[0])),
        stiffness_scale=jnp.asarray(float(stiffness_scale)))


def rigid_one_node_station(mass, inertia) -> StationModesParams:
    """A rigid station of one node at the reference point: ``mass`` [kg], ``inertia`` (3, 3) [kg m^2], no modes."""
    return StationModesParams(node_position=jnp.zeros((1, 3)), node_mass=jnp.array([float(mass)]),
                              node_inertia=jnp.asarray(inertia, dtype=float)[None], shapes=jnp.zeros((1, 6, 0)),
                              frequency=jnp.zeros(0), damping=jnp.zeros(0), stiffness_scale=jnp.asarray(1.0))


def _integrals_one(m, r, Phi, w, zeta):
    """Modal integrals of one mass-point body (the fields :func:`~stariss_jax.bodies.flexible.appendage_terms_one`
    reads; the synthetic-model fields are zeros)."""
    Z = jnp.concatenate([r[:, :, None], Phi], axis=2)
    first = jnp.einsum("k,kai->ai", m, Z)
    second = jnp.einsum("k,kai,kbj->abij", m, Z, Z)
    modal_mass = jnp.einsum("aaij->ij", second[:, :, 1:, 1:])
    mu = jnp.diagonal(modal_mass)
    N = Phi.shape[2]
    z6 = jnp.zeros((6, 6))
    return flexible.ModalIntegrals(
        mass=jnp.sum(m), first=first, second=second, modal_mass=modal_mass, modal_mass_inv=jnp.linalg.inv(modal_mass)
        if N else jnp.zeros((0, 0)), stiffness=mu * w**2, damping=2.0 * zeta * w * mu, delta=jnp.zeros((N, 6)),
        rigid6=z6, synthetic=z6, second_t=jnp.transpose(second, (2, 0, 1, 3)))


def fixed_flex_stack(fp: FixedFlexParams) -> FlexStack:
    """The flexible fixed appendages as a :class:`~stariss_jax.multibody.mechanics.FlexStack` (F rows)."""
    integ = jax.vmap(_integrals_one)(fp.point_mass, fp.point_position, fp.shapes, fp.frequency, fp.damping)
    F = fp.root.shape[0]
    z = jnp.zeros((F, 6, 6))
    return FlexStack(rho=fp.root, integrals=integ, stiffness_scale=fp.stiffness_scale,
                     synthetic_frequency=jnp.zeros((F, 6)), synthetic_damping=jnp.zeros((F, 6)), allocated=z,
                     syn_rows=z)


# ---------------------------------------------------------------------------------------------- kinematics
def node_rotation(theta, theta_dot):
    """Node-frame rotation of the small rotation vectors ``theta`` (K, 3) [rad] applied as the 1-2-3 sequence.

    Returns ``(C (K, 3, 3), W (K, 3, 3), w_dot0 (K, 3))``: ``C = C3(t3) C2(t2) C1(t1)`` (station -> node, passive
    elementary rotations), ``W`` with the relative angular velocity ``omega = W theta'`` (node components) and
    ``w_dot0 = W' theta'`` (the part of ``omega'`` at zero ``theta''``) for the rates ``theta_dot`` (K, 3).
    """
    c1, s1 = jnp.cos(theta[:, 0]), jnp.sin(theta[:, 0])
    c2, s2 = jnp.cos(theta[:, 1]), jnp.sin(theta[:, 1])
    c3, s3 = jnp.cos(theta[:, 2]), jnp.sin(theta[:, 2])
    z, o = jnp.zeros_like(c1), jnp.ones_like(c1)

    def mat(rows):
        return jnp.stack([jnp.stack(r, -1) for r in rows], -2)

    C1 = mat([[o, z, z], [z, c1, s1], [z, -s1, c1]])
    C2 = mat([[c2, z, -s2], [z, o, z], [s2, z, c2]])
    C3 = mat([[c3, s3, z], [-s3, c3, z], [z, z, o]])
    C = jnp.einsum("kab,kbc,kcd->kad", C3, C2, C1)
    W = mat([[c2 * c3, s3, z], [-c2 * s3, c3, z], [s2, z, o]])
    d1, d2, d3 = theta_dot[:, 0], theta_dot[:, 1], theta_dot[:, 2]
    w_dot0 = (d1 * d2)[:, None] * jnp.stack([-s2 * c3, s2 * s3, c2], -1) + d3[:, None] * (
        d1[:, None] * jnp.stack([-c2 * s3, -c2 * c3, z], -1) + d2[:, None] * jnp.stack([c3, -s3, z], -1))
    return C, W, w_dot0


def modal_frames(system: System, body: StationBody, hinge_rho, theta, nu, eta_s) -> Frames:
    """Frames of a modal station: the station reference frame (0), the node frames (``system.node_frames``) and
    the drivers on their node frames (``system.joint_parent``).

    Args:
        body: the station body; hinge_rho: each joint's hinge from its parent node's undeformed position, in the
            node frame (n_joints, 3) [m]; theta: joint angles (n_joints, 2) [rad]; nu: core speeds
            ``(v, w, u, eta_s')`` (n,); eta_s: station modal coordinates (N,).
    Returns:
        :class:`~stariss_jax.multibody.kinematics.Frames` with ``F = 1 + K + n_joints`` rows (fields as for the
        rigid station, with the partials over all ``n`` core speeds).
    """
    nJ, K = system.n_joints, len(system.node_frames)
    n = system.n_speeds
    nr = system.n_rigid_speeds
    v, w, eta_dot = nu[0:3], nu[3:6], nu[nr:]
    E = jnp.eye(3)
    idx = np.asarray(system.node_frames, dtype=int)
    q, G1, G2 = body.node_position[idx], body.G1[idx], body.G2[idx]  # (K, 3), (K, 3, N)
    th, th_dot = G2 @ eta_s, G2 @ eta_dot
    C, W, wd0 = node_rotation(th, th_dot)
    WG2 = jnp.einsum("kab,kbn->kan", W, G2)
    w_rel = jnp.einsum("kab,kb->ka", W, th_dot)
    Cw = jnp.einsum("kab,b->ka", C, w)
    Om_k = Cw + w_rel
    JO_k = jnp.concatenate([jnp.zeros((K, 3, 3)), C, jnp.zeros((K, 3, 2 * nJ)), WG2], axis=2)
    al_k = -jnp.cross(w_rel, Cw) + wd0
    o_k = q + G1 @ eta_s
    d_k = G1 @ eta_dot
    Vo_k = v[None] + jnp.cross(w[None], o_k) + d_k
    JVo_k = jnp.concatenate([jnp.broadcast_to(E, (K, 3, 3)), -skew(o_k), jnp.zeros((K, 3, 2 * nJ)), G1], axis=2)
    ao_k = jnp.cross(w[None], d_k) + jnp.cross(w[None], Vo_k)
    # drivers on their parent node frames (parent slot p = frame index - 1)
    par = np.asarray(system.joint_parent, dtype=int) - 1
    Cp, Omp, JOp, alp = C[par], Om_k[par], JO_k[par], al_k[par]
    u = nu[6:nr].reshape(nJ, 2)
    C_Jp = joint_dcms(theta, system)
    a0 = C_Jp[:, :, 0]
    a1 = jnp.asarray(system.mirrors[:, :, 2])
    w_r = u[:, 0:1] * a0 + u[:, 1:2] * a1
    w_r_dot = -(u[:, 0] * u[:, 1])[:, None] * jnp.cross(a1, a0)
    CO = jnp.einsum("jab,jb->ja", C_Jp, Omp)
    sel = np.zeros((nJ, 2, n))
    for J in range(nJ):
        sel[J, :, 6 + 2 * J:8 + 2 * J] = np.eye(2)
    ax = jnp.stack([a0, a1], -1)
    JO_J = jnp.einsum("jab,jbn->jan", C_Jp, JOp) + jnp.einsum("jak,jkn->jan", ax, jnp.asarray(sel))
    al_J = jnp.einsum("jab,jb->ja", C_Jp, alp) - jnp.cross(w_r, CO) + w_r_dot
    rho = hinge_rho
    Om_x_rho = jnp.cross(Omp, rho)
    Vo_J = Vo_k[par] + jnp.einsum("jba,jb->ja", Cp, Om_x_rho)
    JVo_J = JVo_k[par] - jnp.einsum("jba,jbc,jcn->jan", Cp, skew(rho), JOp)
    a_rel = jnp.cross(alp, rho) + jnp.cross(Omp, Om_x_rho)
    ao_J = ao_k[par] + jnp.einsum("jba,jb->ja", Cp, a_rel)
    org_J = o_k[par] + jnp.einsum("jba,jb->ja", Cp, rho)
    JO_0 = jnp.concatenate([jnp.zeros((3, 3)), E, jnp.zeros((3, n - 6))], axis=1)
    JV_0 = jnp.concatenate([E, jnp.zeros((3, n - 3))], axis=1)
    return Frames(
        C=jnp.concatenate([E[None], C, jnp.einsum("jab,jbc->jac", C_Jp, Cp)]),
        Om=jnp.concatenate([w[None], Om_k, CO + w_r]),
        JO=jnp.concatenate([JO_0[None], JO_k, JO_J]),
        alpha0=jnp.concatenate([jnp.zeros((1, 3)), al_k, al_J]),
        origin=jnp.concatenate([jnp.zeros((1, 3)), o_k, org_J]),
        Vo=jnp.concatenate([v[None], Vo_k, Vo_J]),
        JVo=jnp.concatenate([JV_0[None], JVo_k, JVo_J]),
        ao=jnp.concatenate([jnp.cross(w, v)[None], ao_k, ao_J]),
    )


def modal_system(locks, appendage_model: str, n_modes: int, n_station_modes: int, node_frames, driver_nodes,
                 fixed_nodes=(), inertia_nodes=(), fixed_flex_nodes=()) -> System:
    """The Phase II topology: a modal station with node frames, the report's two drivers on node frames (an
    array on each), rigid appendages fixed on node frames, and rigid rows for the node inertias.

    Args:
        locks: ``Config.locks``; appendage_model: ``"rigid"``, ``"hybrid"`` or ``"synthetic"`` (the arrays'
            model, 4.1.4; a flexible array is a row of the flexible stack on its driver frame either way);
        n_modes: cantilever modes per array; n_station_modes: N;
        node_frames: station node rows (of the modal data) that get a frame (sorted, unique);
        driver_nodes: node row of each joint's hinge; fixed_nodes: node row of each fixed appendage;
        inertia_nodes: node rows whose inertia is a rigid row on their frame; fixed_flex_nodes: node row of each
        flexible fixed appendage.
    Rigid stack order: drivers, rigid arrays, fixed appendages, node inertias.
    """
    if appendage_model not in ("rigid", "hybrid", "synthetic"):
        raise ValueError(f"config.array_model = {appendage_model!r}: the modal station supports 'rigid', "
                         "'hybrid' and 'synthetic' arrays")
    node_frames = tuple(int(k) for k in node_frames)
    slot = {k: 1 + i for i, k in enumerate(node_frames)}
    for name, nodes in (("driver", driver_nodes), ("fixed", fixed_nodes), ("inertia", inertia_nodes),
                        ("fixed_flex", fixed_flex_nodes)):
        for k in nodes:
            if int(k) not in slot:
                raise ValueError(f"modal_system: {name} node {k} has no node frame ({node_frames})")
    nJ = len(REPORT_MIRRORS)
    K = len(node_frames)
    drv = [1 + K + J for J in range(nJ)]
    rigid_frames = list(drv)
    kinds = ["driver"] * nJ
    flex_frames = ()
    if appendage_model == "rigid":
        rigid_frames += drv
        kinds += ["array"] * nJ
    else:
        flex_frames = tuple(drv)
    rigid_frames += [slot[int(k)] for k in fixed_nodes]
    kinds += ["fixed"] * len(fixed_nodes)
    rigid_frames += [slot[int(k)] for k in inertia_nodes]
    kinds += ["node"] * len(inertia_nodes)
    return System(joint_mirror=REPORT_MIRRORS, locked=tuple(bool(x) for pair in locks for x in pair),
                  rigid_frames=tuple(rigid_frames), rigid_kinds=tuple(kinds), flex_frames=flex_frames,
                  appendage_model=appendage_model, n_modes=int(n_modes), n_station_modes=int(n_station_modes),
                  node_frames=node_frames, joint_parent=tuple(slot[int(k)] for k in driver_nodes),
                  fixed_flex_frames=tuple(slot[int(k)] for k in fixed_flex_nodes))


# ---------------------------------------------------------------------------------------------- mechanics
def _leaf_stacks(system: System, flex, ffx):
    """The flexible stacks (arrays, then fixed appendages) with their frames: list of ``(stack, frames)``."""
    out = []
    if system.appendage_model == "hybrid":
        out.append((flex, system.flex_frames))
    if system.fixed_flex_frames:
        out.append((ffx, system.fixed_flex_frames))
    return out


def _synthetic_on_carrier(flex: FlexStack, tm, syn, syn_dot):
    """Elastic and damping forces of synthetic-model arrays on their carriers (A, 6) (root, frame components):
    ``Delta'^T (K eta + C eta') + Delta''^T (sigma^2 eta_s + 2 zeta sigma eta_s')`` (4.1.4.2; as
    :func:`stariss_jax.multibody.mechanics.mechanics`), and the synthetic modes' elastic terms (A, 6)."""
    wsy, zsy = flex.synthetic_frequency, flex.synthetic_damping
    syn_elastic = wsy**2 * syn + 2.0 * zsy * wsy * syn_dot
    on_carrier = (jnp.einsum("aki,ak->ai", flex.integrals.delta, tm.elastic)
                  + jnp.einsum("aki,ak->ai", flex.syn_rows, syn_elastic))
    return on_carrier, syn_elastic


def _assemble(system: System, body: StationBody, hinge_rho, rig: RigidStack, leaves, theta, nu, eta_s, eta_s_dot,
              etas, eta_dots, syn_leaf=None, frames: Frames | None = None):
    """Kinematics and Kane sums of the whole system (shared by :func:`modal_mechanics` and
    :func:`modal_generalised_mass`). ``leaves``: :func:`_leaf_stacks`; ``etas``/``eta_dots``: their modal
    coordinates and rates, one (A_g, N_g) array per leaf stack. ``syn_leaf``: ``None`` or ``(flex, eta,
    eta_dot, syn, syn_dot)`` of synthetic-model arrays on ``system.flex_frames`` (rows after the leaves'): their
    allocated residual inertia rides rigidly on the carrier and their modal forces act on it (Phase I's
    synthetic model, :func:`stariss_jax.multibody.mechanics.mechanics`). ``frames``: :func:`modal_frames` of the
    same arguments when the caller has them already (not computed again)."""
    nr, N = system.n_rigid_speeds, system.n_station_modes
    ms = slice(nr, nr + N)
    fr = modal_frames(system, body, hinge_rho, theta, nu, eta_s) if frames is None else frames
    B = rig.rho.shape[0]
    frames_all = system.rigid_frames + sum((f for _, f in leaves), ())
    rho_all = [rig.rho] + [st_.rho for st_, _ in leaves]
    if syn_leaf is not None:
        frames_all = frames_all + system.flex_frames
        rho_all.append(syn_leaf[0].rho)
    rho_all = jnp.concatenate(rho_all)
    pm = point_maps(fr, frames_all, rho_all)
    bias_r = kane.rigid_bias6(rig.first, rig.inertia, pm.Om[:B])
    w, v = nu[3:6], nu[0:3]
    st = flexible.appendage_terms_one(body.integrals, eta_s, eta_s_dot, w, body.stiffness_scale)
    tms, rows, start = [], [], B
    for (stack, fr_g), e, ed in zip(leaves, etas, eta_dots):  # at most two stacks (arrays, fixed appendages)
        A = len(fr_g)
        tms.append(flexible.appendage_terms_stack(stack.integrals, e, ed, pm.Om[start:start + A],
                                                  stack.stiffness_scale))
        rows.append(slice(start, start + A))
        start += A
    inertia6, bias6 = [rig.inertia6] + [t.inertia6 for t in tms], [bias_r] + [t.bias6 for t in tms]
    syn = None
    if syn_leaf is not None:
        flex, e, ed, sy, syd = syn_leaf
        A = len(system.flex_frames)
        tm = flexible.appendage_terms_stack(flex.integrals, e, ed, pm.Om[start:start + A], flex.stiffness_scale)
        on_carrier, syn_elastic = _synthetic_on_carrier(flex, tm, sy, syd)
        inertia6.append(flex.allocated)
        bias6.append(-on_carrier)
        syn = dict(tm=tm, rows=slice(start, start + A), on_carrier=on_carrier, syn_elastic=syn_elastic)
    M, q_bias = kane.kane_sums(pm.T, jnp.concatenate(inertia6), pm.a0, jnp.concatenate(bias6))
    # the station's node masses: T~ = [T_0; E_s] with T_0 the reference point's map (selection of v, w)
    a0_s = jnp.concatenate([jnp.cross(w, v), jnp.zeros(3)])
    M = M.at[0:6, 0:6].add(st.inertia6).at[0:6, ms].add(st.coupling).at[ms, 0:6].add(st.coupling.T)
    M = M.at[ms, ms].add(body.integrals.modal_mass)
    q_bias = q_bias.at[0:6].add(st.inertia6 @ a0_s + st.bias6).at[ms].add(st.coupling.T @ a0_s + st.bias_modal)
    return dict(fr=fr, pm=pm, bias_r=bias_r, st=st, B=B, tms=tms, rows=rows, M=M, q_bias=q_bias, a0_s=a0_s,
                syn=syn)


def _block_diag(mats):
    """Block-diagonal matrix of stacks (A_g, N_g, N_g) -> (sum A_g N_g) square."""
    blocks = [jnp.einsum("ab,aik->aibk", jnp.eye(m.shape[0]), m).reshape(m.shape[0] * m.shape[1],
                                                                         m.shape[0] * m.shape[1]) for m in mats]
    return jax.scipy.linalg.block_diag(*blocks) if blocks else jnp.zeros((0, 0))


def modal_mechanics(system: System, body: StationBody, hinge_rho, rig: RigidStack, flex: FlexStack | None, theta,
                    nu, eta, eta_dot, q_app, node_wrench=None, ffx: FlexStack | None = None, eta_f=None,
                    eta_f_dot=None, q_fixed_flex=None, syn=None, synthetic_continuous: bool = True,
                    frames: Frames | None = None) -> dict:
    """Accelerations and outputs of a modal-station system at one instant.

    Args:
        system: :func:`modal_system`; body: :func:`station_body`; hinge_rho: (n_joints, 3) (see
            :func:`modal_frames`); rig, flex: the body stacks (``flex`` ``None`` for rigid arrays).
        theta: joint angles (n_joints, 2); nu: core speeds ``(v_s, w_s, u, eta_s')`` (10 + N,).
        eta, eta_dot: pairs ``(eta_s (N,), eta_arrays (A, N_a))`` of the station's and the arrays' modal
            coordinates, and of their rates.
        q_app: applied generalised forces on the core speeds (10 + N,) (e.g. the drive torques on the joints).
        node_wrench: ``None``, ``(frame, f (3,), T (3,))`` or a list of them: a force at the origin of node frame
            ``frame`` and a couple, both in that frame's axes [N, N m]; adds ``(C JV_o)^T f + JO^T T`` to the
            generalised forces.
        ffx, eta_f, eta_f_dot: flexible fixed appendages (:func:`fixed_flex_stack`) and their modal coordinates
            and rates (F, N_f) (``system.fixed_flex_frames``; ``None`` when there are none).
        q_fixed_flex: ``None`` or applied generalised forces on the flexible fixed appendages' modal coordinates
            (F, N_f) (e.g. Phase III's geometric stiffness of the spin pre-load, ``-K_g(w) eta_f``).
        syn: synthetic-model arrays (``system.appendage_model == "synthetic"``): ``(eta_s_syn, eta_s_syn')`` (A, 6)
            their synthetic coordinates and rates (4.1.4.2); the arrays' cantilever coordinates are ``eta[1]``.
        synthetic_continuous: the synthetic modes advance with the state (else their rates are zero here and a
            discrete update advances them once per step, as in Phase I).
        frames: ``None``, or :func:`modal_frames` ``(system, body, hinge_rho, theta, nu, eta_s)`` when the caller
            has computed them already (Phase III's geometric stiffness reads them first): used, not computed again.

    Returns:
        dict: ``nu_dot`` (10 + N,) (the station modal accelerations last), ``eta_ddot`` (A, N_a),
        ``eta_f_ddot`` (F, N_f), ``loads`` (arrays, 6) carrier -> array at its root (frame components),
        ``fixed_flex_loads`` (F, 6), ``rigid_loads`` (B, 6), ``constraint_torque`` (n_joints, 2),
        ``momentum_s`` (3,) about the system mass centre, ``energy`` [J] (kinetic + strain), ``strain_station``
        [J], ``base_acceleration`` (A, 6) (hybrid, synthetic), ``syn_rate``/``syn_ddot`` (A, 6) (synthetic:
        the synthetic modes' rates, continuous), ``frames`` (the
        :class:`~stariss_jax.multibody.kinematics.Frames`, for node outputs).
    """
    eta_s, eta_a = eta
    eta_s_dot, eta_a_dot = eta_dot
    nJ = system.n_joints
    nr, N = system.n_rigid_speeds, system.n_station_modes
    n = system.n_speeds
    ms = slice(nr, nr + N)
    free, locked = system.free_speeds, system.locked_speeds
    leaves = _leaf_stacks(system, flex, ffx)
    hybrid = system.appendage_model == "hybrid"
    etas = ([eta_a] if hybrid else []) + ([eta_f] if system.fixed_flex_frames else [])
    eta_dots = ([eta_a_dot] if hybrid else []) + ([eta_f_dot] if system.fixed_flex_frames else [])
    synthetic = system.appendage_model == "synthetic"
    syn_leaf = (flex, eta_a, eta_a_dot, syn[0], syn[1]) if synthetic else None
    a = _assemble(system, body, hinge_rho, rig, leaves, theta, nu, eta_s, eta_s_dot, etas, eta_dots, syn_leaf,
                  frames)
    pm, st, bias_r, B, M = a["pm"], a["st"], a["bias_r"], a["B"], a["M"]
    rhs = (q_app - a["q_bias"]).at[ms].add(-st.elastic)
    if node_wrench is not None:
        fr = a["fr"]
        for k, f, T in (node_wrench if isinstance(node_wrench, list) else [node_wrench]):
            rhs = rhs + (fr.C[k] @ fr.JVo[k]).T @ f + fr.JO[k].T @ T
    strain_s = 0.5 * body.stiffness_scale * jnp.sum(body.integrals.stiffness * eta_s**2)
    mass, first, inertia = [rig.mass], [rig.first], [rig.inertia]
    energy = strain_s
    out = {}
    if leaves:
        tms, rows = a["tms"], a["rows"]
        # every leaf's modal block is constant and block diagonal: one Schur complement over all of them
        M_re = jnp.concatenate([jnp.einsum("ain,aik->nak", pm.T[r], t.coupling).reshape(n, t.coupling.shape[0]
                                                                                         * t.coupling.shape[2])
                                for t, r in zip(tms, rows)], axis=1)
        rhs_e = jnp.concatenate([-(jnp.einsum("aik,ai->ak", t.coupling, pm.a0[r]) + t.bias_modal + t.elastic)
                                 .reshape(-1) for t, r in zip(tms, rows)])
        if q_fixed_flex is not None and system.fixed_flex_frames:  # the fixed appendages' block is the last
            nf = q_fixed_flex.size
            rhs_e = rhs_e.at[rhs_e.shape[0] - nf:].add(q_fixed_flex.reshape(-1))
        Minv = _block_diag([stk.integrals.modal_mass_inv for stk, _ in leaves])
        nu_dot, ee, lam = kane.solve_hybrid(M, M_re[None], Minv[None], rhs, rhs_e[None], free, locked, 2 * nJ)
        acc = jnp.einsum("bin,n->bi", pm.T, nu_dot) + pm.a0
        parts, i0 = [], 0
        for (stk, _), t, r, e, ed in zip(leaves, tms, rows, etas, eta_dots):
            A_g, N_g = e.shape
            edd = ee[0, i0:i0 + A_g * N_g].reshape(A_g, N_g)
            i0 += A_g * N_g
            base = acc[r]
            ld = (jnp.einsum("aij,aj->ai", t.inertia6, base) + jnp.einsum("aik,ak->ai", t.coupling, edd) + t.bias6)
            parts.append((edd, ld, base))
            energy = (energy + flexible.elastic_energy(stk.integrals, e, stk.stiffness_scale)
                      + 0.5 * jnp.einsum("ai,aik,ak->", ed, stk.integrals.modal_mass, ed))
            mass.append(stk.integrals.mass)
            first.append(t.first)
            inertia.append(t.inertia)
        ed_all = jnp.concatenate([ed.reshape(-1) for ed in eta_dots])
        energy = energy + 0.5 * nu @ M @ nu + nu @ M_re @ ed_all
    else:
        nu_dot, lam = kane.solve_locked(M, rhs, free, locked, 2 * nJ)
        acc = jnp.einsum("bin,n->bi", pm.T, nu_dot) + pm.a0
        energy = energy + 0.5 * nu @ M @ nu
        parts = []
    rigid_loads = jnp.einsum("bij,bj->bi", rig.inertia6, acc[:B]) + bias_r
    k = 0
    if hybrid:
        out["eta_ddot"], out["loads"], out["base_acceleration"] = parts[0]
        k = 1
    elif synthetic:  # the synthetic arrays (4.1.4.2): driven by their base acceleration, acting through forces
        sy = a["syn"]
        tm, r, integ = sy["tm"], sy["rows"], flex.integrals
        base = acc[r]
        out["loads"] = jnp.einsum("aij,aj->ai", flex.allocated, base) - sy["on_carrier"]
        modal_rhs = -(jnp.einsum("aik,ai->ak", tm.coupling, base) + tm.bias_modal + tm.elastic)
        out["eta_ddot"] = jnp.einsum("anm,am->an", integ.modal_mass_inv, modal_rhs)
        out["base_acceleration"] = base
        if synthetic_continuous:
            out["syn_rate"] = syn[1]
            out["syn_ddot"] = -jnp.einsum("aki,ai->ak", flex.syn_rows, base) - sy["syn_elastic"]
        else:  # advanced by the discrete update once per step (stariss_jax.sim.phase2.synthetic_update)
            out["syn_rate"] = out["syn_ddot"] = jnp.zeros_like(syn[0])
        energy = (energy + flexible.elastic_energy(integ, eta_a, flex.stiffness_scale)
                  + 0.5 * jnp.einsum("ai,aik,ak->", eta_a_dot, integ.modal_mass, eta_a_dot)
                  + 0.5 * jnp.sum(syn[1]**2 + flex.synthetic_frequency**2 * syn[0]**2))
        mass.append(integ.mass)
        first.append(tm.first)
        inertia.append(tm.inertia)
    else:
        out["eta_ddot"] = jnp.zeros_like(eta_a)
        out["loads"] = rigid_loads[system.array_rows]
    if system.fixed_flex_frames:
        out["eta_f_ddot"], out["fixed_flex_loads"], out["fixed_flex_base_acceleration"] = parts[k]
    mass, first, inertia = jnp.concatenate(mass), jnp.concatenate(first), jnp.concatenate(inertia)
    L = mass[:, None] * pm.V + jnp.cross(pm.Om, first)
    H = jnp.cross(first, pm.V) + jnp.einsum("bij,bj->bi", inertia, pm.Om)
    for (stk, _), t, r, ed in zip(leaves, a["tms"], a["rows"], eta_dots):
        L = L.at[r].add(jnp.einsum("aik,ak->ai", stk.integrals.first[:, :, 1:], ed))
        H = H.at[r].add(t.modal_momentum)
    if synthetic:
        r = a["syn"]["rows"]
        L = L.at[r].add(jnp.einsum("aik,ak->ai", flex.integrals.first[:, :, 1:], eta_a_dot))
        H = H.at[r].add(a["syn"]["tm"].modal_momentum)
    # the station's node masses, about the reference point (station frame)
    v, w = nu[0:3], nu[3:6]
    L_s = st.inertia6[0:3, 0:3] @ v + jnp.cross(w, st.first) + st.coupling[0:3] @ eta_s_dot
    H_s = jnp.cross(st.first, v) + st.inertia @ w + st.modal_momentum
    E3 = jnp.eye(3)[None]
    momentum = kane.momentum_about_mass_centre(
        jnp.concatenate([E3, pm.C]), jnp.concatenate([jnp.zeros((1, 3)), pm.position]),
        jnp.concatenate([body.integrals.mass[None], mass]), jnp.concatenate([st.first[None], first]),
        jnp.concatenate([L_s[None], L]), jnp.concatenate([H_s[None], H]))
    out.update(nu_dot=nu_dot, rigid_loads=rigid_loads, constraint_torque=lam.reshape(nJ, 2), momentum_s=momentum,
               energy=energy, strain_station=strain_s, frames=a["fr"])
    return out


def modal_generalised_mass(system: System, body: StationBody, hinge_rho, rig: RigidStack, flex: FlexStack | None,
                           theta, eta_s, eta_a, ffx: FlexStack | None = None, eta_f=None):
    """Generalised mass matrix of a modal-station system: core speeds ``(v_s, w_s, u, eta_s')``, then the
    arrays' modal rates (hybrid or synthetic arrays), then the flexible fixed appendages' modal rates. Symmetric
    positive definite. Synthetic arrays (as in Phase I, :func:`stariss_jax.multibody.mechanics.generalised_mass`):
    their allocated inertia in the core block and their modal masses uncoupled (they act through forces)."""
    n = system.n_speeds
    leaves = _leaf_stacks(system, flex, ffx)
    etas = ([eta_a] if system.appendage_model == "hybrid" else []) + ([eta_f] if system.fixed_flex_frames else [])
    syn_leaf = None
    if system.appendage_model == "synthetic":
        z6 = jnp.zeros((eta_a.shape[0], 6))
        syn_leaf = (flex, eta_a, jnp.zeros_like(eta_a), z6, z6)
    a = _assemble(system, body, hinge_rho, rig, leaves, theta, jnp.zeros(n), eta_s, jnp.zeros_like(eta_s), etas,
                  [jnp.zeros_like(e) for e in etas], syn_leaf)
    M = a["M"]
    if leaves:
        M_re = jnp.concatenate([jnp.einsum("ain,aik->nak", a["pm"].T[r], t.coupling).reshape(
            n, t.coupling.shape[0] * t.coupling.shape[2]) for t, r in zip(a["tms"], a["rows"])], axis=1)
        Mee = _block_diag([stk.integrals.modal_mass for stk, _ in leaves])
        M = jnp.block([[M, M_re], [M_re.T, Mee]])
    if syn_leaf is None:
        return M
    Ma = _block_diag([flex.integrals.modal_mass])  # the arrays' block: after the core, before the fixed ones
    na = Ma.shape[0]
    out = jax.scipy.linalg.block_diag(M, Ma)
    perm = np.concatenate([np.arange(n), M.shape[0] + np.arange(na), np.arange(n, M.shape[0])])
    return out[perm][:, perm]
