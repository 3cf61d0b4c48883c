"""Station formulations: one interface over the report's station models, so that the command line (``run``,
``params``, ``--set``, ``sweep``, ``sensitivity``, ``cases``) works on any case file.

A *formulation* is one station model with its own parameter tree, configuration and state: Phase I (rigid
station, report 4.1: :mod:`stariss_jax.sim.simulate`) and Phase II (flexible modal station, 4.2:
:mod:`stariss_jax.sim.phase2`) are registered here. Each :class:`Formulation` names its loader, its jittable
solve (returning an object with ``ts``, ``channels``, ``summary``, ``ok``), its summary keys, how its public
parameter paths map onto its tree, and its run and channel writer.

Which formulation a case file uses
----------------------------------
In this order (:func:`formulation_of`):

1. an explicit ``[case] formulation = "NAME"`` key (``"phase1"``, ``"phase2"``, ...); an unknown name is a
   ``CaseError`` naming ``case.formulation``;
2. the folder: a file in ``data/cases/<folder>/`` belongs to the formulation registered with that ``folder``
   (``data/cases/phase2/`` -> Phase II);
3. the formulation's ``detect(doc)`` test on the parsed TOML, in registration order (Phase II: the document has
   a ``[station_modes]`` table);
4. otherwise Phase I.

The built-in Phase II cases carry ``formulation = "phase2"`` explicitly. Built-in case names are found in
``data/cases/*.toml`` and in every sub-folder ``data/cases/*/*.toml`` (:func:`builtin_cases`), so
``stariss-jax run phase2-baseline`` and a future ``data/cases/phase3/NAME.toml`` are found by name.

Public parameter paths
----------------------
The command line speaks the case file's dotted paths (``acs.k_rate``, ``station.stiffness_scale``). Phase I's
are its ``Params`` tree. Phase II's ``Phase2Params`` nests the Phase I groups under ``base``: its public paths are
the Phase I ones (``acs.k_rate`` -> ``base.acs.k_rate``) except the groups the formulation owns
(``station.*`` -> the modal station :class:`~stariss_jax.multibody.modal_station.StationModesParams`,
``fixed_flex.*`` -> the flexible fixed appendages); the Phase I ``station`` group (the undeformed station's rigid
properties, derived at load from the nodes) is not a public path of Phase II.

Adding a formulation (e.g. Phase III, :mod:`stariss_jax.sim.phase3`) is one :func:`register` call, at the end of
this module or in the formulation's own module (imported here so that the registry is complete)::

    from stariss_jax.sim import phase3
    register(Formulation(
        name="phase3", description="spinning flexible station, hybrid coordinates (report 4.3)",
        folder="phase3",                                   # data/cases/phase3/*.toml are its built-ins
        detect=lambda doc: "spin" in doc,                  # optional: a table only its case files have
        load=nested_loader(phase3.load_phase3_case),       # (name, params, config, doc) -> Case
        solve=solve_from(phase3.simulate, phase3.summary), # (params, config) -> .ts .channels .summary .ok
        scalar_keys=phase3.SCALAR_KEYS,                    # extra scalar summary keys (objectives)
        owned_groups=("station", "spin"),                  # public groups of its own; the rest -> "base.*"
    ))

Everything else has defaults that suit a formulation whose params are ``(base: Params, <own groups>)`` and whose
config is ``(base: Config, <static choices>)`` as in Phase II: path mapping and schema (:func:`nested_paths`),
``--set config.KEY`` (applied to ``config.base``), the run (one compiled whole run, :func:`run_whole`) and the
writer (Phase I's :func:`stariss_jax.sim.run.write_outputs`, every channel the run has). A formulation of another
shape passes its own ``tree_path``, ``schema``, ``base_config``/``with_base_config``, ``run`` or ``write``.
"""

from __future__ import annotations

import dataclasses
import hashlib
import sys
import time
from pathlib import Path
from typing import Callable, NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from stariss_jax.params_spec import ParamSpec, spec_tree
from stariss_jax.paths import cases_dir
from stariss_jax.sim import case as case_mod
from stariss_jax.sim.case import Case, CaseError
from stariss_jax.sim.model import get_path as _tree_get
from stariss_jax.sim.model import set_path as _tree_set


