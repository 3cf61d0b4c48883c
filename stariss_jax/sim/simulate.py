"""The one jitted entry point: :func:`simulate`.

``simulate(params, config)`` integrates the case from t = 0 to ``config.t_end`` and returns a :class:`Solution`
with the saved states, the output channels and the summary. It is pure in ``params``: wrap it in ``jax.vmap``
for sweeps and ``jax.grad`` for sensitivities (see :mod:`stariss_jax.analysis`); values of ``params`` never
cause a retrace, only a different ``config`` does.
"""

from __future__ import annotations

import dataclasses

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp

from stariss_jax.integrate.rk4 import grid_at_saves, grid_start, rk4_solve
from stariss_jax.sim.discrete import discrete_update, has_updates
from stariss_jax.sim.dynamics import derivative, diagnostics, prepare
from stariss_jax.sim.initial import initial_state
from stariss_jax.sim.model import Config, Params, State
from stariss_jax.sim.orbit_grid import frames_on_grid, n_grid_steps, orbit_grid
from stariss_jax.sim.summary import summarize

#: Checkpoint schedule of the RK4 path in reverse mode (:func:`stariss_jax.integrate.rk4.rk4_solve`; docs/numerics.md,
#: "Reverse-mode checkpointing"). Read at every call of :func:`simulate` and passed to the compiled program as a
#: static argument, so changing it selects (and if needed compiles) the program of the new schedule; plain forward
#: runs, ``jvp`` and ``vmap`` do not depend on it.
RK4_CHECKPOINT = "stage"


class Solution(eqx.Module):
    """Result of :func:`simulate`.

    Attributes:
        ts: save times (N,) [s]; states: ``State`` with a leading time axis N; channels: dict of output channels
            with a leading time axis; summary: dict of scalar (and per-array) summaries;
        ok: True when the solver finished and the final state is finite (diffrax failures and NaNs both clear
            it); result_code: solver result code (0 = success) as an int array;
        t_fail: time [s] at which the state first became non-finite (``inf`` when it never did): the end of the
            first non-finite RK4 step, or the first non-finite save time of a diffrax solve.
    """

    ts: jax.Array
    states: State
    channels: dict
    summary: dict
    ok: jax.Array
    result_code: jax.Array
    t_fail: jax.Array


