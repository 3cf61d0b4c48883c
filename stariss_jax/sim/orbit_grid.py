"""The orbit frames of a fixed-step run on its RK4 stage grid, as a compiled program of their own.

The RTN frame depends on time and the orbit parameters only (report 4.1.6, :func:`~stariss_jax.sim.dynamics.
orbit_frame`). :func:`stariss_jax.sim.simulate.simulate` evaluates it on the stage grid ``t0 + k dt / 2``
(k = 0..2 n, :func:`stariss_jax.integrate.rk4.stage_grid`) with :func:`orbit_grid` before it calls the compiled
run, which then takes the frames as an input. The Brouwer-Lyddane generator is as large a program as the vector
field, so the run's program is that much smaller to compile, and the frame program is compiled once per orbit model
and step count, shared by every case, actuator set and array model of that length (docs/numerics.md, "One orbit
generator per program").

Under an outer ``jit``, ``vmap`` or ``grad`` both calls are traced into the caller's program, as one function
would be; the values are the same either way (the same operations on the same inputs).
"""

from __future__ import annotations

import functools

import jax
import jax.numpy as jnp

from stariss_jax.integrate.rk4 import stage_grid
from stariss_jax.orbit.sampled import sampled_fn
from stariss_jax.sim.dynamics import orbit_frame_of


def n_grid_steps(n_steps: int, save_every: int) -> int:
    """The steps a fixed-step run takes: ``n_save * save_every`` with ``n_save = max(1, n_steps // save_every)``
    (:func:`stariss_jax.sim.simulate.simulate` saves ``n_save + 1`` states)."""
    return max(1, n_steps // save_every) * save_every


def frame_function(orbit, orbit_model: str, sample_steps: int, dt, t0, n_steps: int):
    """``frame(t) -> (C_oi (3, 3), w_oi_o (3,))`` over a run of ``n_steps`` steps of ``dt`` [s] from ``t0`` [s]:
    the orbit model itself, or with ``sample_steps > 0`` its cubic interpolant on samples every ``sample_steps``
    steps (:func:`stariss_jax.orbit.sampled.sampled_fn`; ``Config.orbit_sample_steps``)."""
    fn = lambda t: orbit_frame_of(t, orbit, orbit_model)  # noqa: E731
    if sample_steps > 0:
        fn = sampled_fn(fn, t0, -(-n_steps // sample_steps), sample_steps * dt)
    return fn


def frames_on_grid(orbit, orbit_model: str, sample_steps: int, dt, t0, n_steps: int):
    """The frames on the stage grid of ``n_steps`` steps: ``(C_oi (2 n + 1, 3, 3), w_oi_o (2 n + 1, 3))``."""
    return stage_grid(frame_function(orbit, orbit_model, sample_steps, dt, t0, n_steps), t0, dt, n_steps)


@functools.partial(jax.jit, static_argnames=("orbit_model", "sample_steps", "n_steps"))
def _frames_on_grid_compiled(orbit, dt, t0, *, orbit_model: str, sample_steps: int, n_steps: int):
    return frames_on_grid(orbit, orbit_model, sample_steps, dt, t0, n_steps)


def orbit_grid(params, config, t0):
    """The frames on the stage grid of the run ``simulate(params, config)`` from ``t0`` [s], as one compiled program
    keyed on the orbit model, the sampling and the step count (``params.orbit``, ``config.dt`` and ``t0`` traced)."""
    n = n_grid_steps(config.n_steps, config.save_every)
    return _frames_on_grid_compiled(params.orbit, jnp.asarray(config.dt, dtype=jnp.float64),
                                    jnp.asarray(t0, dtype=jnp.float64), orbit_model=config.orbit_model,
                                    sample_steps=int(config.orbit_sample_steps), n_steps=n)
