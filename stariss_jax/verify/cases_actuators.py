"""Verification cases of the full actuators wired into the simulation (issue 5, system level).

The component-level cases (test stands) are in :mod:`stariss_jax.verify.cases_control`; these run the
simulator (:func:`stariss_jax.sim.simulate.simulate`) on the built-in cases ``phase1-cmg3pm``, ``phase1-jets16``,
``phase1-jets6`` and ``phase1-bangbang-ocs``.
"""

from __future__ import annotations

import functools

import numpy as np

from stariss_jax.verify.registry import Row, register

REQ_DEG, REQ_RATE = 0.25, 0.05  # 3.1 line 256

# expected_s of the two cases below: measured at full size like the others (152 s and 55 s of CPU; 586 s and
# 242 s of wall time on the loaded machine). Their former reduced sizes measured 159 s and 52 s: almost all of it
# is compiling the simulation (4 case structures; the forward-mode Jacobian and the primal), not the steps. So
# their reduced size is now the full size: the runs are then those of tests/test_sim_actuators.py (same cases,
# horizons and start states), which runs in the same xdist group as the closed-loop verify cases, so the suite
# compiles each program once (issue 10, CI time) and the reduced check is the full one.


def _case(name, sets=(), **cfg):
    from stariss_jax.sim.case import apply_overrides, load_case

    c = load_case(name)
    p, config = apply_overrides(c.params, c.config, list(sets))
    return p, config.replace(**cfg)


def off_sun_state(p, config, deg=6.0):
    """Initial state with both roll drives ``deg`` behind the sun (array error +deg, beyond the 5-deg deadband of
    the bang-bang OCS, so that it breaks away, runs and re-sticks)."""
    import equinox as eqx

    from stariss_jax.sim.initial import initial_state

    y0 = initial_state(p, config)
    return eqx.tree_at(lambda s: s.theta, y0, y0.theta.at[:, 0].add(-np.deg2rad(deg)))


#: the ``--set`` of ``cmg-momentum``'s system run: a 0.01 deg/s rate disturbance on every station axis
CMG_RATE_OFFSET = 'initial.rate_offset={value=[0.01, -0.01, 0.01], unit="deg/s"}'


def closed_loop_run(name: str, t_end: float, sets: tuple = (), off_sun_deg: float | None = None):
    """``(params, config, Solution)`` of the built-in case ``name`` with the overrides ``sets`` over ``t_end``
    [s], from the initial state or, with ``off_sun_deg``, from :func:`off_sun_state`. Cached for the process:
    the rows below and tests/test_sim_actuators.py's closed-loop tests read the same runs (one xdist group), so
    each is simulated once per suite (issue 10, CI time); callers must not modify the result."""
    # one cache key however the arguments are spelled (positional, keyword, defaults)
    return _closed_loop_run(str(name), float(t_end), tuple(sets), None if off_sun_deg is None else float(off_sun_deg))


@functools.lru_cache(maxsize=None)
def _closed_loop_run(name: str, t_end: float, sets: tuple, off_sun_deg: float | None):
    from stariss_jax.sim.simulate import simulate

    p, config = _case(name, sets, t_end=t_end)
    return p, config, simulate(p, config, None if off_sun_deg is None else off_sun_state(p, config, off_sun_deg))


def cmg_momentum_system_rows(t_end=60.0):
    """Rows of ``cmg-momentum`` at system level: phase1-cmg3pm with a 0.01 deg/s rate disturbance (no external
    torque: CMG and OCS torques are internal); station + arrays + CMG rotors conserve total angular momentum."""
    w_dist = np.deg2rad([0.01, -0.01, 0.01])
    p, config, sol = closed_loop_run("phase1-cmg3pm", float(t_end), (CMG_RATE_OFFSET,))
    H = np.asarray(sol.channels["angular_momentum"])
    h_cmg = np.asarray(sol.channels["cmg_momentum"])
    i_w = float(np.linalg.norm(np.diag(np.asarray(p.station.inertia)) * w_dist))
    c = "cmg-momentum"
    return [
        Row(c, "system (station + arrays + CMG rotors): max |L(t) - L(0)| / |L(0)| [-]",
            float(np.max(np.linalg.norm(H - H[0], axis=1)) / np.linalg.norm(H[0])), 0.0, 1e-9, scale=1.0),
        _ge(c, "system: peak |H_cmg| / |I_station w_disturbance| (the CMG absorbs it)",
            float(np.max(np.linalg.norm(h_cmg, axis=1)) / i_w), 0.3, "-"),
    ]