@dataclasses.dataclass(frozen=True)
class Formulation:
    """One station model as the command line sees it.

    Attributes:
        name: the ``[case] formulation`` value (``"phase1"``, ``"phase2"``, ...).
        description: one line.
        load: ``load(path) -> Case`` (:class:`stariss_jax.sim.case.Case`: name, path, params, config, doc,
            sha256) for a case file path.
        solve: ``solve(params, config)``, pure in ``params`` (jit with ``config`` static, vmap, grad), returning
            an object with ``ts``, ``channels``, ``summary`` (dict) and ``ok``.
        folder: sub-folder of ``data/cases/`` holding its built-in cases (``None``: ``data/cases/`` itself).
        detect: ``detect(doc) -> bool`` on the parsed TOML, for files without a ``formulation`` key.
        scalar_keys: scalar summary keys beyond Phase I's :data:`stariss_jax.sim.summary.SCALAR_KEYS`.
        owned_groups: public path groups of its own tree (the others map to ``base.<path>``; see the module
            docstring); ignored when ``tree_path`` is given.
        tree_path: public dotted path -> path in the params tree (default :func:`nested_paths`).
        schema: ``schema(params) -> {public path: ParamSpec}`` (default: from ``owned_groups``).
        base_config / with_base_config: the Phase I ``Config`` inside the formulation's config, and a copy of the
            config with it replaced (for ``--set config.KEY``, ``--t-end``, ``--dt`` and the writer).
        run: ``run(params, config, progress) -> (ts, channels, summary, ok)`` (NumPy; summary with
            ``wall_time_s``, ``compile_time_s``, ``solver_ok``, ``failure_time_s``); default :func:`run_whole`.
        write: ``write(out_dir, case_name, config, ts, channels, summary, plots, *, case_file, case_sha256,
            overrides) -> dict`` (default: Phase I's writer fed with :attr:`base_config`).
        headline: summary keys printed by ``stariss-jax run`` beyond the common ones.
        config_keys: ``--set config.KEY`` keys of the formulation's own config (not of the Phase I ``Config``):
            key -> allowed values (Phase II: ``modal_solver``).
    """

    name: str
    description: str
    load: Callable
    solve: Callable
    folder: str | None = None
    detect: Callable[[dict], bool] | None = None
    scalar_keys: tuple = ()
    owned_groups: tuple = ()
    tree_path: Callable[[str], str] | None = None
    schema: Callable | None = None
    base_config: Callable = lambda config: config.base  # noqa: E731
    with_base_config: Callable = lambda config, base: config.replace(base=base)  # noqa: E731
    run: Callable | None = None
    write: Callable | None = None
    headline: tuple = ()
    config_keys: dict = dataclasses.field(default_factory=dict)

    # ---- paths
    def path_in_tree(self, path: str) -> str:
        if self.tree_path is not None:
            return self.tree_path(path)
        return nested_paths(self.owned_groups)(path)

    def get_path(self, params, path: str):
        return _tree_get(params, self.path_in_tree(path))

    def set_path(self, params, path: str, value):
        return _tree_set(params, self.path_in_tree(path), value)

    def param_schema(self, params) -> dict[str, ParamSpec]:
        if self.schema is not None:
            return self.schema(params)
        return nested_schema(params, self.owned_groups)

    def objectives(self) -> tuple:
        from stariss_jax.sim.summary import SCALAR_KEYS

        return tuple(SCALAR_KEYS) + tuple(self.scalar_keys)


_REGISTRY: dict[str, Formulation] = {}

#: The formulation of a case file that declares none and is matched by no folder or ``detect``.
DEFAULT = "phase1"


def register(form: Formulation) -> Formulation:
    """Add ``form`` to the registry (a second registration of the same name replaces the first)."""
    _REGISTRY[form.name] = form
    return form


def formulations() -> dict[str, Formulation]:
    """Registered formulations by name, in registration order."""
    return dict(_REGISTRY)


def get(name: str) -> Formulation:
    if name not in _REGISTRY:
        raise CaseError(f"field 'case.formulation': '{name}' is not a registered formulation ({sorted(_REGISTRY)})")
    return _REGISTRY[name]


# ------------------------------------------------------------------------------------------------ paths
def nested_paths(owned: tuple) -> Callable[[str], str]:
    """Public path -> tree path for params ``(base: Params, <owned groups>)``: ``owned.x`` stays, others get
    ``base.`` in front."""

    def tree_path(path: str) -> str:
        return path if path.split(".", 1)[0] in owned else f"base.{path}"

    return tree_path


def nested_schema(params, owned: tuple) -> dict[str, ParamSpec]:
    """Public path -> declaration for params ``(base: Params, <owned groups>)``: Phase I's paths of ``base``
    (except the groups named in ``owned``, which the formulation replaces) then the owned groups' leaves."""
    out = {k: v for k, v in case_mod.schema_for(params.base).items() if k.split(".", 1)[0] not in owned}
    for g in owned:
        sub = getattr(params, g, None)
        if sub is not None:
            out.update(spec_tree(sub, f"{g}."))
    return out


