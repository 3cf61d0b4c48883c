"""Profile of one RK4 step of phase1-baseline (issue 3): vector field, rigid core, hybrid terms, stage arithmetic.

Usage: python studies/benchmarks/profile_flexible.py   (prints microseconds per evaluation / step; each part is
timed in a 2000-iteration fori_loop of an already compiled function; parts timed alone may be partly removed by
XLA dead-code elimination, so read them as lower bounds).
"""
import time, jax, jax.numpy as jnp, numpy as np
import stariss_jax
from stariss_jax.sim.case import load_case
from stariss_jax.sim import dynamics
from stariss_jax.sim.initial import initial_state
from stariss_jax.bodies import rigid, flexible
from stariss_jax.integrate.rk4 import rk4_step
c = load_case("phase1-baseline"); p = c.params; cfg = c.config.replace(orbit_model="circular")
y0 = initial_state(p, cfg); prep = dynamics.prepare(p, cfg); frame = dynamics.orbit_frame(0.0, p, cfg)
N = 2000
def loop(body):
    f = jax.jit(lambda y: jax.lax.fori_loop(0, N, lambda i, yy: body(yy), y))
    jax.block_until_ready(f(y0))
    t = time.perf_counter(); jax.block_until_ready(f(y0)); return (time.perf_counter() - t) / N * 1e6
def eval_body(y):
    d = dynamics.derivative(0.0, y, p, cfg, frame, prep)
    return jax.tree_util.tree_map(lambda a, b: a + 1e-12 * b, y, d)
def rigid_body(y):
    nu = jnp.concatenate([y.v_s, y.w_s, y.u.reshape(-1)])
    dyn = rigid.rigid_dynamics(p.station, p.drivers, dynamics._ghost_arrays(), y.theta, nu)
    return jax.tree_util.tree_map(lambda a: a, y.__class__(**{**{k: getattr(y, k) for k in y.__dataclass_fields__}, "w_s": y.w_s + 1e-12 * dyn.q_bias[3:6]}))
def app_body(y):
    s = 0.0
    for J in range(2):
        tm = flexible.appendage_terms(prep.integrals, J, y.eta[J], y.eta_dot[J], y.w_s, p.arrays.stiffness_scale)
        s = s + tm.bias6[0] + tm.elastic[0] + tm.inertia6[0, 0]
    return y.__class__(**{**{k: getattr(y, k) for k in y.__dataclass_fields__}, "w_s": y.w_s + 1e-12 * s})
env = jax.tree_util.tree_map(lambda a: jnp.stack([a, a, a]), frame)
def step_body(y):
    return rk4_step(lambda t, yy, e: dynamics.derivative(t, yy, p, cfg, e, prep), 0.0, y, 1e-9, env)
n_leaves = len(jax.tree_util.tree_leaves(y0))
print(f"state leaves: {n_leaves}")
print(f"derivative (full vector field): {loop(eval_body):.1f} us/eval")
print(f"rigid core alone (hand-derived Jacobians, lower bound): {loop(rigid_body):.1f} us/eval")
print(f"appendage terms alone, both arrays (lower bound): {loop(app_body):.1f} us/eval")
print(f"one RK4 step (4 evaluations + stage arithmetic): {loop(step_body):.1f} us/step")
