"""The full actuators wired into the simulation (issue 5): discrete hook, closed loop per actuator set,
system-level momentum conservation with the 3PM CMG, smooth -> exact convergence, gradients vs finite differences.

Runs are short (tens of seconds simulated) and share compiled programs where the static Config agrees.
"""

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from stariss_jax.control import jets as J
from stariss_jax.control import ocs_bangbang as O
from stariss_jax.integrate.rk4 import rk4_solve
from stariss_jax.sim.case import CaseError, apply_overrides, load_case
from stariss_jax.sim.initial import initial_state
from stariss_jax.sim.model import set_path
from stariss_jax.sim.simulate import simulate
from stariss_jax.verify.cases_actuators import CMG_RATE_OFFSET, closed_loop_run, off_sun_state

REQ_DEG, REQ_RATE = 0.25, 0.05  # 3.1 line 256

#: One xdist group with test_verify_all's closed-loop cases (issue 10, CI time; since session 10 the closed-loop
#: runs themselves are shared, through ``cases_actuators.closed_loop_run``'s cache): ``actuators-requirements``,
#: ``cmg-momentum`` and ``actuators-gradients`` run the closed loops and the gradient of this file (same cases,
#: horizons, start states and static configurations), so one worker compiles each program once for both files.
pytestmark = pytest.mark.xdist_group("verify-closed-loop")


def _case(name, sets=(), **cfg):
    c = load_case(name)
    p, config = apply_overrides(c.params, c.config, list(sets))
    return p, config.replace(**cfg)


def test_rk4_discrete_hook_closed_form():
    # y' = 1 with the update y -> y/2 at the start of every step: y_{k+1} = y_k/2 + dt exactly (RK4 is exact for a
    # constant field), so y_k = 2 dt (1 - 2^-k) + y0 2^-k. Saved states are those before the next update.
    dt, n = 0.1, 12
    ts, ys, _ = rk4_solve(lambda t, y: jnp.ones_like(y), jnp.asarray(1.0), dt, n, 1, discrete=lambda t, y: 0.5 * y)
    k = np.arange(n + 1)
    np.testing.assert_allclose(np.asarray(ys), 2 * dt * (1 - 0.5**k) + 0.5**k, rtol=1e-14)
    # the update sees the step's start time
    _, yt, _ = rk4_solve(lambda t, y: jnp.zeros_like(y), jnp.asarray(0.0), dt, 3, 2, discrete=lambda t, y: y + t)
    np.testing.assert_allclose(np.asarray(yt), [0.0, 0.1, 0.1 + 0.2 + 0.3, 0.6 + 0.4 + 0.5], rtol=1e-14)


def test_diffrax_refuses_exact_latches():
    with pytest.raises(CaseError, match="actuator_sharpness"):
        _case("phase1-cmg3pm", ["config.solver=tsit5"])
    p, config = _case("phase1-cmg3pm")
    with pytest.raises(ValueError, match="rk4"):
        simulate(p, config.replace(solver="tsit5", t_end=0.2))


def _after(sol):
    s = sol.summary
    return float(s["max_pointing_error_after_acquisition_deg"]), float(s["max_rate_error_after_acquisition_deg_s"])


def test_cmg3pm_closed_loop_and_system_momentum():
    # Baseline bodies, GE 3PM CMG with stiction, continuous OCS, plus a 0.01 deg/s rate disturbance. No external
    # torque acts (CMG and OCS torques are internal), so station + arrays + CMG rotors conserve total angular
    # momentum (a first integral; RK4 round-off accumulation over 1.2e4 steps: bound 1e-9) while the CMG absorbs
    # the disturbance; and the requirement (+-0.25 deg, 0.05 deg/s, 3.1) holds after acquisition.
    # the run of the cmg-momentum verify case (cached there: simulated once for both)
    p, config, sol = closed_loop_run("phase1-cmg3pm", 60.0, (CMG_RATE_OFFSET,))
    assert bool(sol.ok)
    H = np.asarray(sol.channels["angular_momentum"])
    assert np.max(np.linalg.norm(H - H[0], axis=1)) / np.linalg.norm(H[0]) < 1e-9
    # the CMG really absorbed momentum: its rotor momentum is a sizable fraction of the station's disturbance
    h_cmg = np.linalg.norm(np.asarray(sol.channels["cmg_momentum"]), axis=1)
    i_w = np.linalg.norm(np.diag(np.asarray(p.station.inertia)) * np.deg2rad([0.01, -0.01, 0.01]))
    assert h_cmg.max() > 0.3 * i_w
    phi, rate = _after(sol)
    assert phi < REQ_DEG and rate < REQ_RATE
    assert float(np.max(np.asarray(sol.channels["cmg_saturation"]))) < 1.0