# ------------------------------------------------------------------------------------------------ case files
def builtin_cases() -> dict[str, Path]:
    """Built-in case names -> files: ``data/cases/*.toml`` and every ``data/cases/*/*.toml``."""
    root = cases_dir()
    found = {p.stem: p for p in sorted(root.glob("*.toml"))}
    for p in sorted(root.glob("*/*.toml")):
        found.setdefault(p.stem, p)
    return found


def resolve_case(name_or_path: str) -> Path:
    """Path of a built-in case name (any formulation's folder) or of a case file."""
    p = Path(name_or_path)
    if p.suffix == ".toml" and p.is_file():
        return p
    cases = builtin_cases()
    if name_or_path in cases:
        return cases[name_or_path]
    raise FileNotFoundError(f"case '{name_or_path}' is neither a file nor a built-in case ({', '.join(cases)})")


def _read(path: Path) -> dict:
    try:
        return tomllib.loads(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise CaseError(f"{path}: not UTF-8 text (TOML files are UTF-8): {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise CaseError(f"{path}: malformed TOML: {exc}") from exc


def formulation_of(doc: dict, path: Path | None = None) -> Formulation:
    """The formulation of a parsed case document (module docstring: key, folder, detect, default)."""
    declared = doc.get("case", {}).get("formulation") if isinstance(doc.get("case"), dict) else None
    if declared is not None:
        if not isinstance(declared, str):
            raise CaseError(f"field 'case.formulation': expected a name, got {declared!r}")
        return get(declared)
    if path is not None:
        try:
            rel = Path(path).resolve().parent.relative_to(cases_dir().resolve())
        except ValueError:
            rel = None
        if rel is not None and len(rel.parts) == 1:
            for f in _REGISTRY.values():
                if f.folder == rel.parts[0]:
                    return f
    for f in _REGISTRY.values():
        if f.detect is not None and f.detect(doc):
            return f
    return get(DEFAULT)


def load(name_or_path: str) -> tuple[Formulation, Case]:
    """``(formulation, case)`` of a built-in case name or a case file path."""
    path = resolve_case(name_or_path)
    form = formulation_of(_read(path), path)
    return form, form.load(path)


def nested_loader(load_fn: Callable) -> Callable[[Path], Case]:
    """A ``Formulation.load`` from a loader returning ``(name, params, config, doc)`` with ``doc["sha256"]``
    (as :func:`stariss_jax.sim.phase2.load_phase2_case`)."""

    def load_path(path: Path) -> Case:
        name, params, config, doc = load_fn(str(path))
        sha = doc.get("sha256") or hashlib.sha256(Path(path).read_bytes()).hexdigest()
        return Case(name, Path(path), params, config, doc, sha256=sha)

    return load_path


class Solved(NamedTuple):
    """What ``Formulation.solve`` returns when built by :func:`solve_from`."""

    ts: jax.Array
    states: object
    channels: dict
    summary: dict
    ok: jax.Array


def solve_from(simulate: Callable, summary: Callable) -> Callable:
    """A ``Formulation.solve`` from ``simulate(params, config) -> (ts, ys, channels)`` and ``summary(ts,
    channels, t_acquire) -> dict`` (the form of :func:`stariss_jax.sim.phase2.simulate` and
    :func:`~stariss_jax.sim.phase2.summary`); ``t_acquire`` from ``config.base``; ``ok`` = every saved state
    finite."""

    def solve(params, config):
        ts, ys, ch = simulate(params, config)
        ok = jnp.all(jnp.stack([jnp.all(jnp.isfinite(a)) for a in jax.tree_util.tree_leaves(ys)]))
        return Solved(ts, ys, ch, summary(ts, ch, config.base.t_acquire), ok)

    return solve


# ------------------------------------------------------------------------------------------------ overrides
def spec_of(form: Formulation, params, path: str, use: str) -> ParamSpec:
    """The declaration of public ``path`` (as :func:`stariss_jax.sim.case.spec_of`, for any formulation)."""
    return case_mod.spec_in(form.param_schema(params), path, use)


def describe_params(form: Formulation, params) -> list[tuple[str, object, ParamSpec]]:
    """(public path, value as nested list, declaration) for every leaf."""
    return [(p, np.asarray(form.get_path(params, p)).tolist(), sp) for p, sp in form.param_schema(params).items()]


def set_config(form: Formulation, config, table: dict):
    """``config`` with the Phase I ``[config]`` keys of ``table`` applied (checked as in a case file)."""
    if form.name == "phase1":
        return case_mod._config_from(table, config)
    own = {k: v for k, v in table.items() if k in form.config_keys}
    for k, v in own.items():
        if v not in form.config_keys[k]:
            raise CaseError(f"field 'config.{k}': {v!r} not one of {form.config_keys[k]}")
        config = dataclasses.replace(config, **{k: v})
    table = {k: v for k, v in table.items() if k not in own}
    if not table:
        return config
    return form.with_base_config(config, case_mod._config_from(table, form.base_config(config)))


def apply_overrides(form: Formulation, params, config, assignments: list[str]):
    """``--set PATH=VALUE`` for any formulation (as :func:`stariss_jax.sim.case.apply_overrides`)."""
    if form.name == "phase1":
        return case_mod.apply_overrides(params, config, assignments)
    for item in assignments:
        if "=" not in item:
            raise CaseError(f"--set '{item}': expected PATH=VALUE")
        path, raw = (s.strip() for s in item.split("=", 1))
        try:
            val = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            val = raw
        if path.startswith("config."):
            config = set_config(form, config, {path.split(".", 1)[1]: val})
            continue
        spec = spec_of(form, params, path, "--set")
        if isinstance(val, (int, float, list)) and not isinstance(val, bool):
            val = {"value": val, "unit": "" if spec.unit == "1" else spec.unit}
        arr = case_mod._convert(path, val, spec, np.shape(form.get_path(params, path)))
        params = form.set_path(params, path, arr)
    return params, config


def with_times(form: Formulation, config, t_end: float | None = None, dt: float | None = None):
    """``config`` with a new horizon and/or step (``--t-end``, ``--dt``), validated."""
    kw = {k: float(v) for k, v in (("t_end", t_end), ("dt", dt)) if v is not None}
    if not kw:
        return config
    if form.name == "phase1":
        new = config.replace(**kw)
        case_mod._validate_config(new)
        return new
    base = form.base_config(config).replace(**kw)
    case_mod._validate_config(base)
    return form.with_base_config(config, base)


# ------------------------------------------------------------------------------------------------ runs
_JITTED: dict[str, Callable] = {}


def jitted_solve(form: Formulation) -> Callable:
    """``form.solve`` jitted with the config static (one compiled program per formulation and config)."""
    if form.name not in _JITTED:
        _JITTED[form.name] = jax.jit(form.solve, static_argnums=1)
    return _JITTED[form.name]


_COMPILED: dict = {}


def compiled_solve(form: Formulation, params, config) -> Callable:
    """``form.solve`` compiled ahead of time for ``config`` and the structure and shapes of ``params``; returns
    ``run(params)``. Kept per process, so that a second run of the same case structure does not compile again."""
    leaves, tree = jax.tree_util.tree_flatten(params)
    key = (form.name, config, tree, tuple((np.shape(a), str(jnp.asarray(a).dtype)) for a in leaves))
    if key not in _COMPILED:
        _COMPILED[key] = jitted_solve(form).lower(params, config).compile()
    return _COMPILED[key]


def run_whole(form: Formulation, params, config, progress: bool = True):
    """The whole run as one compiled program (compiled ahead of time so that the compilation is timed apart).

    Returns ``(ts, channels, summary, ok)`` with NumPy arrays, as :func:`stariss_jax.sim.run.run_case` does.
    """
    say = (lambda msg: print(msg, file=sys.stderr, flush=True)) if progress else (lambda msg: None)
    start = time.perf_counter()
    say("compiling the simulation ...")
    compiled = compiled_solve(form, params, config)
    compile_s = time.perf_counter() - start
    say(f"compiled in {compile_s:.1f} s")
    sol = compiled(params)
    ts = np.asarray(sol.ts)
    ch = {k: np.asarray(v) for k, v in sol.channels.items()}
    summ = {k: np.asarray(v) for k, v in sol.summary.items()}
    ok = bool(sol.ok)
    t_fail = None
    if not ok:
        rows = np.ones(ts.shape, dtype=bool)
        for v in ch.values():
            rows &= np.all(np.isfinite(np.asarray(v, dtype=float).reshape(len(ts), -1)), axis=1)
        bad = np.flatnonzero(~rows)
        keep = int(bad[0]) if bad.size else len(ts)
        t_fail = float(ts[min(keep, len(ts) - 1)])
        ts, ch = ts[:keep], {k: v[:keep] for k, v in ch.items()}
    summ["wall_time_s"] = time.perf_counter() - start
    summ["compile_time_s"] = compile_s
    summ["solver_ok"] = ok
    summ["failure_time_s"] = t_fail
    return ts, ch, summ, ok


def run(form: Formulation, params, config, progress: bool = True):
    """Run a loaded case as ``stariss-jax run`` does: ``(ts, channels, summary, ok)``."""
    if form.run is not None:
        return form.run(params, config, progress)
    return run_whole(form, params, config, progress)


def write_outputs(form: Formulation, out_dir, case_name: str, config, ts, ch: dict, summ: dict, plots: bool = True,
                  **kw) -> dict:
    """summary.json, timeseries.npz/.csv (every channel of the run) and plots, atomically."""
    if form.write is not None:
        return form.write(out_dir, case_name, config, ts, ch, summ, plots, **kw)
    from stariss_jax.sim.run import write_outputs as write_phase1

    base = config if form.name == "phase1" else form.base_config(config)
    summary = write_phase1(out_dir, case_name, base, ts, ch, summ, plots, **kw)
    if form.name != "phase1":
        summary["formulation"] = form.name
        from stariss_jax.outputs import write_json_atomic

        write_json_atomic(Path(out_dir) / "summary.json", summary)
    return summary


def sweep(form: Formulation, params, config, path: str, values) -> dict:
    """One compiled run over ``values`` of public ``path`` (batched summaries and ``"ok"``), any formulation."""
    values = jnp.asarray(values, dtype=jnp.float64)

    @jax.jit
    def batch(vals, p):
        # one compiled program; Phase I's members run vmapped (analysis.sweep does the same), the others in
        # sequence (lax.map): vmapping Phase II's channels (a vmap over time inside the batch vmap) trips an XLA
        # layout check of a doubly batched dot (jax 0.4 CPU, "hlo verifier: Expected instruction to have shape")
        one = lambda v: form.solve(form.set_path(p, path, v), config)  # noqa: E731
        return jax.vmap(one)(vals) if form.name == "phase1" else jax.lax.map(one, vals)

    sols = batch(values, params)
    out = dict(sols.summary)
    out["ok"] = sols.ok
    return out


def sensitivity(form: Formulation, params, config, objective: str, paths: list[str]):
    """``(value, {path: gradient})`` of a scalar summary key by reverse-mode AD, any formulation."""
    if objective not in form.objectives():
        raise KeyError(f"objective '{objective}' is not a scalar summary key (one of {list(form.objectives())})")

    def f(values):
        p = params
        for path, v in zip(paths, values):
            p = form.set_path(p, path, v)
        return form.solve(p, config).summary[objective]

    val, grads = jax.jit(jax.value_and_grad(f))([form.get_path(params, p) for p in paths])
    return val, dict(zip(paths, grads))


# ------------------------------------------------------------------------------------------------ registry
def _phase1_load(path: Path) -> Case:
    return case_mod.load_case(str(path))


def _phase1_solve(params, config):
    from stariss_jax.sim.simulate import simulate

    return simulate(params, config)


def _phase1_run(params, config, progress):
    from stariss_jax.sim.run import run_case

    return run_case(params, config, progress=progress)


def _phase2_solve(params, config):
    from stariss_jax.sim import phase2

    return phase2.solve(params, config)


def _phase2_load(path: Path) -> Case:
    from stariss_jax.sim import phase2

    case = nested_loader(phase2.load_phase2_case)(path)
    case_mod.check_consistent(case.params.base, case.config.base)
    return case


register(Formulation(
    name="phase1", description="rigid station, arrays on 2-DOF drivers (report 4.1)", load=_phase1_load,
    solve=_phase1_solve, tree_path=lambda p: p, schema=case_mod.schema_for, base_config=lambda c: c,
    with_base_config=lambda c, base: base, run=_phase1_run,
))
register(Formulation(
    name="phase2", description="flexible modal station, arrays on drivers at nodes (report 4.2)",
    load=_phase2_load, solve=_phase2_solve, folder="phase2", detect=lambda doc: "station_modes" in doc,
    scalar_keys=("max_sensed_pointing_error_deg", "rms_sensed_pointing_error_deg",
                 "max_sensed_pointing_error_after_acquisition_deg", "max_station_modal_coordinate"),
    owned_groups=("station", "fixed_flex"),
    headline=("max_sensed_pointing_error_deg", "rms_sensed_pointing_error_deg", "max_station_modal_coordinate"),
    config_keys={"modal_solver": ("rk4", "nastran3")},
))
