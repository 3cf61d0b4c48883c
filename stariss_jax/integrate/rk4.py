"""Classical fixed-step RK4 under ``lax.scan`` (the report integrated with a fixed step too, 4.1.4/Fig 4-5)."""

from __future__ import annotations

import jax
import jax.numpy as jnp
from jax.flatten_util import ravel_pytree


_C = (0.0, 0.5, 0.5, 1.0)  # stage times (and the RK4 a_{i,i-1})
_B = (1.0 / 6.0, 1.0 / 3.0, 1.0 / 3.0, 1.0 / 6.0)
_ENV = (0, 1, 1, 2)  # which precomputed time-only input each stage uses


def rk4_step(f, t, y, dt, env=None):
    """One classical RK4 step of ``y' = f(t, y)`` for a pytree ``y``.

    The four stages run as a ``lax.scan`` so that ``f`` is traced (and compiled) once instead of four times; the
    stage arithmetic runs on the state flattened to one vector (one fused update per stage instead of one per
    pytree leaf). With ``env`` (a pytree whose leaves have a leading axis of 3: values at ``t``, ``t + dt/2``,
    ``t + dt``), the vector field is called as ``f(t, y, env_k)``: time-only inputs (the orbit frame) precomputed
    outside the loop.
    """
    c = jnp.asarray(_C)
    b = jnp.asarray(_B)
    idx = jnp.asarray(_ENV)
    x, unravel = ravel_pytree(y)

    def fx(t_i, x_i, e):
        k = f(t_i, unravel(x_i)) if e is None else f(t_i, unravel(x_i), e)
        return ravel_pytree(k)[0]

    def stage(carry, i):
        k_prev, acc = carry
        x_i = x + (c[i] * dt) * k_prev
        e = None if env is None else jax.tree_util.tree_map(lambda a: a[idx[i]], env)
        k = fx(t + c[i] * dt, x_i, e)
        return (k, acc + b[i] * k), None

    zero = jnp.zeros_like(x)
    (_, acc), _ = jax.lax.scan(stage, (zero, zero), jnp.arange(4))
    return unravel(x + dt * acc)


CHECKPOINT_SCHEDULES = ("block", "step", "step+block", "none", "stage")


def stage_grid(env_fn, t0, dt, n_steps: int):
    """The time-only inputs ``env_fn(t)`` (a pytree) on RK4's stage grid ``t0 + k dt / 2``, k = 0..2 n_steps, one
    vectorised evaluation (every leaf gains a leading axis of ``2 n_steps + 1``): the end point of a step is the
    start of the next, so each step uses the entries ``2 i``, ``2 i + 1``, ``2 i + 2``.

    Computed once per run and shared: :func:`rk4_solve` takes it as ``env_grid``, and the caller reads the start
    (:func:`grid_start`) and the save points (:func:`grid_at_saves`) from it instead of evaluating ``env_fn`` again
    (one copy of the orbit generator in the compiled program instead of three: docs/numerics.md)."""
    t0 = jnp.asarray(t0, dtype=jnp.float64)
    return jax.vmap(env_fn)(t0 + 0.5 * dt * jnp.arange(2 * n_steps + 1, dtype=jnp.float64))


def grid_start(env_grid):
    """The entry of a :func:`stage_grid` at its first time ``t0``."""
    return jax.tree_util.tree_map(lambda a: a[0], env_grid)


def grid_at_saves(env_grid, save_every: int):
    """The entries of a :func:`stage_grid` at the save times ``t0 + j save_every dt`` (j = 0..n_save), the times of
    :func:`rk4_solve`'s saved states."""
    return jax.tree_util.tree_map(lambda a: a[:: 2 * save_every], env_grid)


