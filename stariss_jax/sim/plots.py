"""Standard plots of a run (matplotlib, headless)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

DEG = 180.0 / np.pi


def write_plots(out_dir, ts, ch: dict) -> list[Path]:
    """Write attitude-error, array-angle and root-load plots to ``out_dir/plots``; returns the files."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    def finish(fig, axes, name):
        axes[-1].set_xlabel("t [s]")
        for a in axes:
            a.grid(True)
        fig.tight_layout()
        files.append(pdir / name)
        fig.savefig(files[-1], dpi=100)
        plt.close(fig)

    pdir = Path(out_dir) / "plots"
    pdir.mkdir(parents=True, exist_ok=True)
    files = []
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
