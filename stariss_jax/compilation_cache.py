"""The persistent XLA compilation cache of the command line (and of the test suite).

A compiled simulation is stored on disk, keyed by the program XLA compiles, so a second run of the same case
structure (same static configuration and shapes; any parameter values, step or horizon at the same step count)
loads it instead of compiling again. Location: ``$STARISS_JAX_CACHE`` when set, else
``$XDG_CACHE_HOME/stariss-jax/xla`` (``~/.cache/stariss-jax/xla``); ``STARISS_JAX_CACHE=off`` (or ``0``, or
empty) disables it.
"""

from __future__ import annotations

import os
from pathlib import Path

from stariss_jax import xla_flags as _xla_flags

#: Environment variable that moves (a folder) or disables (``off``, ``0``, empty) the cache.
ENV_VAR = "STARISS_JAX_CACHE"
_DISABLED = {"", "0", "off", "false", "no", "none"}

#: ``STARISS_XLA_LEGACY_EMITTERS=0`` turns off the command line's compile option below (and the process-wide flag
#: of :mod:`stariss_jax.xla_flags`, where the variable is declared).
LEGACY_EMITTERS_ENV = _xla_flags.LEGACY_EMITTERS_ENV
#: XLA:CPU option of the command line's compiled programs: the fused loops emitted by XLA's elemental IR emitters
#: instead of its MLIR fusion emitters. Same HLO and arithmetic, other code generation: ``phase1-baseline``'s
#: first call (trace + compile + one run) 17.9 -> 10.3 s, its RK4 step 69.4 -> 69.0 us (session 8, one pair,
#: BENCHMARKS.md). Passed per compilation (``compile(compiler_options=...)``), so an XLA that does not know it
#: raises a catchable error and the program is compiled without it (:func:`compile_lowered`).
CPU_COMPILER_OPTIONS = {"xla_cpu_use_fusion_emitters": False}


def compiler_options() -> dict:
    """The compile options of the command line's programs on the current backend (empty off the CPU, or with
    ``STARISS_XLA_LEGACY_EMITTERS=0``)."""
    import jax

    if _xla_flags.switched_off(LEGACY_EMITTERS_ENV) or jax.default_backend() != "cpu":
        return {}
    return dict(CPU_COMPILER_OPTIONS)


def compile_lowered(lowered):
    """``lowered.compile()`` with :func:`compiler_options`; an option this XLA does not know (a JAX error naming
    it) falls back to the plain compilation."""
    opts = compiler_options()
    if opts:
        try:
            return lowered.compile(compiler_options=opts)
        except Exception as err:  # e.g. "No such compile option" from another jaxlib
            if "compile option" not in str(err):
                raise
    return lowered.compile()


def default_cache_dir() -> Path:
    """``$XDG_CACHE_HOME/stariss-jax/xla`` (``~/.cache`` when ``XDG_CACHE_HOME`` is unset)."""
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "stariss-jax" / "xla"


def cache_dir_from_env() -> Path | None:
    """The folder the cache should use, or ``None`` when ``$STARISS_JAX_CACHE`` disables it."""
    value = os.environ.get(ENV_VAR)
    if value is None:
        return default_cache_dir()
    if value.strip().lower() in _DISABLED:
        return None
    return Path(value).expanduser()


#: Programs that compile in less than this are not stored by default [s]. ``$STARISS_JAX_CACHE_MIN_COMPILE_S``
#: overrides it (the test suite sets 0, so that its one-operation eager programs are stored too: docs/testing.md,
#: "Session 12").
MIN_COMPILE_TIME_S = 0.1
MIN_COMPILE_ENV_VAR = "STARISS_JAX_CACHE_MIN_COMPILE_S"


def default_min_compile_time_s() -> float:
    """The storing threshold [s]: ``$STARISS_JAX_CACHE_MIN_COMPILE_S`` if set, else :data:`MIN_COMPILE_TIME_S`."""
    value = os.environ.get(MIN_COMPILE_ENV_VAR, "").strip()
    if not value:
        return MIN_COMPILE_TIME_S
    try:
        seconds = float(value)
    except ValueError:
        seconds = float("nan")
    if not seconds >= 0.0:  # also NaN: a value that is not a number
        raise ValueError(f"{MIN_COMPILE_ENV_VAR}={value!r}: expected a number of seconds >= 0")
    return seconds


