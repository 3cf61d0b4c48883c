"""Batch runner: N configurations in memory-bounded chunks, one compiled vmapped call per chunk, results appended
to a chunked zarr store as each chunk completes, so an interrupted run resumes where it stopped.

Layout of a store (a zarr v3 group on disk, readable by :func:`open_results` / ``xarray.open_zarr``):

* one array per input ``name`` (``(N, *shape)``, written in full before the first chunk runs): the swept values;
* one array per output ``name`` (``(N, *shape)``, zarr chunk = one batch chunk along the first axis), filled chunk
  by chunk;
* ``chunk_done`` ``(n_chunks,)`` bool, one zarr chunk (one file) per element, set *after* the chunk's outputs are
  on disk; ``chunk_run`` ``(n_chunks,)`` int, the run (1, 2, ...) that computed each chunk;
* attributes: ``chunk_size``, ``n_configs``, ``inputs``, ``outputs``, ``grid_axes`` (for a full-factorial grid:
  the axis names and values, so :func:`open_results` can unstack the configurations into one dimension per swept
  parameter), ``runs`` and the caller's ``attrs``.

zarr's local store writes every chunk file through a temporary file and a rename, so a chunk is either on disk
whole or not at all; a run killed by any signal between or during chunks loses at most the chunk in progress,
which the next run redoes (``resume=True``, the default) after checking that the inputs stored are the ones
given (same names, shapes, values and chunk size).

Every chunk is one call of the same compiled program ``jit(vmap(fn))`` on ``chunk_size`` configurations: the last
chunk is padded by repeating its last configuration and the padding is dropped. With several local devices
(``jax.local_devices()``, e.g. ``XLA_FLAGS=--xla_force_host_platform_device_count=2`` on a CPU) the chunk size is
rounded up to a multiple of the device count and each chunk is sharded along the configuration axis
(``jax.sharding.NamedSharding`` over a one-axis mesh), so every device computes its share of the chunk.

Multi-process runs (``jax.distributed``): when ``jax.process_count() > 1`` every process calls :func:`run_batch`
with the same arguments and the same store folder (a file system all processes see). Process 0 creates (or
reopens and checks) the store; after a barrier every process reopens it and computes the chunks ``i`` not yet done
with ``i % process_count == process_index`` (round robin), on its own local devices, writing each chunk's files
itself (distinct files, so no two processes write the same file); a final barrier waits for all. The combined
store is the one a single process would have written: every chunk is the same compiled program on the same
inputs. The barriers and process 0's error report use the coordination service of ``jax.distributed``.
"""

from __future__ import annotations

import dataclasses
import json
import time
from pathlib import Path
from typing import Callable

import jax
import jax.numpy as jnp
import numpy as np

CONFIG_DIM = "config"


def grid_inputs(axes: dict[str, object]) -> tuple[dict[str, np.ndarray], dict[str, list[float]]]:
    """Full-factorial grid over scalar parameters: ``({name: (N,) values}, grid_axes)`` with ``N = prod(len)``.

    The first axis varies slowest (``numpy.meshgrid(..., indexing="ij")`` order). ``grid_axes`` is what
    :func:`run_batch` stores so that :func:`open_results` can give one dimension per parameter.
    """
    if not axes:
        raise ValueError("grid_inputs: no axes given")
    vals = {}
    for name, v in axes.items():
        a = np.asarray(v, dtype=np.float64)
        if a.ndim != 1 or a.size == 0:
            raise ValueError(f"grid axis '{name}': expected a non-empty 1-D list of values, got shape {a.shape}")
        vals[name] = a
    mesh = np.meshgrid(*vals.values(), indexing="ij")
    return ({k: m.ravel() for k, m in zip(vals, mesh)}, {k: v.tolist() for k, v in vals.items()})


@dataclasses.dataclass
class BatchReport:
    """What one :func:`run_batch` call did: chunks computed now, chunks found done, wall time [s], store path."""

    store: Path
    n_configs: int
    n_chunks: int
    chunk_size: int
    computed: list[int]
    skipped: list[int]
    wall_s: float
    run: int
    n_devices: int
    process_index: int = 0
    process_count: int = 1


_BARRIER_SEQ = [0]


