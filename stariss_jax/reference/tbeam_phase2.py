"""The report's T-beam (6.1.3) as a Phase II model: the corrected 4.2.4 block twin (:mod:`.phase2_blocks`) with the
centre beam as the free-free station and the two appendages as fixed flexible appendages at the junction node.

NumPy/SciPy only (no JAX). The component data are those of :func:`.tbeam.component_modes`: the centre beam's free-free
modes (its rigid translation is dropped, the twin's rigid speeds carry it) and each appendage's cantilever modes with
the junction clamped. Each appendage's half element at the junction is a mass point at the base (zero shape), so the
twin's rigid inertia of the appendage is complete; the interaction loads are the inertia forces of the appendage's
points *beyond* the junction, which is what the FE root element 39-40 carries (lumped mass, no mass inside elements).

The T's structure file keeps only the symmetric in-plane DOFs (axial centre beam, X-bending appendages); the twin is
three-dimensional (six rigid speeds), and the unloaded directions stay at rest by symmetry. There are no rotating
arrays: the twin's two arrays are massless, modeless and locked.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sl

from stariss_jax.reference import tbeam
from stariss_jax.reference.flex_points import FlexPoints
from stariss_jax.reference.flex_station import FixedAppendage, StationModes
from stariss_jax.reference.phase1 import Phase1Data
from stariss_jax.reference.phase2_blocks import Phase2Blocks

__all__ = ["tbeam_twin", "step_response", "three_point_step"]


def _no_arrays():
    z3, z33 = np.zeros((2, 3)), np.zeros((2, 3, 3))
    d = Phase1Data(m0=1.0, I0=np.eye(3), r0=np.zeros(3), m_d=np.zeros(2), I_d=z33, h=z3, r_d=z3, l=z3,
                   KG=np.ones(2), m_a=np.zeros(2), I_a=z33, c_a=z3, acs={}, ocs={}, orbit={}, sun={}, guidance={},
                   controller="none", ocs_kind="none", locks=((True, True), (True, True)))
    pts = FlexPoints(position=np.zeros((2, 0, 3)), mass=np.zeros((2, 0)), shapes=np.zeros((2, 0, 3, 0)),
                     frequency=np.zeros((2, 0)), damping=np.zeros((2, 0)), stiffness_scale=1.0)
    return d, pts


def tbeam_twin(spec, n_centre_elastic, n_appendage, junction=38, n_centre_nodes=39, n_centre_elements=38, cm=None):
    """``(Phase2Blocks, info)`` of the T with ``n_centre_elastic`` free-free elastic centre modes and
    ``n_appendage`` cantilever modes per appendage (the report's sizes: (0, 1) and (10, 2)).

    ``info``: ``beyond`` (list of boolean masks of each appendage's points beyond the junction), ``y`` (the
    points' Y offsets from the junction), ``cm`` (the component modes of :func:`.tbeam.component_modes`; pass
    them back as ``cm`` to build other sizes without recomputing them).
    """
    cm = tbeam.component_modes(spec, junction, n_centre_elements) if cm is None else cm
    X = np.asarray(spec["nodes"], float)
    wc, Pc = cm["centre"]
    rigid = wc < 1e-6 * wc.max()
    el = np.flatnonzero(~rigid)[:n_centre_elastic]
    nn = n_centre_nodes
    Kc, Mc = tbeam.assemble_ref(tbeam._with_beams(spec, np.arange(len(spec["beams"]["conn"])) < n_centre_elements))
    m_c = np.diag(Mc)[0::6][:nn]
    shapes = Pc[:, el].reshape(len(X), 6, len(el))[:nn]
    station = StationModes(position=X[:nn], mass=m_c, inertia=np.zeros((nn, 3, 3)), shapes=shapes,
                           frequency=wc[el], damping=np.zeros(len(el)))
    fixed, beyond, ys = [], [], []
    for w_a, P_a, M_a, R, _ in cm["appendages"]:
        on = np.flatnonzero(np.diag(M_a)[0::6] > 0)  # nodes the appendage's mass sits on (junction included)
        sh = P_a.reshape(len(X), 6, P_a.shape[1])[on, :3, :n_appendage]
        fixed.append(FixedAppendage(node=junction, base=X[junction], frame=np.eye(3), position=X[on] - X[junction],
                                    mass=np.diag(M_a)[0::6][on], shapes=sh, frequency=w_a[:n_appendage],
                                    damping=np.zeros(n_appendage)))
        beyond.append(on != junction)
        ys.append(X[on, 1] - X[junction, 1])
    d, pts = _no_arrays()
    tw = Phase2Blocks(d, pts, station, [0, 0], fixed=fixed)
    return tw, {"beyond": beyond, "y": ys, "cm": cm}


def _root_loads(tw, info, xdd, app=0):
    """Root shear (global X) and Z moment on appendage ``app`` from the twin's accelerations ``xdd`` (nt, nz)."""
    F = tw.fixed[app]
    b = info["beyond"][app]
    acc = np.stack([tw.fixed_point_accelerations(app, x) for x in xdd])  # (nt, n, 3)
    shear = acc[:, b, 0] @ F.mass[b]
    moment = -(acc[:, b, 0] @ (F.mass[b] * info["y"][app][b]))
    return shear, moment


def step_response(tw, info, node, force, t):
    """Exact step response from rest of the twin's locked linear system to a force (3,) [N] at station node
    ``node`` from t = 0: each eigenmode of ``(K, M)`` solved in closed form (rigid modes: ``t^2/2``).

    Returns a dict ``t``, ``x`` (nt, nz) (driver entries 0), ``xdd`` (nt, nz), ``shear``, ``moment`` (nt,) of the +Y
    appendage's root (sign convention of :func:`.tbeam.root_loads`), ``omega`` the system's frequencies [rad/s].
    """
    M, _, K, keep = tw.linear_system(np.zeros((2, 2)))
    P = tw.applied(external=[(node, np.zeros(3), np.asarray(force, float), np.zeros(3))])[keep]
    w2, V = sl.eigh(K, M)
    t = np.asarray(t, float)
    rigid = w2 < 1e-9 * w2.max()
    w = np.sqrt(np.where(rigid, 1.0, np.abs(w2)))
    g = V.T @ P
    resp = np.where(rigid[None], 0.5 * t[:, None] ** 2, (1 - np.cos(w[None] * t[:, None])) / w[None] ** 2)
    acc = np.where(rigid[None], 1.0, np.cos(w[None] * t[:, None]))
    x = np.zeros((t.size, tw.nz))
    xdd = np.zeros((t.size, tw.nz))
    x[:, keep] = (resp * g) @ V.T
    xdd[:, keep] = (acc * g) @ V.T
    shear, moment = _root_loads(tw, info, xdd)
    return {"t": t, "x": x, "xdd": xdd, "shear": shear, "moment": moment,
            "omega": np.sqrt(np.clip(w2, 0.0, None)), "modes": (w2, V, g, keep)}


def three_point_step(tw, info, node, force, t, samples_per_cycle_fn=None):
    """Closed-form prediction of the NASTRAN three-point scheme (4.2.5.2) at the samples ``t`` (equal steps ``dt``)
    for the same step load: each undamped mode at the scheme's discrete frequency ``omega_h`` with
    ``cos(omega_h dt) = (1 - x/6)/(1 + x/3)``, ``x = (omega dt)^2`` (exact for the Newmark start of
    ``integrate.three_point``), and central-difference accelerations with amplitude ``1/(1 + x/3)``
    (docs/phase2-3-blocks.md 1). Rigid modes are exact (Newmark with a constant load). Returns ``shear``,
    ``moment`` (nt,).
    """
    w2, V, g, keep = step_response(tw, info, node, force, t[:2])["modes"]
    t = np.asarray(t, float)
    dt = t[1] - t[0]
    rigid = w2 < 1e-9 * w2.max()
    w = np.sqrt(np.where(rigid, 1.0, np.abs(w2)))
    x = (w * dt) ** 2
    wh = np.arccos((1 - x / 6) / (1 + x / 3)) / dt
    acc = np.where(rigid[None], 1.0, np.cos(wh[None] * t[:, None]) / (1 + x[None] / 3))
    xdd = np.zeros((t.size, tw.nz))
    xdd[:, keep] = (acc * g) @ V.T
    return dict(zip(("shear", "moment"), _root_loads(tw, info, xdd)))
