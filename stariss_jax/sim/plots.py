"""Standard plots of a run and of a sweep (matplotlib, headless)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

DEG = 180.0 / np.pi


def _time_figure_saver(out_dir):
    """``(plt, finish, files)`` for the time-history plots of a run: ``finish(fig, axes, name)`` labels the last
    axis with t [s], grids every axis, saves ``out_dir/plots/name`` (100 dpi) and appends it to ``files``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pdir = Path(out_dir) / "plots"
    pdir.mkdir(parents=True, exist_ok=True)
    files: list[Path] = []

    def finish(fig, axes, name):
        axes[-1].set_xlabel("t [s]")
        for a in axes:
            a.grid(True)
        fig.tight_layout()
        files.append(pdir / name)
        fig.savefig(files[-1], dpi=100)
        plt.close(fig)

    return plt, finish, files


def write_plots(out_dir, ts, ch: dict) -> list[Path]:
    """Write attitude-error, array-angle and root-load plots to ``out_dir/plots``; returns the files."""
    plt, finish, files = _time_figure_saver(out_dir)
    t = np.asarray(ts)

    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    for k, lab in enumerate(("roll", "pitch", "yaw")):
        ax[0].plot(t, np.asarray(ch["attitude_error"])[:, k] * DEG, label=lab)
        ax[1].plot(t, np.asarray(ch["rate_error"])[:, k] * DEG, label=lab)
    ax[0].set_ylabel("attitude error [deg]")
    ax[1].set_ylabel("rate error [deg/s]")
    ax[0].legend()
    finish(fig, ax, "attitude_errors.png")

    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    ang = np.asarray(ch["driver_angle"]) * DEG
    err = np.asarray(ch["array_error"]) * DEG
    for J in range(2):
        for k, lab in enumerate(("roll-parallel", "vane")):
            ax[0].plot(t, ang[:, J, k], label=f"driver {J + 1} {lab}")
            ax[1].plot(t, err[:, J, k], label=f"driver {J + 1} {lab}")
    ax[0].set_ylabel("array angle [deg]")
    ax[1].set_ylabel("sun-tracking error [deg]")
    ax[0].legend(fontsize=7)
    finish(fig, ax, "array_angles.png")

    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    F = np.linalg.norm(np.asarray(ch["root_force"]), axis=-1)
    M = np.linalg.norm(np.asarray(ch["root_moment"]), axis=-1)
    for J in range(2):
        ax[0].plot(t, F[:, J], label=f"array {J + 1}")
        ax[1].plot(t, M[:, J], label=f"array {J + 1}")
    ax[0].set_ylabel("|root force| [N]")
    ax[1].set_ylabel("|root moment| [N m]")
    ax[0].legend()
    finish(fig, ax, "root_loads.png")
    return files


def write_phase3_plots(out_dir, ts, ch: dict) -> list[Path]:
    """Phase III plots (stariss_jax/sim/phase3.py channels) in ``out_dir/plots``: ``spin.png`` (spin rate [rpm];
    coning and nutation angles [deg]), ``root_loads.png`` (|root force| [N], |root moment| [N m] of each flexible
    fixed appendage, when the case has one) and ``g_level.png`` (g at the crew nodes, when listed)."""
    plt, finish, files = _time_figure_saver(out_dir)
    t = np.asarray(ts)

    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    ax[0].plot(t, np.asarray(ch["spin_rate"]) * 60.0 / (2.0 * np.pi))
    ax[0].set_ylabel("spin rate [rpm]")
    ax[1].plot(t, np.asarray(ch["coning_angle"]) * DEG, label="coning")
    ax[1].plot(t, np.asarray(ch["nutation_angle"]) * DEG, label="nutation")
    ax[1].set_ylabel("angle [deg]")
    ax[1].legend()
    finish(fig, ax, "spin.png")

    if "fixed_flex_root_moment" in ch:
        fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
        F = np.linalg.norm(np.asarray(ch["fixed_flex_root_force"]), axis=-1)
        M = np.linalg.norm(np.asarray(ch["fixed_flex_root_moment"]), axis=-1)
        for j in range(F.shape[1]):
            ax[0].plot(t, F[:, j], label=f"appendage {j + 1}")
            ax[1].plot(t, M[:, j], label=f"appendage {j + 1}")
        ax[0].set_ylabel("|root force| [N]")
        ax[1].set_ylabel("|root moment| [N m]")
        ax[0].legend()
        finish(fig, ax, "root_loads.png")

    g = np.asarray(ch["g_level"])
    if g.ndim == 2 and g.shape[1]:
        fig, ax = plt.subplots(1, 1, figsize=(8, 4))
        for k in range(g.shape[1]):
            ax.plot(t, g[:, k], label=f"crew node {k + 1}")
        ax.set_ylabel("g-level [g]")
        ax.legend(fontsize=7)
        finish(fig, [ax], "g_level.png")
    return files


def write_sweep_plot(path, param: str, unit: str, values, rows: list[dict], keys: tuple) -> Path | None:
    """One panel per summary key of ``keys`` (those the rows have) against the swept values, written to ``path``
    (PNG). ``values`` in ``unit`` (the unit the sweep was given in, e.g. rpm); failed members (``ok`` false) are
    drawn as open markers; a positive key spanning more than two decades gets a log axis. Returns the file, or
    ``None`` when no key is present."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = tuple(k for k in keys if rows and all(np.ndim(r.get(k, [])) == 0 and k in r for r in rows))
    if not keys:
        return None
    x = np.asarray(values, dtype=float)
    ok = np.asarray([bool(r["ok"]) for r in rows])
    fig, ax = plt.subplots(len(keys), 1, figsize=(7, 3 * len(keys)), sharex=True, squeeze=False)
    for a, k in zip(ax[:, 0], keys):
        y = np.asarray([r[k] for r in rows], dtype=float)
        a.plot(x, y, "-", color="C0")
        a.plot(x[ok], y[ok], "o", color="C0")
        if np.any(~ok):
            a.plot(x[~ok], y[~ok], "o", mfc="none", color="C3", label="solver failed")
            a.legend()
        if np.all(y > 0) and y.max() > 100 * y.min():
            a.set_yscale("log")  # e.g. the coning angle: 90 deg at zero spin (the wheel's momentum), 0.1 deg at 12 rpm
        a.set_ylabel(k)
        a.grid(True, which="both")
    ax[-1, 0].set_xlabel(f"{param} [{unit}]")
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path