def rk4_solve(f, y0, dt, n_save: int, save_every: int, checkpoint: bool | str = True, t0=0.0, env_fn=None,
              discrete=None, env_grid=None):
    """Integrate from ``t0`` and return the states at ``t = t0 + k * save_every * dt``, k = 0..n_save.

    ``dt`` and ``t0`` may be traced; ``n_save`` and ``save_every`` are static counts.

    ``env_fn(t) -> pytree`` (optional) gives time-only inputs; it is evaluated once, vectorised, at every stage
    time of the grid, and ``f`` is then called as ``f(t, y, env)``. ``env_grid`` (optional, instead of ``env_fn``)
    is that evaluation done by the caller (:func:`stage_grid` with the same ``t0``, ``dt`` and
    ``n_save * save_every`` steps), for a caller that also needs the inputs at the start or the save times.

    ``discrete(t, y) -> y`` (optional; ``discrete(t, y, env_t)`` when ``env_fn`` is given, ``env_t`` = the
    time-only inputs at ``t``) is applied at the start of every step, before the stages: latches and other
    discrete logic that must stay exact (stick/slip, jet on/off). The vector field sees the latches constant
    within a step, so RK4 keeps its order between events; switching instants are quantised to the step. Saved
    states are those before the update of the step that starts there.

    ``checkpoint`` sets what reverse mode stores and recomputes (``jax.checkpoint``; docs/numerics.md,
    "Reverse-mode checkpointing"); forward runs, ``jvp`` and ``vmap`` do not depend on it:

    - ``"block"`` (or ``True``, the default): the carry at each saved point; the reverse pass recomputes each
      interval of ``save_every`` steps storing every stage intermediate of the interval, then transposes it.
      Gradient memory scales with the saved points and the interval, not with the steps.
    - ``"step"``: the carry of every step (``n_save * save_every`` states); the reverse pass recomputes one step
      at a time. Faster (one step's residuals stay in cache) and a smaller reverse program, for states small
      enough to store once per step.
    - ``"step+block"``: the carry at each saved point; each interval is recomputed storing its step carries,
      then one step at a time (one more forward sweep than ``"block"``; memory of one interval of carries).
    - ``"stage"``: the input of every vector-field evaluation (4 per step: ``n_save * save_every * 4`` flat
      states, with the stage times and time-only inputs); the reverse pass re-evaluates the vector field at one
      stage, storing its residuals, and transposes it at once. No forward recomputation of the step and no
      stage-stacked residuals: the fastest gradient for small states (docs/numerics.md, "Reverse-mode cost
      (session 9)"); memory 4x ``"step"``'s carries (0.27 GB for 1e5 steps of 84 floats).
    - ``"none"`` (or ``False``): no rematerialisation; every stage intermediate of every step is stored.

    Returns:
        ``(ts (n_save + 1,), ys, t_fail)`` with every leaf of ``ys`` stacked along a new leading axis, and
        ``t_fail`` the end time [s] of the first step whose state is not finite (``inf`` when every step is
        finite): the time a failure is reported at, to one step rather than one output interval.
    """

    t0 = jnp.asarray(t0, dtype=jnp.float64)
    envs = None
    if env_fn is not None and env_grid is not None:
        raise ValueError("rk4_solve: give env_fn or env_grid, not both")
    n = n_save * save_every
    half = stage_grid(env_fn, t0, dt, n) if env_fn is not None else env_grid  # shared end points
    if half is not None:
        envs = jax.tree_util.tree_map(
            lambda a: jnp.stack([a[0:-1:2], a[1::2], a[2::2]], axis=1).reshape((n_save, save_every, 3) + a.shape[1:]),
            half,
        )

    schedule = _schedule(checkpoint)
    # "stage": the vector field (and the discrete update) is rematerialised where it is transposed, from its stored
    # inputs; no CSE barrier needed inside a scan
    f_stage = jax.checkpoint(f, prevent_cse=False) if schedule == "stage" else f
    if discrete is not None and schedule == "stage":
        discrete = jax.checkpoint(discrete, prevent_cse=False)

    def inner(carry, env):
        t, y, t_fail = carry
        if discrete is not None:
            y = discrete(t, y) if env is None else discrete(t, y, jax.tree_util.tree_map(lambda a: a[0], env))
        y_new = rk4_step(f_stage, t, y, dt, env)
        finite = jnp.all(jnp.isfinite(ravel_pytree(y_new)[0]))
        t_fail = jnp.where(finite | jnp.isfinite(t_fail), t_fail, t + dt)
        return (t + dt, y_new, t_fail), None

    step = inner
    if schedule in ("step", "step+block"):
        step = jax.checkpoint(inner, prevent_cse=False)  # inside a scan: no CSE barrier needed

    def block(carry, env):
        return jax.lax.scan(step, carry, env, length=save_every)[0]

    if schedule in ("block", "step+block"):
        block = jax.checkpoint(block)

    def outer(carry, env):
        carry = block(carry, env)
        return carry, carry[1]

    (_, _, t_fail), ys = jax.lax.scan(outer, (t0, y0, jnp.asarray(jnp.inf)), envs, length=n_save)
    ys = jax.tree_util.tree_map(lambda a, b: jnp.concatenate([a[None], b]), y0, ys)
    ts = t0 + jnp.arange(n_save + 1, dtype=float) * (save_every * dt)
    return ts, ys, t_fail


def _schedule(checkpoint) -> str:
    if checkpoint is True:
        return "block"
    if checkpoint is False or checkpoint is None:
        return "none"
    if checkpoint not in CHECKPOINT_SCHEDULES:
        raise ValueError(f"checkpoint = {checkpoint!r}: expected a bool or one of {CHECKPOINT_SCHEDULES}")
    return checkpoint
