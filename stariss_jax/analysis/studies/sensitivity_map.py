"""Study ``sensitivity-map``: objectives and their gradients over a grid of two parameters in one compiled batch.

Phase I (the default, ``--case phase1-baseline``; Phase III below): the smooth peak root moment and peak pointing error over a grid of two parameters,
the CMG rate gain ``acs.k_rate`` and the array stiffness scale ``arrays.stiffness_scale``, with their gradients,
in one compiled vmapped batch (the evaluator of :mod:`stariss_jax.analysis.design`: every grid point runs the
load cases together and returns the values and their forward-mode derivatives with respect to ``ln s`` and
``ln(k_rate / k_rate_case)``).

The grid is log-spaced over ``[s_min, s_max] x [k_min, k_max] * k_rate_case`` and runs through the batch runner
(``map.zarr``, resumable). The figures are contour plots of both objectives with the gradient field as arrows (in
the log coordinates of the axes: an arrow is ``(d obj / d ln s, d obj / d ln k)``). Check: at ``n_check`` grid
points the gradients equal central differences of the same objectives (step ``fd_step`` in the log coordinates).

Phase III (``--case phase3-baseline`` or any Phase III case, :mod:`stariss_jax.sim.phase3`; the settings are
:class:`Phase3Settings`): the smooth peak root moment of the flexible appendage(s) (``|fixed_flex_root_moment|``
over time and appendages) and the smooth peak coning angle (angle between the total angular momentum and the spin
axis, over ``t >= coning_from``) over a grid of the spin rate ``initial.spin_rate`` x the wobble-damper gain
(``wobble.k_lag`` by default, the steering gain of report 3.1.1's damper), with forward-mode derivatives with
respect to ``ln(spin / spin_case)`` and ``ln(gain / gain_case)``. Every run starts from the steady-spin
equilibrium at its own spin rate (``phase3.initial_state``: centrifugal deflection by Newton steps, the damper's
tilted spin), then the case's transverse-rate disturbance; the equilibrium is inside the differentiated function,
so the gradients include the change of the start with the spin rate. The smooth peaks are log-sum-exp aggregates
of the normalised samples with ``beta = ln(samples) / tol``: they over-estimate the sampled peaks by at most
``tol`` times the normalisation (``moment_ref_Nm``, ``coning_ref_deg``); the sampled peaks are reported beside
them.
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.analysis.studies.common import (DesignSettings, Outputs, StudySettings, batch_in, check_step_for,
                                                 json_safe, settings_md, table_md)

NAME = "sensitivity-map"
DESCRIPTION = ("peak root moment and pointing error and their gradients over a grid of CMG rate gain x array "
               "stiffness (one compiled batch), contour plots with the gradient field")
AXES = ("arrays.stiffness_scale", "acs.k_rate")
INPUTS = ("ln_stiffness_scale", "ln_k_rate_scale")


@dataclasses.dataclass(frozen=True)
class Settings(DesignSettings):
    """Settings of ``sensitivity-map`` (``--set KEY=VALUE``).

    Attributes:
        s_min, s_max: stiffness-scale range; k_min, k_max: range of ``acs.k_rate`` as multiples of the case's.
        n_s, n_k: grid points per axis; chunk: design points per compiled call (batch of the evaluator).
        n_check: grid points whose gradients are checked by central differences; fd_step: their step (log units).
    """

    s_min: float = 0.1
    s_max: float = 10.0
    k_min: float = 0.5
    k_max: float = 2.0
    n_s: int = 8
    n_k: int = 6
    chunk: int = 4
    n_check: int = 3
    fd_step: float = 1e-4

    QUICK = dict(**DesignSettings.QUICK_COMMON, n_s=3, n_k=2, chunk=2, n_check=1)

    @classmethod
    def make(cls, quick: bool = False, case: str | None = None, sets=()):
        """As :meth:`StudySettings.make`; a Phase III ``case`` gives :class:`Phase3Settings` instead."""
        if case is not None and is_phase3_case(case):
            return Phase3Settings.make(quick=quick, case=case, sets=sets)
        return super().make(quick=quick, case=case, sets=sets)


def fd_check(ev, z, h, dims):
    """Central differences of the evaluator's smooth objectives at ``z`` (n,) along the design components ``dims``,
    step ``h``: ``(fd (2, len(dims)), ad (2, len(dims)), value (2,))``."""
    e = np.eye(ev.n)
    Z = np.concatenate([z[None, :], np.array([z + s * h * e[i] for i in dims for s in (1.0, -1.0)])])
    r = ev.evaluate(Z)
    v = r["smooth"]
    fd = np.stack([(v[1 + 2 * j] - v[2 + 2 * j]) / (2 * h) for j in range(len(dims))], axis=1)
    return fd, r["jac"][0][:, list(dims)], v[0]


def run(settings: Settings, out, progress: bool = True) -> dict:
    """Run the study; writes ``report.md``, ``result.json``, ``map.csv``, ``sensitivity_map.png`` and ``map.zarr``
    (Phase III settings: :func:`run_phase3`)."""
    if isinstance(settings, Phase3Settings):
        return run_phase3(settings, out, progress)
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from stariss_jax.analysis.batch import grid_inputs, open_results
    from stariss_jax.sim.model import get_path

    o = Outputs(out)
    case, params, config = settings.setup()
    check_step_for(params, config, "arrays.stiffness_scale", [settings.s_max])
    ev = settings.evaluator(params, config, k=settings.chunk)
    k0 = float(np.asarray(get_path(params, "acs.k_rate")))
    zs = np.linspace(np.log(settings.s_min), np.log(settings.s_max), settings.n_s)
    zk = np.linspace(np.log(settings.k_min), np.log(settings.k_max), settings.n_k)
    ins, axes = grid_inputs({INPUTS[0]: zs, INPUTS[1]: zk})
    batch_in(o, "map.zarr", ins, chunk_size=ev.k, grid_axes=axes, progress=progress,
              desc="sensitivity map", batched=ev.batched_fn(dict(zip(INPUTS, AXES))),
              attrs={"study": NAME, "settings": json_safe(settings.as_dict())})
    ds = open_results(o.dir / "map.zarr")  # dims (ln_stiffness_scale, ln_k_rate_scale, ...)
    refs = np.array([settings.moment_limit_Nm, settings.pointing_limit_deg])
    val = ds["smooth"].values * refs  # (n_s, n_k, 2) [N m, deg]
    dims = [ev.paths.index(p) for p in AXES]
    jac = ds["jac"].values[..., dims] * refs[None, None, :, None]  # (n_s, n_k, 2, 2): d obj / d (ln s, ln k)
    ok = ds["ok"].values.all(axis=-1)

    # gradient check by central differences at n_check grid points (spread over the grid)
    flat2 = np.stack(np.meshgrid(zs, zk, indexing="ij"), axis=-1).reshape(-1, 2)
    flat = np.zeros((flat2.shape[0], ev.n))
    flat[:, dims] = flat2
    pick = np.unique(np.linspace(0, flat.shape[0] - 1, settings.n_check).round().astype(int))
    rows, errs = [], []
    for j in pick:
        fd, ad, _ = fd_check(ev, flat[j], settings.fd_step, dims)
        for m, name in enumerate(("root moment", "pointing")):
            err = float(np.linalg.norm(ad[m] - fd[m]) / max(np.linalg.norm(fd[m]), 1e-300))
            errs.append(err)
            rows.append([f"s = {np.exp(flat2[j, 0]):.4g}, k_rate = {k0 * np.exp(flat2[j, 1]):.4g}", name,
                         f"({ad[m, 0]:.6g}, {ad[m, 1]:.6g})", f"({fd[m, 0]:.6g}, {fd[m, 1]:.6g})", err])
    fd_tol = 1e-4
    checks = [("every simulation finished (solver ok, finite)", bool(ok.all())),
              (f"AD gradients equal central differences (normwise relative error <= {fd_tol:g})",
               bool(max(errs) <= fd_tol))]
    passed = all(c for _, c in checks)

    S, K = np.meshgrid(np.exp(zs), k0 * np.exp(zk), indexing="ij")
    o.csv("map.csv", {"stiffness_scale": S, "k_rate": K, "peak_root_moment_Nm": val[..., 0],
                      "peak_pointing_deg": val[..., 1], "dM_dlns": jac[..., 0, 0], "dM_dlnk": jac[..., 0, 1],
                      "dP_dlns": jac[..., 1, 0], "dP_dlnk": jac[..., 1, 1], "ok": ok})
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.2))
    for m, (ax, title, unit) in enumerate(zip(axs, ("smooth peak root moment", "smooth peak pointing error"),
                                              ("N m", "deg"))):
        if min(val.shape[:2]) >= 2:
            cs = ax.contourf(np.log(S), np.log(K), val[..., m], levels=12, cmap="viridis")
            fig.colorbar(cs, ax=ax, label=unit)
        ax.quiver(np.log(S), np.log(K), jac[..., m, 0], jac[..., m, 1], color="w", edgecolor="k", linewidth=0.4)
        ax.set_xlabel("ln(stiffness scale)")
        ax.set_ylabel(f"ln(acs.k_rate [1/s]), case {k0:g}")
        ax.set_title(title + " and its gradient")
    o.figure("sensitivity_map.png", fig)
    result = {"study": NAME, "case": case.name, "quick": settings.quick, "axes": list(AXES), "k_rate_case": k0,
              "stiffness_scale": np.exp(zs).tolist(), "k_rate": (k0 * np.exp(zk)).tolist(),
              "peak_root_moment_Nm": val[..., 0].tolist(), "peak_pointing_deg": val[..., 1].tolist(),
              "gradient_ln": jac.tolist(), "fd_max_rel_error": max(errs), "fd_tolerance": fd_tol,
              "checks": {n: bool(c) for n, c in checks}, "checks_passed": passed,
              "settings": json_safe(settings.as_dict())}
    result["headline"] = (f"sensitivity map {settings.n_s} x {settings.n_k}: peak root moment "
                          f"{val[..., 0].min():.4g}..{val[..., 0].max():.4g} N m, pointing {val[..., 1].min():.4g}.."
                          f"{val[..., 1].max():.4g} deg; gradient check max rel. error {max(errs):.2e}; checks "
                          f"{'passed' if passed else 'FAILED'}")
    o.json("result.json", result)
    o.report(f"Study {NAME}: {case.name}" + (" (quick)" if settings.quick else ""), [
        ("What", __doc__.strip()),
        ("Settings", settings_md(settings)),
        ("Result", result["headline"] + "\n\n" + table_md(
            ["stiffness scale", "k_rate [1/s]", "peak root moment [N m]", "peak pointing [deg]",
             "dM/dln s", "dM/dln k", "dP/dln s", "dP/dln k"],
            [[S[a, b], K[a, b], val[a, b, 0], val[a, b, 1], *jac[a, b].ravel()]
             for a in range(S.shape[0]) for b in range(S.shape[1])])),
        ("Convergence", "Not an optimisation: one batch of the grid (chunks of "
         f"{ev.k} design points x {len(ev.names)} load cases)."),
        ("Checks", table_md(["point", "objective", "AD gradient (ln s, ln k)", "central difference", "rel. error"],
                            rows) + "\n\n" + table_md(["check", "passed"], [[n, "yes" if c else "NO"]
                                                                             for n, c in checks])),
    ])
    return result


# ------------------------------------------------------------------------------------------------------- Phase III
P3_AXES = ("initial.spin_rate", "wobble.k_lag")
P3_INPUTS = ("ln_spin_rate_scale", "ln_gain_scale")
RPM = 2.0 * np.pi / 60.0  # rad/s per rpm


def is_phase3_case(case: str) -> bool:
    """Whether ``case`` names a built-in Phase III case (``data/cases/phase3``) or a TOML file whose ``[case]``
    has ``formulation = "phase3"``."""
    from pathlib import Path

    from stariss_jax.paths import cases_dir

    if (cases_dir() / "phase3" / f"{case}.toml").is_file():
        return True
    path = Path(case)
    if path.suffix == ".toml" and path.is_file():
        from stariss_jax.sim.phase3 import tomllib

        try:
            doc = tomllib.loads(path.read_text())
        except (tomllib.TOMLDecodeError, UnicodeDecodeError):
            return False
        from stariss_jax.sim.formulations import CaseError, formulation_of

        try:  # the registry's rule (key, folder, detect), as `stariss-jax run` decides; this study serves Phase III
            return formulation_of(doc, path).name == "phase3"
        except CaseError:
            return False
    return False


@dataclasses.dataclass(frozen=True)
class Phase3Settings:
    """Settings of ``sensitivity-map`` on a Phase III case (``--set KEY=VALUE``).

    Attributes:
        case: Phase III case name or TOML path; overrides: ``--set`` items that are not settings fields: a
            parameter path of :class:`~stariss_jax.sim.phase3.Phase3Params` (``wobble.eps_rate=0.5``, SI value) or
            ``config.KEY`` (``dt``, ``save_every``, ``wobble``, ``geometric_stiffness``, ``smooth``).
        t_end: horizon [s] (the case's 300 s is about three nutation time constants of the damper at 4 rpm; the
            map uses 100 s by default); dt: RK4 step [s] (0 = the case's, 0.005 s); save_every: output stride.
        spin_min_rpm, spin_max_rpm, n_spin: spin-rate axis [rpm] (log-spaced); gain_path: the damper gain swept
            (a scalar positive leaf of ``wobble``); gain_min, gain_max, n_gain: its range as multiples of the
            case's value (log-spaced).
        coning_from: the coning peak is taken over ``t >= coning_from`` [s] (the damper's effect is on the later
            nutation; at the start the coning is the disturbance's and the wheel's tilt).
        moment_ref_Nm, coning_ref_deg: normalisations of the two objectives; tol: smooth-peak over-estimate bound
            (fraction of the normalisation).
        chunk: grid points per compiled call; n_check: grid points whose gradients are checked by central
            differences; fd_step: their step (log units).
    """

    case: str = "phase3-baseline"
    overrides: tuple = ()
    t_end: float = 100.0
    dt: float = 0.0
    save_every: int = 20
    spin_min_rpm: float = 2.0
    spin_max_rpm: float = 6.0
    n_spin: int = 6
    gain_path: str = "wobble.k_lag"
    gain_min: float = 0.25
    gain_max: float = 4.0
    n_gain: int = 5
    coning_from: float = 50.0
    moment_ref_Nm: float = 6000.0
    coning_ref_deg: float = 0.5
    tol: float = 0.005
    chunk: int = 4
    n_check: int = 2
    fd_step: float = 1e-4
    quick: bool = False

    #: 2-s runs (400 RK4 steps of 0.005 s, outputs every 0.1 s), coning over t >= 1 s, a 3 x 2 grid.
    QUICK = dict(t_end=2.0, coning_from=1.0, n_spin=3, n_gain=2, chunk=2, n_check=1)

    make = classmethod(StudySettings.make.__func__)
    as_dict = StudySettings.as_dict

    def setup(self):
        """``(name, params, config)`` of the case with the overrides, horizon and step applied."""
        from stariss_jax.sim import phase3 as p3
        from stariss_jax.sim.model import get_path, set_path

        name, params, config, _ = p3.load_phase3_case(self.case)
        cfg_fields = {f.name: f.default for f in dataclasses.fields(config)}
        for item in self.overrides:
            key, val = (v.strip() for v in item.split("=", 1))
            if key.startswith("config."):
                k = key[len("config."):]
                if k not in ("dt", "save_every", "wobble", "geometric_stiffness", "smooth"):
                    raise ValueError(f"--set {item}: unknown Phase III config key '{k}' (dt, save_every, wobble, "
                                     "geometric_stiffness, smooth)")
                from stariss_jax.analysis.studies.common import _parse

                config = config.replace(**{k: _parse(key, val, cfg_fields[k])})
            else:
                try:
                    get_path(params, key)
                except KeyError as exc:
                    raise ValueError(f"--set {item}: {exc.args[0]} (not a setting of the Phase III map either: "
                                     f"{[f.name for f in dataclasses.fields(self)]})") from None
                try:
                    params = set_path(params, key, float(val))
                except ValueError:
                    raise ValueError(f"--set {item}: expected a number (SI units)") from None
        dt = float(self.dt) if self.dt > 0 else config.dt
        if not self.t_end > 0:
            raise ValueError(f"field 't_end': must be positive, got {self.t_end}")
        se = int(self.save_every)
        n_steps = max(se, int(round(self.t_end / dt)) // se * se)
        config = config.replace(dt=dt, n_steps=n_steps, save_every=se)
        if not config.fixed_flex_nodes:
            raise ValueError(f"field 'case': '{self.case}' has no flexible appendage (fixed_flex): the map's "
                             "root-moment objective needs one (e.g. phase3-baseline)")
        if not config.wobble:
            raise ValueError(f"field 'case': '{self.case}' has the wobble damper off (config.wobble = false): the "
                             "map sweeps its gain")
        return name, params, config


class Phase3Map(eqx.Module):
    """One compiled function for a batch of K grid points of a Phase III case: smooth and sampled peaks of the
    root moment and the coning angle and the smooth peaks' derivatives with respect to ``z`` (forward mode).

    ``z`` (2,) = ``(ln(spin / spin_case), ln(gain / gain_case))``. ``evaluate(Z)`` with ``Z`` (K', 2) returns NumPy
    arrays ``smooth`` (K', 2) and ``peak`` (K', 2) (normalised by ``refs``), ``jac`` (K', 2, 2)
    (``d smooth_m / d z_j``) and ``ok`` (K',) (the state finite at every saved instant); batches other than K are
    padded (repeats) and trimmed so that every call reuses the compiled program.
    """

    params: object  # Phase3Params
    base: jax.Array  # (2,) the case's spin rate [rad/s] and gain
    config: object = eqx.field(static=True)  # Phase3Config
    paths: tuple = eqx.field(static=True)
    refs: tuple = eqx.field(static=True)  # (moment [N m], coning [deg])
    coning_from: float = eqx.field(static=True)
    tol: float = eqx.field(static=True)
    k: int = eqx.field(static=True)

    @property
    def n(self) -> int:
        return 2

    def times(self) -> np.ndarray:
        """Saved times (n_save + 1,) [s]."""
        c = self.config
        return np.arange(max(1, c.n_steps // c.save_every) + 1) * c.dt * c.save_every

    def betas(self) -> tuple[float, float]:
        """``beta = ln(samples) / tol`` of the two aggregates (samples over time and appendages / over the coning
        window)."""
        ts = self.times()
        n_ff = len(self.config.fixed_flex_nodes)
        n_after = int(np.sum(ts >= self.coning_from - 1e-9))
        return float(np.log(ts.size * n_ff) / self.tol), float(np.log(max(n_after, 1)) / self.tol)

    def point_params(self, z):
        """The case's parameters at design ``z`` (2,)."""
        from stariss_jax.sim.model import set_path

        p = self.params
        for i, path in enumerate(self.paths):
            p = set_path(p, path, self.base[i] * jnp.exp(z[i]))
        return p

    def objectives(self, z):
        """``(smooth (2,), peak (2,), ok)`` at design ``z`` (2,), normalised by ``refs``."""
        from stariss_jax.sim import phase3 as p3

        ts, ys, ch = p3.simulate(self.point_params(z), self.config)
        m = jnp.sqrt(jnp.sum(ch["fixed_flex_root_moment"] ** 2, axis=-1) + 1e-300) / self.refs[0]  # (n_t, F)
        c = ch["coning_angle"] * (180.0 / np.pi) / self.refs[1]  # (n_t,)
        after = jnp.asarray(self.times() >= self.coning_from - 1e-9)
        b_m, b_c = self.betas()
        c_after = jnp.where(after, c, -1.0)  # excluded samples sit far below every included one
        smooth = jnp.stack([jax.nn.logsumexp(b_m * m.ravel()) / b_m,
                            jax.nn.logsumexp(b_c * c_after, b=after.astype(c.dtype)) / b_c])
        peak = jnp.stack([jnp.max(m), jnp.max(c_after)])
        leaves = jax.tree_util.tree_leaves(ys)
        ok = jnp.all(jnp.stack([jnp.all(jnp.isfinite(a)) for a in leaves]))
        return smooth, peak, ok

    def _value_and_jac(self, z):
        def push(t):
            (s, aux_p, aux_ok), (ds, _, _) = jax.jvp(self.objectives, (z,), (t,))
            return s, aux_p, aux_ok, ds

        s, peak, ok, ds = jax.vmap(push, out_axes=(None, None, None, -1))(jnp.eye(2, dtype=z.dtype))
        return s, ds, peak, ok

    @eqx.filter_jit
    def _batch(self, Z):
        return jax.vmap(self._value_and_jac)(Z)

    def evaluate(self, Z) -> dict:
        Z = np.atleast_2d(np.asarray(Z, dtype=np.float64))
        out = {"smooth": [], "jac": [], "peak": [], "ok": []}
        for lo in range(0, Z.shape[0], self.k):
            part = Z[lo:lo + self.k]
            h = part.shape[0]
            if h < self.k:
                part = np.concatenate([part, np.repeat(part[-1:], self.k - h, axis=0)])
            s, ds, peak, ok = jax.device_get(self._batch(jnp.asarray(part)))
            for key, v in zip(("smooth", "jac", "peak", "ok"), (s, ds, peak, ok)):
                out[key].append(np.asarray(v)[:h])
        return {k: np.concatenate(v) for k, v in out.items()}

    def batched_fn(self):
        """Chunk function for :func:`stariss_jax.analysis.batch.run_batch` (``batched=``): inputs
        ``P3_INPUTS`` (each (K,)); outputs as :meth:`evaluate`."""
        def call(chunk):
            Z = jnp.stack([chunk[P3_INPUTS[0]], chunk[P3_INPUTS[1]]], axis=1)
            s, ds, peak, ok = self._batch(Z)
            return {"smooth": s, "jac": ds, "peak": peak, "ok": ok}

        return call


def make_phase3_map(params, config, *, gain_path: str = "wobble.k_lag", refs=(6000.0, 0.5), coning_from=0.0,
                    tol=0.005, k: int = 2) -> Phase3Map:
    """The :class:`Phase3Map` of a Phase III case (``params``, ``config`` from ``phase3.load_phase3_case``)."""
    from stariss_jax.sim.model import get_path

    paths = (P3_AXES[0], gain_path)
    base = []
    for path in paths:
        try:
            v = np.asarray(get_path(params, path))
        except KeyError as exc:
            raise ValueError(f"field 'gain_path': {exc.args[0]}") from None
        if v.shape != () or not float(v) > 0:
            raise ValueError(f"design path '{path}': needs a positive scalar, got {v}")
        base.append(float(v))
    return Phase3Map(params=params, base=jnp.asarray(base), config=config, paths=paths,
                     refs=(float(refs[0]), float(refs[1])), coning_from=float(coning_from), tol=float(tol), k=int(k))


def run_phase3(settings: Phase3Settings, out, progress: bool = True) -> dict:
    """The Phase III map; writes ``report.md``, ``result.json``, ``map.csv``, ``sensitivity_map.png`` and
    ``map.zarr`` (dims ``ln_spin_rate_scale`` x ``ln_gain_scale``)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from stariss_jax.analysis.batch import grid_inputs, open_results

    for f in ("spin_min_rpm", "spin_max_rpm", "gain_min", "gain_max"):
        if not getattr(settings, f) > 0:
            raise ValueError(f"field '{f}': must be positive, got {getattr(settings, f)}")
    o = Outputs(out)
    name, params, config = settings.setup()
    ev = make_phase3_map(params, config, gain_path=settings.gain_path,
                         refs=(settings.moment_ref_Nm, settings.coning_ref_deg), coning_from=settings.coning_from,
                         tol=settings.tol, k=settings.chunk)
    spin0, gain0 = (float(b) for b in np.asarray(ev.base))
    zs = np.linspace(np.log(settings.spin_min_rpm * RPM / spin0), np.log(settings.spin_max_rpm * RPM / spin0),
                     settings.n_spin)
    zg = np.linspace(np.log(settings.gain_min), np.log(settings.gain_max), settings.n_gain)
    ins, axes = grid_inputs({P3_INPUTS[0]: zs, P3_INPUTS[1]: zg})
    batch_in(o, "map.zarr", ins, chunk_size=ev.k, grid_axes=axes, progress=progress,
             desc="sensitivity map (Phase III)", batched=ev.batched_fn(),
             attrs={"study": NAME, "case": name, "settings": json_safe(settings.as_dict())})
    ds = open_results(o.dir / "map.zarr")  # dims (ln_spin_rate_scale, ln_gain_scale, ...)
    refs = np.array(ev.refs)
    val = ds["smooth"].values * refs  # (n_spin, n_gain, 2) [N m, deg]
    peak = ds["peak"].values * refs
    jac = ds["jac"].values * refs[None, None, :, None]  # d obj / d (ln spin, ln gain)
    ok = ds["ok"].values

    flat = np.stack(np.meshgrid(zs, zg, indexing="ij"), axis=-1).reshape(-1, 2)
    pick = np.unique(np.linspace(0, flat.shape[0] - 1, max(settings.n_check, 0)).round().astype(int))
    rows, errs = [], []
    for j in pick:
        fd, ad, _ = fd_check(ev, flat[j], settings.fd_step, (0, 1))
        for m, oname in enumerate(("root moment", "coning")):
            err = float(np.linalg.norm(ad[m] - fd[m]) / max(np.linalg.norm(fd[m]), 1e-300))
            errs.append(err)
            rows.append([f"spin = {spin0 * np.exp(flat[j, 0]) / RPM:.4g} rpm, gain = {gain0 * np.exp(flat[j, 1]):.4g}",
                         oname, f"({ad[m, 0] * refs[m]:.6g}, {ad[m, 1] * refs[m]:.6g})",
                         f"({fd[m, 0] * refs[m]:.6g}, {fd[m, 1] * refs[m]:.6g})", err])
    fd_tol = 1e-4
    fd_max = max(errs) if errs else float("nan")  # n_check = 0: no check (the tests check independently)
    bound = settings.tol * refs
    smooth_ok = bool(np.all((val >= peak - 1e-9 * np.abs(peak)) & (val <= peak + bound * (1 + 1e-9))))
    checks = [("every simulation finished (state finite)", bool(ok.all())),
              (f"smooth peaks within [sampled peak, sampled peak + tol x ref] ({bound[0]:.3g} N m, "
               f"{bound[1]:.3g} deg)", smooth_ok),
              (f"AD gradients equal central differences (normwise relative error <= {fd_tol:g}; "
               f"{len(pick)} grid points)", bool(not errs or fd_max <= fd_tol))]
    passed = all(c for _, c in checks)

    SP, G = np.meshgrid(spin0 * np.exp(zs) / RPM, gain0 * np.exp(zg), indexing="ij")
    o.csv("map.csv", {"spin_rate_rpm": SP, settings.gain_path: G, "smooth_peak_root_moment_Nm": val[..., 0],
                      "smooth_peak_coning_deg": val[..., 1], "peak_root_moment_Nm": peak[..., 0],
                      "peak_coning_deg": peak[..., 1], "dM_dlnspin": jac[..., 0, 0], "dM_dlngain": jac[..., 0, 1],
                      "dC_dlnspin": jac[..., 1, 0], "dC_dlngain": jac[..., 1, 1], "ok": ok})
    fig, axs = plt.subplots(1, 2, figsize=(11, 4.2))
    for m, (ax, title, unit) in enumerate(zip(axs, ("smooth peak root moment (flexible appendage)",
                                                    f"smooth peak coning angle, t >= {settings.coning_from:g} s"),
                                              ("N m", "deg"))):
        if min(val.shape[:2]) >= 2:
            cs = ax.contourf(np.log(SP), np.log(G), val[..., m], levels=12, cmap="viridis")
            fig.colorbar(cs, ax=ax, label=unit)
        ax.quiver(np.log(SP), np.log(G), jac[..., m, 0], jac[..., m, 1], color="w", edgecolor="k", linewidth=0.4,
                  pivot="mid")
        ax.set_xlabel("ln(spin rate [rpm])")
        ax.set_ylabel(f"ln({settings.gain_path}), case {gain0:g}")
        ax.set_title(title, fontsize=9)
    fig.tight_layout()
    o.figure("sensitivity_map.png", fig)
    result = {"study": NAME, "formulation": "phase3", "case": name, "quick": settings.quick,
              "axes": list(ev.paths), "spin_rate_case_rpm": spin0 / RPM, "gain_case": gain0,
              "spin_rate_rpm": (spin0 * np.exp(zs) / RPM).tolist(), "gain": (gain0 * np.exp(zg)).tolist(),
              "smooth_peak_root_moment_Nm": val[..., 0].tolist(), "smooth_peak_coning_deg": val[..., 1].tolist(),
              "peak_root_moment_Nm": peak[..., 0].tolist(), "peak_coning_deg": peak[..., 1].tolist(),
              "gradient_ln": jac.tolist(), "fd_max_rel_error": fd_max, "fd_tolerance": fd_tol,
              "checks": {n: bool(c) for n, c in checks}, "checks_passed": passed,
              "settings": json_safe(settings.as_dict())}
    result["headline"] = (f"Phase III sensitivity map {settings.n_spin} x {settings.n_gain} (spin rate x "
                          f"{settings.gain_path}): peak root moment {val[..., 0].min():.5g}..{val[..., 0].max():.5g} "
                          f"N m, peak coning {val[..., 1].min():.4g}..{val[..., 1].max():.4g} deg; gradient check "
                          f"max rel. error {fd_max:.2e}; checks {'passed' if passed else 'FAILED'}")
    o.json("result.json", result)
    o.report(f"Study {NAME}: {name}" + (" (quick)" if settings.quick else ""), [
        ("What", __doc__.strip()),
        ("Settings", settings_md(settings)),
        ("Result", result["headline"] + "\n\n" + table_md(
            ["spin [rpm]", settings.gain_path, "smooth peak root moment [N m]", "sampled [N m]",
             "smooth peak coning [deg]", "sampled [deg]", "dM/dln spin", "dM/dln gain", "dC/dln spin",
             "dC/dln gain"],
            [[SP[a, b], G[a, b], val[a, b, 0], peak[a, b, 0], val[a, b, 1], peak[a, b, 1], *jac[a, b].ravel()]
             for a in range(SP.shape[0]) for b in range(SP.shape[1])])),
        ("Convergence", "Not an optimisation: one batch of the grid (chunks of "
         f"{ev.k} grid points, each a primal run and two forward-mode tangents, {config.n_steps} RK4 steps of "
         f"{config.dt:g} s)."),
        ("Checks", table_md(["point", "objective", "AD gradient (ln spin, ln gain)", "central difference",
                             "rel. error"], rows) + "\n\n" + table_md(["check", "passed"],
                                                                      [[n, "yes" if c else "NO"] for n, c in checks])),
    ])
    return result
