"""``simulate``'s reverse-mode checkpoint schedule (``stariss_jax.sim.simulate.RK4_CHECKPOINT``) keys its program.

The schedule was read when ``simulate``'s jitted core was traced and was not part of its cache key, so a change
after a first call silently reused the first schedule's program (session 9). It is now a static argument of the
jitted core. The check traces the gradient of a short ``phase1-rigid`` run (40 steps, no compilation) under two
schedules: the programs differ, and switching back gives the first program again (the cache hit is of the right
schedule). The values of the gradients under each schedule are checked in ``tests/test_rk4_checkpoint.py``.
"""

import jax
import jax.numpy as jnp

from stariss_jax.sim import simulate as simulate_module
from stariss_jax.sim.case import load_case
from stariss_jax.sim.model import set_path
from stariss_jax.sim.simulate import simulate


def _gradient_program(monkeypatch, schedule, params, config):
    monkeypatch.setattr(simulate_module, "RK4_CHECKPOINT", schedule)

    def objective(k):
        return simulate(set_path(params, "acs.k_rate", k), config).summary["rms_pointing_error_deg"]

    return str(jax.make_jaxpr(jax.grad(objective))(jnp.asarray(float(params.acs.k_rate))))


def test_changing_the_schedule_changes_the_gradient_program(monkeypatch):
    case = load_case("phase1-rigid")
    config = case.config.replace(t_end=40 * case.config.dt, save_every=20)
    step = _gradient_program(monkeypatch, "step", case.params, config)
    block = _gradient_program(monkeypatch, "block", case.params, config)
    assert block != step
    assert _gradient_program(monkeypatch, "step", case.params, config) == step