def _process_group():
    """``(process index, process count, coordination client)`` (client ``None`` for a single process)."""
    count = jax.process_count()
    if count == 1:
        return 0, 1, None
    from jax._src import distributed

    return jax.process_index(), count, distributed.global_state.client


def _check_inputs(inputs: dict) -> int:
    if not inputs:
        raise ValueError("run_batch: no inputs")
    n = None
    for name, a in inputs.items():
        if a.ndim == 0:
            raise ValueError(f"input '{name}': expected a leading configuration axis, got a scalar")
        if n is None:
            n = a.shape[0]
        elif a.shape[0] != n:
            raise ValueError(f"input '{name}': {a.shape[0]} configurations, the other inputs have {n}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"input '{name}': non-finite values")
    if n == 0:
        raise ValueError("run_batch: zero configurations")
    return n


def _open_or_create(store: Path, inputs, out_shapes, chunk_size, n, n_chunks, grid_axes, attrs, resume):
    import zarr

    if store.exists() and resume:
        root = zarr.open_group(str(store), mode="r+")
        a = dict(root.attrs)
        if a.get("chunk_size") != chunk_size or a.get("n_configs") != n:
            raise ValueError(
                f"store {store}: made with chunk_size {a.get('chunk_size')} and {a.get('n_configs')} configurations, "
                f"this run has chunk_size {chunk_size} and {n}; use another --out folder or resume=False")
        if sorted(a.get("inputs", [])) != sorted(inputs) or sorted(a.get("outputs", [])) != sorted(out_shapes):
            raise ValueError(f"store {store}: its inputs/outputs {a.get('inputs')}/{a.get('outputs')} differ from "
                             f"this run's {sorted(inputs)}/{sorted(out_shapes)}")
        for name, v in inputs.items():
            if not np.array_equal(np.asarray(root[name][...]), v):
                raise ValueError(f"store {store}: input '{name}' holds other values than this run's")
        stored = a.get("attrs", {})
        new = json.loads(json.dumps(attrs or {}, default=str))
        if stored != new:
            keys = sorted(k for k in set(stored) | set(new) if stored.get(k) != new.get(k))
            raise ValueError(f"store {store}: made with other settings (attrs {keys} differ); use another output "
                             "folder or start afresh")
        return root
    if store.exists():
        import shutil

        shutil.rmtree(store)
    attrs = json.loads(json.dumps(attrs or {}, default=str))
    root = zarr.open_group(str(store), mode="w")
    for name, v in inputs.items():
        dims = [CONFIG_DIM] + [f"{name}_dim{i}" for i in range(1, v.ndim)]
        arr = root.create_array(name, shape=v.shape, dtype=v.dtype, chunks=(max(1, n),) + v.shape[1:],
                                dimension_names=dims)
        arr[...] = v
    for name, (shape, dtype) in out_shapes.items():
        dims = [CONFIG_DIM] + [f"{name}_dim{i}" for i in range(len(shape))]
        fill = False if dtype == np.bool_ else (0 if np.issubdtype(dtype, np.integer) else np.nan)
        root.create_array(name, shape=(n,) + shape, dtype=dtype, chunks=(chunk_size,) + shape,
                          dimension_names=dims, fill_value=fill)
    root.create_array("chunk_done", shape=(n_chunks,), dtype=np.bool_, chunks=(1,), fill_value=False,
                      dimension_names=["chunk"])
    root.create_array("chunk_run", shape=(n_chunks,), dtype=np.int32, chunks=(1,), fill_value=0,
                      dimension_names=["chunk"])
    root.attrs.update({"chunk_size": chunk_size, "n_configs": n, "inputs": list(inputs), "outputs": list(out_shapes),
                       "grid_axes": grid_axes or {}, "runs": 0, "attrs": attrs or {}})
    return root


def run_batch(fn: Callable[[dict], dict], inputs: dict, store, *, chunk_size: int = 8, grid_axes: dict | None = None,
              attrs: dict | None = None, resume: bool = True, progress: bool = True, desc: str = "batch",
              throttle_s: float = 0.0, devices=None, batched: Callable[[dict], dict] | None = None,
              barrier_timeout_s: float = 24 * 3600.0) -> BatchReport:
    """Evaluate ``fn`` on every configuration of ``inputs``, chunk by chunk, appending the results to ``store``.

    Args:
        fn: pure JAX function of one configuration, ``{name: array (*shape)} -> {name: array}`` (fixed output
            shapes); it is ``vmap``-ed and compiled once.
        inputs: ``{name: (N, *shape)}`` values of every configuration (float64; ``grid_inputs`` builds a grid).
        store: folder of the zarr store (created; resumed when it exists and ``resume``).
        chunk_size: configurations per compiled call (bounds the memory: the batch of one call); rounded up to a
            multiple of the number of devices.
        grid_axes: stored so that :func:`open_results` unstacks a full-factorial grid (from :func:`grid_inputs`).
        attrs: JSON-able settings stored with the results.
        resume: keep the chunks an earlier run of the same inputs and ``attrs`` finished (a store of other inputs
            or attrs is refused, naming what differs); ``False`` starts afresh.
        progress: tqdm progress bar over chunks; throttle_s: pause after each chunk [s] (to share a machine).
        devices: devices to shard each chunk over (default ``jax.local_devices()``).
        batched: instead of ``jit(vmap(fn))``, an already compiled JAX function of a whole chunk (inputs and
            outputs with the leading chunk axis, exactly ``chunk_size`` long; ``fn`` is then unused and no
            sharding is applied): lets a study share one compiled program between its optimiser and its grid.
        barrier_timeout_s: under ``jax.distributed`` (module docstring), how long a process waits for the others
            at the barriers [s].

    Returns:
        :class:`BatchReport`; the results are in the store (:func:`open_results`).
    """
    if chunk_size < 1:
        raise ValueError(f"chunk_size = {chunk_size}: must be >= 1")
    inputs = {k: np.asarray(v, dtype=np.float64) for k, v in inputs.items()}
    n = _check_inputs(inputs)
    devices = list(devices) if devices is not None else jax.local_devices()
    n_dev = len(devices) if batched is None else 1
    chunk_size = -(-chunk_size // n_dev) * n_dev
    n_chunks = -(-n // chunk_size)
    store = Path(store)

    given = batched is not None
    batched = batched if given else jax.vmap(fn)
    example = {k: jax.ShapeDtypeStruct((chunk_size,) + v.shape[1:], v.dtype) for k, v in inputs.items()}
    shapes = jax.eval_shape(batched, example)
    if not isinstance(shapes, dict):
        raise TypeError("run_batch: fn must return a dict of arrays")
    out_shapes = {k: (tuple(s.shape[1:]), np.dtype(s.dtype)) for k, s in shapes.items()}
    clash = set(out_shapes) & (set(inputs) | {"chunk_done", "chunk_run"})
    if clash:
        raise ValueError(f"run_batch: output names {sorted(clash)} clash with inputs or bookkeeping arrays")
    p_index, p_count, client = _process_group()
    if p_count == 1:
        root = _open_or_create(store, inputs, out_shapes, chunk_size, n, n_chunks, grid_axes, attrs, resume)
        run = int(root.attrs.get("runs", 0)) + 1
        root.attrs["runs"] = run
    else:
        _BARRIER_SEQ[0] += 1
        tag = f"stariss_jax.batch.{_BARRIER_SEQ[0]}"
        timeout_ms = int(barrier_timeout_s * 1000)
        if p_index == 0:
            try:
                root = _open_or_create(store, inputs, out_shapes, chunk_size, n, n_chunks, grid_axes, attrs, resume)
                run = int(root.attrs.get("runs", 0)) + 1
                root.attrs["runs"] = run
                client.key_value_set(tag + ".error", "")
            except Exception as exc:
                client.key_value_set(tag + ".error", f"{type(exc).__name__}: {exc}")
                client.wait_at_barrier(tag + ".open", timeout_ms)
                raise
        client.wait_at_barrier(tag + ".open", timeout_ms)
        if p_index != 0:
            err = client.blocking_key_value_get(tag + ".error", timeout_ms)
            if err:
                raise RuntimeError(f"run_batch: process 0 could not open the store {store}: {err}")
            root = _open_or_create(store, inputs, out_shapes, chunk_size, n, n_chunks, grid_axes, attrs, True)
            run = int(root.attrs["runs"])
    done = np.asarray(root["chunk_done"][...], dtype=bool)

    if given:
        sharding, call = None, batched
    elif n_dev > 1:
        from jax.sharding import Mesh, NamedSharding, PartitionSpec

        mesh = Mesh(np.array(devices), ("batch",))
        sharding = NamedSharding(mesh, PartitionSpec("batch"))
        call = jax.jit(batched, in_shardings=(sharding,), out_shardings=sharding)
    else:
        sharding = None
        call = jax.jit(batched)

    todo = [i for i in range(n_chunks) if not done[i] and i % p_count == p_index]
    skipped = [i for i in range(n_chunks) if done[i]]
    t0 = time.perf_counter()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(skipped) + len(todo), initial=len(skipped), unit="chunk",
                   desc=desc if p_count == 1 else f"{desc} [process {p_index}/{p_count}]")
    computed = []
    try:
        for i in todo:
            lo, hi = i * chunk_size, min(n, (i + 1) * chunk_size)
            chunk = {}
            for k, v in inputs.items():
                part = v[lo:hi]
                if hi - lo < chunk_size:  # pad: same compiled shape for every chunk
                    part = np.concatenate([part, np.repeat(part[-1:], chunk_size - (hi - lo), axis=0)])
                chunk[k] = jax.device_put(part, sharding) if sharding is not None else jnp.asarray(part)
            out = jax.device_get(call(chunk))
            for k, v in out.items():
                root[k][lo:hi] = np.asarray(v)[: hi - lo]
            root["chunk_run"][i] = run
            root["chunk_done"][i] = True  # last: a chunk counts as done only once its outputs are on disk
            computed.append(i)
            if bar is not None:
                bar.update(1)
            if throttle_s > 0:
                time.sleep(throttle_s)
    finally:
        if bar is not None:
            bar.close()
    if p_count > 1:
        client.wait_at_barrier(tag + ".done", timeout_ms)  # every process's chunks are on disk
    return BatchReport(store=store, n_configs=n, n_chunks=n_chunks, chunk_size=chunk_size, computed=computed,
                       skipped=skipped, wall_s=time.perf_counter() - t0, run=run, n_devices=n_dev,
                       process_index=p_index, process_count=p_count)


def chunk_status(store) -> tuple[int, int]:
    """``(chunks done, chunks in all)`` of the store at ``store`` (``(0, 0)`` when there is none yet)."""
    import zarr

    try:
        done = np.asarray(zarr.open_group(str(store), mode="r")["chunk_done"][...])
    except (FileNotFoundError, KeyError):
        return 0, 0
    return int(done.sum()), int(done.size)


def open_results(store, unstack: bool = True):
    """The store as an ``xarray.Dataset``: outputs as data variables, swept inputs as coordinates.

    Dimension ``config`` (one entry per configuration) with every input as a coordinate along it; for a grid
    (``grid_axes`` stored by :func:`grid_inputs` / :func:`run_batch`) and ``unstack``, one dimension per swept
    parameter instead, labelled by its values. The bookkeeping arrays (``chunk_done``, ``chunk_run``) are dropped.
    Refuses an incomplete store (resume it first).
    """
    import xarray as xr

    ds = xr.open_zarr(str(store), consolidated=False, chunks=None)
    if not bool(np.all(ds["chunk_done"].values)):
        missing = int(np.sum(~ds["chunk_done"].values))
        raise ValueError(f"store {store}: {missing} of {ds.sizes['chunk']} chunks not computed yet; rerun to resume")
    ds = ds.drop_vars(["chunk_done", "chunk_run"]).load()
    ins = list(ds.attrs.get("inputs", []))
    ds = ds.set_coords(ins)
    grid = ds.attrs.get("grid_axes") or {}
    if unstack and grid and set(grid) <= set(ins) and all(ds[k].ndim == 1 for k in grid):
        if len(grid) == 1:  # one axis: a plain index (unstack needs a multi-index)
            ds = ds.swap_dims({CONFIG_DIM: next(iter(grid))})
        else:
            ds = ds.set_index({CONFIG_DIM: list(grid)}).unstack(CONFIG_DIM)
        ds = ds.reindex({k: np.asarray(v) for k, v in grid.items()}).transpose(*grid, ...)
    return ds


def write_summary(store, out_dir=None, max_rows: int = 10_000) -> tuple[Path, Path]:
    """Small summaries beside the store: ``summary.csv`` (one row per configuration: scalar inputs and outputs)
    and ``summary.json`` (settings, counts, min/max of every scalar output), written atomically.

    Returns the two paths. ``max_rows`` bounds the CSV (the zarr store holds everything).
    """
    import csv
    import io
    import json

    from stariss_jax.outputs import write_json_atomic, write_text_atomic

    store = Path(store)
    out_dir = Path(out_dir) if out_dir is not None else store.parent
    ds = open_results(store, unstack=False)
    names = list(ds.attrs.get("inputs", [])) + list(ds.attrs.get("outputs", []))
    scalars = [k for k in names if k in ds.variables and ds[k].dims == (CONFIG_DIM,)]
    n = ds.sizes[CONFIG_DIM]
    buf = io.StringIO()
    w = csv.writer(buf)
    w.writerow(scalars)
    cols = [np.asarray(ds[k].values) for k in scalars]
    for i in range(min(n, max_rows)):
        w.writerow([repr(float(c[i])) if c.dtype != np.bool_ else str(bool(c[i])) for c in cols])
    csv_path = out_dir / "summary.csv"
    write_text_atomic(csv_path, buf.getvalue())
    info = {"store": store.name, "n_configs": n, "chunk_size": ds.attrs.get("chunk_size"),
            "runs": ds.attrs.get("runs"), "inputs": ds.attrs.get("inputs"), "grid_axes": ds.attrs.get("grid_axes"),
            "attrs": ds.attrs.get("attrs"),
            "outputs": {k: {"min": float(np.nanmin(ds[k].values)), "max": float(np.nanmax(ds[k].values))}
                        for k in ds.data_vars if np.issubdtype(ds[k].dtype, np.number)}}
    json_path = out_dir / "summary.json"
    write_json_atomic(json_path, json.loads(json.dumps(info, default=float)))
    return csv_path, json_path


def simulation_fn(params, config, outputs=None, form=None) -> Callable[[dict], dict]:
    """``fn`` for :func:`run_batch` that simulates one configuration of a case of formulation ``form`` (a
    :class:`stariss_jax.sim.formulations.Formulation`; default: the registry's default, Phase I): inputs are its
    public parameter paths (scalars fill the whole leaf, as ``set_path``), outputs its scalar summary keys
    ``outputs`` (default: every one the case's summary has, :meth:`~stariss_jax.sim.formulations.Formulation.
    objectives`: a Phase III case without a flexible appendage has no root loads) and ``ok``; the run is the
    formulation's ``solve``."""
    from stariss_jax.sim import formulations as F

    form = F.get(F.DEFAULT) if form is None else form
    scalar = form.objectives()
    keys = tuple(outputs) if outputs is not None else scalar
    unknown = [k for k in keys if k not in scalar]
    if unknown:
        raise KeyError(f"outputs {unknown} are not scalar summary keys (one of {list(scalar)})")

    def fn(x: dict) -> dict:
        p = params
        for path, v in x.items():
            p = form.set_path(p, path, jnp.broadcast_to(v, jnp.shape(form.get_path(params, path))))
        sol = form.solve(p, config)
        absent = [k for k in keys if k not in sol.summary]
        if outputs is not None and absent:
            raise KeyError(f"outputs {absent}: not in this case's summary (it has {sorted(sol.summary)})")
        out = {k: sol.summary[k] for k in keys if k in sol.summary}
        out["ok"] = sol.ok
        return out

    return fn


def formulation_batch(form, params, config, outputs=None):
    """``(fn, batched)`` for :func:`run_batch` over a case of formulation ``form``: ``fn`` from
    :func:`simulation_fn`; ``batched`` ``None`` for a formulation whose members vmap (``form.batch == "vmap"``:
    Phase I, Phase III; :func:`run_batch` compiles ``jit(vmap(fn))`` and shards it over the devices), else one
    compiled ``lax.map`` of ``fn`` over a chunk (Phase II: its members run in sequence, as in ``sweep``; one
    device)."""
    fn = simulation_fn(params, config, outputs, form)
    if form.batch == "vmap":
        return fn, None
    return fn, jax.jit(lambda chunk: jax.lax.map(fn, chunk))
