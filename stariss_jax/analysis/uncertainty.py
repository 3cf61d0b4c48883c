"""Uncertain modal data of the flexible arrays: a bounded perturbation model, the peaks it produces, and their
first-order (linearised) statistics from forward-mode derivatives.

Perturbation model (the same perturbation on both arrays: they are one design built twice). A sample is a vector
``u`` (d,) with every component in ``[-1, 1]`` (drawn uniform), ``d = 2 N + N (N - 1) / 2`` for ``N`` modes:

* frequencies: ``sigma_i -> sigma_i exp(ln(1 + freq_rel) u_i)`` (a factor within ``[1/(1+f), 1+f]``; default
  ``f = 0.1``, the scatter of Table 5-5's rebuilt frequencies against the report's is below 1 %, so 10 % is a
  design-stage band, not a measured one);
* damping ratios: ``zeta_i -> zeta_i exp(ln(damping_factor) u_{N+i})`` (default factor 2: the report gives no
  damping; the stand-in's 0.5 % [A12] is a guess, taken here as uncertain by a factor of two either way);
* mode shapes: ``Phi -> Phi R``, ``R = (I - S)^-1 (I + S)`` (the Cayley transform, exactly orthogonal) of the
  skew-symmetric ``S`` whose upper-triangle entries are ``shape_angle u_{2N+k} / 2`` (default ``shape_angle`` 0.05
  rad): each pair of modes is mixed by a rotation of at most about ``shape_angle`` rad (Cayley: ``2 atan(s/2)``
  per pair), which keeps the generalised masses and the modal basis' span and changes how the modes share the
  participations (the part of a mode shape a test would measure least well). Scaling one shape alone changes
  nothing physical (the modal coordinate absorbs it), so only the mixing is a shape uncertainty.

The outputs per sample are the sampled (exact) peaks of :mod:`stariss_jax.analysis.design` over time, both arrays
and the load cases: peak root moment ``|M_root|`` [N m] and peak pointing error [deg] over ``t >= pointing_from``.
They are the maxima of *candidates*: the peak of each load case and array (moment) and of each load case
(pointing). Two candidates tie at the nominal data whenever the station is symmetric (both arrays carry the same
moment), and there the maximum has a kink (measured: one-sided slopes 1.83 and 0.03 N m along a draw, where
``jnp.max``'s derivative returns their mean), so the first-order model linearises every candidate and takes the
maximum of the linearisations. The Monte-Carlo samples run a primal-only program (:meth:`ModalUncertainty.samples`);
the gradient at the nominal data runs forward mode along the unit vectors (:meth:`ModalUncertainty.gradient`).

First-order estimate: with ``G = d c / d u`` at ``u = 0`` and ``u`` uniform on ``[-1, 1]^d`` (mean 0, variance
1/3 per component, independent), the active candidate gives ``mean ~ c(0)``, ``std ~ sqrt(sum g_i^2 / 3)`` in
closed form; the first-order distribution is that of ``max(c(0) + G u)`` over each group (its mean, std and
percentiles are taken on the same draws ``u`` as the Monte Carlo).
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.analysis.design import DEG, LOAD_CASES, Aggregation, LoadCaseSettings, load_cases
from stariss_jax.sim.model import Config, Params
from stariss_jax.sim.simulate import simulate

OUTPUTS = ("peak_root_moment_Nm", "peak_pointing_deg")


@dataclasses.dataclass(frozen=True)
class UncertaintyBounds:
    """Bounds of the modal-data perturbation (module docstring).

    Attributes:
        freq_rel: frequency factor within ``[1/(1+freq_rel), 1+freq_rel]`` [-].
        damping_factor: damping-ratio factor within ``[1/damping_factor, damping_factor]`` [-] (> 1).
        shape_angle: largest mixing generator entry of a pair of mode shapes [rad].
    """

    freq_rel: float = 0.10
    damping_factor: float = 2.0
    shape_angle: float = 0.05

    def __post_init__(self):
        if not self.freq_rel >= 0:
            raise ValueError(f"field 'freq_rel': must be >= 0, got {self.freq_rel}")
        if not self.damping_factor >= 1:
            raise ValueError(f"field 'damping_factor': must be >= 1, got {self.damping_factor}")
        if not self.shape_angle >= 0:
            raise ValueError(f"field 'shape_angle': must be >= 0, got {self.shape_angle}")

    def scaled(self, factor: float) -> "UncertaintyBounds":
        """The bounds shrunk by ``factor`` in their log/angle measures (``factor`` < 1: smaller uncertainty)."""
        return UncertaintyBounds(freq_rel=float(np.expm1(factor * np.log1p(self.freq_rel))),
                                 damping_factor=float(np.exp(factor * np.log(self.damping_factor))),
                                 shape_angle=factor * self.shape_angle)


def n_uncertain(n_modes: int) -> int:
    """Number of uncertain components ``d`` for ``n_modes`` modes."""
    return 2 * n_modes + n_modes * (n_modes - 1) // 2


def cayley(S):
    """``(I - S)^-1 (I + S)`` of a skew-symmetric ``S`` (N, N): an orthogonal matrix (differentiable)."""
    eye = jnp.eye(S.shape[0], dtype=S.dtype)
    return jnp.linalg.solve(eye - S, eye + S)


def bound_scales(bounds: UncertaintyBounds) -> np.ndarray:
    """``(ln(1 + freq_rel), ln(damping_factor), shape_angle / 2)``: the factors that map ``u`` to the perturbation
    (traced, so that other bounds reuse a compiled program)."""
    return np.array([np.log1p(bounds.freq_rel), np.log(bounds.damping_factor), 0.5 * bounds.shape_angle])


def perturb_arrays(arrays, u, scales):
    """``arrays`` (:class:`~stariss_jax.bodies.flexible.FlexArrayParams`) with the perturbation ``u`` (d,);
    ``scales`` (3,) from :func:`bound_scales`."""
    N = arrays.frequency.shape[-1]
    if u.shape != (n_uncertain(N),):
        raise ValueError(f"uncertainty vector: expected shape ({n_uncertain(N)},) for {N} modes, got {u.shape}")
    freq = arrays.frequency * jnp.exp(scales[0] * u[:N])[None, :]
    damp = jnp.broadcast_to(arrays.damping, arrays.frequency.shape) * jnp.exp(scales[1] * u[N:2 * N])[None, :]
    iu = np.triu_indices(N, 1)
    S = jnp.zeros((N, N), dtype=u.dtype).at[iu].set(scales[2] * u[2 * N:])
    R = cayley(S - S.T)
    shapes = jnp.einsum("jkan,nm->jkam", arrays.shapes, R)
    return eqx.tree_at(lambda a: (a.frequency, a.damping, a.shapes), arrays, (freq, damp, shapes))


def split_load_cases(pb: Params) -> tuple[Params, tuple]:
    """``(params, axes)``: the load-case batch ``pb`` (every leaf (L, ...)) with each leaf that is the same in every
    load case replaced by its single copy (``axes[i] = None``, leaf ``i`` of ``jax.tree_util.tree_leaves``) and the
    others kept batched (``axes[i] = 0``).

    The load cases differ only in their initial conditions, so everything else (the arrays' modal data above all)
    is then shared: under the ``vmap`` over load cases the per-simulation preparation (modal integrals) is computed
    once per draw instead of once per load case, and the time step's contractions against those integrals are one
    matrix product for the three load cases instead of three (the Monte Carlo's cost per configuration-step was
    about three times the plain batch's, docs/studies.md)."""
    leaves, treedef = jax.tree_util.tree_flatten(pb)
    out, axes = [], []
    for a in leaves:
        v = np.asarray(a)
        if all(np.array_equal(v[i], v[0]) for i in range(1, v.shape[0])):
            out.append(jnp.asarray(v[0]))
            axes.append(None)
        else:
            out.append(a)
            axes.append(0)
    return jax.tree_util.tree_unflatten(treedef, out), tuple(axes)


class ModalUncertainty(eqx.Module):
    """Peaks of the load cases as a function of the modal perturbation ``u``, with directional derivatives.

    ``batched(U, T)`` for ``U``, ``T`` (K, d) returns ``{"peaks": (K, 2), "dpeaks": (K, 2), "ok": (K,)}``:
    peak root moment [N m] and peak pointing error [deg] (over ``t >= pointing_from``, sampled peaks over time,
    both arrays and all load cases) at ``U[k]``, and their derivative along ``T[k]`` (forward mode).

    ``axes`` (static): ``None`` for the layout of every leaf batched over the load cases (``params`` (L, ...), the
    perturbation applied per load case: the layout before session 7, kept for comparison), else the per-leaf axes
    of :func:`split_load_cases` (the default of :func:`make_modal_uncertainty`: the perturbed arrays and every
    other shared leaf computed once per draw). Both give the same values to round-off.
    """

    params: Params  # load-case batched (L, ...), or split (axes)
    scales: jax.Array  # (3,) bound_scales(bounds)
    config: Config = eqx.field(static=True)
    names: tuple = eqx.field(static=True)
    pointing_from: float = eqx.field(static=True)
    axes: tuple | None = eqx.field(static=True, default=None)

    def with_bounds(self, bounds: UncertaintyBounds) -> "ModalUncertainty":
        """The same model (same compiled programs) under other bounds."""
        return eqx.tree_at(lambda m: m.scales, self, jnp.asarray(bound_scales(bounds)))

    @property
    def n_modes(self) -> int:
        return int(self.params.arrays.frequency.shape[-1])

    @property
    def d(self) -> int:
        return n_uncertain(self.n_modes)

    def _one(self, u, p):
        p = eqx.tree_at(lambda q: q.arrays, p, perturb_arrays(p.arrays, u, self.scales))
        return self._peaks(p)

    def _peaks(self, p):
        sol = simulate(p, self.config)
        m = jnp.sqrt(jnp.sum(sol.channels["root_moment"] ** 2, axis=-1) + 1e-300)  # (n_save, 2) [N m]
        pe = jnp.sqrt(jnp.sum(sol.channels["attitude_error"] ** 2, axis=-1) + 1e-300) / DEG  # [deg]
        after = sol.ts >= self.pointing_from - 1e-9
        return jnp.max(m, axis=0), jnp.max(jnp.where(after, pe, -1.0)), sol.ok

    def candidates(self, u):
        """``(c (3 L,), ok)``: the peak root moment of each load case and array (``2 L``, [N m]) then the peak
        pointing error of each load case (``L``, [deg]), at perturbation ``u`` (d,). The outputs are the maxima
        of the two groups (:func:`peaks_of`); they are kept apart because two candidates can tie at the nominal
        data (the two arrays of a symmetric station peak together), where the maximum has a kink and only the
        candidates have derivatives."""
        if self.axes is None:
            cm, cp, ok = jax.vmap(lambda p: self._one(u, p))(self.params)
        else:
            # the shared leaves (arrays included) stay unbatched under the vmap over load cases: the perturbed
            # arrays are built once per draw and every load case runs with them
            arrays = perturb_arrays(self.params.arrays, u, self.scales)
            leaves, treedef = jax.tree_util.tree_flatten(self.params)
            var = [i for i, a in enumerate(self.axes) if a == 0]

            def case(var_leaves):
                ls = list(leaves)
                for i, v in zip(var, var_leaves):
                    ls[i] = v
                p = jax.tree_util.tree_unflatten(treedef, ls)
                return self._peaks(eqx.tree_at(lambda q: q.arrays, p, arrays))

            cm, cp, ok = jax.vmap(case)([leaves[i] for i in var])
        return jnp.concatenate([cm.ravel(), cp]), jnp.all(ok)

    @property
    def n_candidates(self) -> int:
        return 3 * len(self.names)

    @eqx.filter_jit
    def samples(self, U):
        """``{"peaks": (K, 2), "ok": (K,)}`` at the perturbations ``U`` (K, d) (primal only)."""
        c, ok = jax.vmap(self.candidates)(U)
        return {"peaks": peaks_of(c, len(self.names)), "ok": ok}

    @eqx.filter_jit
    def batched(self, U, T):
        """``{"candidates": (K, 3 L), "dcandidates": (K, 3 L), "ok": (K,)}``: the candidates at ``U[k]`` and
        their derivatives along ``T[k]`` (forward mode)."""
        def one(u, t):
            (c, ok), (dc, _) = jax.jvp(self.candidates, (u,), (t,))
            return c, dc, ok

        c, dc, ok = jax.vmap(one)(U, T)
        return {"candidates": c, "dcandidates": dc, "ok": ok}

    def chunk_fn(self):
        """Chunk function for :func:`stariss_jax.analysis.batch.run_batch` (``batched=``): input ``u`` (K, d);
        outputs ``peaks`` (K, 2) and ``ok`` (K,)."""
        return lambda chunk: self.samples(chunk["u"])

    def gradient(self, k: int) -> tuple[np.ndarray, np.ndarray, bool]:
        """``(candidates (3 L,), grad (3 L, d), ok)`` at the nominal data ``u = 0``: forward mode along the ``d``
        unit vectors, ``k`` directions per compiled call."""
        d = self.d
        E = np.eye(d)
        rows, v0, ok = [], None, True
        for lo in range(0, d, k):
            part = E[lo:lo + k]
            h = part.shape[0]
            if h < k:
                part = np.concatenate([part, np.zeros((k - h, d))])
            r = jax.device_get(self.batched(jnp.zeros((k, d)), jnp.asarray(part)))
            rows.append(np.asarray(r["dcandidates"])[:h])
            v0 = np.asarray(r["candidates"][0])
            ok = ok and bool(np.all(r["ok"]))
        return v0, np.concatenate(rows).T, ok


def make_modal_uncertainty(params: Params, config: Config, *, bounds=UncertaintyBounds(),
                           settings=LoadCaseSettings(), names=LOAD_CASES, agg=Aggregation(),
                           shared: bool = True) -> ModalUncertainty:
    """The :class:`ModalUncertainty` of the case ``params``/``config`` under the load cases ``names``.

    ``shared``: the leaves common to every load case (the arrays' modal data among them) are kept unbatched
    (:func:`split_load_cases`); ``False`` gives the former layout (every leaf batched over the load cases), the
    same values to round-off at 1.7 times the wall time per chunk (measured at full size on a loaded machine,
    docs/studies.md)."""
    if not hasattr(params.arrays, "shapes"):
        raise ValueError("modal uncertainty needs flexible arrays (config.array_model hybrid or synthetic)")
    pb, cfg, names = load_cases(params, config, settings, names)
    axes = None
    # the load cases vary the initial conditions only; should they ever vary the arrays, keep the old layout
    if shared and all(a is None for a in split_load_cases(pb.arrays)[1]):
        pb, axes = split_load_cases(pb)
    return ModalUncertainty(params=pb, scales=jnp.asarray(bound_scales(bounds)), config=cfg, names=names,
                            pointing_from=agg.pointing_from, axes=axes)


def sample_uniform(n: int, d: int, seed: int) -> np.ndarray:
    """``(n, d)`` samples uniform on ``[-1, 1]^d`` (NumPy's PCG64, reproducible from ``seed``)."""
    return np.random.default_rng(seed).uniform(-1.0, 1.0, size=(n, d))


def peaks_of(c, n_cases: int):
    """The outputs ``(..., 2)`` (peak root moment, peak pointing) of candidates ``c`` (..., 3 L)."""
    return jnp.stack([jnp.max(c[..., :2 * n_cases], axis=-1), jnp.max(c[..., 2 * n_cases:], axis=-1)], axis=-1)


def first_order(c0, grad, U, n_cases: int) -> dict:
    """First-order model of the outputs: every candidate linearised, ``c0 + grad . u``, then the maxima.

    Args:
        c0: (3 L,) candidates at ``u = 0``; grad: (3 L, d) their derivatives; U: (n, d) draws; n_cases: L.

    Returns:
        ``{"linear": (n, 2) outputs of the linearised candidates on the draws, "active": (2,) index of the
        largest candidate of each group at u = 0, "mean": (2,) and "std": (2,) of the active candidate's linear
        model in closed form (u uniform on [-1, 1]^d: mean c0, variance sum g^2 / 3), "ties": (2,) number of
        candidates within 1e-9 relative of the active one}``.
    """
    c0, grad, U = np.asarray(c0), np.asarray(grad), np.asarray(U)
    lin = np.asarray(peaks_of(jnp.asarray(c0[None, :] + U @ grad.T), n_cases))
    groups = [np.arange(2 * n_cases), np.arange(2 * n_cases, 3 * n_cases)]
    active = np.array([g[np.argmax(c0[g])] for g in groups])
    ties = np.array([int(np.sum(np.abs(c0[g] - c0[a]) <= 1e-9 * abs(c0[a]))) for g, a in zip(groups, active)])
    return {"linear": lin, "active": active, "mean": c0[active],
            "std": np.sqrt(np.sum(grad[active] ** 2, axis=1) / 3.0), "ties": ties}
