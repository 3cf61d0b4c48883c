"""A full run as the command line does it: chunked simulation with progress, summary, outputs on disk."""

from __future__ import annotations

import sys
import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.sim.model import Config, Params
from stariss_jax.outputs import write_csv_atomic, write_json_atomic, write_npz_atomic
from stariss_jax.sim.summary import summarize

#: Channels every run has, written first to timeseries.npz/csv (after ``t``); every other channel of the run
#: (flexible arrays: ``modal_coordinate``, ``base_acceleration``; actuators: ``cmg_*``, ``jet_*``, ``ocs_*``,
#: ``wobble_*``, ...) follows in name order (:func:`series_for_output`).
CHANNELS = (
    "station_rate", "attitude_error", "rate_error", "driver_angle", "driver_rate", "array_error", "drive_torque",
    "motor_torque", "station_side_rate", "control_torque", "root_force", "root_moment", "constraint_torque",
    "angular_momentum", "energy",
)


def _n_chunks(n_save: int, max_chunks: int = 20) -> int:
    for k in range(min(max_chunks, n_save), 0, -1):
        if n_save % k == 0:
            return k
    return 1


def run_case(params: Params, config: Config, progress: bool = True, check: bool = True):
    """Simulate in chunks (one compiled chunk reused), showing a progress bar on long runs.

    Before a fixed-step run the step is checked against RK4's stability limit of the case's fastest declared
    mode or lag (:func:`stariss_jax.sim.stability.check_step`; ``check=False`` skips it). The chunk program is
    compiled ahead of time, so that the progress display can say that it is compiling and how long it took
    (``compile_time_s`` in the summary; a second run of the same case structure takes it from the persistent
    compilation cache, :mod:`stariss_jax.compilation_cache`).

    Returns:
        ``(ts, channels, summary, ok)`` with NumPy arrays; ``summary`` includes ``wall_time_s``,
        ``compile_time_s``, ``solver_ok`` and ``failure_time_s`` (``None`` when the run succeeded). A failed
        chunk (solver failure or non-finite state) stops the run; the channels and the summary cover the finite
        part, up to the last finite output before the failure, with ``ok = False``.

    Raises:
        StepTooLargeError: ``config.dt`` above the stability limit (before anything is compiled).
    """
    from stariss_jax.sim.initial import initial_state
    from stariss_jax.sim.simulate import compile_simulation
    from stariss_jax.sim.stability import check_step

    if check and config.solver == "rk4":
        check_step(params, config)
    n_save = max(1, config.n_steps // config.save_every)
    k = _n_chunks(n_save)
    per = n_save // k
    cfg_chunk = config.replace(t_end=per * config.save_every * config.dt)
    start = time.perf_counter()
    y, t0, ok, t_fail = initial_state(params, config), 0.0, True, None  # built here: every chunk shares one compilation
    say = (lambda msg: print(msg, file=sys.stderr, flush=True)) if progress else (lambda msg: None)
    say("compiling the simulation ...")
    t_c = time.perf_counter()
    run_chunk = compile_simulation(params, cfg_chunk, y, t0)
    compile_s = time.perf_counter() - t_c
    say(f"compiled in {compile_s:.1f} s")
    ts_parts, ch_parts = [], []
    bar = None
    if progress and k > 1:
        from tqdm import tqdm

        bar = tqdm(total=k, desc="simulating", unit="chunk", leave=False)
    for i in range(k):
        sol = run_chunk(params, y, t0)
        sl = slice(0 if i == 0 else 1, None)
        ts_i = np.asarray(sol.ts)[sl]
        ch_i = {key: np.asarray(v)[sl] for key, v in sol.channels.items()}
        if not bool(sol.ok):
            ok = False
            t_fail = float(sol.t_fail) if np.isfinite(float(sol.t_fail)) else float(ts_i[-1])
            keep = _finite_prefix(ts_i, ch_i, t_fail)
            ts_parts.append(ts_i[:keep])
            ch_parts.append({key: v[:keep] for key, v in ch_i.items()})
            break
        ts_parts.append(ts_i)
        ch_parts.append(ch_i)
        y = jax.tree_util.tree_map(lambda a: a[-1], sol.states)
        t0 = float(sol.ts[-1])
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    wall = time.perf_counter() - start
    ts = np.concatenate(ts_parts)
    ch = {key: np.concatenate([c[key] for c in ch_parts]) for key in ch_parts[0]}
    if ts.size:
        # one compiled program, not one per operation (see initial_state): ~35 compilations fewer per run
        summ = {key: np.asarray(v) for key, v in
                _summarize_compiled(jnp.asarray(ts), {k2: jnp.asarray(v) for k2, v in ch.items()},
                                    jnp.asarray(config.t_acquire, dtype=jnp.float64)).items()}
    else:
        summ = {}
    summ["wall_time_s"] = wall
    summ["compile_time_s"] = compile_s
    summ["solver_ok"] = ok
    summ["failure_time_s"] = t_fail
    return ts, ch, summ, ok


_summarize_compiled = jax.jit(summarize)


def _finite_prefix(ts, ch: dict, t_fail: float) -> int:
    """Number of leading output rows that are finite in every channel and saved before ``t_fail``."""
    rows = ts < t_fail
    for v in ch.values():
        rows &= np.all(np.isfinite(np.asarray(v, dtype=float).reshape(len(ts), -1)), axis=1)
    bad = np.flatnonzero(~rows)
    return int(bad[0]) if bad.size else len(ts)


def series_for_output(ts, ch: dict) -> dict:
    """``{"t": ts, **channels}`` with every channel of the run: :data:`CHANNELS` first, then the rest by name.

    Multi-dimensional channels stay whole in the NPZ; the CSV writer flattens them into columns named
    ``name[i][j]`` (:func:`stariss_jax.outputs.write_csv_atomic`).
    """
    series = {"t": np.asarray(ts)}
    series.update({k: np.asarray(ch[k]) for k in CHANNELS if k in ch})
    series.update({k: np.asarray(ch[k]) for k in sorted(ch) if k not in series})
    return series


def write_outputs(out_dir, case_name: str, config: Config, ts, ch: dict, summ: dict, plots: bool = True, *,
                  case_file=None, case_sha256: str | None = None, overrides: list[str] | None = None) -> dict:
    """Write summary.json, timeseries.npz/.csv and plots/*.png atomically; returns the summary written.

    The summary records what produced it: ``stariss_jax_version``, ``case_file`` and ``case_sha256`` (hex SHA-256
    of the case file's bytes, :attr:`stariss_jax.sim.case.Case.sha256`; ``null`` when not given) and the
    ``--set`` ``overrides`` applied on top of the file.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = run_provenance(case_name, ts, config.dt, case_file, case_sha256, overrides) | {
        "solver": config.solver,
        "controller": config.controller,
        "ocs": config.ocs,
    }
    from stariss_jax.sim.plots import write_plots

    return write_run_files(out, ts, ch, summary, summ, write_plots if plots else None)


def run_provenance(case_name: str, ts, dt, case_file=None, case_sha256: str | None = None,
                   overrides: list[str] | None = None) -> dict:
    """The first keys of every formulation's ``summary.json``: what produced it (case, package version, case file
    and its SHA-256, ``--set`` overrides) and its horizon (``t_end_s`` and ``dt_s`` [s], ``n_steps`` from the save
    times ``ts`` [s] and the step ``dt``)."""
    from stariss_jax._version import __version__

    return {
        "case": case_name,
        "stariss_jax_version": __version__,
        "case_file": None if case_file is None else str(Path(case_file).resolve()),
        "case_sha256": case_sha256,
        "overrides": list(overrides or []),
        "t_end_s": float(ts[-1]),
        "dt_s": float(dt),
        "n_steps": int(round(float(ts[-1] - ts[0]) / float(dt))),
    }


def write_run_files(out: Path, ts, ch: dict, header: dict, summ: dict, plot_fn=None) -> dict:
    """The files of one run in ``out`` (every formulation): ``timeseries.npz``/``.csv`` (every channel,
    :func:`series_for_output`), the plots (``plot_fn(out, ts, ch)``, none when ``None``) and ``summary.json``
    (``header`` then the summary values ``summ``, arrays as lists), each written atomically and the summary last,
    so that a summary on disk means a complete run. Returns the summary written."""
    summary = dict(header)
    summary.update({k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in summ.items()})
    series = series_for_output(ts, ch)
    write_npz_atomic(out / "timeseries.npz", series)
    write_csv_atomic(out / "timeseries.csv", series)
    if plot_fn is not None:
        plot_fn(out, ts, ch)
    write_json_atomic(out / "summary.json", summary)
    return summary
