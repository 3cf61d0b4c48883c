"""Study ``modal-monte-carlo``: the distribution of the peak root moment and of the peak pointing error when the
arrays' modal data (frequencies, damping ratios, mode shapes) are uncertain within stated bounds, by Monte Carlo
through the batch runner, compared with the first-order estimate from the gradients.

Uncertainty model and bounds: :mod:`stariss_jax.analysis.uncertainty` (uniform in ``[-1, 1]`` per component:
frequencies within a factor ``1 +- freq_rel`` (10 %), damping ratios within a factor ``damping_factor`` (2) either
way, every pair of mode shapes mixed by a rotation of up to ``shape_angle`` (0.05 rad); both arrays alike).

Samples: ``n_samples`` (10^4 at full size) draws from NumPy's PCG64 (``seed``), run in chunks of ``chunk``
through the batch runner (``samples.zarr``, resumable: an interrupted study resumes where it stopped); every
sample runs the three load cases of :mod:`stariss_jax.analysis.design` (OCS slew, CMG manoeuvre, RCS firing) and
returns the sampled peaks over time, both arrays and the load cases.

First-order estimate: the gradient at the nominal data (forward mode along every component), ``mean ~
peak(0)``, ``std ~ |g| / sqrt(3)``; its percentiles are those of ``peak(0) + g . u`` on the same draws.

Statistics reported with their sampling uncertainty: the mean with its 99 % normal interval (``2.576 s /
sqrt(n)``) and the 99th percentile with its distribution-free 99 % interval (order statistics: the ranks
``r_lo, r_hi`` with ``P(r_lo <= rank of the true p99 <= r_hi) >= 0.99`` under the binomial(n, 0.99) law).
"""

from __future__ import annotations

import dataclasses

import numpy as np

from stariss_jax.analysis.studies.common import (DesignSettings, Outputs, batch_in, json_safe, settings_md,
                                                 table_md)

NAME = "modal-monte-carlo"
DESCRIPTION = ("distribution and 99th percentile of peak root moment and pointing error under uncertain modal "
               "data (Monte Carlo through the batch runner) vs the first-order estimate from the gradients")
LABELS = ("peak root moment [N m]", "peak pointing error [deg]")


@dataclasses.dataclass(frozen=True)
class Settings(DesignSettings):
    """Settings of ``modal-monte-carlo`` (``--set KEY=VALUE``).

    Attributes:
        n_samples: Monte-Carlo draws; chunk: draws per compiled call (the memory bound); seed: PCG64 seed.
        freq_rel, damping_factor, shape_angle: the bounds (:class:`~stariss_jax.analysis.uncertainty.
            UncertaintyBounds`).
        grad_chunk: gradient directions per compiled call.
        small_factors: the bounds shrunk by these factors (log/angle measures) for the check of the first-order
            estimate against the sampled simulation at small uncertainty (the first ``chunk`` draws, one chunk
            per factor, the same compiled program).
    """

    n_samples: int = 10_000
    chunk: int = 32
    seed: int = 2026
    freq_rel: float = 0.10
    damping_factor: float = 2.0
    shape_angle: float = 0.05
    grad_chunk: int = 16
    small_factors: tuple = (0.1, 0.05)

    QUICK = dict(**DesignSettings.QUICK_COMMON, n_samples=64, chunk=16, grad_chunk=16)

    def bounds(self):
        from stariss_jax.analysis.uncertainty import UncertaintyBounds

        return UncertaintyBounds(freq_rel=self.freq_rel, damping_factor=self.damping_factor,
                                 shape_angle=self.shape_angle)

    def model(self, params, config):
        """The :class:`~stariss_jax.analysis.uncertainty.ModalUncertainty` of these settings."""
        from stariss_jax.analysis.design import Aggregation, LoadCaseSettings
        from stariss_jax.analysis.uncertainty import make_modal_uncertainty

        lc = LoadCaseSettings(slew_deg=self.slew_deg, manoeuvre_deg=self.manoeuvre_deg, rcs_burn_s=self.rcs_burn_s)
        return make_modal_uncertainty(params, config, bounds=self.bounds(), settings=lc,
                                      agg=Aggregation(pointing_from=self.pointing_from))