def enable(path: str | os.PathLike | None = None, min_compile_time_s: float | None = None) -> Path | None:
    """Turn the persistent compilation cache on (``path`` or :func:`cache_dir_from_env`); returns the folder,
    ``None`` when disabled. Programs that compile in under ``min_compile_time_s`` (default
    :func:`default_min_compile_time_s`) are not stored."""
    import jax

    folder = Path(path) if path is not None else cache_dir_from_env()
    if folder is None:
        return None
    if min_compile_time_s is None:
        min_compile_time_s = default_min_compile_time_s()
    folder.mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", str(folder))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", float(min_compile_time_s))
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    return folder


# ---------------------------------------------------------------------------------------------------------------
# Exported programs: a second run skips tracing as well as compiling (issue 10, "a second run of the same case
# structure spends <= 1 s compiling"). The persistent cache above stores what XLA compiled, but JAX must still
# trace and lower the Python program to find its key: ~2-3 s for a flexible simulation with the Brouwer orbit.
# Here the lowered program itself (jax.export's serialised StableHLO) is stored under a key of everything that
# can change it, so that a second run deserialises it (~0.3 s) and compiles it from the persistent cache.

#: Version of the stored record; bump when its layout changes.
_EXPORT_FORMAT = 1
_source_digest_value: str | None = None


def _source_digest() -> str:
    """SHA-256 of every ``.py`` file of the installed package (paths and bytes): any code change is a new key."""
    global _source_digest_value
    if _source_digest_value is None:
        import hashlib

        root = Path(__file__).resolve().parent
        h = hashlib.sha256()
        for f in sorted(root.rglob("*.py")):
            h.update(str(f.relative_to(root)).encode())
            h.update(f.read_bytes())
        _source_digest_value = h.hexdigest()
    return _source_digest_value


def _export_key(name: str, static, in_tree, avals) -> str:
    """Hex key of a program: package source, library versions, precision and XLA flags, the static half of the
    configuration (pickled: its arrays' values are baked into the program as constants), the input structure
    and the input shapes and dtypes."""
    import hashlib
    import pickle

    import equinox
    import jax
    import jaxlib
    import numpy

    try:
        static_bytes = pickle.dumps(static, protocol=4)
    except Exception:  # an unpicklable static value: its repr (dataclass reprs show every field)
        static_bytes = repr(static).encode()
    h = hashlib.sha256()
    for part in (str(_EXPORT_FORMAT), name, _source_digest(), jax.__version__, jaxlib.__version__,
                 equinox.__version__, numpy.__version__, str(jax.config.jax_enable_x64),
                 os.environ.get("XLA_FLAGS", ""), jax.default_backend(), str(in_tree), repr(avals)):
        h.update(part.encode())
        h.update(b"\0")
    h.update(static_bytes)
    return h.hexdigest()


