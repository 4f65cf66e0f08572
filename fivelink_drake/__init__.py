"""fivelink-drake: stochastic stability of the five-link biped on rough terrain (Saglam & Byl,
ICRA 2013), built on Drake.

The public API (`fivelink_drake.api`; docs/api.md)::

    import fivelink_drake as fl
    model = fl.load_model("literal")                      # a ModelSpec
    log = fl.walk("c1", steps=8, terrain="sine")          # a WalkLog
    mesh = fl.build_mesh("ci", out="out/mesh_ci.npz")     # a Mesh (and the file); fl.Mesh.load(path)
    q = mesh.question("c2", 5.0, 1.5)                     # a Question
    q.answer().steps_exact_nominal                        # a ChainAnswer
    fl.simulate("c2", 5.0, 1.5, 200, mesh=mesh, seed=1)   # a SimulationResult

Importing the package is light: every name is imported when first used (PEP 562), so
``import fivelink_drake`` (and ``import fivelink_drake.fast``) loads neither pydrake nor numba.
"""
from __future__ import annotations

from .errors import catch_early_interrupts as _catch_early_interrupts

_catch_early_interrupts()  # first: a Ctrl-C while the ``fivelink`` command imports is its clean exit (errors.py)

from importlib import import_module  # noqa: E402

_NAMES = {  # public name -> the module that defines it
    "load_model": "api", "load_controllers": "api", "walk": "api", "build_mesh": "api", "simulate": "api",
    "Mesh": "api", "Question": "api",
    "ChainAnswer": "results", "SimulationResult": "results",
    "ModelSpec": "model.spec", "ControllerSet": "control.sets", "MeshConfig": "analysis.mesh.config",
    "WalkLog": "records", "controller_id": "control.sets",
}
# no __all__: the names are documented where they are defined (docs/api.md), not twice, and
# `from fivelink_drake import *` would import every layer; dir() lists them (__dir__)


def __getattr__(name):
    if name == "__version__":  # read when asked: importlib.metadata is slow to import (the CLI starts here)
        return _version()
    if name in _NAMES:
        value = getattr(import_module(f"{__name__}.{_NAMES[name]}"), name)
        globals()[name] = value  # imported once
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version
    try:
        return version("fivelink-drake")  # the installed metadata: pyproject.toml's version
    except PackageNotFoundError:  # imported from a source tree that was never installed
        return "0+unknown"


def __dir__():
    return sorted(set(globals()) | set(_NAMES) | {"__version__"})