def quantile_interval(x: np.ndarray, q: float = 0.99, conf: float = 0.99) -> tuple[float, float, float]:
    """``(estimate, lower, upper)`` of the ``q``-quantile of the samples ``x`` (n,): the empirical quantile
    (``numpy.quantile``, linear) and a distribution-free ``conf`` interval from order statistics (the binomial
    ``(n, q)`` law of the number of samples below the true quantile). Ranks beyond the sample give +-inf."""
    from scipy.stats import binom

    x = np.sort(np.asarray(x))
    n = x.size
    a = (1.0 - conf) / 2.0
    lo_rank = int(binom.ppf(a, n, q))  # P(B <= lo_rank) >= a: x[lo_rank - 1] is below the quantile w.p. <= a
    hi_rank = int(binom.ppf(1.0 - a, n, q)) + 1
    lower = float(x[lo_rank - 1]) if lo_rank >= 1 else float("-inf")
    upper = float(x[hi_rank - 1]) if hi_rank <= n else float("inf")
    return float(np.quantile(x, q)), lower, upper


def statistics(x: np.ndarray) -> dict:
    """Mean (99 % normal interval), std, 99th percentile (distribution-free 99 % interval) of ``x`` (n,)."""
    n = x.size
    m, s = float(np.mean(x)), float(np.std(x, ddof=1)) if n > 1 else 0.0
    p, lo, hi = quantile_interval(x)
    return {"mean": m, "mean_ci99": [m - 2.576 * s / np.sqrt(n), m + 2.576 * s / np.sqrt(n)], "std": s,
            "p99": p, "p99_ci99": [lo, hi], "min": float(np.min(x)), "max": float(np.max(x))}


