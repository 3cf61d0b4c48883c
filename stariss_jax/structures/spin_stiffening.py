"""Centrifugal (geometric) stiffening of a spinning structure, projected on its modes (issue 12).

A linear modal model of an appendage with exact rigid kinematics (the hybrid coordinates of ``bodies/``) has the
spinning base's Coriolis and centrifugal *inertial* terms (the report's mass-only matrices of Tables A-11/12 and
A-16/17), but not the stiffness the steady centrifugal pre-load gives the structure: such models soften where the
real structure stiffens (Kane, Ryan and Banerjee, J. Guidance 10(2), 1987). The report's Table 5-22 in-plane trend
``f^2 = f0^2 - f_spin^2`` is that softening (line 4894; verify case ``spin-trend``). This module supplies the
missing term.

Pre-load and its geometric stiffness (NASA CR-112145 4.3.1 Eq 2, ``K' = K_e + K_c + B``, with ``B`` the "beam
column effect" the report neglected, line 4714): a body spinning with angular velocity ``w`` about an axis through
``p`` carries the steady body force ``f_i = -m_i W W (x_i - p) = m_i (|w|^2 I - w w^T)(x_i - p)`` on node ``i``
(``W = w~``). That load is linear in the symmetric tensor ``S = w w^T``, so the linear static pre-stress and its
geometric stiffness are too:

    B(w) = sum_b c_b(w) B_b,    c = (w_x^2, w_y^2, w_z^2, w_x w_y, w_x w_z, w_y w_z),

with the six unit matrices ``B_b`` computed once (:func:`geometric_stiffness_basis`, by polarisation of
:func:`.gyroscopic.centrifugal_prestress`, which solves ``K u = f`` and takes the element axial forces). For spin
about a fixed axis ``n`` at rate ``Omega``: ``B = Omega^2 B(n)``.

On mass-normalised modes ``Phi`` (full DOFs) the modal geometric stiffness is ``Phi^T B(w) Phi`` [1/s^2]: a
quadratic form in the current angular velocity, differentiable in it (and in every structural parameter through
the static solve). :class:`ModalGeometricStiffness` holds the six projected ``(N, N)`` matrices; a simulation adds
``Phi^T B(w(t)) Phi eta`` to the modal stiffness (quasi-static pre-stress: the pre-load is taken to follow the
current spin; its own dynamics are the structure's axial modes, far above the spin rate).

For the stand-alone linear model about a fixed axis (frequency against spin rate, the report's Table 5-22
comparison) :class:`ModalSpinMatrices` also carries the mass terms ``Phi^T K_c(n) Phi`` (per ``Omega^2``) and
``Phi^T G(n) Phi`` (per ``Omega``) of :func:`.gyroscopic.spin_matrices`:
``eta'' + Omega G_1 eta' + (diag(w0^2) + Omega^2 (K_c1 + B_1)) eta = 0``. In a hybrid-coordinate simulation the
mass terms come from the kinematics; add only the geometric part there, or they are counted twice.

Closed forms this reproduces (tests, verify case ``centrifugal-stiffening``):
- rigid panel on a torsional hinge of stiffness ``k`` at radius ``a``, centre of mass at ``d`` from the hinge
  along the radius, inertia ``I_h`` about the hinge: lead-lag (in the spin plane)
  ``w^2 = k/I_h + Omega^2 m a d / I_h``; flap (out of the plane) ``w^2 = k/I_h + Omega^2 (1 + m a d / I_h)``.
  (The geometric part is ``Omega^2 (m a d + I_h) / I_h`` in both; the centrifugal mass term is ``-Omega^2`` for
  lead-lag and 0 for flap.)
- uniform cantilever, root at radius ``R``: ``w^2 = w0^2 + (K1 + K2 R/L) Omega^2`` for flap and
  ``w^2 = w0^2 + (K1 + K2 R/L - 1) Omega^2`` for lead-lag to first order (Southwell), ``K1 = 1.1933`` and
  ``K2 = 1.5709`` for the first mode (Rayleigh quotients of the exact non-rotating mode, e.g. Bramwell,
  Done & Balmford, *Bramwell's Helicopter Dynamics*, 2001, ch. 7; recomputed by quadrature in the tests).

Limits: the pre-stress is the linear static solution (no stiffening of the static solve itself, valid while
``Omega`` is well below the axial frequencies); beam and rod axial forces only (membrane tension changes are not
followed). Strings are rods (``[[strings]]`` load into :class:`.assembly.Rods`): their centrifugal tension change IS
followed, linearly and with no slack check here (the report instead held the array strip tension fixed, 5.2.4;
Phase III refuses a spin rate past the first slack segment: :func:`stariss_jax.sim.phase3.string_slack_limit`), so
a segment whose pre-tension plus change goes negative gets a negative lateral stiffness ``N/l``: on the rebuilt
artificial-G array about the phase3-baseline spin point the outboard strip segments go slack at 8.6 rpm and
``K_e + K_c + B`` is indefinite from 9.2 rpm (verify case ``phase3-rebuilt-loads``, docs/phase3-complex.md).
The structure must be supported (a cantilevered appendage). Torsional (Wagner) terms are omitted, as in
:func:`.elements.beam3d_geometric_stiffness`.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp

from stariss_jax.structures import assembly as asm
from stariss_jax.structures import gyroscopic as gy

__all__ = [
    "spin_tensor_coefficients",
    "geometric_stiffness_basis",
    "ModalGeometricStiffness",
    "modal_geometric_stiffness",
    "ModalSpinMatrices",
    "modal_spin_matrices",
]

_PAIRS = ((0, 0), (1, 1), (2, 2), (0, 1), (0, 2), (1, 2))


def spin_tensor_coefficients(spin):
    """The six coefficients ``(w_x^2, w_y^2, w_z^2, w_x w_y, w_x w_z, w_y w_z)`` of ``S = w w^T``; ``spin`` (3,)
    [rad/s] in structure axes -> (6,) [rad^2/s^2]."""
    w = jnp.asarray(spin, dtype=float)
    return jnp.stack([w[i] * w[j] for i, j in _PAIRS])


def geometric_stiffness_basis(s: "asm.Structure", point=(0.0, 0.0, 0.0)):
    """Full-DOF geometric stiffness of the centrifugal pre-load for the six unit spin tensors.

    Args:
        s: supported structure (the pre-load static solve needs a stiffness matrix without rigid-body modes).
        point: (3,) a point of the spin axis [m], structure axes.

    Returns:
        (6, 6n, 6n) ``B_b`` [N/m per (rad/s)^2 ...] with ``B(w) = sum_b spin_tensor_coefficients(w)_b B_b``.
    """
    e = jnp.eye(3)

    def B(w):
        return gy.centrifugal_prestress(s, w, point)[0]

    diag = [B(e[i]) for i in range(3)]
    off = [B(e[i] + e[j]) - diag[i] - diag[j] for i, j in _PAIRS[3:]]  # S(e_i + e_j) = E_ii + E_jj + E_ij
    return jnp.stack(diag + off)


def string_slack_rates(tension, unit_forces):
    """Spin rate [rad/s] at which each pre-tensioned rod (string) goes slack under the linear centrifugal
    pre-stress: its force is ``T_0 + Omega^2 N_1`` (``tension`` (ne,) [N] the pre-tension, ``unit_forces`` (ne,)
    [N] the pre-stress force at 1 rad/s), so a string that unloads (``T_0 > 0``, ``N_1 < 0``) is slack from
    ``sqrt(T_0 / -N_1)``; ``inf`` for the others (NumPy, host side)."""
    import numpy as np

    T0, N1 = np.asarray(tension, dtype=float), np.asarray(unit_forces, dtype=float)
    unload = (T0 > 0) & (N1 < 0)
    return np.where(unload, np.sqrt(np.where(unload, T0, 1.0) / np.where(unload, -N1, 1.0)), np.inf)


class ModalGeometricStiffness(eqx.Module):
    """Modal geometric stiffness of the centrifugal pre-load, a quadratic form in the angular velocity.

    Attributes:
        basis: (6, N, N) ``Phi^T B_b Phi`` [1/s^2 per (rad/s)^2, i.e. dimensionless for mass-normalised modes].
    """

    basis: jax.Array

    def at(self, spin):
        """``Phi^T B(w) Phi`` (N, N) [1/s^2] for the angular velocity ``spin`` (3,) [rad/s], structure axes."""
        return jnp.tensordot(spin_tensor_coefficients(spin), self.basis, axes=1)

    def basis_in(self, R):
        """(6, N, N) basis for spin-tensor coefficients in OTHER axes: ``R`` (3, 3) maps structure-axes
        components to those axes (``w_other = R w_structure``), so ``self.at(R^T w_other) = sum_b
        c_b(w_other) out_b`` (polarisation, as :func:`geometric_stiffness_basis`)."""
        R = jnp.asarray(R, dtype=float)
        e = jnp.eye(3)
        diag = [self.at(R.T @ e[i]) for i in range(3)]
        off = [self.at(R.T @ (e[i] + e[j])) - diag[i] - diag[j] for i, j in _PAIRS[3:]]
        return jnp.stack(diag + off)

    def about_axis(self, axis):
        """(N, N) per ``Omega^2`` for spin about ``axis`` (3,) (normalised here)."""
        n = jnp.asarray(axis, dtype=float)
        return self.at(n / jnp.linalg.norm(n))


def _full_shapes(modes):
    return modes.full_shapes if hasattr(modes, "full_shapes") else jnp.asarray(modes, dtype=float)


def modal_geometric_stiffness(s: "asm.Structure", modes, point=(0.0, 0.0, 0.0)) -> ModalGeometricStiffness:
    """Project the six unit geometric stiffnesses on ``modes``.

    Args:
        s: the supported structure the modes belong to.
        modes: a :class:`.modal.ModalResult` or (6n, N) full-DOF mass-normalised shapes.
        point: (3,) a point of the spin axis [m] (the hub: where the axis passes relative to the structure).

    Returns:
        :class:`ModalGeometricStiffness`.
    """
    P = _full_shapes(modes)
    Bb = geometric_stiffness_basis(s, point)
    return ModalGeometricStiffness(basis=jnp.einsum("in,bij,jm->bnm", P, Bb, P))


class ModalSpinMatrices(eqx.Module):
    """Modal matrices of a structure spinning about a fixed axis, per power of the spin rate ``Omega``.

    Attributes:
        omega2: (N,) non-spinning modal eigenvalues ``w0^2`` [1/s^2].
        geometric: (N, N) ``Phi^T B(n) Phi`` per ``Omega^2`` [-].
        centrifugal: (N, N) ``Phi^T K_c(n) Phi`` per ``Omega^2`` [-] (mass term, softening).
        coriolis: (N, N) skew ``Phi^T G(n) Phi`` per ``Omega`` [-].
    """

    omega2: jax.Array
    geometric: jax.Array
    centrifugal: jax.Array
    coriolis: jax.Array

    def stiffness(self, spin_rate, stiffening: bool = True):
        """Modal stiffness (N, N) [1/s^2] at ``spin_rate`` [rad/s] (traced): ``diag(w0^2) + Omega^2 (K_c1 + B_1)``;
        ``stiffening=False`` drops ``B_1`` (the report's convention)."""
        extra = self.centrifugal + (self.geometric if stiffening else 0.0 * self.geometric)
        return jnp.diag(self.omega2) + spin_rate**2 * extra

    def gyroscopic(self, spin_rate):
        """Modal Coriolis matrix (N, N) [1/s] at ``spin_rate`` [rad/s]."""
        return spin_rate * self.coriolis


def modal_spin_matrices(s: "asm.Structure", modes, axis=(0.0, 0.0, 1.0), point=(0.0, 0.0, 0.0),
                        rotational_centrifugal: bool = True) -> ModalSpinMatrices:
    """Per-rate modal spin matrices of structure ``s`` on ``modes`` for spin about ``axis`` through ``point``.

    Args:
        s: supported structure. modes: :class:`.modal.ModalResult` (its ``omega2`` is used).
        axis: (3,) spin axis, structure axes (normalised here). point: (3,) a point of the axis [m].
        rotational_centrifugal: see :func:`.gyroscopic.spin_matrices`.
    """
    n = jnp.asarray(axis, dtype=float)
    n = n / jnp.linalg.norm(n)
    P = _full_shapes(modes)
    B1 = gy.centrifugal_prestress(s, n, point)[0]
    G1, Kc1 = gy.structure_spin_matrices(s, n, rotational_centrifugal)
    proj = lambda A: P.T @ A @ P  # noqa: E731
    return ModalSpinMatrices(omega2=modes.omega2, geometric=proj(B1), centrifugal=proj(Kc1), coriolis=proj(G1))
