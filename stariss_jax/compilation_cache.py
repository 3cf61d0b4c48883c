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

#: Environment variable that moves (a folder) or disables (``off``, ``0``, empty) the cache.
ENV_VAR = "STARISS_JAX_CACHE"
_DISABLED = {"", "0", "off", "false", "no", "none"}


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


def enable(path: str | os.PathLike | None = None, min_compile_time_s: float = 0.1) -> Path | None:
    """Turn the persistent compilation cache on (``path`` or :func:`cache_dir_from_env`); returns the folder,
    ``None`` when disabled. Programs that compile in under ``min_compile_time_s`` are not stored."""
    import jax

    folder = Path(path) if path is not None else cache_dir_from_env()
    if folder is None:
        return None
    folder.mkdir(parents=True, exist_ok=True)
    jax.config.update("jax_compilation_cache_dir", str(folder))
    jax.config.update("jax_persistent_cache_min_compile_time_secs", float(min_compile_time_s))
    jax.config.update("jax_persistent_cache_min_entry_size_bytes", 0)
    return folder