@pytest.mark.parametrize("name", ["phase1-jets16", "phase1-jets6"])
def test_jets_closed_loop_and_propellant(name):
    # Acquisition from 0.5 deg; after t_acquire the limit cycle stays inside the requirement. Propellant equals
    # the jets' total impulse / (Isp g0) (the rocket equation's mass flow; independent of the switching).
    p, config, sol = closed_loop_run(name, 120.0)  # the run of the actuators-requirements verify case
    assert bool(sol.ok)
    phi, rate = _after(sol)
    assert phi < REQ_DEG and rate < REQ_RATE
    prop = np.asarray(sol.channels["propellant"])
    imp = np.asarray(sol.channels["jet_impulse"])
    g = p.rcs16 if name.endswith("16") else p.rcs6
    assert prop[-1] > 0
    np.testing.assert_allclose(prop[-1], imp[-1] / (float(g.isp) * J.G0), rtol=1e-12)
    # the firing history is a 0/1 pattern in exact form
    f = np.asarray(sol.channels["jet_firing"])
    assert set(np.unique(f)) <= {0.0, 1.0}


def test_bangbang_ocs_closed_loop_running_rate():
    # Both roll drives start 6 deg behind the sun, so the Ball Brothers drive breaks away, runs and re-sticks
    # within 60 s. While running, the array-side roll rate approaches the closed-form running rate
    # (A G - T_c/(K_G k_m))/(K_B K_G) (3.2.2; the station's slow reaction changes it < 2%); while stuck the
    # drive rate is zero to within one step of coupling drift; station pointing meets the requirement.
    p, config, sol = closed_loop_run("phase1-bangbang-ocs", 60.0, (), 6.0)  # actuators-requirements' run
    assert bool(sol.ok)
    phi, rate = _after(sol)
    assert phi < REQ_DEG and rate < REQ_RATE
    stuck = np.asarray(sol.channels["ocs_stuck"])[:, 0, 0]
    u = np.asarray(sol.states.u)[:, 0, 0]
    run = np.flatnonzero(stuck < 0.5)
    assert run.size > 10 and stuck[-1] > 0.5  # it ran and re-stuck
    w_run = float(O.running_rate(p.ocs_bb))
    assert np.max(np.abs(u[run])) == pytest.approx(w_run, rel=0.02)
    assert np.max(np.abs(u[stuck > 0.5][5:])) < 1e-3 * w_run


def _jets_smooth_case(s):
    return _case("phase1-jets16", ["rcs16.min_on_time=0.0"], t_end=40.0, actuator_sharpness=s, orbit_model="circular")


def test_smooth_converges_to_exact_jets():
    # Smooth jet switching sigmoid(k (E - E_DB)) vs the exact relay (minimum on-time 0, so both describe the same
    # relay): the attitude-history difference falls as the sharpness grows (it is bounded below by the exact
    # form's one-step quantisation of the switching instants).
    ref = simulate(*_jets_smooth_case(None))
    phi_ref = np.asarray(ref.channels["attitude_error"])
    errs = []
    for s in (0.05, 0.5, 5.0):
        sol = simulate(*_jets_smooth_case(s))
        errs.append(float(np.max(np.abs(np.asarray(sol.channels["attitude_error"]) - phi_ref))))
    scale = float(np.max(np.abs(phi_ref)))
    print("smooth-vs-exact max |dphi| / max|phi|:", [e / scale for e in errs])
    # measured: 0.32, 0.19, 0.047 of the peak error
    assert errs[0] > errs[1] > errs[2]
    assert errs[2] < 0.1 * scale and errs[0] > 5 * errs[2]


def _grad_case():
    p, config = _case("phase1-cmg3pm", ["config.ocs=bangbang"], t_end=8.0, actuator_sharpness=1.0,
                      orbit_model="circular")
    return p, config, off_sun_state(p, config)


def test_gradients_cmg_gains_and_ocs_time_constant_vs_central_differences():
    # d RMS pointing error / d (acs.k_attitude, acs.k_rate, ocs_bb.tau_gen) through the smooth forms (3PM CMG
    # friction and limiters, bang-bang relay and Coulomb friction), forward mode, against central differences
    # with relative step 1e-4 (truncation ~ 1e-8 relative; round-off of the 1600-step run ~ 1e-10 / 1e-4):
    # tolerance 1e-4 relative.
    p0, config, y0 = _grad_case()
    x0 = jnp.array([p0.acs.k_attitude, p0.acs.k_rate, p0.ocs_bb.tau_gen])

    def params_at(x):
        p = p0
        for path, v in zip(("acs.k_attitude", "acs.k_rate", "ocs_bb.tau_gen"), x):
            p = set_path(p, path, v)
        return p

    f = jax.jit(lambda x: simulate(params_at(x), config, y0).summary["rms_pointing_error_deg"])
    g = np.asarray(jax.jit(jax.jacfwd(f))(x0))
    fd = []
    for i in range(3):
        h = 1e-4 * float(x0[i])
        e = jnp.zeros(3).at[i].set(h)
        fd.append((float(f(x0 + e)) - float(f(x0 - e))) / (2 * h))
    fd = np.asarray(fd)
    print("grad", g, "fd", fd)
    assert np.all(np.abs(g) > 0)
    np.testing.assert_allclose(g, fd, rtol=1e-4)


