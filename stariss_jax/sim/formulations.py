"""Station formulations: one interface over the report's station models, so that the command line (``run``,
``params``, ``--set``, ``sweep``, ``sensitivity``, ``cases``) works on any case file.

A *formulation* is one station model with its own parameter tree, configuration and state: Phase I (rigid
station, report 4.1: :mod:`stariss_jax.sim.simulate`), Phase II (flexible modal station, 4.2:
:mod:`stariss_jax.sim.phase2`) and Phase III (spinning flexible station, 4.3: :mod:`stariss_jax.sim.phase3`;
its own paths, a derived step count and a traced ``dt``: see the section at the end of this module) are
registered here. Each :class:`Formulation` names its loader, its jittable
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

Adding a formulation is one :func:`register` call, at the end of this module or in the formulation's own module
(imported here so that the registry is complete)::

    from stariss_jax.sim import phase4
    register(Formulation(
        name="phase4", description="...",
        folder="phase4",                                   # data/cases/phase4/*.toml are its built-ins
        detect=lambda doc: "rotor" in doc,                 # optional: a table only its case files have
        load=nested_loader(phase4.load_phase4_case),       # (name, params, config, doc) -> Case
        solve=solve_from(phase4.simulate, phase4.summary), # (params, config) -> .ts .channels .summary .ok
        scalar_keys=phase4.SCALAR_KEYS,                    # extra scalar summary keys (objectives)
        owned_groups=("station", "rotor"),                 # public groups of its own; the rest -> "base.*"
    ))

Everything else has defaults that suit a formulation whose params are ``(base: Params, <own groups>)`` and whose
config is ``(base: Config, <static choices>)`` as in Phase II: path mapping and schema (:func:`nested_paths`),
``--set config.KEY`` (applied to ``config.base``), the run (one compiled whole run, :func:`run_whole`) and the
writer (Phase I's :func:`stariss_jax.sim.run.write_outputs`, every channel the run has). A formulation of another
shape passes its own ``tree_path``, ``schema``, ``base_config``/``with_base_config``, ``run`` or ``write``.

Hooks, not names (issue 10: a new formulation is data plus one module)
----------------------------------------------------------------------
No code outside a registration compares with a formulation's name (tests/test_layering.py greps the package;
the one-formulation design studies of ``analysis/studies/`` excepted). What differs between formulations is a
field of its :class:`Formulation`; Phase I, whose params and config are the Phase I trees themselves, passes its
own: ``configure`` (``--set config.KEY``: the case loader's ``[config]`` reader), ``times`` (``--t-end``/``--dt``,
validated), ``overrides`` (``--set``: :func:`stariss_jax.sim.case.apply_overrides`), ``write`` (its writer, no
``formulation`` key), ``run`` (the chunked :func:`stariss_jax.sim.run.run_case` with its progress bar),
``sweep``/``sensitivity`` (:mod:`stariss_jax.sim.param_sweep`, the one implementation, which
:mod:`stariss_jax.analysis.sweep`/:mod:`~stariss_jax.analysis.sensitivity` re-export) and ``check_step``.

The step check and failed runs: :func:`run` calls the formulation's ``check_step`` and ``member_note`` before
running (:func:`refuse_invalid`; Phase I: RK4's limit of the declared modes and lags,
:func:`stariss_jax.sim.stability.check_step`, for ``solver = "rk4"``; Phase II:
:func:`stariss_jax.sim.phase2.check_step`, Phase I's rates of the base, the station modes when RK4 integrates
them, the flexible fixed appendages' modes; Phase III: :func:`~stariss_jax.sim.stability.check_step_phase3`,
station and appendage modes with the geometric stiffness at the spin rate, the wobble damper's motor lag and
steering gain, the spin, and the slack-string limit of :func:`~stariss_jax.sim.phase3.spin_validity`),
``stariss-jax batch`` calls them at the extremes of every grid axis and ``stariss-jax sweep`` for every member
(:func:`sweep_notes`: a step too large for every member is refused, a member past the step bound or the
validity limit is run and marked ``"valid": false`` with the reason). A failed :func:`run_whole` (Phase II and III)
keeps the finite output rows, summarises them with the formulation's ``summarize`` and reports the end of the
first non-finite step with its ``failure_time`` (Phase III; Phase II: the first non-finite output row), as Phase
I's chunked run does. ``stariss-jax batch`` runs any formulation (:func:`stariss_jax.analysis.batch.
formulation_batch`: its ``solve``, its public paths, its scalar keys, ``vmap`` or ``lax.map`` by ``batch``).
"""