def _closed_loop(name, t_end, off_sun_deg=None):
    s = closed_loop_run(name, float(t_end), (), off_sun_deg)[2].summary
    return float(s["max_pointing_error_after_acquisition_deg"]), float(s["max_rate_error_after_acquisition_deg_s"])


def _ge(case, name, value, limit, unit):
    return Row(case, f"{name} >= limit [{unit}]", float(value), float(limit), 0.0,
               rel_err=max(0.0, limit - float(value)) / abs(limit))


def _le(case, name, value, limit, unit):
    return Row(case, f"{name} <= limit [{unit}]", float(value), float(limit), 0.0,
               rel_err=max(0.0, float(value) - limit) / abs(limit))


@register("actuators-requirements",
          "baseline bodies with each full actuator set vs the 3.1 requirement (+-0.25 deg, 0.05 deg/s) "
          "after acquisition", expected_s=150)
def case_actuators_requirements(reduced: bool = False):
    """Peak pointing and rate errors after each case's ``t_acquire`` (20 s; 60 s for the jets) against the 3.1
    limits. Reduced: 30 / 80 / 80 / 40 s instead of 60 / 120 / 120 / 60 s, i.e. windows of 10-20 s after
    acquisition instead of 40-60 s) until issue 10; now the reduced size is the full size (60 / 120 / 120 / 60 s):
    the runs of tests/test_sim_actuators.py's closed-loop tests (same cases, horizons and start states, one
    xdist group), so the suite compiles them once instead of twice (the compilation, not the steps, was almost
    all of the reduced time). The 60 s run of phase1-cmg3pm shares its compiled program with ``cmg-momentum``'s
    system rows (the rate offset is a parameter, not part of the static configuration)."""
    rows = []
    c = "actuators-requirements"
    runs = [("phase1-cmg3pm", 60.0, None), ("phase1-jets16", 120.0, None), ("phase1-jets6", 120.0, None),
            ("phase1-bangbang-ocs", 60.0, 6.0)]
    for name, t_end, off_sun_deg in runs:
        phi, rate = _closed_loop(name, t_end, off_sun_deg)
        rows.append(_le(c, f"{name} ({t_end:.0f} s): peak pointing error", phi, REQ_DEG, "deg"))
        rows.append(_le(c, f"{name} ({t_end:.0f} s): peak rate error", rate, REQ_RATE, "deg/s"))
    return rows


@register("actuators-gradients",
          "d RMS pointing / d (acs.k_attitude, acs.k_rate, ocs_bb.tau_gen) through the smooth forms vs central "
          "differences", expected_s=55)
def case_actuators_gradients(reduced: bool = False):
    """Forward-mode derivatives vs central differences (relative step 1e-4: truncation ~1e-8 relative, round-off
    of the run ~1e-10 / 1e-4 = 1e-6), tolerance 1e-4 relative. Reduced: the full 8 s (1600 steps) since issue 10
    (was 4 s): the run and the two compiled programs (primal and forward-mode Jacobian) of
    tests/test_sim_actuators.py's gradient test, which runs in the same xdist group, so the suite compiles them
    once."""
    import jax
    import jax.numpy as jnp

    from stariss_jax.sim.model import set_path
    from stariss_jax.sim.simulate import simulate

    p0, config = _case("phase1-cmg3pm", ["config.ocs=bangbang"], t_end=8.0,
                       actuator_sharpness=1.0,
                       orbit_model="circular")
    y0 = off_sun_state(p0, config)
    paths = ("acs.k_attitude", "acs.k_rate", "ocs_bb.tau_gen")
    x0 = jnp.array([float(np.asarray(p0.acs.k_attitude)), float(np.asarray(p0.acs.k_rate)),
                    float(np.asarray(p0.ocs_bb.tau_gen))])

    def params_at(x):
        p = p0
        for path, v in zip(paths, x):
            p = set_path(p, path, v)
        return p

    f = jax.jit(lambda x: simulate(params_at(x), config, y0).summary["rms_pointing_error_deg"])
    g = np.asarray(jax.jit(jax.jacfwd(f))(x0))
    rows = []
    for i, path in enumerate(paths):
        h = 1e-4 * float(x0[i])
        e = jnp.zeros(3).at[i].set(h)
        fd = (float(f(x0 + e)) - float(f(x0 - e))) / (2 * h)
        rows.append(Row("actuators-gradients", f"d rms_pointing_error_deg / d {path} (jvp vs central diff.)",
                        float(g[i]), fd, 1e-4))
    return rows