def test_wobble_damper_conserves_momentum_in_the_system():
    # phase1-free with all drive axes locked (one rigid body) spinning at 0.2 rad/s about roll with a 0.004 rad/s
    # wobble, the wobble damper on and nothing else: no external torque, so body + wheel conserve total angular
    # momentum (bound 1e-9 for 2000 RK4 steps); the gimbal really turns (the check is not vacuous).
    p, config = _case("phase1-free", ['initial.rate_offset={value=[0.2, 0.004, 0.0], unit="rad/s"}',
                                      "config.wobble_damper=true"],
                      locks=((True, True), (True, True)), t_end=10.0, orbit_model="circular")
    sol = simulate(p, config)
    assert bool(sol.ok)
    H = np.asarray(sol.channels["angular_momentum"])
    assert np.max(np.linalg.norm(H - H[0], axis=1)) / np.linalg.norm(H[0]) < 1e-9
    a = np.asarray(sol.channels["wobble_angle"])
    assert np.ptp(a) > 0.05


def test_cmg_desaturation_by_jets16():
    # The CMG starts loaded with 3h sin 50 deg = 2.30 h along roll (all inner gimbals at 50 deg). With
    # cmg_desat = rcs16 the jets fire while the momentum is above desat_band h = 1.5 h; the CMG attitude loop
    # (0.2 rad/s) absorbs the jet torque with a lag, so the momentum keeps falling for a while after the jets
    # stop (measured: 0.99 h at 30 s). The jets fire only while |H| > 1.5 h: after the last firing |H| < 1.5 h.
    p, config = _case("phase1-cmg3pm", ["config.cmg_desat=rcs16"], t_end=30.0, orbit_model="circular")
    y0 = initial_state(p, config)
    y0 = eqx.tree_at(lambda s: s.act["cmg3pm"].cmg.gamma, y0, jnp.full(3, np.deg2rad(50.0)))
    sol = simulate(p, config, y0)
    assert bool(sol.ok)
    h = float(p.cmg3pm.h)
    H = np.linalg.norm(np.asarray(sol.channels["cmg_momentum"]), axis=1) / h
    assert H[0] == pytest.approx(3 * np.sin(np.deg2rad(50.0)), rel=1e-9)
    fire = np.asarray(sol.channels["jet_firing"]).sum(axis=1) > 0
    assert fire.any() and not fire[-50:].any()  # fired, then stopped
    assert H[-1] < 1.5 and H[-1] > 0.5
    assert float(sol.summary["propellant_kg"]) > 0
    # no firing without excess: every saved sample with a jet on has |H| above the band (within the minimum
    # on-time of 0.5 s = 5 samples after the last excess)
    last_excess = np.flatnonzero(H > 1.5).max()
    assert np.flatnonzero(fire).max() <= last_excess + 6
    phi, rate = _after(sol)
    assert phi < REQ_DEG and rate < REQ_RATE


def test_actuator_sections_units_defaults_and_channel_map(tmp_path):
    # Optional sections: omitted -> defaults; given -> converted from report units; unknown key -> named error;
    # a changed jet geometry gets its channel map recomputed (moment arm sign decides +/- channels).
    from stariss_jax.sim.case import builtin_cases

    c = load_case("phase1-cmg3pm")
    assert float(c.params.cmg3pm.h) == pytest.approx(2300.0 * 1.3558179483314004, rel=1e-12)  # ft*lb*s -> N m s
    assert float(c.params.ocs_bb.coulomb) == pytest.approx(1250.0 * 1.3558179483314004, rel=1e-12)  # default
    src = builtin_cases()["phase1-jets6"].read_text()
    bad = tmp_path / "bad.toml"
    bad.write_text(src.replace('isp = "220 s"', 'isp = "220 s"\nspecific_impulse = "1 s"'))
    with pytest.raises(CaseError, match="rcs6.specific_impulse"):
        load_case(str(bad))
    flipped = tmp_path / "flip.toml"
    dirs = "[[0, 0, -1.0], [0, 0, 1.0], [1.0, 0, 0], [-1.0, 0, 0], [1.0, 0, 0], [-1.0, 0, 0]]"
    flipped.write_text(src.replace('isp = "220 s"', f'isp = "220 s"\ndirections = {dirs}'))
    p = load_case(str(flipped)).params.rcs6
    cmap = np.asarray(p.channel_map)
    assert cmap[0, 1] == 1.0 and cmap[1, 0] == 1.0  # the two roll jets swap channels
    tau = np.cross(np.asarray(p.positions), np.asarray(p.directions) * np.asarray(p.thrust)[:, None])
    for ch in range(6):
        axis, sgn = divmod(ch, 2)
        assert (1 - 2 * sgn) * (cmap[:, ch] @ tau[:, axis]) > 0