from __future__ import annotations

import dataclasses
import functools
import hashlib
import sys
import time
from pathlib import Path
from typing import Callable, NamedTuple

import equinox as eqx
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
        configure: ``configure(config, table) -> config`` for a config without a Phase I ``base`` (replaces
            ``config_keys``/``base_config`` in :func:`set_config`; Phase III).
        times: ``times(config, t_end, dt) -> config`` for ``--t-end``/``--dt`` (replaces the ``base`` route of
            :func:`with_times`; Phase III derives its step count).
        split_config: ``split_config(config) -> (static, traced)`` with ``static.merge(traced)`` the config again:
            the values in ``traced`` (a dict of arrays, e.g. the step ``dt``) are passed to the compiled program as
            arguments, so changing them does not recompile (:func:`jitted_solve`, :func:`sweep`,
            :func:`sensitivity`). ``None``: everything static.
        batch: how :func:`sweep` batches its members: ``"vmap"`` (one vectorised program) or ``"map"``
            (``lax.map``: one compiled program, members in sequence; Phase II).
        default_objective: summary keys ``sweep`` prints when no ``--objective`` is given (the first present).
        own_objectives: the objectives are :attr:`scalar_keys` only (the summary does not extend Phase I's).
        sweep_plot: summary keys that ``sweep`` plots against the swept value (``sweep.png``), when present.
        overrides: ``overrides(params, config, assignments) -> (params, config)``: its own ``--set PATH=VALUE``
            (replaces :func:`apply_overrides`' generic route; Phase I).
        sweep: ``sweep(params, config, path, values) -> dict`` (batched summaries and ``"ok"``): its own batched
            run (replaces :func:`sweep`'s; Phase I: :func:`stariss_jax.analysis.sweep.sweep`).
        sensitivity: ``sensitivity(params, config, objective, paths) -> (value, {path: gradient})`` (replaces
            :func:`sensitivity`'s; Phase I: :func:`stariss_jax.analysis.sensitivity.sensitivity`).
        check_step: ``check_step(params, config)``: raises
            :class:`~stariss_jax.sim.stability.StepTooLargeError` (naming the mode, its frequency and the largest
            safe step) for a fixed step above RK4's stability limit; :func:`run` calls it before every run
            (:func:`refuse_invalid`), ``stariss-jax batch`` at the extremes of every grid axis and ``stariss-jax
            sweep`` for every member (:func:`sweep_notes`: refused when no member passes, else the failing
            members are marked). ``None``: no check. Phase I: :func:`stariss_jax.sim.stability.check_step` (for
            ``solver = "rk4"``); Phase II: :func:`stariss_jax.sim.phase2.check_step`; Phase III:
            :func:`stariss_jax.sim.stability.check_step_phase3`.
        member_note: ``member_note(params, config) -> str | None``: why a configuration is outside the model's
            validity (``None``: valid); :func:`run` and ``stariss-jax batch`` refuse it (a ``CaseError`` with the
            note, :func:`refuse_invalid`), ``stariss-jax sweep`` runs every member and marks those rows
            ``"valid": false`` with the note (Phase III: a string of an appendage slack at that spin rate,
            :func:`stariss_jax.sim.phase3.spin_validity`).
        summarize: ``summarize(ts, channels, config) -> dict``: the summary of a run's channels, so that
            :func:`run_whole` summarises the finite part of a failed run (``None``: the solve's summary is kept).
        failure_time: ``failure_time(params, config, y, t) -> float``: the end time [s] of the first non-finite
            step after the last finite saved state ``y`` at ``t`` (:func:`run_whole` reports a failure to one step;
            ``None``: to one output interval).
        params_type: ``params_type() -> type``: the class of its params tree (Phase I: ``Params``), whose fields
            and their declarations ``docs/parameters.md`` tables (:mod:`stariss_jax.sim.param_docs`); a function,
            so that the formulation's module is imported only when asked.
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
    configure: Callable | None = None
    times: Callable | None = None
    split_config: Callable | None = None
    batch: str = "map"
    default_objective: tuple = ("max_pointing_error_deg",)
    own_objectives: bool = False
    sweep_plot: tuple = ()
    overrides: Callable | None = None
    sweep: Callable | None = None
    sensitivity: Callable | None = None
    check_step: Callable | None = None
    member_note: Callable | None = None
    summarize: Callable | None = None
    failure_time: Callable | None = None
    params_type: Callable[[], type] | None = None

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

        if self.own_objectives:
            return tuple(self.scalar_keys)
        return tuple(SCALAR_KEYS) + tuple(self.scalar_keys)

    # ---- static / traced configuration
    def split(self, config):
        """``(static, traced)`` (:attr:`split_config`; everything static by default)."""
        return (config, {}) if self.split_config is None else self.split_config(config)

    def merge(self, static, traced: dict):
        return static if not traced else static.merge(traced)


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
    """``config`` with the ``[config]`` keys of ``table`` applied (checked as in a case file): the formulation's
    :attr:`~Formulation.configure`, or its :attr:`~Formulation.config_keys` and the Phase I keys of its base."""
    if form.configure is not None:
        return form.configure(config, table)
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
    """``--set PATH=VALUE`` for any formulation (as :func:`stariss_jax.sim.case.apply_overrides`; a formulation
    with :attr:`~Formulation.overrides` applies them itself)."""
    if form.overrides is not None:
        return form.overrides(params, config, assignments)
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
    if form.times is not None:
        return form.times(config, kw.get("t_end"), kw.get("dt"))
    base = form.base_config(config).replace(**kw)
    case_mod._validate_config(base)
    return form.with_base_config(config, base)


# ------------------------------------------------------------------------------------------------ runs
_JITTED: dict[str, Callable] = {}


def jitted_solve(form: Formulation) -> Callable:
    """``form.solve`` jitted as ``solve(params, traced, static)``: the static half of the config
    (:meth:`Formulation.split`) is a compile-time constant, its traced values (e.g. Phase III's ``dt``) and the
    parameters are arguments (one compiled program per formulation and static config)."""
    if form.name not in _JITTED:
        def _solve_split(params, traced, static):
            return form.solve(params, form.merge(static, traced))

        _JITTED[form.name] = jax.jit(_solve_split, static_argnums=2)
    return _JITTED[form.name]


_COMPILED: dict = {}


def compiled_solve(form: Formulation, params, config) -> Callable:
    """``form.solve`` compiled ahead of time for the static half of ``config`` and the structure and shapes of
    ``params``; returns ``run(params)``. Kept per process, so that a second run of the same case structure (or of
    another traced value such as Phase III's ``dt``) does not compile again."""
    static, traced = form.split(config)
    leaves, tree = jax.tree_util.tree_flatten(params)
    key = (form.name, static, tree, tuple((np.shape(a), str(jnp.asarray(a).dtype)) for a in leaves))
    if key not in _COMPILED:
        from stariss_jax.compilation_cache import compile_lowered

        _COMPILED[key] = compile_lowered(jitted_solve(form).lower(params, traced, static))
    compiled = _COMPILED[key]
    return lambda p: compiled(p, traced)


def run_whole(form: Formulation, params, config, progress: bool = True):
    """The whole run as one compiled program (compiled ahead of time so that the compilation is timed apart).

    Returns ``(ts, channels, summary, ok)`` with NumPy arrays, as :func:`stariss_jax.sim.run.run_case` does. A
    failed run (a non-finite state) keeps the output rows before the first non-finite one; ``failure_time_s`` is
    the end of the first non-finite step when the formulation has :attr:`~Formulation.failure_time` (else the
    time of the first non-finite output row), and the summary is that of the finite part when it has
    :attr:`~Formulation.summarize` (as Phase I's :func:`~stariss_jax.sim.run.run_case`).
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
        if form.failure_time is not None and 0 < keep:
            y_last = jax.tree_util.tree_map(lambda a: a[keep - 1], sol.states)
            if all(bool(jnp.all(jnp.isfinite(a))) for a in jax.tree_util.tree_leaves(y_last)):
                t_fail = float(form.failure_time(params, config, y_last, float(ts[keep - 1])))
        ts, ch = ts[:keep], {k: v[:keep] for k, v in ch.items()}
        if form.summarize is not None:
            summ = ({k: np.asarray(v) for k, v in form.summarize(ts, ch, config).items()} if keep else {})
    summ["wall_time_s"] = time.perf_counter() - start
    summ["compile_time_s"] = compile_s
    summ["solver_ok"] = ok
    summ["failure_time_s"] = t_fail
    return ts, ch, summ, ok


def refuse_invalid(form: Formulation, params, config) -> None:
    """Refuse one configuration before anything is compiled: a fixed step above RK4's stability limit
    (:attr:`Formulation.check_step`, :class:`~stariss_jax.sim.stability.StepTooLargeError`), then a case outside
    the model's validity (:attr:`Formulation.member_note`, a :class:`~stariss_jax.sim.case.CaseError` with its
    sentence; Phase III: a string slack at the spin rate). :func:`run` and ``stariss-jax batch`` (at the extremes
    of every grid axis) call it; a ``sweep`` marks such members instead (:func:`sweep_notes`)."""
    if form.check_step is not None:
        form.check_step(params, config)
    if form.member_note is not None:
        why = form.member_note(params, config)
        if why is not None:
            raise CaseError(why)


def sweep_notes(form: Formulation, params, config, path: str, batch) -> list[str | None]:
    """Per member of a sweep over public ``path`` (``batch``: the values, leading axis = members, each of the
    leaf's shape), ``None`` when the member is valid, else why not: its fixed step above RK4's stability limit
    (the message of :attr:`Formulation.check_step` for that member: the bound may depend on the swept value, e.g.
    a stiffness scale or a lag) and/or the formulation's :attr:`~Formulation.member_note` (Phase III: a slack
    string). Host-side, concrete values, nothing compiled.

    Raises:
        StepTooLargeError: when the step is too large for every member (the bound does not depend on the swept
            value, or every value is past it): the sweep is refused as ``run`` would refuse the case.
    """
    from stariss_jax.sim.stability import StepTooLargeError

    notes, refused = [], []
    for value in batch:
        member = form.set_path(params, path, np.asarray(value))
        why = []
        if form.check_step is not None:
            try:
                form.check_step(member, config)
            except StepTooLargeError as exc:
                refused.append(exc)
                why.append(f"step not stable for this member: {exc}")
        if form.member_note is not None:
            note = form.member_note(member, config)
            if note is not None:
                why.append(note)
        notes.append("; ".join(why) if why else None)
    if refused and len(refused) == len(notes):
        raise StepTooLargeError(f"every member of the sweep over {path}: {refused[0]}") from refused[0]
    return notes


def run(form: Formulation, params, config, progress: bool = True):
    """Run a loaded case as ``stariss-jax run`` does: ``(ts, channels, summary, ok)``; the case is checked first
    (:func:`refuse_invalid`: a too-large fixed step or a case outside the model's validity is refused before
    anything is compiled)."""
    refuse_invalid(form, params, config)
    if form.run is not None:
        return form.run(params, config, progress)
    return run_whole(form, params, config, progress)


def write_outputs(form: Formulation, out_dir, case_name: str, config, ts, ch: dict, summ: dict, plots: bool = True,
                  **kw) -> dict:
    """summary.json, timeseries.npz/.csv (every channel of the run) and plots, atomically."""
    if form.write is not None:
        return form.write(out_dir, case_name, config, ts, ch, summ, plots, **kw)
    from stariss_jax.outputs import write_json_atomic
    from stariss_jax.sim.run import write_outputs as write_phase1

    summary = write_phase1(out_dir, case_name, form.base_config(config), ts, ch, summ, plots, **kw)
    summary["formulation"] = form.name
    write_json_atomic(Path(out_dir) / "summary.json", summary)
    return summary


def sweep(form: Formulation, params, config, path: str, values) -> dict:
    """One compiled run over ``values`` of public ``path`` (batched summaries and ``"ok"``), any formulation (its
    own :attr:`Formulation.sweep` when it has one)."""
    if form.sweep is not None:
        return form.sweep(params, config, path, values)
    values = jnp.asarray(values, dtype=jnp.float64)
    static, traced = form.split(config)

    @jax.jit
    def _sweep_batch(vals, p, tr):
        # one compiled program; Phase I's and Phase III's members run vmapped (analysis.sweep does the same for
        # Phase I), Phase II's in sequence (lax.map, Formulation.batch): vmapping Phase II's channels (a vmap over
        # time inside the batch vmap) tripped an XLA layout check of a doubly batched dot (jax 0.4 CPU, "hlo
        # verifier: Expected instruction to have shape"); Phase III's channels are traced with fused small
        # products (stariss_jax.fusion), which vmap
        one = lambda v: form.solve(form.set_path(p, path, v), form.merge(static, tr))  # noqa: E731
        return jax.vmap(one)(vals) if form.batch == "vmap" else jax.lax.map(one, vals)

    sols = _sweep_batch(values, params, traced)
    out = dict(sols.summary)
    out["ok"] = sols.ok
    return out


def sensitivity(form: Formulation, params, config, objective: str, paths: list[str]):
    """``(value, {path: gradient})`` of a scalar summary key by reverse-mode AD, any formulation (its own
    :attr:`Formulation.sensitivity` when it has one)."""
    if form.sensitivity is not None:
        return form.sensitivity(params, config, objective, paths)
    if objective not in form.objectives():
        raise KeyError(f"objective '{objective}' is not a scalar summary key (one of {list(form.objectives())})")

    static, traced = form.split(config)

    def f(values, tr):
        p = params
        for path, v in zip(paths, values):
            p = form.set_path(p, path, v)
        return form.solve(p, form.merge(static, tr)).summary[objective]

    val, grads = jax.jit(jax.value_and_grad(f))([form.get_path(params, p) for p in paths], traced)
    return val, dict(zip(paths, grads))


# ------------------------------------------------------------------------------------------------ registry
def _phase1_load(path: Path) -> Case:
    return case_mod.load_case(str(path))


def _phase1_solve(params, config):
    from stariss_jax.sim.simulate import simulate

    return simulate(params, config)


def _phase1_run(params, config, progress):
    from stariss_jax.sim.run import run_case

    return run_case(params, config, progress=progress, check=False)  # checked by run() (_phase1_check_step)


def _phase1_check_step(params, config):
    """RK4's step check of the declared rates (:func:`stariss_jax.sim.stability.check_step`), for the fixed-step
    solver only (the adaptive solvers choose their own step)."""
    from stariss_jax.sim.stability import check_step

    if config.solver == "rk4":
        check_step(params, config)


def _phase1_times(config, t_end, dt):
    new = config.replace(**{k: v for k, v in (("t_end", t_end), ("dt", dt)) if v is not None})
    case_mod._validate_config(new)
    return new


def _phase1_write(out_dir, case_name: str, config, ts, ch: dict, summ: dict, plots: bool = True, **kw) -> dict:
    from stariss_jax.sim.run import write_outputs

    return write_outputs(out_dir, case_name, config, ts, ch, summ, plots, **kw)


def _phase1_sweep(params, config, path, values):
    """Phase I's sweep: :func:`stariss_jax.sim.param_sweep.sweep` (one ``vmap`` over the jitted simulation)."""
    from stariss_jax.sim.param_sweep import sweep as phase1_sweep

    return phase1_sweep(params, config, path, values)


def _phase1_sensitivity(params, config, objective, paths):
    """Phase I's sensitivity: :func:`stariss_jax.sim.param_sweep.sensitivity` (reverse mode)."""
    from stariss_jax.sim.param_sweep import sensitivity as phase1_sensitivity

    return phase1_sensitivity(params, config, objective, paths)


def _phase2_solve(params, config):
    from stariss_jax.sim import phase2

    return phase2.solve(params, config)


def _phase2_load(path: Path) -> Case:
    from stariss_jax.sim import phase2

    case = nested_loader(phase2.load_phase2_case)(path)
    case_mod.check_consistent(case.params.base, case.config.base)
    return case


def summarize_channels(summary_of: Callable[[], Callable], t_acquire_of: Callable, ts, ch, config) -> dict:
    """A formulation's :attr:`Formulation.summarize` (the summary of a failed run's finite part): its
    ``summary(ts, channels, t_acquire)`` (returned by ``summary_of()``, so that the formulation's module is imported
    only when needed), jitted once (:func:`_jitted_summary`), with ``t_acquire = t_acquire_of(config)`` [s].
    Registered with :func:`functools.partial` over the first two arguments (Phase II: ``config.base.t_acquire``;
    Phase III: 0, its summary has no acquisition window)."""
    return _jitted_summary(summary_of())(jnp.asarray(ts), {k: jnp.asarray(v) for k, v in ch.items()},
                                         jnp.asarray(t_acquire_of(config), dtype=jnp.float64))


def _phase2_check_step(params, config):
    """RK4's step check of the Phase II case (:func:`stariss_jax.sim.phase2.check_step`: Phase I's rates of the
    base, the station modes when RK4 integrates them, the flexible fixed appendages' modes)."""
    from stariss_jax.sim import phase2

    phase2.check_step(params, config)


def _phase2_params():
    from stariss_jax.sim.phase2 import Phase2Params

    return Phase2Params


def _phase2_summary():
    from stariss_jax.sim import phase2

    return phase2.summary


_SUMMARIES: dict = {}


def _jitted_summary(fn: Callable) -> Callable:
    """``jax.jit(fn)``, kept per function (a failed run's summary of its finite part: one program, not one
    dispatch per operation)."""
    if fn not in _SUMMARIES:
        _SUMMARIES[fn] = jax.jit(fn)
    return _SUMMARIES[fn]


register(Formulation(
    name="phase1", description="rigid station, arrays on 2-DOF drivers (report 4.1)", load=_phase1_load,
    solve=_phase1_solve, tree_path=lambda p: p, schema=case_mod.schema_for, base_config=lambda c: c,
    with_base_config=lambda c, base: base, run=_phase1_run, batch="vmap",
    configure=lambda config, table: case_mod._config_from(table, config), times=_phase1_times, write=_phase1_write,
    overrides=case_mod.apply_overrides, sweep=_phase1_sweep, sensitivity=_phase1_sensitivity,
    check_step=_phase1_check_step, params_type=lambda: case_mod.Params,
))
register(Formulation(
    name="phase2", description="flexible modal station, arrays on drivers at nodes (report 4.2)",
    load=_phase2_load, solve=_phase2_solve, folder="phase2", detect=lambda doc: "station_modes" in doc,
    scalar_keys=("max_sensed_pointing_error_deg", "rms_sensed_pointing_error_deg",
                 "max_sensed_pointing_error_after_acquisition_deg", "max_station_modal_coordinate"),
    owned_groups=("station", "fixed_flex"),
    headline=("max_sensed_pointing_error_deg", "rms_sensed_pointing_error_deg", "max_station_modal_coordinate"),
    config_keys={"modal_solver": ("rk4", "nastran3")}, check_step=_phase2_check_step, params_type=_phase2_params,
    summarize=functools.partial(summarize_channels, _phase2_summary, lambda c: c.base.t_acquire),
))


# ------------------------------------------------------------------------------------------------ Phase III
# The spinning flexible station (report 4.3, stariss_jax/sim/phase3.py). Its params have no Phase I ``base``: the
# public paths are the tree's own (station.*, fixed_flex.*, fixed.*, wobble.*, initial.*, geometric), and its
# config has no Phase I ``Config``: the horizon is a static step count ``n_steps`` with ``t_end = n_steps * dt``
# derived (Phase3Config.with_horizon: ``--t-end``/``--dt``/``config.t_end`` re-derive the count as the loader
# does), and the step ``dt`` is traced (Phase3Config.split): another ``--dt`` with the same step count reuses the
# compiled program.
_PHASE3_LOADED: dict = {}


def _phase3_load(path: Path) -> Case:
    """The Phase III case, loaded once per process and file content (the array's FE modal analysis and pre-stress
    basis take ~30 s; the params and config are immutable, so a second ``load`` of the same bytes shares them)."""
    from stariss_jax.sim import phase3

    key = (str(Path(path).resolve()), hashlib.sha256(Path(path).read_bytes()).hexdigest())
    if key not in _PHASE3_LOADED:
        _PHASE3_LOADED[key] = nested_loader(phase3.load_phase3_case)(path)
    c = _PHASE3_LOADED[key]
    return Case(c.name, c.path, c.params, c.config, dict(c.doc), sha256=c.sha256)


def _phase3_solve(params, config):
    from stariss_jax.sim import phase3

    ts, ys, ch = phase3.simulate(params, config)
    ok = jnp.all(jnp.stack([jnp.all(jnp.isfinite(a)) for a in jax.tree_util.tree_leaves(ys)]))
    return Solved(ts, ys, ch, phase3.summary(ts, ch, 0.0), ok)


def _phase3_schema(params) -> dict[str, ParamSpec]:
    """Public path -> declaration of every leaf of a :class:`~stariss_jax.sim.phase3.Phase3Params` (groups the
    case does not have, ``None``, are left out: no ``fixed_flex.*`` for phase3-rigid)."""
    from stariss_jax.params_spec import PARAM_KEY, UndeclaredParameter

    out: dict[str, ParamSpec] = {}
    for f in dataclasses.fields(params):
        value = getattr(params, f.name)
        if value is None:
            continue
        if isinstance(value, eqx.Module):
            out.update(spec_tree(value, f"{f.name}."))
        elif PARAM_KEY in f.metadata:
            out[f.name] = f.metadata[PARAM_KEY]
        else:  # pragma: no cover (every field of Phase3Params is a group or declared)
            raise UndeclaredParameter(f"parameter '{f.name}' (Phase3Params.{f.name}) has no param() declaration")
    return out


_PHASE3_CONFIG_BOOLS = ("wobble", "geometric_stiffness", "smooth")


def _phase3_configure(config, table: dict):
    """``--set config.KEY`` for Phase III: ``dt``/``t_end`` (quantities, e.g. ``"0.01 s"``), ``save_every``
    (steps), ``wobble``/``geometric_stiffness``/``smooth`` (true/false); the step count is re-derived.
    ``geometric_stiffness = true`` on a case loaded without it has no effect (the pre-stress basis is built at
    load, :func:`stariss_jax.sim.phase3.load_phase3_case`): set it in the case file."""
    from stariss_jax.units import UnitError, quantity_to_si

    known = ("dt", "t_end", "save_every") + _PHASE3_CONFIG_BOOLS
    times, flags = {}, {}
    for key, val in table.items():
        if key not in known:
            raise CaseError(f"field 'config.{key}': unknown key for a Phase III case (known: {sorted(known)})")
        if key in ("dt", "t_end"):
            try:
                times[key] = float(quantity_to_si(val, f"config.{key}", "s"))
            except UnitError as exc:
                raise CaseError(str(exc)) from exc
        elif key == "save_every":
            if not isinstance(val, int) or isinstance(val, bool) or val < 1:
                raise CaseError(f"field 'config.save_every': expected a positive integer, got {val!r}")
            times[key] = val
        else:
            if not isinstance(val, bool):
                raise CaseError(f"field 'config.{key}': expected true/false, got {val!r}")
            flags[key] = val
    if flags:
        config = config.replace(**flags)
    if times:
        try:
            config = config.with_horizon(times.get("t_end"), times.get("dt"), times.get("save_every"))
        except ValueError as exc:
            raise CaseError(str(exc)) from exc
    return config


def _phase3_times(config, t_end, dt):
    try:
        return config.with_horizon(t_end, dt)
    except ValueError as exc:
        raise CaseError(str(exc)) from exc


def _phase3_write(out_dir, case_name: str, config, ts, ch: dict, summ: dict, plots: bool = True, *,
                  case_file=None, case_sha256: str | None = None, overrides: list[str] | None = None) -> dict:
    """summary.json, timeseries.npz/.csv (every channel) and the Phase III plots (spin, coning/nutation, root
    loads, g-level: :func:`stariss_jax.sim.plots.write_phase3_plots`), atomically."""
    from stariss_jax.sim.plots import write_phase3_plots
    from stariss_jax.sim.run import run_provenance, write_run_files

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = {"case": case_name, "formulation": "phase3"} | run_provenance(
        case_name, ts, config.dt, case_file, case_sha256, overrides) | {
        "solver": "rk4", "wobble": config.wobble, "geometric_stiffness": config.geometric_stiffness}
    return write_run_files(out, ts, ch, summary, summ, write_phase3_plots if plots else None)


def _phase3_params():
    from stariss_jax.sim.phase3 import Phase3Params

    return Phase3Params


def _phase3_summary():
    from stariss_jax.sim import phase3

    return phase3.summary


def _phase3_failure_time(params, config, y, t):
    """End time [s] of the first non-finite RK4 step after the finite saved state ``y`` at ``t`` [s]: the output
    interval that follows is integrated again from ``y`` with every step saved (the vector field does not depend
    on time, so the re-integration starts at 0). ``t + save_every * dt`` when every step of it is finite."""
    from stariss_jax.sim import phase3

    static, traced = config.split()

    @jax.jit
    def steps(p, y0, tr):
        c = static.merge(tr)
        return phase3.simulate(p, c, y0=y0, n_steps=c.save_every, save_every=1, with_channels=False)[1]

    ys = steps(params, y, traced)
    rows = np.ones(config.save_every + 1, dtype=bool)
    for a in jax.tree_util.tree_leaves(ys):
        rows &= np.all(np.isfinite(np.asarray(a).reshape(config.save_every + 1, -1)), axis=1)
    bad = np.flatnonzero(~rows)
    return t + float(config.dt) * (int(bad[0]) if bad.size else config.save_every)


def _phase3_check_step(params, config):
    from stariss_jax.sim.stability import check_step_phase3

    check_step_phase3(params, config)


def _phase3_member_note(params, config):
    from stariss_jax.sim.phase3 import spin_validity

    return spin_validity(params, config)


def _phase3_scalar_keys():
    from stariss_jax.sim.phase3 import SCALAR_KEYS

    return SCALAR_KEYS


register(Formulation(
    name="phase3", description="spinning flexible station, hybrid coordinates, wobble damper (report 4.3)",
    load=_phase3_load, solve=_phase3_solve, folder="phase3", detect=None,
    scalar_keys=_phase3_scalar_keys(), tree_path=lambda p: p, schema=_phase3_schema,
    base_config=lambda c: c, with_base_config=lambda c, base: base, write=_phase3_write,
    headline=("max_coning_angle_deg", "final_coning_angle_deg", "max_nutation_angle_deg", "final_nutation_angle_deg",
              "spin_rate_min_rpm", "spin_rate_max_rpm", "g_level_min", "g_level_max", "momentum_drift"),
    configure=_phase3_configure, times=_phase3_times, split_config=lambda c: c.split(), batch="vmap",
    default_objective=("peak_root_moment_Nm", "max_coning_angle_deg"), own_objectives=True,
    sweep_plot=("peak_root_moment_Nm", "max_coning_angle_deg"), check_step=_phase3_check_step, member_note=_phase3_member_note,
    summarize=functools.partial(summarize_channels, _phase3_summary, lambda c: 0.0),
    failure_time=_phase3_failure_time, params_type=_phase3_params,
))
