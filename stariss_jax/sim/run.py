"""A full run as the command line does it: chunked simulation with progress, summary, outputs on disk."""

from __future__ import annotations

import time
from pathlib import Path

import jax
import jax.numpy as jnp
import numpy as np

from stariss_jax.sim.model import Config, Params
from stariss_jax.outputs import write_csv_atomic, write_json_atomic, write_npz_atomic
from stariss_jax.sim.simulate import simulate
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


def run_case(params: Params, config: Config, progress: bool = True):
    """Simulate in chunks (one compiled chunk reused), showing a progress bar on long runs.

    Returns:
        ``(ts, channels, summary, ok)`` with NumPy arrays; ``summary`` includes ``wall_time_s`` and
        ``solver_ok``. A failed chunk (solver failure or non-finite state) stops the run; what was computed up
        to it is returned with ``ok = False``.
    """
    n_save = max(1, config.n_steps // config.save_every)
    k = _n_chunks(n_save)
    per = n_save // k
    cfg_chunk = config.replace(t_end=per * config.save_every * config.dt)
    start = time.perf_counter()
    ts_parts, ch_parts = [], []
    from stariss_jax.sim.initial import initial_state

    y, t0, ok = initial_state(params, config), 0.0, True  # built here so every chunk shares one compilation
    bar = None
    if progress and k > 1:
        from tqdm import tqdm

        bar = tqdm(total=k, desc="simulating", unit="chunk", leave=False)
    for i in range(k):
        sol = simulate(params, cfg_chunk, y, jnp.asarray(t0, dtype=jnp.float64))
        sl = slice(0 if i == 0 else 1, None)
        ts_parts.append(np.asarray(sol.ts)[sl])
        ch_parts.append({key: np.asarray(v)[sl] for key, v in sol.channels.items()})
        if not bool(sol.ok):
            ok = False
            break
        y = jax.tree_util.tree_map(lambda a: a[-1], sol.states)
        t0 = float(sol.ts[-1])
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    wall = time.perf_counter() - start
    ts = np.concatenate(ts_parts)
    ch = {key: np.concatenate([c[key] for c in ch_parts]) for key in ch_parts[0]}
    summ = {key: np.asarray(v) for key, v in summarize(jnp.asarray(ts), {k2: jnp.asarray(v) for k2, v in ch.items()}, config.t_acquire).items()}
    summ["wall_time_s"] = wall
    summ["solver_ok"] = ok
    return ts, ch, summ, ok


def series_for_output(ts, ch: dict) -> dict:
    """``{"t": ts, **channels}`` with every channel of the run: :data:`CHANNELS` first, then the rest by name.

    Multi-dimensional channels stay whole in the NPZ; the CSV writer flattens them into columns named
    ``name[i][j]`` (:func:`stariss_jax.outputs.write_csv_atomic`).
    """
    series = {"t": np.asarray(ts)}
    series.update({k: np.asarray(ch[k]) for k in CHANNELS if k in ch})
    series.update({k: np.asarray(ch[k]) for k in sorted(ch) if k not in series})
    return series


def write_outputs(out_dir, case_name: str, config: Config, ts, ch: dict, summ: dict, plots: bool = True) -> dict:
    """Write summary.json, timeseries.npz/.csv and plots/*.png atomically; returns the summary written."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    summary = {
        "case": case_name,
        "t_end_s": float(ts[-1]),
        "dt_s": config.dt,
        "n_steps": int(round(float(ts[-1] - ts[0]) / config.dt)),
        "solver": config.solver,
        "controller": config.controller,
        "ocs": config.ocs,
    }
    summary.update({k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in summ.items()})
    series = series_for_output(ts, ch)
    write_npz_atomic(out / "timeseries.npz", series)
    write_csv_atomic(out / "timeseries.csv", series)
    if plots:
        from stariss_jax.sim.plots import write_plots

        write_plots(out, ts, ch)
    write_json_atomic(out / "summary.json", summary)
    return summary
