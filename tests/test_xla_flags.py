"""The XLA options set at import (:mod:`stariss_jax.xla_flags`) and the scatter-free placement of the Kane solves
(:func:`stariss_jax.multibody.kane.place`), which together let XLA:CPU compile the simulation loops as single
calls. Exact checks: string handling, and placement against NumPy indexing (no arithmetic, so equality)."""

import os
import re

import jax
import numpy as np
import pytest

from stariss_jax import xla_flags
from stariss_jax.multibody.kane import place
from stariss_jax.sim.case import load_case
from stariss_jax.sim.simulate import simulate


def test_apply_appends_once_respects_user_flags_and_opt_out():
    env = {}
    out = xla_flags.apply(env, jaxlib_version=xla_flags.TESTED_JAXLIB[0])
    assert out == " ".join(f for f, _ in xla_flags.FLAGS)
    assert "--xla_cpu_use_fusion_emitters=false" in out
    assert xla_flags.apply(env, jaxlib_version=xla_flags.TESTED_JAXLIB[0]) == out  # idempotent
    user = {"XLA_FLAGS": "--xla_backend_extra_options=mine=1 --xla_dump_to=/tmp/x"}
    out = xla_flags.apply(user, jaxlib_version=xla_flags.TESTED_JAXLIB[0])
    assert out.startswith("--xla_backend_extra_options=mine=1 --xla_dump_to=/tmp/x")
    assert "small_while_loop" not in out  # the user's extra options win
    assert "--xla_cpu_experimental_ynn_fusion_type=" in out
    out = xla_flags.apply({"STARISS_XLA_FLAGS": "0"}, jaxlib_version=xla_flags.TESTED_JAXLIB[0])
    assert out == "--xla_cpu_use_fusion_emitters=false"  # the hoisting switch leaves the emitters' flag
    # the emitter switch drops that flag only; a flag the user set is not repeated
    out = xla_flags.apply({"STARISS_XLA_LEGACY_EMITTERS": "0"}, jaxlib_version=xla_flags.TESTED_JAXLIB[0])
    assert "fusion_emitters" not in out and "small_while_loop" in out
    out = xla_flags.apply({"XLA_FLAGS": "--xla_cpu_use_fusion_emitters=true"},
                          jaxlib_version=xla_flags.TESTED_JAXLIB[0])
    assert out.count("fusion_emitters") == 1 and out.startswith("--xla_cpu_use_fusion_emitters=true")
    assert xla_flags.apply({}, jaxlib_version="0.0.1") == ""  # an untested XLA may abort on an unknown flag


def test_place_matches_indexed_assignment():
    rng = np.random.default_rng(0)
    for n, idx in [(10, [0, 1, 2, 3, 4, 5, 8, 9]), (4, [3, 1]), (5, [0, 1, 2, 3, 4]), (3, [])]:
        idx = np.asarray(idx, dtype=int)
        v = rng.standard_normal(idx.size)
        ref = np.zeros(n)
        ref[idx] = v
        got = np.asarray(jax.jit(lambda x: place(x, idx, n))(v))
        assert np.array_equal(got, ref)


def test_simulation_loops_are_compiled_as_single_calls():
    """The point of :data:`xla_flags.FLAGS`: with them in effect (the tested jaxlib, ``STARISS_XLA_FLAGS`` not 0),
    XLA:CPU compiles the step and stage loops of a run into single functions. In the optimised HLO a hoisted
    loop is a ``call`` carrying the frontend attribute ``xla_cpu_small_call="true"`` (jaxlib 0.10.2's
    ``small_while_loop_hoisting`` pass); without the flags the simulation's loops stay ``while`` thunks. An XLA
    that accepts the flags but no longer hoists fails here; for a jaxlib outside ``TESTED_JAXLIB`` the flags are
    not set and the test is skipped with its reason (re-measure with studies/benchmarks/ab_step.py)."""
    flags = os.environ.get("XLA_FLAGS", "")
    if "xla_cpu_small_while_loop_byte_threshold" not in flags:
        pytest.skip("the hoisting flags are not in effect (STARISS_XLA_FLAGS=0 or an untested jaxlib)")
    c = load_case("phase1-rigid")
    cfg = c.config.replace(t_end=20 * c.config.dt, save_every=10)
    text = jax.jit(lambda p: simulate(p, cfg).summary["rms_pointing_error_deg"]).lower(c.params).compile().as_text()
    hoisted = [m for m in re.findall(r"^.* call\(.*$", text, re.M)
               if 'xla_cpu_small_call="true"' in m and "_simulate_static" in m and "/while" in m]
    # the save loop's body holds the step loop, whose body holds the stage loop: at least the two inner ones
    assert len(hoisted) >= 2, "no hoisted simulation loop in the compiled program"
