"""Batch and study subcommands of ``stariss-jax``: ``batch`` (a resumable grid of simulations into a zarr store)
and ``study`` (the design studies of :mod:`stariss_jax.analysis.studies`)."""

from __future__ import annotations

import contextlib
import signal
import sys
from pathlib import Path


@contextlib.contextmanager
def _interruptible():
    """SIGINT and SIGTERM raise ``KeyboardInterrupt`` (also where the parent process ignores SIGINT), so that a
    batch stops with a message; the chunks already on disk are kept (the store is consistent at any instant)."""

    def handler(signum, frame):
        raise KeyboardInterrupt(signal.Signals(signum).name)

    old = {s: signal.signal(s, handler) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _parse_grid(items: list[str]) -> dict[str, list[float]]:
    axes = {}
    for item in items:
        if "=" not in item:
            raise ValueError(f"--grid '{item}': expected PATH=V1,V2,... or PATH=START:STOP:NUM")
        path, text = item.split("=", 1)
        path = path.strip()
        try:
            if ":" in text:
                a, b, k = text.split(":")
                import numpy as np

                vals = np.linspace(float(a), float(b), int(k)).tolist()
            else:
                vals = [float(v) for v in text.split(",") if v.strip()]
        except ValueError as exc:
            raise ValueError(f"--grid '{item}': values must be numbers ({exc})") from exc
        if not vals:
            raise ValueError(f"--grid '{item}': no values")
        if path in axes:
            raise ValueError(f"--grid: path '{path}' given twice")
        axes[path] = vals
    return axes


def _init_distributed(args) -> None:
    """``jax.distributed.initialize`` from ``--distributed`` (auto-detected cluster: SLURM, Open MPI, ...) or the
    explicit ``--coordinator/--num-processes/--process-id``; before any JAX computation."""
    explicit = [args.coordinator, args.num_processes, args.process_id]
    if not args.distributed and all(v is None for v in explicit):
        return
    import jax

    if args.distributed and any(v is not None for v in explicit):
        raise ValueError("--distributed auto-detects the cluster; give it or --coordinator/--num-processes/"
                         "--process-id, not both")
    if args.distributed:
        jax.distributed.initialize()
        return
    if any(v is None for v in explicit):
        raise ValueError("--coordinator, --num-processes and --process-id go together")
    if not 0 <= args.process_id < args.num_processes:
        raise ValueError(f"--process-id {args.process_id}: must be in 0..{args.num_processes - 1}")
    jax.distributed.initialize(coordinator_address=args.coordinator, num_processes=args.num_processes,
                               process_id=args.process_id)


def cmd_batch(args) -> int:
    _init_distributed(args)  # before the case is loaded (which starts JAX's backend)
    from stariss_jax.analysis.batch import formulation_batch, grid_inputs, open_results, run_batch, write_summary
    from stariss_jax.cli.sim import _load
    from stariss_jax.sim import formulations as F

    form, case, params, config = _load(args)  # any registered formulation (its solve, summary keys and paths)
    axes = _parse_grid(args.grid)
    for path in axes:
        F.spec_of(form, params, path, "--grid")  # unknown path -> a clear error naming it
    inputs, grid_axes = grid_inputs(axes)
    outputs = [k.strip() for k in args.outputs.split(",")] if args.outputs else None
    if form.check_step is not None or form.member_note is not None:
        import numpy as np

        # the step must be stable and the model valid for every configuration: check the extremes of each axis
        for path, vals in axes.items():
            shape = np.shape(form.get_path(params, path))
            for v in (min(vals), max(vals)):
                F.refuse_invalid(form, form.set_path(params, path, np.broadcast_to(v, shape) if shape else v), config)
    fn, batched = formulation_batch(form, params, config, outputs)
    base = form.base_config(config)
    out = Path(args.out)
    store = out / "results.zarr"
    with _interruptible():
        try:
            report = run_batch(fn, inputs, store, chunk_size=args.chunk, grid_axes=grid_axes,
                               resume=not args.fresh, progress=not args.no_progress, throttle_s=args.throttle,
                               batched=batched,
                               attrs={"case": case.name, "case_sha256": case.sha256, "overrides": list(args.sets),
                                      "t_end": base.t_end, "dt": base.dt})
        except KeyboardInterrupt:
            from stariss_jax.analysis.batch import chunk_status

            done, total = chunk_status(store)
            print(f"stariss-jax: interrupted with {done} of {total} chunks on disk in {store}; run the same "
                  "command again to resume", file=sys.stderr, flush=True)
            return 130
    print(f"{len(report.computed)} chunks computed, {len(report.skipped)} already done (resumed), "
          f"{report.n_chunks} in all, {report.chunk_size} configurations each, {report.n_devices} device(s)",
          flush=True)
    if report.process_count > 1:
        print(f"process {report.process_index} of {report.process_count}: computed chunks {report.computed}",
              flush=True)
        if report.process_index != 0:
            return 0  # process 0 writes the summaries

    csv_path, json_path = write_summary(store, out)
    ds = open_results(store)
    print(ds)
    print(f"written {store}, {csv_path}, {json_path}")
    ok = ds["ok"].values if "ok" in ds else None
    return 0 if ok is None or bool(ok.all()) else 3


def cmd_study(args) -> int:
    from stariss_jax.analysis import studies

    if args.list:
        if args.name:
            raise ValueError("study --list takes no study name")
        for s in studies.registry().values():
            print(f"{s.name:<18} {s.description}")
        return 0
    if not args.name:
        raise ValueError("study: give a study NAME (see `stariss-jax study --list`)")
    result = studies.run_study(args.name, case=args.case, out=args.out, quick=args.quick, sets=args.sets,
                               progress=not args.no_progress)
    print(result.get("headline", ""))
    print(f"outputs written to {args.out}")
    return 0 if result.get("checks_passed", True) else 1


def add_subcommands(sub) -> None:
    from stariss_jax.cli.sim import _add_run_options

    p = sub.add_parser("batch", help="resumable vmapped grid of simulations into a zarr store (xarray)")
    p.add_argument("case")
    p.add_argument("--grid", action="append", required=True, metavar="PATH=V1,V2,...",
                   help="swept parameter (SI values, or START:STOP:NUM); repeatable: full-factorial grid")
    p.add_argument("--outputs", default=None, help="comma-separated scalar summary keys (default: all)")
    p.add_argument("--chunk", type=int, default=8, help="configurations per compiled call (memory bound)")
    p.add_argument("--out", default="./stariss-batch", help="output folder (results.zarr, summary.csv/json)")
    p.add_argument("--fresh", action="store_true", help="start afresh instead of resuming an existing store")
    p.add_argument("--throttle", type=float, default=0.0, help="pause after each chunk [s]")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    g = p.add_argument_group("multi-process (jax.distributed; every process runs the same command)")
    g.add_argument("--distributed", action="store_true",
                   help="jax.distributed.initialize() with the cluster auto-detected (SLURM, Open MPI, ...)")
    g.add_argument("--coordinator", default=None, metavar="HOST:PORT", help="coordinator address (process 0's)")
    g.add_argument("--num-processes", type=int, default=None, help="number of processes")
    g.add_argument("--process-id", type=int, default=None, help="this process's index, 0..N-1")
    _add_run_options(p)
    p.set_defaults(func=cmd_batch)

    p = sub.add_parser("study", help="design studies (array stiffness, sensitivity maps, ...)")
    p.add_argument("name", nargs="?", default=None, help="study name (see --list)")
    p.add_argument("--list", action="store_true", help="list the studies")
    p.add_argument("--case", default=None, help="case (default: the study's own)")
    p.add_argument("--out", default="./stariss-study", help="output folder")
    p.add_argument("--quick", action="store_true", help="reduced size (about a minute)")
    p.add_argument("--set", dest="sets", action="append", default=[], metavar="KEY=VALUE",
                   help="study setting (see the study's report) or parameter path / config.KEY; repeatable")
    p.add_argument("--no-progress", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_study)

