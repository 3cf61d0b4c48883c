"""The XLA options set at import (:mod:`stariss_jax.xla_flags`) and the scatter-free placement of the Kane solves
(:func:`stariss_jax.multibody.kane.place`), which together let XLA:CPU compile the simulation loops as single
calls. Exact checks: string handling, and placement against NumPy indexing (no arithmetic, so equality)."""

import jax
import numpy as np

from stariss_jax import xla_flags
from stariss_jax.multibody.kane import place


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
    out = xla_flags.apply({"XLA_FLAGS": "--xla_cpu_use_fusion_emitters=true"}, jaxlib_version=xla_flags.TESTED_JAXLIB[0])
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
