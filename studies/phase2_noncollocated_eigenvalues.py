"""Closed-loop eigenvalues of the Phase II cases about their commanded attitude (docs/phase2.md, "Why
phase2-noncollocated grows").

The Jacobian of ``phase2.derivative`` (``jax.jacfwd`` on the raveled ``Phase2State``) at the initial state with the
acquisition error removed (attitude = the commanded -90, 0, 0 deg, so the CMG is off its torque limit and the loop
acts linearly; at the case's own initial state the simplified CMG is saturated and the Jacobian shows the open
loop only). Variants for the sign check are built by patching the two sensor lines of a copy of
``stariss_jax/sim/phase2.py`` in memory (the model in the package is not changed):

* ``flipped``: sensed attitude ``phi + Gamma''_s eta_s`` and rate ``w - Gamma''_s eta_s'`` (the opposite sign);
* ``rigid sensing``: the sensor sees the station reference frame only.

Run: ``python studies/phase2_noncollocated_eigenvalues.py`` (about a minute on one core).
"""

from __future__ import annotations

import sys
import tempfile
import types
from pathlib import Path

import jax
import numpy as np
from jax.flatten_util import ravel_pytree

jax.config.update("jax_enable_x64", True)

import stariss_jax.sim.phase2 as P2  # noqa: E402
from stariss_jax.paths import cases_dir  # noqa: E402

SENSOR_LINES = {
    "flipped": [("phi_sensed = phi_eps - th_s", "phi_sensed = phi_eps + th_s"),
                ("rate_sensed = rate_err + th_s_dot", "rate_sensed = rate_err - th_s_dot"),
                ("b.w_s + th_s_dot, phi_sensed", "b.w_s - th_s_dot, phi_sensed")],
    "rigid sensing": [("th_s, th_s_dot = G2s @ state.eta_s, G2s @ state.eta_s_dot",
                       "th_s, th_s_dot = 0.0 * (G2s @ state.eta_s), 0.0 * (G2s @ state.eta_s_dot)")],
}


def variant(label):
    """A copy of the Phase II module with its sensor lines patched (in memory only)."""
    src = Path(P2.__file__).read_text()
    for old, new in SENSOR_LINES[label]:
        if old not in src:
            raise RuntimeError(f"sensor line not found in phase2.py: {old!r}")
        src = src.replace(old, new)
    name = "stariss_jax.sim._phase2_" + label.replace(" ", "_")
    mod = types.ModuleType(name)
    mod.__package__, mod.__file__ = "stariss_jax.sim", P2.__file__
    sys.modules[name] = mod
    exec(compile(src, P2.__file__, "exec"), mod.__dict__)
    return mod


def at_commanded_attitude(case, tmp):
    text = (cases_dir() / "phase2" / f"{case}.toml").read_text()
    old = 'attitude = { value = [-89.9, 0.05, -0.05], unit = "deg" }'
    if old not in text:
        raise RuntimeError(f"{case}: initial attitude line not found")
    path = Path(tmp) / f"{case}-commanded.toml"
    path.write_text(text.replace(old, 'attitude = { value = [-90.0, 0.0, 0.0], unit = "deg" }'))
    return path


def eigenvalues(path, mod=P2):
    """``(lam, V, is_station)``: eigenvalues, eigenvectors and the mask of the station modal coordinates."""
    _, p, cfg, _ = mod.load_phase2_case(path)
    y0 = mod.initial_state(p, cfg)
    x0, unravel = ravel_pytree(y0)
    A = np.asarray(jax.jacfwd(lambda x: ravel_pytree(mod.derivative(0.0, unravel(x), p, cfg))[0])(x0))
    lam, V = np.linalg.eig(A)
    N = p.station.frequency.shape[0]
    probe = mod.Phase2State(base=jax.tree_util.tree_map(np.zeros_like, y0.base), eta_s=np.ones(N),
                            eta_s_dot=np.zeros(N), eta_f=y0.eta_f, eta_f_dot=y0.eta_f_dot)
    return lam, V, np.asarray(ravel_pytree(probe)[0]) == 1, np.asarray(p.station.frequency)


def report(label, path, mod=P2, n=5):
    lam, V, is_s, f_s = eigenvalues(path, mod)
    osc = [i for i in np.argsort(-lam.real) if 3.0 < lam[i].imag < 40.0]  # 0.5 .. 6 Hz, one of each pair
    print(f"\n{label}: largest real part {lam.real.max():+.3e} 1/s (oscillatory 0.5-6 Hz: "
          f"{lam[osc[0]].real:+.3e} 1/s)")
    for i in osc[:n]:
        k = int(np.argmax(np.abs(V[is_s, i])))
        print(f"  {lam[i].real:+.4f} {lam[i].imag:+.4f}j 1/s  f = {lam[i].imag / (2 * np.pi):.3f} Hz  "
              f"zeta = {-lam[i].real / abs(lam[i]):+.4f}  largest station mode {k + 1} ({f_s[k] / (2 * np.pi):.3f} Hz)")


def main():
    with tempfile.TemporaryDirectory() as tmp:
        nc, bl = at_commanded_attitude("phase2-noncollocated", tmp), at_commanded_attitude("phase2-baseline", tmp)
        report("phase2-baseline (collocated, as built)", bl)
        report("phase2-noncollocated (as built)", nc)
        for label in SENSOR_LINES:
            report(f"phase2-noncollocated ({label})", nc, variant(label))


if __name__ == "__main__":
    main()
