"""Simulation subcommands of ``stariss-jax``: run, params, sweep, sensitivity, cases (every station formulation of
:mod:`stariss_jax.sim.formulations`: Phase I, Phase II, ...)."""

from __future__ import annotations

import json
import sys

import numpy as np


def _add_run_options(p) -> None:
    p.add_argument("--t-end", type=float, default=None, help="final time [s]")
    p.add_argument("--dt", type=float, default=None, help="integration step [s]")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="PATH=VALUE",
                   help="override a parameter (SI value or 'VALUE UNIT') or config.KEY; repeatable")


def _load(args):
    """``(formulation, case, params, config)`` of the case named on the command line, with ``--set``, ``--t-end``
    and ``--dt`` applied (any registered station formulation: :mod:`stariss_jax.sim.formulations`)."""
    from stariss_jax.sim import formulations as F

    form, case = F.load(args.case)
    params, config = F.apply_overrides(form, case.params, case.config, args.sets)
    config = F.with_times(form, config, args.t_end, args.dt)
    return form, case, params, config


def cmd_run(args) -> int:
    from stariss_jax.sim import formulations as F

    form, case, params, config = _load(args)
    ts, ch, summ, ok = F.run(form, params, config, progress=not args.no_progress)
    summary = F.write_outputs(form, args.out, case.name, config, ts, ch, summ, plots=not args.no_plots,
                              case_file=case.path, case_sha256=case.sha256, overrides=args.sets)
    keys = ("max_pointing_error_deg", "rms_pointing_error_deg", "max_rate_error_deg_s", "peak_root_force_N",
            "peak_root_moment_Nm") + form.headline + (
            "angular_momentum_drift_rel", "energy_drift_rel", "wall_time_s", "compile_time_s")
    print(json.dumps({k: summary[k] for k in ("case",) + keys if k in summary}, indent=2))
    print(f"outputs written to {args.out}")
    if not ok:
        print(f"stariss-jax: error: the solver failed or the state became non-finite at t = "
              f"{summary['failure_time_s']:.6g} s; the outputs and the summary cover the finite part, up to t = "
              f"{ts[-1]:.6g} s, in {args.out}", file=sys.stderr)
        return 3
    return 0


def _value_text(value) -> str:
    """The value as JSON, or a summary (shape, range) for a leaf of more than 12 elements."""
    arr = np.asarray(value)
    if arr.size == 0 and arr.ndim > 1:
        return f"<shape {arr.shape}, empty>"
    if arr.size <= 12:
        return json.dumps(value)
    return f"<shape {arr.shape}, min {arr.min():.6g}, max {arr.max():.6g}>"


def cmd_params(args) -> int:
    from stariss_jax.sim import formulations as F

    form, case = F.load(args.case)
    for path, value, spec in F.describe_params(form, case.params):
        print(f"{path:<30} {_value_text(value):<60} [{spec.unit}]  {spec.doc}")
    print(f"# formulation: {form.name} ({form.description})")
    print(f"# config: {case.config}")
    return 0


def cmd_cases(args) -> int:
    """Built-in cases with their formulation and description, read from the files (nothing is loaded: a Phase III
    case's FE modal analysis takes ~30 s); a case of a formulation the command line does not know is marked."""
    from stariss_jax.sim import formulations as F

    from stariss_jax.sim.case import CaseError

    for name, path in F.builtin_cases().items():
        doc = F._read(path)
        case = doc.get("case", {}) if isinstance(doc.get("case"), dict) else {}
        desc = case.get("description", "")
        try:
            kind = F.formulation_of(doc, path).name
        except CaseError:
            kind = f"{case.get('formulation', '?')}*"
            desc = f"{desc} [* not a registered formulation: not runnable from the command line]"
        print(f"{name:<24} {kind:<8} {desc}")
    return 0


def _parse_values(text: str, unit: str = "1"):
    """``--values``: ``(si, shown, shown_unit)`` (:func:`stariss_jax.units.values_to_si`: numbers in the path's SI
    unit, or with a unit on the last value, ``0,2,4,8,12rpm``)."""
    from stariss_jax.units import values_to_si

    si, shown, shown_unit = values_to_si(text, "--values", unit)
    return [float(v) for v in si], [float(v) for v in shown], shown_unit