def _solve_states(params: Params, config: Config, y0: State | None, t0, prep, checkpoint, grid=None):
    """``(ts, ys, result_code, t_fail, frames)``: the saved states and, on the RK4 path, the orbit frames at the
    save times (read from the frames of the RK4 stage grid, so that the compiled program holds one copy of the
    orbit generator, not three; ``None`` on the diffrax path). ``checkpoint``: the RK4 reverse-mode schedule
    (:data:`RK4_CHECKPOINT`); ``grid``: the frames on the stage grid (:func:`stariss_jax.sim.orbit_grid.orbit_grid`),
    or ``None`` to evaluate them here."""
    n_save = max(1, config.n_steps // config.save_every)
    discrete = None
    if has_updates(config):
        if config.solver != "rk4":
            raise ValueError(
                f"config.solver = {config.solver!r}: the exact forms of the full actuators (controller "
                f"{config.controller!r}, ocs {config.ocs!r}) have latches, or the synthetic modes "
                f"(synthetic_integration {config.synthetic_integration!r}) a difference equation, updated once per "
                "fixed step; use solver = 'rk4' (or the smooth actuator forms / continuous synthetic modes)"
            )
        discrete = lambda t, y, frame: discrete_update(t, y, params, config, frame, prep)  # noqa: E731
    if config.solver == "rk4":
        # the orbit frame depends on time only: evaluate it once, vectorised, on the RK4 stage grid; the start
        # state and the channels at the save times read their frames from the same grid
        f = lambda t, y, frame: derivative(t, y, params, config, frame, prep)  # noqa: E731
        if grid is None:
            grid = frames_on_grid(params.orbit, config.orbit_model, config.orbit_sample_steps, config.dt, t0,
                                  n_grid_steps(config.n_steps, config.save_every))
        if y0 is None:
            y0 = initial_state(params, config, grid_start(grid))
        ts, ys, t_fail = rk4_solve(
            f, y0, config.dt, n_save, config.save_every, checkpoint=checkpoint, t0=t0, env_grid=grid,
            discrete=discrete,
        )
        return ts, ys, jnp.asarray(0), t_fail, grid_at_saves(grid, config.save_every)
    if y0 is None:
        y0 = initial_state(params, config)
    term = diffrax.ODETerm(lambda t, y, args: derivative(t, y, params, config, None, prep))
    solver = {
        "tsit5": diffrax.Tsit5,
        "dopri8": diffrax.Dopri8,
        "kvaerno5": diffrax.Kvaerno5,
    }[config.solver]()
    t_save = n_save * config.save_every * config.dt
    ts = t0 + jnp.linspace(0.0, t_save, n_save + 1)
    sol = diffrax.diffeqsolve(
        term,
        solver,
        t0=ts[0],
        t1=ts[-1],
        dt0=config.dt,
        y0=y0,
        saveat=diffrax.SaveAt(ts=ts),
        stepsize_controller=diffrax.PIDController(rtol=config.rtol, atol=config.atol),
        adjoint=diffrax.RecursiveCheckpointAdjoint(),
        max_steps=config.max_steps,
        throw=False,
    )
    finite = _finite_rows(sol.ys)
    t_fail = jnp.where(jnp.all(finite), jnp.inf, ts[jnp.argmin(finite)])
    return ts, sol.ys, jnp.asarray(sol.result._value), t_fail, None


def _finite_rows(ys) -> jax.Array:
    """(N,) True where every leaf of the saved state ``ys`` (leading time axis) is finite."""
    leaves = jax.tree_util.tree_leaves(ys)
    return jnp.all(jnp.stack([jnp.all(jnp.isfinite(a.reshape(a.shape[0], -1)), axis=1) for a in leaves]), axis=0)


def _simulate(params: Params, config: Config, y0: State | None, t0, checkpoint: str, grid=None) -> Solution:
    prep = prepare(params, config)  # parameter-only quantities (modal integrals), once per simulation
    ts, ys, code, t_fail, frames = _solve_states(params, config, y0, t0, prep, checkpoint, grid)
    if frames is None:
        channels = jax.vmap(lambda t, y: diagnostics(t, y, params, config, prep))(ts, ys)
    else:
        channels = jax.vmap(lambda t, y, fr: diagnostics(t, y, params, config, prep, fr))(ts, ys, frames)
    ok = (code == 0) & ~jnp.isfinite(t_fail) & jnp.all(_finite_rows(ys))
    return Solution(
        ts=ts, states=ys, channels=channels, summary=summarize(ts, channels, config.t_acquire), ok=ok,
        result_code=code, t_fail=t_fail,
    )


@eqx.filter_jit
def _simulate_static(params: Params, static: Config, traced: dict, y0: State | None, t0, checkpoint: str,
                     grid) -> Solution:
    # ``checkpoint`` (a string: static under filter_jit) keys the compiled program with the static Config
    return _simulate(params, static.merge(traced), y0, t0, checkpoint, grid)


def simulate(params: Params, config: Config, y0: State | None = None, t0=0.0) -> Solution:
    """Integrate ``params`` under ``config`` from ``t0`` [s] for ``config.t_end`` seconds.

    Compiled once per static half of ``config`` (:meth:`Config.split`): the step ``dt``, the horizon (at a fixed
    step count), the tolerances and the smooth-form sharpness values are traced, so changing them does not
    recompile.

    Args:
        params: parameters (any leaf may be traced: ``vmap``/``grad`` through this call).
        config: configuration.
        y0: start state; ``None`` builds the initial state of ``params`` (t0 should then be 0).
        t0: start time [s] (used by chunked runs of the command line).

    Returns:
        :class:`Solution` with ``n_steps // save_every + 1`` saved points including the start.
    """
    static, traced = config.split()
    t0 = jnp.asarray(t0, dtype=jnp.float64)
    # the orbit frames on the RK4 grid: a program of their own, shared by every run of this length (orbit_grid.py)
    grid = orbit_grid(params, config, t0) if config.solver == "rk4" else None
    return _simulate_static(params, static, traced, y0, t0, RK4_CHECKPOINT, grid)


def compile_simulation(params: Params, config: Config, y0: State, t0=0.0):
    """Compile :func:`simulate` ahead of time for ``(params, config, y0)``; returns ``run(params, y0, t0)``.

    ``run`` takes parameters and a start state of the same structure and shapes (the traced values of ``config``
    are those given here). Used by the command line to time the compilation separately. The lowered program
    is stored beside the persistent compilation cache (:func:`stariss_jax.compilation_cache.compile_exported`),
    so that a second run of the same case structure neither traces nor compiles it again.
    """
    from stariss_jax.compilation_cache import compile_exported

    static, traced = config.split()
    checkpoint = RK4_CHECKPOINT  # the stored program is a forward run: the same for every schedule
    state_tree = jax.tree_util.tree_structure(y0)

    grid_of = lambda p, t: None  # noqa: E731
    if config.solver == "rk4":  # the chunk's orbit frames: their own program, as in simulate, stored as well
        n = n_grid_steps(config.n_steps, config.save_every)
        model, every = config.orbit_model, int(config.orbit_sample_steps)
        dt = jnp.asarray(config.dt, dtype=jnp.float64)
        # stored like the run's program, so that a warm start traces neither (warm compile 1.27 -> 0.8-0.9 s for
        # ~1 s more on a cold one, session 9, BENCHMARKS.md)
        grid_run, _ = compile_exported(
            "orbit_grid", lambda o, h, t: frames_on_grid(o, model, every, h, t, n),
            (params.orbit, dt, jnp.asarray(t0, dtype=jnp.float64)), static=(model, every, n))
        grid_of = lambda p, t: grid_run(p.orbit, dt, t)  # noqa: E731

    def plain(p, tr, y, t, grid):  # the fields as a dict, the states as their leaves: a plain, storable structure
        sol = _simulate(p, static.merge(tr), y, t, checkpoint, grid)
        return {f.name: getattr(sol, f.name) for f in dataclasses.fields(sol)} | {
            "states": jax.tree_util.tree_leaves(sol.states)}

    t0 = jnp.asarray(t0, dtype=jnp.float64)
    run_flat, _ = compile_exported("simulate", plain, (params, traced, y0, t0, grid_of(params, t0)), static=static)

    def run(p: Params, y: State, t) -> Solution:
        t = jnp.asarray(t, dtype=jnp.float64)
        out = run_flat(p, traced, y, t, grid_of(p, t))
        return Solution(**(out | {"states": jax.tree_util.tree_unflatten(state_tree, out["states"])}))

    return run
