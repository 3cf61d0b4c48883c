"""Study ``array-stiffness``: the least array stiffness (as boom mass) for which the peak root moment and the
station's pointing error stay within limits over a batch of load cases.

Design variable: the arrays' stiffness scale ``s`` (``arrays.stiffness_scale``: every modal stiffness times
``s``, frequencies times ``sqrt(s)``), optimised as ``x = ln s``.

Boom mass-stiffness relation (the assumption of this study). The boom is taken as a thin-walled tube whose
cross-section keeps its shape and is scaled in size: with radius ``r`` and wall ``t ~ r``, the area goes as
``r^2``, the second moment ``I ~ r^3 t ~ r^4`` and the section modulus ``Z = I / r ~ r^3``. Hence, for a fixed
material and length,

* boom mass ``m ~ A ~ (EI)^(1/2)``: ``m(s) / m(1) = s^mass_exponent``, ``mass_exponent = 1/2``;
* allowable root bending moment ``M_allow = sigma_allow Z ~ (EI)^(3/4)``: ``M_allow(s) = moment_limit_Nm *
  s^strength_exponent``, ``strength_exponent = 3/4``.

This is the fixed-shape-factor scaling of M. F. Ashby, *Materials Selection in Mechanical Design* (ch. 11,
shape factors: ``I = phi A^2 / (4 pi)`` for a section of shape factor ``phi``). The mass change does not enter
the simulation (the boom is 2 x 147 lb of the 3345-lb wing, Table 5-1 and data/structures/phase1-rollup/README:
at ``s = 4`` its doubled mass adds ~9 % to the wing, which would lower the frequencies ~4 %); the stiffness
scale applies to the whole wing (membrane, supports and boom together).

Problem: minimise ``m(s)/m(1)`` subject to

* ``g_M = smax(|M_root|) / M_allow(s) - 1 <= 0`` (both arrays, all times, all load cases);
* ``g_P = smax(pointing error, t >= pointing_from) / pointing_limit_deg - 1 <= 0``;

with the smooth peak ``smax`` of :mod:`stariss_jax.analysis.design` (log-sum-exp, over-estimate <= ``tol`` of
the limit at ``s = 1``, so the constraints are conservative). Solved three ways on the same evaluator (one
compiled program, forward-mode derivatives through the whole simulation):

1. augmented Lagrangian (Powell-Hestenes-Rockafellar for inequalities) with optax's Adam on the inner problems,
   ``n_starts`` starting points as one batch;
2. scipy's SLSQP with the same values and gradients;
3. a brute-force grid of ``n_grid`` stiffness scales, log-spaced over ``[s_min, s_max]``, through the batch runner
   (``grid.zarr``, resumable): the least feasible grid point and its infeasible neighbour bracket the optimum.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from stariss_jax.analysis.studies.common import (DesignSettings, Outputs, batch_in, check_step_for, json_safe,
                                                 settings_md, table_md)

NAME = "array-stiffness"
FEAS_TOL = 0.01  # constraint tolerance of the Adam iterates (1 % of a limit)
DESCRIPTION = ("least array stiffness (boom mass) keeping peak root moment and pointing error within limits over "
               "a batch of load cases; augmented Lagrangian (optax) vs SLSQP vs a grid")


@dataclasses.dataclass(frozen=True)
class Settings(DesignSettings):
    """Settings of ``array-stiffness`` (``--set KEY=VALUE``); see the module docstring for the model, and
    :class:`~stariss_jax.analysis.studies.common.DesignSettings` for the limits and load cases.

    Attributes:
        strength_exponent, mass_exponent: the boom scaling (allowable moment and mass ~ s^exponent).
        s_min, s_max: stiffness-scale bounds; n_grid: grid points.
        n_starts: Adam starting points (one batch; also the evaluator's batch size); outer, inner:
            augmented-Lagrangian outer iterations and Adam steps per outer iteration; lr, lr_decay: Adam step and
            its decay per step; b1: Adam's first-moment decay; mu: penalty parameter; slsqp_maxiter: SLSQP
            iterations.
        members: also evaluate, at the SLSQP optimum, the constraints' derivatives with respect to the member
            properties of the rebuilt rollup FE model (ln boom EI, ln boom GJ, ln strip tension; forward mode
            through the FE modal analysis and the simulation, :mod:`stariss_jax.analysis.structural`), checked by
            central differences with step ``members_fd_step`` (needs the rebuilt Phase I arrays, phase1-baseline;
            one more compiled program).
    """

    strength_exponent: float = 0.75
    mass_exponent: float = 0.5
    s_min: float = 0.1
    s_max: float = 10.0
    n_grid: int = 24
    n_starts: int = 4
    outer: int = 4
    inner: int = 8
    lr: float = 0.3
    lr_decay: float = 0.75
    b1: float = 0.5
    mu: float = 10.0
    slsqp_maxiter: int = 20
    members: bool = False
    members_fd_step: float = 1e-3

    QUICK = dict(**DesignSettings.QUICK_COMMON, n_grid=6, n_starts=2, outer=3, inner=4,
                 slsqp_maxiter=10)


class Problem:
    """Objective and constraints of ``x = ln s`` (design component 0; the other design components at 0)."""

    def __init__(self, ev, settings):
        self.ev, self.s = ev, settings
        self.cache: dict[float, tuple] = {}
        self.n_sim_calls = 0

    def f(self, x):
        a = self.s.mass_exponent
        return np.exp(a * x), a * np.exp(a * x)

    def constraints(self, xs) -> tuple[np.ndarray, np.ndarray, dict]:
        """``g`` (K, 2) and ``dg/dx`` (K, 2) at the points ``xs`` (K,), and the raw evaluation."""
        xs = np.atleast_1d(np.asarray(xs, dtype=np.float64))
        Z = np.zeros((xs.size, self.ev.n))
        Z[:, 0] = xs
        r = self.ev.evaluate(Z)
        self.n_sim_calls += -(-xs.size // self.ev.k)
        return (*self.g_from(xs, r["smooth"], r["jac"][:, :, 0]), r)

    def g_from(self, xs, smooth, dsmooth):
        b = self.s.strength_exponent
        scale = np.exp(-b * xs)
        g = np.stack([smooth[:, 0] * scale - 1.0, smooth[:, 1] - 1.0], axis=1)
        dg = np.stack([(dsmooth[:, 0] - b * smooth[:, 0]) * scale, dsmooth[:, 1]], axis=1)
        return g, dg

    def single(self, x):
        key = float(x)
        if key not in self.cache:
            g, dg, r = self.constraints(np.array([key]))
            self.cache[key] = (g[0], dg[0], bool(np.all(r["ok"])))
        return self.cache[key]


def augmented_lagrangian(prob: Problem, x0: np.ndarray, settings, progress=True):
    """PHR augmented Lagrangian, Adam inner steps (optax), all starts ``x0`` (K,) as one batch.

    ``L(x, lam) = f(x) + (1 / 2 mu) sum_i (max(0, lam_i + mu g_i)^2 - lam_i^2)``; after each inner solve
    ``lam_i <- max(0, lam_i + mu g_i)``. ``x`` is kept within the bounds (projection after each step). Each inner
    solve starts a fresh Adam (``b1``) whose step is ``lr 0.5^k lr_decay^j`` (outer k, inner step j): a
    shrinking trust region, so that the iterates settle instead of orbiting the optimum with Adam's unit-size
    normalised steps.
    """
    import jax
    import jax.numpy as jnp
    import optax

    lo, hi = np.log(settings.s_min), np.log(settings.s_max)

    def adam(k):  # a fresh Adam per outer iteration, its step halved each time and decaying within
        sched = optax.exponential_decay(settings.lr * 0.5**k, transition_steps=1, decay_rate=settings.lr_decay)
        return optax.adam(sched, b1=settings.b1)

    x = np.array(x0, dtype=np.float64)
    lam = np.zeros((x.size, 2))
    mu = settings.mu
    hist = []
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=settings.outer * settings.inner, desc="augmented Lagrangian (Adam)", unit="step")
    it = 0
    for k in range(settings.outer):
        opt = adam(k)
        with jax.numpy_dtype_promotion("standard"):
            state = opt.init(jnp.asarray(x))
        for _ in range(settings.inner):
            g, dg, r = prob.constraints(x)
            f, df = prob.f(x)
            w = np.maximum(0.0, lam + mu * g)
            L = f + np.sum(w**2 - lam**2, axis=1) / (2 * mu)
            dL = df + np.sum(w * dg, axis=1)
            hist.append({"iteration": it, "outer": k, "x": x.copy(), "s": np.exp(x), "f": f, "g": g.copy(),
                         "lam": lam.copy(), "L": L, "ok": np.all(r["ok"], axis=1)})
            with jax.numpy_dtype_promotion("standard"):  # optax mixes Python floats with its int32 step count
                upd, state = opt.update(jnp.asarray(dL), state, jnp.asarray(x))
            x = np.clip(x + np.asarray(upd), lo, hi)
            it += 1
            if bar is not None:
                bar.update(1)
        g, dg, r = prob.constraints(x)
        lam = np.maximum(0.0, lam + mu * g)
    if bar is not None:
        bar.close()
    g, dg, r = prob.constraints(x)
    f, _ = prob.f(x)
    hist.append({"iteration": it, "outer": settings.outer, "x": x.copy(), "s": np.exp(x), "f": f, "g": g.copy(),
                 "lam": lam.copy(), "L": f, "ok": np.all(r["ok"], axis=1)})
    return x, g, lam, hist


def slsqp(prob: Problem, x0: float, settings):
    """scipy SLSQP on the same values and gradients (constraints ``-g >= 0``), bounds ``[ln s_min, ln s_max]``."""
    from scipy.optimize import minimize

    hist = []

    def cons(x):
        g, _, _ = prob.single(x[0])
        return -g

    def cons_jac(x):
        _, dg, _ = prob.single(x[0])
        return -dg[:, None]

    def cb(x):
        g, _, _ = prob.single(x[0])
        hist.append({"x": float(x[0]), "s": float(np.exp(x[0])), "g": g.tolist()})

    res = minimize(lambda x: prob.f(x[0])[0], np.array([x0]), jac=lambda x: np.array([prob.f(x[0])[1]]),
                   method="SLSQP", bounds=[(np.log(settings.s_min), np.log(settings.s_max))],
                   constraints=[{"type": "ineq", "fun": cons, "jac": cons_jac}],
                   options={"maxiter": settings.slsqp_maxiter, "ftol": 1e-10}, callback=cb)
    return res, hist


def grid(prob: Problem, settings, out: Outputs, progress=True):
    """Brute-force grid through the batch runner (store ``grid.zarr`` in the output folder, resumable)."""
    from stariss_jax.analysis.batch import open_results

    xs = np.linspace(np.log(settings.s_min), np.log(settings.s_max), settings.n_grid)
    name = "log_stiffness_scale"
    batch_in(out, "grid.zarr", {name: xs}, chunk_size=prob.ev.k, progress=progress,
              desc="grid", batched=prob.ev.batched_fn({name: "arrays.stiffness_scale"}),
              attrs={"study": NAME, "settings": json_safe(settings.as_dict())})
    ds = open_results(out.dir / "grid.zarr", unstack=False)
    smooth, jac = ds["smooth"].values, ds["jac"].values[:, :, 0]
    g, dg = prob.g_from(xs, smooth, jac)
    b = settings.strength_exponent
    peak = ds["peak"].values.max(axis=1)  # (n, 2) sampled peaks over the load cases
    g_exact = np.stack([peak[:, 0] * np.exp(-b * xs) - 1.0, peak[:, 1] - 1.0], axis=1)
    ok = ds["ok"].values.all(axis=1)
    return xs, g, dg, g_exact, ok, ds


def bracket(xs, g):
    """Index of the least feasible grid point (all constraints <= 0) or ``None``; the optimum lies in
    ``(xs[i-1], xs[i]]`` when the feasible set is an interval ``[x*, x_max]``."""
    feas = np.all(g <= 0.0, axis=1)
    idx = np.nonzero(feas)[0]
    return int(idx[0]) if idx.size else None


def run(settings: Settings, out, progress: bool = True) -> dict:
    """Run the study; writes ``report.md``, ``result.json``, ``grid.csv``, ``history.csv``, figures and
    ``grid.zarr`` to ``out``; returns the result dict."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    o = Outputs(out)
    case, params, config = settings.setup()
    check_step_for(params, config, "arrays.stiffness_scale", [settings.s_min, settings.s_max])
    ev = settings.evaluator(params, config, k=settings.n_starts)
    prob = Problem(ev, settings)
    lo, hi = np.log(settings.s_min), np.log(settings.s_max)

    xs, g_grid, dg_grid, g_exact, ok_grid, ds = grid(prob, settings, o, progress)
    i = bracket(xs, g_grid)
    x_grid = float(xs[i]) if i is not None else float("nan")
    x_grid_lo = float(xs[i - 1]) if i not in (None, 0) else float(lo)
    step = float(xs[1] - xs[0])

    starts = np.linspace(lo, hi, settings.n_starts + 2)[1:-1]
    x_al, g_al, lam_al, hist = augmented_lagrangian(prob, starts, settings, progress)
    res, hist_sq = slsqp(prob, 0.5 * (lo + hi), settings)
    x_sq = float(res.x[0])
    g_sq, dg_sq, ok_sq = prob.single(x_sq)

    members = member_sensitivities(ev, x_sq, settings, progress) if settings.members else None

    # checks; over-estimate of the smooth peaks in units of their normalisation (moment: the limit at s = 1)
    over = (g_grid - g_exact) * np.stack([np.exp(settings.strength_exponent * xs), np.ones_like(xs)], axis=1)
    feas_al = np.all(g_al <= FEAS_TOL, axis=1)
    best = int(np.argmin(np.where(feas_al, x_al, np.inf))) if feas_al.any() else int(np.argmin(g_al.max(axis=1)))
    x_best = float(x_al[best])
    feasible_interval = bool(np.all(np.diff(np.all(g_grid <= 0, axis=1).astype(int)) >= 0))
    checks = [
        ("every simulation finished (solver ok, finite)", bool(ok_grid.all() and all(np.all(h["ok"]) for h in hist)
                                                                and ok_sq)),
        ("grid: the feasible set is one interval [s*, s_max] (monotone constraints on the grid)", feasible_interval),
        ("grid: a feasible grid point exists", i is not None),
        (f"AL/Adam: a start ends feasible (max g <= {FEAS_TOL:g})", bool(feas_al.any())),
        ("AL/Adam optimum within the grid bracket (x_grid - step, x_grid] +- 0.1 step",
         i is not None and x_grid_lo - 0.1 * step <= x_best <= x_grid + 0.1 * step),
        ("SLSQP converged", bool(res.success)),
        ("SLSQP optimum within the grid bracket +- 0.1 step",
         i is not None and x_grid_lo - 0.1 * step <= x_sq <= x_grid + 0.1 * step),
        ("AL/Adam and SLSQP agree within one grid step", abs(x_best - x_sq) <= step),
        ("smooth peaks over-estimate the sampled peaks by at most tol of the normalisation",
         bool(np.all(over >= -1e-12) and np.all(over <= settings.tol + 1e-12))),
    ]
    if members is not None:
        checks.append((f"member-property derivatives equal central differences (normwise relative <= "
                       f"{MEMBERS_FD_TOL:g})", bool(members["fd_max_rel_error"] <= MEMBERS_FD_TOL)))
    passed = all(c for _, c in checks)
    active = ["root moment", "pointing"][int(np.argmax(g_sq))]
    result = {
        "study": NAME, "case": case.name, "quick": settings.quick,
        "s_adam": float(np.exp(x_best)), "s_slsqp": float(np.exp(x_sq)),
        "s_grid": float(np.exp(x_grid)), "s_grid_infeasible_below": float(np.exp(x_grid_lo)),
        "boom_mass_ratio_slsqp": float(prob.f(x_sq)[0]), "g_slsqp": np.asarray(g_sq).tolist(),
        "active_constraint": active, "multipliers_adam": lam_al[best].tolist(),
        "adam_all_starts": {"s": np.exp(x_al).tolist(), "g": g_al.tolist()},
        "slsqp": {"success": bool(res.success), "message": str(res.message), "nit": int(res.nit)},
        "grid_log_step": step, "simulation_batches": prob.n_sim_calls + -(-xs.size // ev.k),
        "load_cases": list(ev.names), "checks": {name: bool(c) for name, c in checks}, "checks_passed": passed,
        "members": members,
        "wall_time_s": __import__("time").perf_counter() - o.t0,
        "settings": json_safe(settings.as_dict()),
    }
    result["headline"] = (f"least stiffness scale s = {result['s_slsqp']:.4g} (SLSQP), {result['s_adam']:.4g} "
                          f"(AL/Adam), grid bracket ({result['s_grid_infeasible_below']:.4g}, "
                          f"{result['s_grid']:.4g}]; boom mass x{result['boom_mass_ratio_slsqp']:.4g}; active: "
                          f"{active}; checks {'passed' if passed else 'FAILED'}")

    # tables
    o.csv("grid.csv", {"stiffness_scale": np.exp(xs), "g_moment": g_grid[:, 0], "g_pointing": g_grid[:, 1],
                       "dg_moment_dlns": dg_grid[:, 0], "dg_pointing_dlns": dg_grid[:, 1],
                       "g_moment_sampled": g_exact[:, 0], "g_pointing_sampled": g_exact[:, 1], "ok": ok_grid})
    cols = {"iteration": [], "start": [], "outer": [], "stiffness_scale": [], "mass_ratio": [], "g_moment": [],
            "g_pointing": [], "lam_moment": [], "lam_pointing": []}
    for h in hist:
        for k in range(len(h["x"])):
            for key, v in (("iteration", h["iteration"]), ("start", k), ("outer", h["outer"]),
                           ("stiffness_scale", h["s"][k]), ("mass_ratio", h["f"][k]), ("g_moment", h["g"][k, 0]),
                           ("g_pointing", h["g"][k, 1]), ("lam_moment", h["lam"][k, 0]),
                           ("lam_pointing", h["lam"][k, 1])):
                cols[key].append(v)
    o.csv("history.csv", cols)
    o.json("result.json", result)

    # figures
    fig, ax = plt.subplots(1, 2, figsize=(11, 4))
    S = np.exp(xs)
    ax[0].semilogx(S, g_grid[:, 0] + 1, "o-", label="root moment / allowable (smooth)")
    ax[0].semilogx(S, g_exact[:, 0] + 1, "k.", ms=3, label="sampled peak")
    ax[0].semilogx(S, g_grid[:, 1] + 1, "s-", label="pointing / limit (smooth)")
    ax[0].axhline(1.0, color="r", lw=0.8)
    for xv, lab, st in ((x_sq, "SLSQP", "--"), (x_best, "AL/Adam", ":")):
        ax[0].axvline(np.exp(xv), ls=st, color="g", label=lab)
    ax[0].set_xlabel("stiffness scale s")
    ax[0].set_ylabel("constraint value (feasible <= 1)")
    ax[0].legend(fontsize=7)
    ax[0].set_title("constraints over the grid")
    its = [h["iteration"] for h in hist]
    for k in range(len(starts)):
        ax[1].semilogy(its, [h["s"][k] for h in hist], label=f"AL/Adam start {k}")
    ax[1].axhline(np.exp(x_sq), color="g", ls="--", label="SLSQP")
    ax[1].axhspan(np.exp(x_grid_lo), np.exp(x_grid) if i is not None else settings.s_max, color="0.85",
                  label="grid bracket")
    ax[1].set_xlabel("Adam step")
    ax[1].set_ylabel("stiffness scale s")
    ax[1].legend(fontsize=7)
    ax[1].set_title("convergence")
    o.figure("array_stiffness.png", fig)

    rows = [[name, "yes" if c else "NO"] for name, c in checks]
    hist_rows = [[h["iteration"], h["outer"], ", ".join(f"{v:.4g}" for v in h["s"]),
                  ", ".join(f"{v:+.3g}" for v in h["g"].max(axis=1)), ", ".join(f"{v:.3g}" for v in h["lam"][:, 0])]
                 for h in hist[:: max(1, len(hist) // 12)] + [hist[-1]]]
    o.report(f"Study {NAME}: {case.name}" + (" (quick)" if settings.quick else ""), [
        ("Problem", __doc__.split("Problem:")[1].split("Solved three ways")[0].strip()),
        ("Assumption: boom mass and strength vs stiffness",
         "Thin-walled boom tube of fixed cross-section shape scaled in size (Ashby, fixed shape factor): boom mass "
         f"m(s)/m(1) = s^{settings.mass_exponent}, allowable root moment M_allow(s) = {settings.moment_limit_Nm:g} N m "
         f"x s^{settings.strength_exponent}. The mass change is not fed back into the dynamics (see the module "
         "docstring, stariss_jax/analysis/studies/array_stiffness.py)."),
        ("Load cases (one batch)", ", ".join(ev.names) + ": OCS slew of "
         f"{settings.slew_deg:g} deg to the sun, commanded pitch manoeuvre of {settings.manoeuvre_deg:g} deg, "
         f"RCS couple of {settings.rcs_burn_s:g} s taken as impulsive (a finite burn needs the jets controller, "
         "a different static configuration: see stariss_jax/analysis/design.py)."),
        ("Settings", settings_md(settings)),
        ("Result", result["headline"] + "\n\n" + table_md(
            ["method", "s", "boom mass ratio", "g_moment", "g_pointing"],
            [["SLSQP", np.exp(x_sq), prob.f(x_sq)[0], g_sq[0], g_sq[1]],
             ["AL/Adam (best start)", np.exp(x_best), prob.f(x_best)[0], g_al[best, 0], g_al[best, 1]],
             ["grid (least feasible)", np.exp(x_grid), prob.f(x_grid)[0],
              g_grid[i, 0] if i is not None else float("nan"), g_grid[i, 1] if i is not None else float("nan")]])),
        ("Convergence history (AL/Adam, all starts)",
         table_md(["step", "outer", "s per start", "max g per start", "lambda_M per start"], hist_rows)
         + f"\n\nSLSQP: {res.message} after {res.nit} iterations; full history in `history.csv`."),
        ("Member properties of the rollup FE model (at the SLSQP optimum)", members_md(members)),
        ("Checks", table_md(["check", "passed"], rows)),
    ])
    return result


MEMBERS_FD_TOL = 1e-3  # eigenvalue round-off ~1e-8 relative / step 1e-3 -> 1e-5; truncation ~1e-6 (structural.py)


def member_sensitivities(ev, x_opt: float, settings, progress=True) -> dict:
    """Derivatives of the two constraints with respect to ``(ln boom EI, ln boom GJ, ln strip tension)`` of the
    rebuilt rollup FE model, for the wing whose stiffness is scaled by ``s* = exp(x_opt)``, with central
    differences (step ``members_fd_step``) as the check. ``g_M = smooth_M s*^-b - 1`` so ``dg_M = dsmooth_M
    s*^-b``; ``dg/d ln s`` of the stiffness scale is given beside them for comparison."""
    from stariss_jax.analysis.structural import VARIABLES, make_structural_evaluator

    if progress:
        print("member properties: FE modal analysis -> simulation (compiles one more program)", flush=True)
    z = np.zeros(ev.n)
    z[0] = x_opt
    se = make_structural_evaluator(ev, z_design=z)
    r = se.evaluate(np.zeros(3))
    h, e = settings.members_fd_step, np.eye(3)
    # the values of the same compiled program (forward mode carries the primal): no second compilation
    fd = np.stack([(se.evaluate(h * e[i])["smooth"] - se.evaluate(-h * e[i])["smooth"]) / (2 * h)
                   for i in range(3)], axis=1)
    scale = np.array([np.exp(-settings.strength_exponent * x_opt), 1.0])
    dg, dg_fd = r["jac"] * scale[:, None], fd * scale[:, None]
    err = max(float(np.linalg.norm(dg[m] - dg_fd[m]) / max(np.linalg.norm(dg_fd[m]), 1e-300)) for m in range(2))
    return {"variables": list(VARIABLES), "s": float(np.exp(x_opt)), "smooth": r["smooth"].tolist(),
            "dg_dln": dg.tolist(), "dg_dln_fd": dg_fd.tolist(), "fd_max_rel_error": err,
            "fd_step": h, "ok": bool(np.all(r["ok"]))}


def members_md(members) -> str:
    if members is None:
        return "Not evaluated (`--set members=true`)."
    rows = []
    for m, name in enumerate(("g_moment", "g_pointing")):
        rows.append([name, *members["dg_dln"][m], *members["dg_dln_fd"][m]])
    return (f"At s = {members['s']:.4g}: derivatives of the constraints with respect to the log member properties "
            "(forward mode through the FE modal analysis with cluster-safe eigen-derivatives and the whole "
            "simulation; central differences beside them, step "
            f"{members['fd_step']:g}; max normwise relative difference {members['fd_max_rel_error']:.2e}). "
            "The masses are kept fixed.\n\n" + table_md(
                ["constraint", *(f"d/dln {v}" for v in members["variables"]),
                 *(f"FD d/dln {v}" for v in members["variables"])], rows))
