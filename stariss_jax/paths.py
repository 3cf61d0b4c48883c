"""Locations of the project's data folder (report data, built-in cases, arrays' modal data).

The data lives in one place, the repository's top-level ``data/``. Building a wheel or an sdist maps that folder
into the package as ``stariss_jax/data`` (``[tool.setuptools.package-dir]`` in ``pyproject.toml``), so an
installed package finds it through :mod:`importlib.resources`; a source checkout (``pip install -e .`` or
``PYTHONPATH``) has no ``stariss_jax/data`` and reads the repository's ``data/`` directly. Setting
``STARISS_DATA`` to a folder of the same layout (``cases/``, ``arrays/``, ``structures/``, ``verification/``)
replaces the shipped folder; relative modal-data file names in case files then fall back to the shipped data
(:func:`data_search_path`).
"""

from __future__ import annotations

import os
from importlib import resources
from pathlib import Path

#: Environment variable naming a user's data folder, used instead of the shipped one.
DATA_ENV = "STARISS_DATA"


def shipped_data_dir() -> Path:
    """The data shipped with the package: ``stariss_jax/data`` when installed, else the checkout's ``data/``.

    Raises:
        FileNotFoundError: when neither exists (a partial install), or the package is imported from a zip file.
    """
    packaged = resources.files("stariss_jax").joinpath("data")
    if packaged.is_dir():
        if not isinstance(packaged, Path):
            raise FileNotFoundError(
                f"stariss-jax data is inside an archive ({packaged}); install the package unpacked (pip install) "
                f"or set {DATA_ENV} to a data folder"
            )
        return packaged
    checkout = Path(__file__).resolve().parent.parent / "data"
    if checkout.is_dir():
        return checkout
    raise FileNotFoundError(
        f"stariss-jax data folder not found (neither {packaged} nor {checkout}); reinstall the package "
        f"(pip install stariss-jax, or pip install -e . from a checkout) or set {DATA_ENV} to a data folder"
    )


def data_dir() -> Path:
    """The folder that holds ``cases/`` and the report's structural data: ``$STARISS_DATA`` if set, else shipped.

    Raises:
        FileNotFoundError: when ``$STARISS_DATA`` names a missing folder, or no data is shipped.
    """
    env = os.environ.get(DATA_ENV)
    if env:
        path = Path(env).expanduser()
        if not path.is_dir():
            raise FileNotFoundError(
                f"{DATA_ENV}={env!r} is not a folder (unset it to use the data shipped with stariss-jax)"
            )
        return path
    return shipped_data_dir()


def data_search_path() -> list[Path]:
    """Folders searched, in order, for a data file named by a relative path: :func:`data_dir`, then the shipped data.

    The second entry lets a user's ``STARISS_DATA`` folder hold only its own cases while the cases still name the
    shipped modal data (``arrays/phase1-rebuilt/modes.npz``); duplicates are dropped.
    """
    folders = [data_dir()]
    try:
        shipped = shipped_data_dir()
    except FileNotFoundError:
        return folders
    if shipped.resolve() != folders[0].resolve():
        folders.append(shipped)
    return folders


def cases_dir() -> Path:
    """Folder of the built-in case files (``data/cases``)."""
    return data_dir() / "cases"
