"""Shared test helpers: central finite differences and pytree comparison."""

from __future__ import annotations

import contextlib
import os

import numpy as np


def central_difference(fun, x: float, h: float) -> float:
    """Second-order central difference of a scalar function ``fun`` at ``x`` with step ``h``."""
    return (float(fun(x + h)) - float(fun(x - h))) / (2.0 * h)


def rel_err(a, b, floor: float = 0.0) -> float:
    """Max-norm relative difference ``|a-b|_inf / max(|b|_inf, floor)``."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), floor, 1e-300))


def phase3_rigid_damped_source(t_end: str, save_every: int, transverse_rate: str | None = None) -> str:
    """The text of ``phase3-rigid`` with the wobble damper in the loop (exact rate limiter, the stable steering
    gain ``eps_rate = 1 rad/s`` of docs/phase3.md [C8]), horizon ``t_end`` (a quantity, e.g. ``"40 s"``), outputs
    every ``save_every`` steps, and optionally another transverse rate (a TOML value, e.g.
    ``'{ value = [0.0, 1e-4, 0.0], unit = "rad/s" }'``); data paths made absolute so that the text can be written
    to any folder."""
    from stariss_jax.paths import data_dir

    src = (data_dir() / "cases/phase3/phase3-rigid.toml").read_text()
    src = src.replace("wobble = false", "wobble = true\nsmooth = false").replace('t_end = "60 s"', f't_end = "{t_end}"')
    src = src.replace("save_every = 10", f"save_every = {save_every}")
    if transverse_rate is not None:
        src = src.replace('transverse_rate = { value = [0.0, 0.3, 0.2], unit = "deg/s" }',
                          f"transverse_rate = {transverse_rate}")
    return src.replace('"stations/', f'"{data_dir()}/stations/') + '\n[wobble]\neps_rate = "1 rad/s"\n'


def notebook_kernel_arguments() -> list[str]:
    """Arguments for the notebook kernels the suite starts (``nbclient.NotebookClient(extra_arguments=...)``):
    the kernel raises its garbage-collector thresholds at start-up as the suite's workers do
    (:func:`stariss_jax.gc_thresholds.raise_for_tracing`), before the notebook's first cell. The notebooks
    themselves are unchanged."""
    return ["--IPKernelApp.exec_lines=['from stariss_jax import gc_thresholds; gc_thresholds.raise_for_tracing()']"]


#: the suite's XLA backend level-0 flag (tests/conftest.py adds it to ``XLA_FLAGS``)
XLA_OPT0_FLAG = "--xla_backend_optimization_level=0"


@contextlib.contextmanager
def full_opt_subprocesses():
    """``XLA_FLAGS`` without the suite's level-0 flag while the block runs, so that the subprocesses started in it
    (a notebook kernel, the command line) compile at XLA's default backend level 3: for those whose cost is
    running compiled programs rather than compiling them (docs/testing.md, "Session 10"). The test process's
    own compilations are not affected (XLA read the flags when its backend started; the ``xla_full_opt`` marker
    of tests/conftest.py covers those)."""
    old = os.environ.get("XLA_FLAGS")
    if old is not None:
        os.environ["XLA_FLAGS"] = " ".join(f for f in old.split() if f != XLA_OPT0_FLAG)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("XLA_FLAGS", None)
        else:
            os.environ["XLA_FLAGS"] = old


class Compiles:
    """Records the compiled function names of XLA compilations (``/jax/core/compile/backend_compile_duration``,
    also fired on a persistent-cache hit) while active (``with counter as c: ...``, then ``c.names``); with
    ``events=Compiles.TRACES_AND_COMPILES`` JAX's traces too. One listener per instance, for the life of the
    process: make one per test module."""

    COMPILES = ("/jax/core/compile/backend_compile_duration",)
    TRACES_AND_COMPILES = ("/jax/core/compile/jaxpr_trace_duration", "/jax/core/compile/backend_compile_duration")

    def __init__(self, events: tuple[str, ...] = COMPILES):
        import jax  # not at import: conftest imports this module before it sets the XLA flags

        self.events = events
        self.names: list[str] = []
        self.active = False
        jax.monitoring.register_event_duration_secs_listener(self._on)

    def _on(self, name, duration, **kw):
        if self.active and name in self.events:
            self.names.append(str(kw.get("fun_name", "?")))

    def __enter__(self):
        self.names, self.active = [], True
        return self

    def __exit__(self, *exc):
        self.active = False

    def count(self, fun_name: str) -> int:
        return sum(n == f"jit({fun_name})" for n in self.names)
