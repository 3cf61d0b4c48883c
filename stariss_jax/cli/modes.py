"""``stariss-jax modes STRUCTURE.toml [--spin-rpm R ...] [--out DIR]``.

Writes ``DIR/modes.json``, ``DIR/modes.npz`` (schema: ``docs/structures.md``) and ``DIR/mode_<k>.png``
plots of the lowest modes. Spin rates other than 0 add complex (gyroscopic) modes about the file's
``[spin]`` axis; a spin rate of 0 is always analysed as the real modes.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

__all__ = ["main", "plot_modes"]


def plot_modes(out_dir, s, res, n_plot=4) -> list:
    """Save ``mode_<k>.png`` (k = 1..n_plot): undeformed (grey) and deformed (colour) nodes and elements,
    2-D for line/planar structures (in-plane axis of largest extent against the DOF of largest motion), 3-D
    otherwise; the largest displacement is drawn at 15% of the structure's size."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    X = np.asarray(s.nodes)
    N = min(n_plot, res.omega2.shape[0])
    U = np.asarray(res.full_shapes).reshape(s.n_nodes, 6, -1)[:, :3, :]
    span = max(float(np.ptp(X, axis=0).max()), 1e-9)
    lines = []
    for grp in (s.beams, s.rods):
        if grp is not None:
            lines += list(grp.conn)
    if s.membranes is not None:
        for c in s.membranes.conn:
            lines += [(c[0], c[1]), (c[1], c[2]), (c[2], c[3]), (c[3], c[0])]
    paths = []
    f_hz = np.asarray(res.frequencies_hz)
    for k in range(N):
        u = U[:, :, k]
        amp = 0.15 * span / max(float(np.abs(u).max()), 1e-300)
        Y = X + amp * u
        fig = plt.figure(figsize=(6, 4.5))
        ext = np.ptp(X, axis=0)
        if np.sum(ext > 1e-9 * span) <= 2:  # line or planar structure: a 2-D view is clearer
            h = int(np.argmax(ext))
            v = int(np.argmax(np.where(np.arange(3) == h, -1.0, np.abs(u).max(0))))
            ax = fig.add_subplot()
            for i, j in lines:
                ax.plot(X[[i, j], h], X[[i, j], v], color="0.7", lw=0.8)
                ax.plot(Y[[i, j], h], Y[[i, j], v], color="C0", lw=1.2)
            ax.scatter(X[:, h], X[:, v], s=4, color="0.5")
            ax.scatter(Y[:, h], Y[:, v], s=8, color="C3")
            ax.set_xlabel("xyz"[h] + " [m]")
            ax.set_ylabel("xyz"[v] + " [m]")
            ax.set_title(f"mode {k + 1}: {f_hz[k]:.6g} Hz")
            p = Path(out_dir) / f"mode_{k + 1}.png"
            fig.savefig(p, dpi=90)
            plt.close(fig)
            paths.append(str(p))
            continue
        ax = fig.add_subplot(projection="3d")
        for i, j in lines:
            ax.plot(*X[[i, j]].T, color="0.7", lw=0.8)
            ax.plot(*Y[[i, j]].T, color="C0", lw=1.2)
        ax.scatter(*X.T, s=4, color="0.5")
        ax.scatter(*Y.T, s=8, color="C3")
        ax.set_title(f"mode {k + 1}: {f_hz[k]:.6g} Hz")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m]")
        p = Path(out_dir) / f"mode_{k + 1}.png"
        fig.savefig(p, dpi=90)
        plt.close(fig)
        paths.append(str(p))
    return paths


def main(args) -> int:
    """Entry point called by ``stariss_jax.cli`` with ``args.structure`` (path), ``args.spin_rpm`` (list of
    float, rpm) and ``args.out`` (folder). Returns the exit status (0 on success)."""
    import equinox as eqx

    from stariss_jax.structures import assembly as asm
    from stariss_jax.structures import export, gyroscopic, io, modal

    path = Path(args.structure)
    if not path.is_file():
        raise FileNotFoundError(f"structure file {path} not found")
    s, spec = io.load_structure(path)
    n_modes = spec["modes"]["n_modes"]
    res = eqx.filter_jit(modal.modal_analysis)(s, n_modes)
    spins = [float(r) for r in (getattr(args, "spin_rpm", None) or [0.0])]
    spin_results = []
    sp = spec["spin"]
    for rpm in spins:
        if rpm == 0.0:
            continue
        g = eqx.filter_jit(gyroscopic.spinning_modal_analysis)(
            s, gyroscopic.rpm_to_rad_s(rpm), axis=sp["axis"], point=sp["point"], prestress=sp["prestress"],
            rotational_centrifugal=sp["rotational_centrifugal"], n_modes=n_modes)
        K, _ = asm.assemble(s)
        T = asm.reduction(s, K).T  # shapes are expanded with the zero-spin reduction (same retained DOFs)
        if not np.all(np.isfinite(np.asarray(g.omega))):
            raise ValueError(f"spin {rpm} rpm: K + K_c is not positive definite (free-free or beyond divergence)")
        spin_results.append((rpm, g, T))
    if any(r == 0.0 for r in spins) and spin_results:
        spin_results.insert(0, (0.0, _as_gyro(res), asm.reduction(s).T))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    info = export.write_modes(out, s, res, title=spec["title"], damping=spec["modes"]["damping"],
                              participation_point=spec["modes"]["participation_point"],
                              spin_results=spin_results or None, source=str(path))
    plot_modes(out, s, res)
    f = np.asarray(info["frequencies_hz"])
    print(f"{spec['title']}: {info['boundary']}, {s.n_nodes} nodes, {len(f)} modes -> {out}")
    for k, fk in enumerate(f[:10]):
        print(f"  mode {k + 1:3d}  {fk:14.6g} Hz")
    for r, g, _ in spin_results:
        print(f"  spin {r:g} rpm: " + ", ".join(f"{x:.6g}" for x in np.asarray(g.frequencies_hz)[:6]) + " Hz")
    return 0


def _as_gyro(res):
    from stariss_jax.structures.gyroscopic import GyroModes

    q = res.shapes.astype(complex)
    return GyroModes(omega=res.omega, shapes=q, velocity_shapes=1j * res.omega.astype(q.dtype)[None, :] * q)
