"""Uniform-beam modal data for the flexible-array model: analytic cantilever modes at lumped mass points.

Used by the verification problems of report 6.1.1 (NASA CR-112145, lines 4944-4975: a free-free uniform beam
built from two cantilevers on a rigid centre). NumPy only (modal data are inputs of
:class:`stariss_jax.bodies.flexible.FlexArrayParams`, computed once).

Why analytic shapes rather than the project's FE: the existing case ``table-6-1-fe`` already uses FE cantilever
modes; analytic Euler-Bernoulli shapes and frequencies ``(beta_i l)^2 sqrt(EI / (m l^4))`` keep this data
independent of :mod:`stariss_jax.structures`, and are what the report input ("modal descriptions of 25 discrete
mass points", line 4967).

Lumping (trapezoidal): ``n`` equal segments of length ``h = l / n``, mass points at ``x_k = k h`` (k = 1..n), mass
``m h`` except the tip point ``m h / 2``. The root half-segment ``m h / 2`` sits at the clamp, moves with the
centre and is returned separately as ``root_mass`` (add it to the centre body). The section ``x = l / 2`` of the
quarter span then falls between two points for any ``n`` (between points 12 and 13 for ``n = 25``) and the points
outboard of it carry exactly the continuous outboard mass ``m l / 2`` (``n`` odd).

The sampled shapes are not exactly mass-orthogonal under the lumped mass; they are re-orthonormalised by
Gram-Schmidt in mode order (mode ``i`` changes only by components of modes ``< i``) to generalised mass
``m l`` (the continuous normalisation ``int phi^2 dx = l``), keeping the analytic frequencies.
"""

from __future__ import annotations

import numpy as np

from stariss_jax.bodies.flexible import uniform_cantilever_modes

#: Roots of ``cos x cosh x = 1`` (free-free uniform beam), elastic modes 1..10; odd index = symmetric about centre.
FREE_FREE_BETA = np.array([4.730040745, 7.853204624, 10.99560784, 14.13716549, 17.27875966, 20.42035225,
                           23.56194490, 26.70353756, 29.84513021, 32.98672286])


def cantilever_shape(xi, beta):
    """Clamped-free uniform beam shape at ``xi = x / l`` in [0, 1] for root ``beta = beta_i l``.

    ``phi = cosh bx - cos bx - s (sinh bx - sin bx)``, ``s = (cosh b + cos b) / (sinh b + sin b)``; normalised so
    that ``int_0^1 phi^2 dxi = 1`` (tip value 2 (-1)^(i+1)).
    """
    xi = np.asarray(xi, float)
    s = (np.cosh(beta) + np.cos(beta)) / (np.sinh(beta) + np.sin(beta))
    bx = beta * xi
    return np.cosh(bx) - np.cos(bx) - s * (np.sinh(bx) - np.sin(bx))


def free_free_shape(xi, beta):
    """Free-free uniform beam shape at ``xi = x / L`` in [0, 1] (``L`` the whole length) for ``beta = beta L``.

    ``w = cosh bx + cos bx - s (sinh bx + sin bx)``, ``s = (cosh b - cos b) / (sinh b - sin b)`` (unnormalised).
    """
    xi = np.asarray(xi, float)
    s = (np.cosh(beta) - np.cos(beta)) / (np.sinh(beta) - np.sin(beta))
    bx = beta * xi
    return np.cosh(bx) + np.cos(bx) - s * (np.sinh(bx) + np.sin(bx))


def uniform_cantilever_points(n_modes, *, n_points=25, length=1.0, mass_per_length=1.0, EI=1.0, axis=2,
                              deflection=1):
    """Lumped mass points and analytic cantilever modes of a uniform beam, in the driver frame of an array.

    Args:
        n_modes: number of cantilever (bending) modes N.
        n_points: mass points n (trapezoidal lumping, see module docstring).
        length [m], mass_per_length [kg/m], EI [N m^2].
        axis: driver-frame axis (0, 1, 2) along which the beam runs from the root.
        deflection: driver-frame axis of the transverse deflection (!= axis).

    Returns:
        dict: ``point_position`` (n, 3) [m], ``point_mass`` (n,) [kg], ``shapes`` (n, 3, N) [m per unit modal
        coordinate, generalised mass ``m l`` each], ``frequency`` (N,) [rad/s], ``root_mass`` [kg] (the clamped
        half-segment, to be added to the centre), ``xi`` (n,) = x / l.
    """
    if axis == deflection:
        raise ValueError("deflection axis must differ from the beam axis")
    h = length / n_points
    xi = np.arange(1, n_points + 1) / n_points
    m = np.full(n_points, mass_per_length * h)
    m[-1] *= 0.5
    beta = uniform_cantilever_modes(n_modes)
    P = np.stack([cantilever_shape(xi, b) for b in beta], axis=1)
    mu = mass_per_length * length
    Q = np.zeros_like(P)
    for i in range(n_modes):  # Gram-Schmidt under the lumped mass, in mode order
        v = P[:, i].copy()
        for j in range(i):
            v -= (Q[:, j] @ (m * v)) / mu * Q[:, j]
        Q[:, i] = v * np.sqrt(mu / (v @ (m * v)))
    pos = np.zeros((n_points, 3))
    pos[:, axis] = xi * length
    shapes = np.zeros((n_points, 3, n_modes))
    shapes[:, deflection, :] = Q
    freq = beta**2 * np.sqrt(EI / (mass_per_length * length**4))
    return dict(point_position=pos, point_mass=m, shapes=shapes, frequency=freq,
                root_mass=0.5 * mass_per_length * h, xi=xi)


def uniform_beam_arrays(n_modes, *, damping=0.0, synthetic_frequency=None, synthetic_damping=0.8, **kw):
    """Both arrays as the same uniform cantilever (:func:`uniform_cantilever_points`), as ``FlexArrayParams``.

    ``synthetic_frequency`` [rad/s] defaults to 50 times the highest cantilever frequency. Returns
    ``(arrays, data)`` with ``data`` the dict of :func:`uniform_cantilever_points`.
    """
    import jax.numpy as jnp

    from stariss_jax.bodies.flexible import N_SYNTHETIC, FlexArrayParams

    d = uniform_cantilever_points(n_modes, **kw)
    two = lambda a: jnp.asarray(np.stack([a, a]), dtype=jnp.float64)  # noqa: E731
    w_syn = 50.0 * d["frequency"].max() if synthetic_frequency is None else synthetic_frequency
    arrays = FlexArrayParams(
        point_position=two(d["point_position"]), point_mass=two(d["point_mass"]), shapes=two(d["shapes"]),
        frequency=two(d["frequency"]), damping=two(np.full(n_modes, float(damping))),
        stiffness_scale=jnp.asarray(1.0), synthetic_frequency=jnp.full((2, N_SYNTHETIC), float(w_syn)),
        synthetic_damping=jnp.full((2, N_SYNTHETIC), float(synthetic_damping)),
        synthetic_allocation=jnp.asarray(0.0),
    )
    return arrays, d
