"""Locations of the project's data folder (report data, built-in cases).

The data folder is the top-level ``data/`` of the repository (install with ``pip install -e .``). Set
``STARISS_DATA`` to point elsewhere.
"""

from __future__ import annotations

import os
from pathlib import Path


def data_dir() -> Path:
    """Return the folder that holds ``cases/`` and the report's structural data.

    Raises:
        FileNotFoundError: when neither ``$STARISS_DATA`` nor the repository's ``data/`` exists.
    """
    env = os.environ.get("STARISS_DATA")
    if env:
        path = Path(env)
    else:
        path = Path(__file__).resolve().parent.parent / "data"
    if not path.is_dir():
        raise FileNotFoundError(
            f"stariss-jax data folder not found at {path}; install the repository in editable mode "
            "(pip install -e .) or set STARISS_DATA"
        )
    return path


def cases_dir() -> Path:
    """Folder of the built-in case files (``data/cases``)."""
    return data_dir() / "cases"