def compile_exported(name: str, fn, args: tuple, static=None):
    """Compile ``fn(*args)`` (a pure function of the pytree ``args``) ahead of time, through a stored export.

    As ``equinox.filter_jit`` does, the array leaves of ``args`` become the program's inputs and every other leaf
    (Python numbers, strings, callables) is static: it is baked into the program and hashed into the key.
    With the persistent cache on (:func:`enable`), the lowered program is serialised with :mod:`jax.export` into
    ``<cache>/exported/<name>-<key>.pkl`` (written atomically) and compiled from there; a later process with the
    same key (:func:`_export_key`: same code, libraries, ``static`` value, static leaves and input shapes) loads
    it instead of tracing ``fn`` again, and XLA's persistent cache supplies the executable. A missing serialiser
    (``flatbuffers``), a disabled cache, a program that cannot be exported, or an unreadable record falls back
    to an ordinary ``jax.jit`` lowering (with a warning for the last two).

    Args:
        name: program name (part of the file name).
        fn: the function; its output must be a pytree of arrays.
        args: example arguments (shapes and dtypes of the array leaves are fixed by them).
        static: the values ``fn`` closes over that change the program (hashed into the key).

    Returns:
        ``(run, loaded)``: ``run(*args)`` calls the compiled program on arguments of the same structure and the
        same static leaves (else ``ValueError``); ``loaded`` is True when the program came from a stored export
        (no tracing).
    """
    import pickle
    import warnings

    import equinox as eqx
    import jax

    dynamic, fixed = eqx.partition(args, eqx.is_array)
    leaves, in_tree = jax.tree_util.tree_flatten(dynamic)
    fixed_leaves = jax.tree_util.tree_leaves(fixed)
    avals = tuple((tuple(jax.numpy.shape(x)), str(jax.numpy.result_type(x))) for x in leaves)
    out_box = {}

    def flat(*lv):
        out = fn(*eqx.combine(jax.tree_util.tree_unflatten(in_tree, lv), fixed))
        out_leaves, out_tree = jax.tree_util.tree_flatten(out)
        out_box["tree"] = out_tree
        return tuple(out_leaves)

    def wrap(compiled, out_tree, loaded):
        def run(*a):
            dyn, fix = eqx.partition(a, eqx.is_array)
            lv, tree = jax.tree_util.tree_flatten(dyn)
            if tree != in_tree or jax.tree_util.tree_leaves(fix) != fixed_leaves:
                raise ValueError(f"program {name!r}: arguments of another structure or other static values "
                                 "than it was compiled for")
            return jax.tree_util.tree_unflatten(out_tree, compiled(*lv))

        return run, loaded

    def plain():
        compiled = compile_lowered(jax.jit(flat).lower(*leaves))
        return wrap(compiled, out_box["tree"], False)

    folder = jax.config.jax_compilation_cache_dir
    import importlib.util

    from jax import export

    if importlib.util.find_spec("flatbuffers") is None:  # jax.export's serialiser needs it
        folder = None
    if not folder:
        return plain()
    key = _export_key(name, (static, fixed_leaves), in_tree, avals)
    path = Path(folder) / "exported" / f"{name}-{key[:40]}.pkl"
    if path.exists():
        try:
            with open(path, "rb") as f:
                record = pickle.load(f)
            if record.get("format") != _EXPORT_FORMAT:
                raise ValueError(f"record format {record.get('format')!r}")
            exported = export.deserialize(bytearray(record["exported"]))
            compiled = compile_lowered(jax.jit(exported.call).lower(*leaves))
            return wrap(compiled, record["out_tree"], True)
        except Exception as err:  # a damaged or foreign record: trace again and replace it
            warnings.warn(f"stored program {path} unreadable ({err!r}); tracing again", RuntimeWarning,
                          stacklevel=2)
    shapes = [jax.ShapeDtypeStruct(jax.numpy.shape(x), jax.numpy.result_type(x)) for x in leaves]
    try:
        exported = export.export(jax.jit(flat))(*shapes)
        blob = bytes(exported.serialize())
    except Exception as err:  # e.g. a host callback that export does not support
        warnings.warn(f"program {name!r} cannot be exported ({err!r}); compiled without a stored export",
                      RuntimeWarning, stacklevel=2)
        return plain()
    try:  # the output structure must survive pickling (an equinox Module's may not: keep outputs plain)
        record = pickle.dumps({"format": _EXPORT_FORMAT, "exported": blob, "out_tree": out_box["tree"]},
                              protocol=4)
        if pickle.loads(record)["out_tree"] != out_box["tree"]:
            raise ValueError("the output structure does not survive pickling")
    except Exception as err:
        warnings.warn(f"program {name!r} not stored ({err!r})", RuntimeWarning, stacklevel=2)
        return plain()
    from stariss_jax.outputs import _atomic_write_bytes

    _atomic_write_bytes(path, record)
    # compile what was stored, so that the persistent cache holds the executable a later load looks up
    compiled = compile_lowered(jax.jit(exported.call).lower(*leaves))
    return wrap(compiled, out_box["tree"], False)
