"""The actuator protocol (issue 10): only selected actuators have state, the loader's choices come from the
registry, and a new actuator is one module-level record plus one registration.

The new-actuator test adds a momentum device that exists nowhere in the package (a rate-damping wheel, written
here) and checks the physics it must obey with no other change to the code: the system's total angular momentum
including the device's stays constant (the device only exchanges momentum with the station), and the station's
mechanical energy changes by exactly the work of the device torque, ``E(t) - E(0) = int w . T dt``.
"""

from __future__ import annotations

import dataclasses

import jax.numpy as jnp
import numpy as np
import pytest

from stariss_jax.sim import actuators
from stariss_jax.sim.actuators.protocol import Actuator, output
from stariss_jax.sim.case import CaseError, apply_overrides, builtin_cases, load_case
from stariss_jax.sim.initial import initial_state


def test_only_selected_actuators_have_state():
    expected = {
        "phase1-baseline": {"simple_cmg", "ocs_continuous"},
        "phase1-rigid": {"simple_cmg", "ocs_continuous"},
        "phase1-free": set(),
        "phase1-cmg3pm": {"cmg3pm", "ocs_continuous"},
        "phase1-jets16": {"jets16", "ocs_continuous"},
        "phase1-bangbang-ocs": {"simple_cmg", "ocs_bangbang"},
    }
    for name in builtin_cases():
        case = load_case(name)
        act = initial_state(case.params, case.config).act
        stateful = {a.name for a in actuators.selected(case.config) if a.init(case.params, case.config) is not None}
        assert set(act) == stateful, name
        if name in expected:
            assert set(act) == expected[name] | set(), (name, set(act))
    # the desaturation jets and the wobble damper appear only when selected
    case = load_case("phase1-cmg3pm")
    cfg = dataclasses.replace(case.config, cmg_desat="rcs6", wobble_damper=True)
    assert set(initial_state(case.params, cfg).act) == {"cmg3pm", "cmg_desat_rcs6", "wobble_damper", "ocs_continuous"}


def test_loader_choices_come_from_the_registry():
    case = load_case("phase1-rigid")
    for field in ("controller", "ocs", "cmg_desat"):
        for a in actuators.REGISTRY:
            if a.option[0] == field:
                _, cfg = apply_overrides(case.params, case.config, [f"config.{field}={a.option[1]}"])
                assert getattr(cfg, field) == a.option[1]
    with pytest.raises(CaseError, match="config.controller"):
        apply_overrides(case.params, case.config, ["config.controller=warp_drive"])


def _wheel(gain):
    """A rate-damping momentum wheel: stored momentum h (3,) [N m s], station axes, ``h' = gain I_kk w`` per axis;
    the torque on the station is ``-(h' + w x h)`` and the device momentum ``h``."""

    def init(params, config):
        return jnp.zeros(3)

    def derivative(states, inp, params, config):
        h = states["test_wheel"]
        h_dot = gain * jnp.diagonal(inp.station_inertia) * inp.w_s
        return output(h_dot, torque_s=-(h_dot + jnp.cross(inp.w_s, h)), momentum_s=h,
                      channels={"test_wheel_momentum": h})

    return Actuator("test_wheel", ("controller", "test_wheel"), init, derivative, node="cmg")


def test_a_new_actuator_is_one_record_and_one_registration(monkeypatch):
    from stariss_jax.sim.simulate import simulate

    monkeypatch.setattr(actuators, "REGISTRY", actuators.REGISTRY + (_wheel(0.05),))
    case = load_case("phase1-free")  # no control, drivers free, rigid arrays
    w0 = jnp.array([0.002, -0.001, 0.003])
    params = dataclasses.replace(case.params, initial=dataclasses.replace(case.params.initial, rate_offset=w0))
    cfg = dataclasses.replace(case.config, controller="test_wheel", ocs="none", t_end=40.0, dt=0.01, save_every=10)
    sol = simulate(params, cfg)
    assert bool(sol.ok)
    assert set(sol.states.act) == {"test_wheel"}
    h = np.asarray(sol.channels["test_wheel_momentum"])
    assert np.abs(h[-1]).max() > 1e-3 * np.abs(np.asarray(sol.channels["angular_momentum"][0])).max()  # it acts
    # total angular momentum (structure + device), inertial axes: constant to round-off and RK4 error. RK4 at
    # dt = 0.01 s on motions of period > 100 s: (w dt)^4 ~ 1e-12 per unit time; bound 1e-9 relative.
    H = np.asarray(sol.channels["angular_momentum"])
    assert np.abs(H - H[0]).max() <= 1e-9 * np.abs(H[0]).max()
    # work-energy: E(t) - E(0) = int w . T dt (trapezoid on the saved grid, O(dt_save^2) = 1e-2 s^2 times the
    # curvature of the power; bound 1e-4 of the energy change)
    ts = np.asarray(sol.ts)
    power = np.einsum("ti,ti->t", np.asarray(sol.channels["station_rate"]), np.asarray(sol.channels["control_torque"]))
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(ts))])
    E = np.asarray(sol.channels["energy"])
    assert abs(E[-1] - E[0]) > 0.1 * abs(E[0])  # the damper removes a sizeable part of the energy
    assert np.abs((E - E[0]) - work).max() <= 1e-4 * abs(E[-1] - E[0])