def run(settings: Settings, out, progress: bool = True) -> dict:
    """Run the study; writes ``report.md``, ``result.json``, ``samples.csv``, ``gradient.csv``,
    ``modal_monte_carlo.png`` and ``samples.zarr`` to ``out``; returns the result dict."""
    import jax
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from stariss_jax.analysis.batch import open_results
    from stariss_jax.analysis.uncertainty import first_order, peaks_of, sample_uniform

    if settings.n_samples < 2:
        raise ValueError(f"field 'n_samples': must be >= 2, got {settings.n_samples}")
    o = Outputs(out)
    case, params, config = settings.setup()
    model = settings.model(params, config)
    # the step must stay within RK4's limit at the highest perturbed frequency
    from stariss_jax.sim.stability import check_step

    check_step(_scaled_freq(params, 1 + settings.freq_rel), config)

    import time

    t_grad = time.perf_counter()
    c0, grad, ok0 = model.gradient(settings.grad_chunk)
    t_grad = time.perf_counter() - t_grad
    U = sample_uniform(settings.n_samples, model.d, settings.seed)
    t_mc = time.perf_counter()
    rep = batch_in(o, "samples.zarr", {"u": U}, chunk_size=settings.chunk, progress=progress,
                   desc="modal Monte Carlo", batched=model.chunk_fn(),
                   attrs={"study": NAME, "settings": json_safe(settings.as_dict())})
    t_mc = time.perf_counter() - t_mc
    ds = open_results(o.dir / "samples.zarr", unstack=False)
    Y = np.asarray(ds["peaks"].values)  # (n, 2)
    ok = np.asarray(ds["ok"].values)
    L = len(model.names)
    fo = first_order(c0, grad, U, L)
    v0 = np.asarray(peaks_of(c0, L))
    stats = [statistics(Y[:, j]) for j in range(2)]
    lin = [statistics(fo["linear"][:, j]) for j in range(2)]

    # first order against the sampled simulation at small uncertainty: the same draws u, bounds times eps; every
    # block of the perturbation is linear in (bound scale x u), so the gradient at eps is eps x grad
    small_rows = {"eps": [], "sample": [], "output": [], "value": [], "first_order": [], "remainder": []}
    remainder = {}
    k = settings.chunk
    Us = U[:k]
    for eps in settings.small_factors:
        ys = np.asarray(jax.device_get(model.with_bounds(settings.bounds().scaled(eps)).samples(Us))["peaks"])
        lin_s = np.asarray(peaks_of(c0[None, :] + eps * Us @ grad.T, L))
        remainder[eps] = np.max(np.abs(ys - lin_s), axis=0)
        for i in range(Us.shape[0]):
            for j in range(2):
                for key, v in zip(small_rows, (eps, i, j, ys[i, j], lin_s[i, j], ys[i, j] - lin_s[i, j])):
                    small_rows[key].append(v)
    ga = grad[fo["active"]]  # (2, d) the active candidates
    spread = {eps: eps * np.sum(np.abs(ga), axis=1) for eps in settings.small_factors}  # max |eps g.u|

    N = model.n_modes
    blocks = {"frequency": slice(0, N), "damping": slice(N, 2 * N), "shape mixing": slice(2 * N, model.d)}
    share = {name: (np.sum(ga[:, sl] ** 2, axis=1) / np.maximum(np.sum(ga**2, axis=1), 1e-300)).tolist()
             for name, sl in blocks.items()}
    e_big, e_small = max(settings.small_factors), min(settings.small_factors)
    ratio = remainder[e_big] / np.maximum(remainder[e_small], 1e-300)
    quad = (e_big / e_small) ** 2
    checks = [("every simulation finished (solver ok, finite)", bool(ok.all() and ok0)),
              ("nominal peaks inside the sampled range", bool(np.all((Y.min(0) <= v0) & (v0 <= Y.max(0))))),
              (f"small uncertainty: the first-order remainder shrinks like eps^2 (ratio >= {0.5 * quad:g} for eps "
               f"{e_big:g} -> {e_small:g}; eps^2 gives {quad:g})", bool(np.all(ratio >= 0.5 * quad))),
              (f"small uncertainty (eps = {e_small:g}): remainder <= 5 % of the first-order spread",
               bool(np.all(remainder[e_small] <= 0.05 * spread[e_small])))]
    passed = all(c for _, c in checks)
    rate = len(rep.computed) * rep.chunk_size / t_mc if rep.computed else float("nan")
    result = {
        "study": NAME, "case": case.name, "quick": settings.quick, "n_samples": settings.n_samples,
        "n_uncertain": model.d, "n_modes": N, "load_cases": list(model.names),
        "bounds": dataclasses.asdict(settings.bounds()), "outputs": list(LABELS), "nominal": v0.tolist(),
        "sample": {LABELS[j]: stats[j] for j in range(2)},
        "first_order": {LABELS[j]: {"mean_active": float(fo["mean"][j]), "std_active": float(fo["std"][j]),
                                    "tied_candidates": int(fo["ties"][j]), "mean_on_draws": lin[j]["mean"],
                                    "std_on_draws": lin[j]["std"], "p99_on_draws": lin[j]["p99"]}
                        for j in range(2)},
        "variance_share_first_order": share,
        "small_uncertainty": {str(eps): {"max_remainder": remainder[eps].tolist(), "first_order_spread":
                                         spread[eps].tolist()} for eps in settings.small_factors},
        "gradient_wall_s": t_grad, "samples_wall_s": t_mc,
        "samples_per_s": rate, "chunks_computed": len(rep.computed), "chunks_resumed": len(rep.skipped),
        "checks": {n: bool(c) for n, c in checks}, "checks_passed": passed,
        "settings": json_safe(settings.as_dict()),
    }
    result["headline"] = (
        f"{settings.n_samples} samples: peak root moment p99 {stats[0]['p99']:.5g} N m (first order "
        f"{lin[0]['p99']:.5g}), mean {stats[0]['mean']:.5g} +- {stats[0]['std']:.3g} (first order "
        f"{lin[0]['mean']:.5g} +- {lin[0]['std']:.3g}); pointing p99 {stats[1]['p99']:.4g} deg (first order "
        f"{lin[1]['p99']:.4g}); checks {'passed' if passed else 'FAILED'}")

    o.csv("samples.csv", {"sample": np.arange(settings.n_samples), "peak_root_moment_Nm": Y[:, 0],
                          "peak_pointing_deg": Y[:, 1], "first_order_root_moment_Nm": fo["linear"][:, 0],
                          "first_order_pointing_deg": fo["linear"][:, 1], "ok": ok})
    o.csv("small_uncertainty.csv", small_rows)
    kind = ["frequency"] * N + ["damping"] * N + ["shape mixing"] * (model.d - 2 * N)
    o.csv("gradient.csv", {"component": np.arange(model.d), "kind": np.array(kind),
                           **{f"d_candidate{i}_du": grad[i] for i in range(grad.shape[0])}})
    o.json("candidates.json", {"names": [f"root moment [N m], {n}, array {a + 1}" for n in model.names
                                         for a in range(2)] + [f"pointing [deg], {n}" for n in model.names],
                               "nominal": c0.tolist()})
    o.json("result.json", result)

    fig, axs = plt.subplots(1, 2, figsize=(11, 4))
    for j, ax in enumerate(axs):
        bins = max(10, min(60, settings.n_samples // 20))
        ax.hist(Y[:, j], bins=bins, density=True, alpha=0.6, label="Monte Carlo")
        ax.hist(fo["linear"][:, j], bins=bins, density=True, histtype="step", color="k",
                label="first order (same draws)")
        ax.axvline(stats[j]["p99"], color="r", label="p99 (sample)")
        ax.axvspan(*np.clip(stats[j]["p99_ci99"], Y[:, j].min(), Y[:, j].max()), color="r", alpha=0.15,
                   label="p99 99 % interval (clipped to the sample)")
        ax.axvline(lin[j]["p99"], color="k", ls="--", label="p99 (first order)")
        ax.axvline(v0[j], color="g", ls=":", label="nominal")
        ax.set_xlabel(LABELS[j])
        ax.legend(fontsize=7)
    fig.suptitle(f"{NAME}: {settings.n_samples} samples of uncertain modal data")
    o.figure("modal_monte_carlo.png", fig)

    rows = []
    for j in range(2):
        s, f = stats[j], result["first_order"][LABELS[j]]
        rows.append([LABELS[j], v0[j], s["mean"], f"[{s['mean_ci99'][0]:.6g}, {s['mean_ci99'][1]:.6g}]",
                     f["mean_on_draws"], s["std"], f["std_on_draws"], f["std_active"], s["p99"],
                     f"[{s['p99_ci99'][0]:.6g}, {s['p99_ci99'][1]:.6g}]", f["p99_on_draws"]])
    o.report(f"Study {NAME}: {case.name}" + (" (quick)" if settings.quick else ""), [
        ("What", __doc__.strip()),
        ("Uncertainty bounds", table_md(["quantity", "bound"], [
            ["frequencies", f"factor within [1/{1 + settings.freq_rel:g}, {1 + settings.freq_rel:g}]"],
            ["damping ratios", f"factor within [1/{settings.damping_factor:g}, {settings.damping_factor:g}]"],
            ["mode shapes", f"pairwise mixing rotation up to ~{settings.shape_angle:g} rad (Cayley)"]])
         + f"\n\n{N} modes per array, {model.d} uncertain components, uniform; the same draw for both arrays."),
        ("Settings", settings_md(settings)),
        ("Result", result["headline"] + "\n\n" + table_md(
            ["output", "nominal", "MC mean", "99 % interval", "1st-order mean", "MC std", "1st-order std",
             "1st-order std (active candidate, closed form)", "MC p99", "p99 99 % interval", "1st-order p99"], rows)
         + "\n\nFirst order: every candidate (peak per load case and array) linearised at the nominal data, then "
         f"the maximum, on the same draws; tied candidates at the nominal data: {fo['ties'].tolist()} (moment, "
         "pointing)"
         + "\n\nShare of the first-order variance (active candidates): " + "; ".join(
             f"{k}: {100 * v[0]:.1f} % (moment), {100 * v[1]:.1f} % (pointing)" for k, v in share.items())),
        ("First order at small uncertainty", table_md(
            ["eps", "max remainder, moment [N m]", "first-order spread", "max remainder, pointing [deg]",
             "first-order spread"],
            [[eps, remainder[eps][0], spread[eps][0], remainder[eps][1], spread[eps][1]]
             for eps in settings.small_factors])
         + f"\n\nThe first {k} draws with the bounds shrunk by eps (remainder = sampled peak - (nominal + eps g.u); "
         "spread = max over the box of |eps g.u|); all rows in `small_uncertainty.csv`."),
        ("Convergence", f"Gradient: {model.d} forward-mode directions in {t_grad:.1f} s; samples: "
         f"{len(rep.computed)} chunks of {rep.chunk_size} computed in {t_mc:.1f} s ({rate:.3g} samples/s), "
         f"{len(rep.skipped)} resumed from the store."),
        ("Checks", table_md(["check", "passed"], [[n, "yes" if c else "NO"] for n, c in checks])),
    ])
    return result


def _scaled_freq(params, factor):
    import equinox as eqx

    return eqx.tree_at(lambda p: p.arrays.frequency, params, params.arrays.frequency * factor)
