"""Verification cases of the Phase I rigid system (issue 2), listed by ``stariss-jax verify``."""

from __future__ import annotations

import numpy as np

from stariss_jax.verify.registry import Row, register


def _case(name, sets=(), **cfg):
    from stariss_jax.sim.case import apply_overrides, load_case

    c = load_case(name)
    p, config = apply_overrides(c.params, c.config, list(sets))
    return p, config.replace(**cfg)


@register("phase1-reference", "JAX core vs the NumPy reference in the report's A1..A16 form (instantaneous)",
          expected_s=16)
def _reference(reduced: bool = False):
    """Two instantaneous evaluations (free and locked drives): nothing to reduce."""
    import jax

    from stariss_jax.reference.phase1 import Phase1Reference, data_from_params
    from stariss_jax.sim.dynamics import evaluate
    from stariss_jax.sim.initial import initial_state

    rows = []
    for locks in (((False, False), (False, False)), ((True, False), (False, True))):
        p, config = _case("phase1-free", orbit_model="circular", locks=locks)
        y = initial_state(p, config)
        ref = Phase1Reference(data_from_params(p, config))
        ini = p.initial
        yr = ref.initial(np.asarray(ini.attitude), np.asarray(ini.rate_offset), np.asarray(ini.driver_angles),
                         np.asarray(ini.driver_rates), False)
        dj, ch = jax.jit(lambda t, s: evaluate(t, s, p, config))(0.0, y)
        dr = ref.unpack(ref.rhs(0.0, yr))
        out = ref.outputs(0.0, yr)
        tag = "locked" if any(sum(locks, ())) else "free"
        w, wr = np.asarray(dj.w_s), dr["w0"]
        rows.append(Row("phase1-reference", f"station angular acceleration ({tag}) max-norm [rad/s^2]",
                        float(np.abs(w - wr).max() / np.abs(wr).max()), 0.0, 1e-10, scale=1.0))
        m, mr = np.asarray(ch["root_moment"]), out["root_moment"]
        rows.append(Row("phase1-reference", f"root moment ({tag}) rel. diff [-]",
                        float(np.abs(m - mr).max() / np.abs(mr).max()), 0.0, 1e-10, scale=1.0))
    return rows


@register("phase1-conservation", "phase1-free over 200 s: angular momentum and energy conserved", expected_s=32)
def _conservation(reduced: bool = False):
    """Reduced: 20 s instead of 200 s (2000 RK4 steps instead of 20000; saved every 2 s). The bounds are those
    of the full run: the momentum drift is round-off accumulation and the energy drift truncation error, both
    growing with the number of steps, so they hold with more margin on the shorter run; the drivers and the
    station still turn (nonzero initial rates), so the check is not vacuous."""
    from stariss_jax.sim.simulate import simulate

    if reduced:
        p, config = _case("phase1-free", t_end=20.0, dt=0.01, save_every=200)
    else:
        p, config = _case("phase1-free", t_end=200.0, dt=0.01, save_every=1000)
    s = simulate(p, config).summary
    return [
        Row("phase1-conservation", "angular momentum drift (rel.) [-]", float(s["angular_momentum_drift_rel"]), 0.0,
            1e-10, scale=1.0),
        Row("phase1-conservation", "energy drift (rel.) [-]", float(s["energy_drift_rel"]), 0.0, 1e-9, scale=1.0),
    ]


@register("phase1-requirements", "phase1-baseline closed loop vs the +-0.25 deg / 0.05 deg/s requirement (3.1)",
          expected_s=49)
def _requirements(reduced: bool = False):
    """Reduced: 40 s instead of 100 s, i.e. a requirement window of 20 s after the 20 s acquisition instead of
    80 s. The limits are the requirement's (not size-dependent); the shorter run checks the first 20 s of the
    window."""
    from stariss_jax.sim.simulate import simulate

    p, config = _case("phase1-baseline", t_end=40.0 if reduced else 100.0)
    s = simulate(p, config).summary
    # ours / limit must be <= 1: reference 0 with the limit as the scale gives rel_err = value / limit
    return [
        Row("phase1-requirements", "max pointing error after acquisition [deg]",
            float(s["max_pointing_error_after_acquisition_deg"]), 0.0, 1.0, scale=0.25),
        Row("phase1-requirements", "max rate error after acquisition [deg/s]",
            float(s["max_rate_error_after_acquisition_deg_s"]), 0.0, 1.0, scale=0.05),
    ]
