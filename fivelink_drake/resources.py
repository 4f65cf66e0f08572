"""The data the package ships, found through `importlib.resources` (one function per kind).

Installed from a wheel, the files live in the package, under ``fivelink_drake/data/``:

* ``data/models/``: model files (``literal.toml``, ``paper_fit.toml``) and ``rabbit.urdf``;
* ``data/configs/``: mesh configs, and ``data/configs/controllers/``: controller-set files;
* ``data/docs/``: the studies the report reads (``fidelity.json``, ``how_many_family8.json``).

In a checkout the top-level ``models/``, ``configs/`` and ``docs/`` are the source of truth (the
paths the documentation names, e.g. ``models/rabbit.urdf``), and ``fivelink_drake/data/``
holds symbolic links to them, which setuptools follows when it builds a wheel
(``[tool.setuptools.package-data]`` in pyproject.toml), so an editable install, a checkout and
a wheel read the same files. No other module looks for data relative to its own file.
"""
from __future__ import annotations

from importlib.resources import files
from pathlib import Path


def _data(*parts: str) -> Path:
    root = files("fivelink_drake").joinpath("data", *parts)
    if not isinstance(root, Path):  # e.g. imported from a zip: the data must be files on disk
        raise RuntimeError(f"fivelink_drake's data {'/'.join(parts)} is not on the file system ({root!r}): "
                           "install the package from its wheel (pip install) rather than importing it from an archive")
    return root


def models_dir() -> Path:
    """The directory of the shipped model files (``*.toml``, ``rabbit.urdf``).

    Returns
    -------
    pathlib.Path
        ``fivelink_drake/data/models`` (in a checkout, a link to the top-level ``models/``).
    """
    return _data("models")


def configs_dir() -> Path:
    """The directory of the shipped mesh configs (``*.toml``, by name: ``ci``, ``default``, ...).

    Returns
    -------
    pathlib.Path
        ``fivelink_drake/data/configs`` (in a checkout, a link to the top-level ``configs/``).
    """
    return _data("configs")


def controller_sets_dir() -> Path:
    """The directory of the shipped controller-set files (``paper.toml``, ``family4.toml``, ...).

    Returns
    -------
    pathlib.Path
        ``fivelink_drake/data/configs/controllers``.
    """
    return _data("configs", "controllers")


def study_json(name: str) -> Path:
    """A shipped study the report reads, by file name.

    Parameters
    ----------
    name : str
        ``"fidelity.json"`` or ``"how_many_family8.json"``.

    Returns
    -------
    pathlib.Path
        ``fivelink_drake/data/docs/NAME`` (in a checkout, a link to ``docs/NAME``).
    """
    return _data("docs", name)