def cmd_sweep(args) -> int:
    from stariss_jax.outputs import write_json_atomic
    from stariss_jax.sim import formulations as F

    form, case, params, config = _load(args)
    spec = F.spec_of(form, params, args.param, "--param")  # against the loaded case's own declarations
    if args.objective and args.objective not in form.objectives():
        raise KeyError(f"--objective '{args.objective}' is not a scalar summary key ({list(form.objectives())})")
    values, shown, shown_unit = _parse_values(args.values, spec.unit)
    leaf_shape = np.shape(form.get_path(params, args.param))
    batch = np.broadcast_to(np.reshape(values, (-1,) + (1,) * len(leaf_shape)), (len(values),) + leaf_shape)
    # a step too large for every member is refused (before anything is compiled); a member past the step bound or
    # outside the model's validity is run, but marked "valid": false with the reason (F.sweep_notes)
    notes = F.sweep_notes(form, params, config, args.param, batch)
    res = F.sweep(form, params, config, args.param, batch)
    rows = []
    for i, v in enumerate(values):
        row = {"value": v, "ok": bool(res["ok"][i]), "valid": notes[i] is None}
        if notes[i] is not None:
            row["note"] = notes[i]
        for k, arr in res.items():
            if k != "ok":
                row[k] = np.asarray(arr[i]).tolist()
        rows.append(row)
    out = {"case": case.name, "formulation": form.name, "param": args.param, "unit": spec.unit, "values": values,
           "values_as_given": shown, "unit_as_given": shown_unit, "objective": args.objective, "runs": rows}
    if args.objective:
        out["objective_values"] = [r[args.objective] for r in rows]
    write_json_atomic(f"{args.out}/sweep.json", out)
    written = [f"{args.out}/sweep.json"]
    if form.sweep_plot and not args.no_plots:
        from stariss_jax.sim.plots import write_sweep_plot

        png = write_sweep_plot(f"{args.out}/sweep.png", args.param, shown_unit, shown, rows, form.sweep_plot)
        if png is not None:
            written.append(str(png))
    key = args.objective or next((k for k in form.default_objective if k in rows[0]), None)
    for r, v in zip(rows, shown):
        print(f"{args.param} = {v:<10g} {shown_unit:<6} " + (f"{key} = {r[key]}" if key else f"ok = {r['ok']}")
              + ("" if r.get("valid", True) else "   NOT VALID (see below)"))
    for r, v in zip(rows, shown):
        if not r.get("valid", True):
            print(f"warning: {args.param} = {v:g} {shown_unit}: {r['note']}")
    print(f"written {', '.join(written)}")
    return 0 if all(r["ok"] for r in rows) else 3


def cmd_sensitivity(args) -> int:
    from stariss_jax.sim import formulations as F

    form, case, params, config = _load(args)
    units = {p: F.spec_of(form, params, p, "--wrt").unit for p in args.wrt}  # against the loaded case's declarations
    val, grads = F.sensitivity(form, params, config, args.objective, args.wrt)
    print(json.dumps({"objective": args.objective, "value": float(val),
                      "gradient": {k: np.asarray(g).tolist() for k, g in grads.items()},
                      "wrt_unit": units}, indent=2))  # gradient: objective units per SI unit of the path
    return 0


def add_subcommands(sub) -> None:
    p = sub.add_parser("run", help="simulate a case and write summary, time series and plots")
    p.add_argument("case", nargs="?", default="phase1-baseline", help="built-in case name or TOML path")
    p.add_argument("--out", default="./stariss-out", help="output folder")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    _add_run_options(p)
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("params", help="list every parameter path with its value and SI unit")
    p.add_argument("case", nargs="?", default="phase1-baseline")
    p.set_defaults(func=cmd_params)

    p = sub.add_parser("cases", help="list built-in cases")
    p.set_defaults(func=cmd_cases)

    p = sub.add_parser("sweep", help="one vmapped run over several values of a parameter")
    p.add_argument("case")
    p.add_argument("--param", required=True, help="parameter path")
    p.add_argument("--values", required=True,
                   help="comma-separated values in the path's SI unit, or with a unit on the last value that "
                        "applies to all (0,2,4,8,12rpm); one value fills every element of the leaf")
    p.add_argument("--objective", default=None, help="scalar summary key to report")
    p.add_argument("--out", default="./stariss-out", help="output folder for sweep.json (and sweep.png)")
    p.add_argument("--no-plots", action="store_true", help="skip the sweep plot (formulations that draw one)")
    _add_run_options(p)
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("sensitivity", help="gradient of a scalar summary key by automatic differentiation")
    p.add_argument("case")
    p.add_argument("--objective", required=True, help="scalar summary key")
    p.add_argument("--wrt", action="append", required=True, help="parameter path (repeatable)")
    _add_run_options(p)
    p.set_defaults(func=cmd_sensitivity)
