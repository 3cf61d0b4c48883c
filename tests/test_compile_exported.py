"""Stored exports (stariss_jax/compilation_cache.py, ``compile_exported``): a second process with the same code,
static values and input shapes loads the lowered program instead of tracing it (issue 10, warm start). Checked
against plain ``jax.jit`` of the same function (bitwise: the same program on the same inputs), and for the
simulation against :func:`stariss_jax.sim.simulate.simulate` (same inputs, same HLO up to the stored
round trip: bitwise as well)."""

from __future__ import annotations

import warnings

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from stariss_jax import compilation_cache as cc


@pytest.fixture
def export_dir(tmp_path, monkeypatch):
    """A fresh folder for the stored exports (the persistent XLA cache of the suite stays where it is: JAX fixes
    it once per process; only the export records follow the configured folder)."""
    old = jax.config.jax_compilation_cache_dir
    jax.config.update("jax_compilation_cache_dir", str(tmp_path))
    yield tmp_path / "exported"
    jax.config.update("jax_compilation_cache_dir", old)


class Box(eqx.Module):
    a: jax.Array
    scale: float  # a non-array leaf: static, baked into the program


def _fn(box, x):
    return {"y": jnp.sin(box.a * x) * box.scale, "n": jnp.sum(x)}


def test_second_compile_loads_the_stored_program(export_dir):
    args = (Box(jnp.arange(3.0), 2.0), jnp.linspace(0.0, 1.0, 3))
    run1, loaded1 = cc.compile_exported("toy", _fn, args, static="s1")
    assert not loaded1 and len(list(export_dir.glob("toy-*.pkl"))) == 1
    run2, loaded2 = cc.compile_exported("toy", _fn, args, static="s1")
    assert loaded2
    ref = jax.jit(_fn)(*args)
    for run in (run1, run2):
        out = run(*args)
        assert set(out) == {"y", "n"}
        np.testing.assert_array_equal(np.asarray(out["y"]), np.asarray(ref["y"]))
    # new values of the array inputs: same program, new result
    args_b = (Box(jnp.arange(3.0) + 1.0, 2.0), jnp.linspace(0.0, 2.0, 3))
    np.testing.assert_array_equal(np.asarray(run2(*args_b)["y"]), np.asarray(jax.jit(_fn)(*args_b)["y"]))


def test_key_follows_static_values_and_shapes(export_dir):
    base = (Box(jnp.arange(3.0), 2.0), jnp.zeros(3))
    cc.compile_exported("toy", _fn, base, static="s1")
    cc.compile_exported("toy", _fn, base, static="s2")  # another static configuration
    cc.compile_exported("toy", _fn, (Box(jnp.arange(3.0), 3.0), jnp.zeros(3)), static="s1")  # static leaf
    cc.compile_exported("toy", _fn, (Box(jnp.arange(4.0), 2.0), jnp.zeros(4)), static="s1")  # shapes
    assert len(list(export_dir.glob("toy-*.pkl"))) == 4
    run, _ = cc.compile_exported("toy", _fn, base, static="s1")
    with pytest.raises(ValueError, match="other static values"):
        run(Box(jnp.arange(3.0), 5.0), jnp.zeros(3))  # would silently use scale 2.0


def test_damaged_record_is_replaced_with_a_warning(export_dir):
    args = (Box(jnp.arange(3.0), 2.0), jnp.ones(3))
    cc.compile_exported("toy", _fn, args, static="d")
    (path,) = export_dir.glob("toy-*.pkl")
    path.write_bytes(b"not a pickle")
    with pytest.warns(RuntimeWarning, match="unreadable"):
        run, loaded = cc.compile_exported("toy", _fn, args, static="d")
    assert not loaded
    np.testing.assert_array_equal(np.asarray(run(*args)["y"]), np.asarray(jax.jit(_fn)(*args)["y"]))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert cc.compile_exported("toy", _fn, args, static="d")[1]  # the replacement loads


def test_without_a_cache_folder_it_compiles_plainly(monkeypatch):
    old = jax.config.jax_compilation_cache_dir
    jax.config.update("jax_compilation_cache_dir", None)
    try:
        args = (Box(jnp.arange(3.0), 2.0), jnp.ones(3))
        run, loaded = cc.compile_exported("toy", _fn, args)
        assert not loaded
        np.testing.assert_array_equal(np.asarray(run(*args)["y"]), np.asarray(jax.jit(_fn)(*args)["y"]))
    finally:
        jax.config.update("jax_compilation_cache_dir", old)


def test_compiled_simulation_stored_and_loaded_equals_simulate(export_dir):
    """The command line's chunk program (``compile_simulation``), stored then loaded, against ``simulate`` on the
    same inputs: phase1-rigid, 0.5 s."""
    from stariss_jax.sim.case import load_case
    from stariss_jax.sim.initial import initial_state
    from stariss_jax.sim.simulate import compile_simulation, simulate

    c = load_case("phase1-rigid")
    cfg = c.config.replace(t_end=0.5, save_every=10)
    y0 = initial_state(c.params, cfg)
    ref = simulate(c.params, cfg, y0)
    sols = []
    for _ in range(2):
        run = compile_simulation(c.params, cfg, y0)
        sols.append(run(c.params, y0, 0.0))
    assert len(list(export_dir.glob("simulate-*.pkl"))) == 1
    for sol in sols:
        assert type(sol.states) is type(ref.states)
        for a, b in zip(jax.tree_util.tree_leaves((sol.ts, sol.states, sol.channels, sol.summary)),
                        jax.tree_util.tree_leaves((ref.ts, ref.states, ref.channels, ref.summary))):
            np.testing.assert_array_equal(np.asarray(a), np.asarray(b))


def test_compile_lowered_options_and_fallback(monkeypatch):
    """``compile_lowered``: with the command line's CPU option the program computes what the plain compilation
    computes (same HLO, other code generation: 1e-14 relative, round-off of a few elementwise operations), and an
    option this XLA does not know falls back to the plain compilation instead of failing."""
    f = lambda x: jnp.sin(x) * jnp.exp(0.3 * x) + jnp.sum(x**2)  # noqa: E731
    x = jnp.linspace(0.0, 2.0, 7)
    lowered = jax.jit(f).lower(x)
    ref = np.asarray(lowered.compile()(x))
    monkeypatch.setenv(cc.LEGACY_EMITTERS_ENV, "1")
    assert cc.compiler_options() == (cc.CPU_COMPILER_OPTIONS if jax.default_backend() == "cpu" else {})
    np.testing.assert_allclose(np.asarray(cc.compile_lowered(lowered)(x)), ref, rtol=1e-14, atol=0)
    monkeypatch.setattr(cc, "CPU_COMPILER_OPTIONS", {"xla_cpu_no_such_option_anywhere": True})
    np.testing.assert_array_equal(np.asarray(cc.compile_lowered(lowered)(x)), ref)
    monkeypatch.setenv(cc.LEGACY_EMITTERS_ENV, "0")
    assert cc.compiler_options() == {}
