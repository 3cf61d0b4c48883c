"""Shared set-up for the Phase I tests: JAX runs and the NumPy reference on the same case."""

from __future__ import annotations

import functools

import jax
import numpy as np

from stariss_jax.frames.rotations import dcm_from_quat
from stariss_jax.reference.case_files import load_reference_case
from stariss_jax.reference.phase1 import Phase1Reference
from stariss_jax.sim.case import apply_overrides, load_case
from stariss_jax.sim.simulate import simulate

#: A controlled case smooth enough for tight adaptive integration on both sides: the proportional RCS law
#: (4.1.5.3.2) and the continuous OCS with 1 s filters (the simplified CMG's exact limiter is not smooth).
CONTROLLED_SETS = (
    "config.controller=rcs_proportional",
    "acs.k_attitude=0.01",
    "acs.k_rate=0.2",
    "ocs.tau_error=1.0",
    "ocs.tau_rate=1.0",
    "ocs.tau_torque=1.0",
)


def case(name: str, sets=(), **cfg):
    """Load a built-in case with overrides; the circular orbit unless ``orbit_model`` is given (the NumPy
    reference implements the circular orbit only)."""
    c = load_case(name)
    p, config = apply_overrides(c.params, c.config, list(sets))
    cfg.setdefault("orbit_model", "circular")
    return p, config.replace(**cfg)


@functools.lru_cache(maxsize=None)
def jax_run(name: str, sets: tuple = (), **cfg):
    p, config = case(name, sets, **cfg)
    return p, config, simulate(p, config)


def reference_for(name: str, sets=(), **cfg):
    """The NumPy reference of a built-in case and its initial state, with the inputs read by the reference's own
    loader (:mod:`stariss_jax.reference.case_files`) from the case file, not taken from the JAX ``Params``: a
    unit slip in either loader then shows as a disagreement. Same ``sets`` / config overrides as :func:`case`."""
    rc = load_reference_case(name, sets, **cfg)
    ref = Phase1Reference(rc.data)
    ini = rc.initial
    y0 = ref.initial(ini["attitude"], ini["rate_offset"], ini["driver_angles"], ini["driver_rates"], rc.start_on_sun)
    return ref, y0


def jax_trajectory(sol):
    """(t, w (N,3), theta (N,2,2), C_is (N,3,3)) of a JAX Solution."""
    C = np.asarray(jax.vmap(dcm_from_quat)(sol.states.q_is))
    return np.asarray(sol.ts), np.asarray(sol.states.w_s), np.asarray(sol.states.theta), C


def ref_trajectory(ref, y0, ts, rtol=1e-12, atol=1e-14):
    rs = ref.integrate(y0, float(ts[-1]), np.asarray(ts), rtol=rtol, atol=atol)
    states = [ref.unpack(rs.y[:, k]) for k in range(rs.y.shape[1])]
    w = np.stack([s["w0"] for s in states])
    th = np.stack([s["theta"] for s in states])
    C = np.stack([s["C0"] for s in states])
    return rs, w, th, C


#: The flexible baseline of the reverse-mode gradient tests (``test_cli``'s ``sensitivity`` command and
#: ``test_flexible_sim``'s root-moment gradients): phase1-baseline as loaded (Brouwer orbit), 10 s (2000 RK4
#: steps), outputs every 50 steps, smooth torque limiter. One static configuration and one set of paths, so that
#: the two tests (one xdist group, one worker) compile the linearised run and the RMS objective's reverse pass
#: once (~135 CPU s). The quickstart notebook's ``sensitivity`` cell uses the same run, objective
#: (``rms_root_moment_Nm``) and path list, and its kernel runs after this group in the same worker (the group is
#: second in collection order, the notebook file third), so it loads those programs from the persistent cache
#: (docs/testing.md, "CI time"): keep the three in step. 10 s, not less: over 2 s the peak root moment hardly
#: depends on ocs.tau_error (relative sensitivity 2e-4) and its difference quotient is then half round-off
#: (4.4e-5 against the 1e-4 bound).
GRADIENT_SETS = ("config.t_end=10 s", "config.save_every=50", "config.limiter_sharpness=4.0")
GRADIENT_PATHS = ("acs.k_rate", "ocs.tau_error", "arrays.stiffness_scale")
GRADIENT_GROUP = "flexible-baseline-gradient"


def gradient_case():
    """``(params, config)`` of phase1-baseline with :data:`GRADIENT_SETS` (the command line's loader path)."""
    c = load_case("phase1-baseline")
    return apply_overrides(c.params, c.config, list(GRADIENT_SETS))


def simple_actuator_view(y) -> dict:
    """The simple actuators' states of a JAX ``State`` (or of its rate) in the NumPy reference's names: ``acs``
    (3,) lagged attitude error of the simplified CMG, ``oe``/``orr``/``ot`` (2, 2) continuous-OCS filters. An
    actuator the case does not select has no state in JAX; its entries are zeros here, which is what the reference
    integrates for it (zero rates)."""
    import jax.numpy as jnp

    acs = y.act.get("simple_cmg", jnp.zeros(3))
    ocs = y.act.get("ocs_continuous")
    z = jnp.zeros((2, 2))
    oe, orr, ot = (z, z, z) if ocs is None else (ocs.err, ocs.rate, ocs.torque)
    return {k: np.asarray(v) for k, v in dict(acs=acs, oe=oe, orr=orr, ot=ot).items()}


def with_simple_actuators(act: dict, acs, oe, orr, ot) -> dict:
    """``State.act`` with the simple actuators' states set where the case selects them (see
    :func:`simple_actuator_view`)."""
    from stariss_jax.sim.actuators.ocs_continuous import OCSFilterState

    act = dict(act)
    if "simple_cmg" in act:
        act["simple_cmg"] = acs
    if "ocs_continuous" in act:
        act["ocs_continuous"] = OCSFilterState(oe, orr, ot)
    return act
