"""The package version, declared once: ``pyproject.toml`` reads it (``[tool.setuptools.dynamic]``), and
``stariss_jax.__version__``, ``stariss-jax --version`` and every ``summary.json`` report it.

This module imports nothing, so the build backend can read the value without importing JAX.
"""

__version__ = "0.1.0"
