"""The one jitted entry point: :func:`simulate`.

``simulate(params, config)`` integrates the case from t = 0 to ``config.t_end`` and returns a :class:`Solution`
with the saved states, the output channels and the summary. It is pure in ``params``: wrap it in ``jax.vmap``
for sweeps and ``jax.grad`` for sensitivities (see :mod:`stariss_jax.analysis`); values of ``params`` never
cause a retrace, only a different ``config`` does.
"""

from __future__ import annotations

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp

from stariss_jax.integrate.rk4 import rk4_solve
from stariss_jax.orbit.sampled import sampled_fn
from stariss_jax.sim.discrete import discrete_update, has_updates
from stariss_jax.sim.dynamics import derivative, diagnostics, orbit_frame, prepare
from stariss_jax.sim.initial import initial_state
from stariss_jax.sim.model import Config, Params, State
from stariss_jax.sim.summary import summarize


class Solution(eqx.Module):
    """Result of :func:`simulate`.

    Attributes:
        ts: save times (N,) [s]; states: ``State`` with a leading time axis N; channels: dict of output channels
            with a leading time axis; summary: dict of scalar (and per-array) summaries;
        ok: True when the solver finished and the final state is finite (diffrax failures and NaNs both clear
            it); message: solver result code (0 = success) as an int array.
    """

    ts: jax.Array
    states: State
    channels: dict
    summary: dict
    ok: jax.Array
    result_code: jax.Array


def _solve_states(params: Params, config: Config, y0: State | None, t0, prep):
    if y0 is None:
        y0 = initial_state(params, config)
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
        # the orbit frame depends on time only: evaluate it once, vectorised, on the RK4 stage grid
        f = lambda t, y, frame: derivative(t, y, params, config, frame, prep)  # noqa: E731
        frame_fn = lambda t: orbit_frame(t, params, config)  # noqa: E731
        if config.orbit_sample_dt > 0:
            frame_fn = sampled_fn(frame_fn, t0, n_save * config.save_every * config.dt, config.orbit_sample_dt)
        ts, ys = rk4_solve(
            f, y0, config.dt, n_save, config.save_every, t0=t0, env_fn=frame_fn, discrete=discrete
        )
        code = jnp.asarray(0)
        return ts, ys, code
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
    return ts, sol.ys, jnp.asarray(sol.result._value)


def _simulate(params: Params, config: Config, y0: State | None = None, t0=0.0) -> Solution:
    prep = prepare(params, config)  # parameter-only quantities (modal integrals), once per simulation
    ts, ys, code = _solve_states(params, config, y0, t0, prep)
    channels = jax.vmap(lambda t, y: diagnostics(t, y, params, config, prep))(ts, ys)
    finite = jnp.all(jnp.stack([jnp.all(jnp.isfinite(leaf)) for leaf in jax.tree_util.tree_leaves(ys)]))
    ok = jnp.logical_and(code == 0, finite)
    return Solution(
        ts=ts, states=ys, channels=channels, summary=summarize(ts, channels, config.t_acquire), ok=ok, result_code=code
    )


@eqx.filter_jit
def simulate(params: Params, config: Config, y0: State | None = None, t0=0.0) -> Solution:
    """Integrate ``params`` under static ``config`` from ``t0`` [s] for ``config.t_end`` seconds.

    Args:
        params: parameters (any leaf may be traced: ``vmap``/``grad`` through this call).
        config: static configuration.
        y0: start state; ``None`` builds the initial state of ``params`` (t0 should then be 0).
        t0: start time [s] (used by chunked runs of the command line).

    Returns:
        :class:`Solution` with ``n_steps // save_every + 1`` saved points including the start.
    """
    return _simulate(params, config, y0, t0)
