"""What the reverse-mode evaluation of the vector field costs, and which part of the model it goes to (issue 10).

Usage: python studies/benchmarks/vjp_parts.py [CASE] [--cut NAME[,NAME...]] [--evaluations 2000] [--repeats 7]

The reverse sweep of a gradient under the ``"stage"`` schedule re-linearises and transposes the vector field once
per RK4 stage (docs/numerics.md, "Reverse-mode checkpointing"), so its cost per step is four times the cost of one
``jax.vjp`` of the vector field. This script times, in one process, ``--evaluations`` evaluations in one compiled
``fori_loop`` (so the loop is hoisted as the simulation's is and dispatch does not count) of:

- ``fwd``: the vector field (``dynamics.derivative`` with the frame and the modal integrals given);
- ``jvp``: its forward-mode derivative along a state tangent;
- ``vjp``: its reverse-mode derivative with respect to the state (re-linearisation + transpose), which is what
  the reverse sweep repeats.

``--cut`` names model functions (``module.function`` among ``flexible.appendage_terms_stack``,
``kane.kane_sums``, ``mech.point_maps``, ``mech.frames``, ``kane.rigid_bias6``) whose array arguments are
wrapped in ``stop_gradient`` before the programs are traced: the derivative then does not flow through that
function, and the drop of ``vjp``'s time is the cost of differentiating it (and the transposes of its consumers
with respect to its outputs). The values are wrong under a cut; it is a measurement, not a model.

Prints one JSON line: microseconds per evaluation (best of ``--repeats``) and the ratios to ``fwd``.
"""

from __future__ import annotations

import argparse
import json
import platform
import time

import jax
import jax.numpy as jnp
import numpy as np

import stariss_jax  # noqa: F401  (float64, the package's XLA flags)
from stariss_jax.bodies import flexible
from stariss_jax.multibody import kane
from stariss_jax.multibody import mechanics as mech
from stariss_jax.sim import dynamics
from stariss_jax.sim.case import load_case
from stariss_jax.sim.initial import initial_state

_MODULES = {"flexible": flexible, "kane": kane, "mech": mech}


def _stop(x):
    if x is None or isinstance(x, (np.ndarray, bool, int, str)) or hasattr(x, "rigid_frames"):
        return x  # static data (index arrays, the System) passes unchanged
    return jax.tree_util.tree_map(jax.lax.stop_gradient, x)


def cut(name: str) -> None:
    """Wrap ``module.function`` so that no derivative flows through its arguments (see the module docstring)."""
    module_name, fn_name = name.split(".")
    module = _MODULES[module_name]
    original = getattr(module, fn_name)

    def wrapped(*args, **kwargs):
        return original(*[_stop(a) for a in args], **kwargs)

    setattr(module, fn_name, wrapped)


def programs(case_name: str, n: int):
    """``(args, {name: compiled loop})`` for the three loops of the module docstring."""
    case = load_case(case_name)
    p, cfg = case.params, case.config
    static, traced = cfg.split()
    y0 = initial_state(p, cfg)
    frame = dynamics.orbit_frame(0.0, p, cfg)
    prep = dynamics.prepare(p, cfg)
    tm = jax.tree_util.tree_map

    def f(y, p, prep):
        return dynamics.derivative(0.0, y, p, static.merge(traced), frame, prep)

    def axpy(a, x, y):
        return tm(lambda u, v: u + a * v, y, x)

    def fwd(y, p, prep):
        return jax.lax.fori_loop(0, n, lambda i, y: axpy(1e-9, f(y, p, prep), y), y)

    def jvp(y, p, prep):
        def body(i, c):
            y, yd = c
            out, od = jax.jvp(lambda yy: f(yy, p, prep), (y,), (yd,))
            return axpy(1e-9, out, y), axpy(1e-9, od, yd)

        return jax.lax.fori_loop(0, n, body, (y, tm(jnp.ones_like, y)))

    def vjp(y, p, prep):
        def body(i, c):
            y, yb = c
            out, back = jax.vjp(lambda yy: f(yy, p, prep), y)
            (g,) = back(yb)
            return axpy(1e-9, out, y), axpy(1e-9, g, yb)

        return jax.lax.fori_loop(0, n, body, (y, tm(jnp.ones_like, y)))

    args = (y0, p, prep)
    return args, {name: jax.jit(fn).lower(*args).compile() for name, fn in
                  (("fwd", fwd), ("jvp", jvp), ("vjp", vjp))}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("case", nargs="?", default="phase1-baseline")
    ap.add_argument("--cut", default="", help="comma-separated module.function names (see the docstring)")
    ap.add_argument("--evaluations", type=int, default=2000)
    ap.add_argument("--repeats", type=int, default=7)
    a = ap.parse_args()
    for name in filter(None, a.cut.split(",")):
        cut(name)
    args, progs = programs(a.case, a.evaluations)
    for c in progs.values():
        jax.block_until_ready(c(*args))
    best = {k: float("inf") for k in progs}
    for _ in range(a.repeats):  # round-robin, so that a change of the machine's load hits all alike
        for k, c in progs.items():
            t = time.perf_counter()
            jax.block_until_ready(c(*args))
            best[k] = min(best[k], time.perf_counter() - t)
    us = {k: v / a.evaluations * 1e6 for k, v in best.items()}
    print(json.dumps({"case": a.case, "cut": a.cut, "us_per_evaluation": us,
                      "over_fwd": {k: v / us["fwd"] for k, v in us.items()}, "jax": jax.__version__,
                      "machine": platform.machine(), "date": time.strftime("%Y-%m-%dT%H:%M:%S")}))


if __name__ == "__main__":
    main()
