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

import _signal  # the first statements use only what the interpreter has already loaded: see below
import os as _os
import sys as _sys


def _started_as_command() -> bool:
    """Whether this process is the ``fivelink`` command (the console script, or ``python -m
    fivelink_drake.cli``: argv[0] is "-m" while runpy locates it, then the cli's __main__.py),
    not a program that imported the package (its Ctrl-C is its own)."""
    argv0 = (getattr(_sys, "argv", None) or [""])[0]
    return (_os.path.basename(argv0) == "fivelink" or argv0 == "-m"
            or argv0.endswith(_os.path.join("cli", "__main__.py")))


def _end_now(signum=None, frame=None, line: bool = True):
    """The ``fivelink`` command's Ctrl-C outside `cli.main`'s handling: while it still imports
    its modules (nothing has started) or after its work (the interpreter shutting down). The
    process ends at once with the promised line and status 130: no import traceback, no death
    by the signal (status -2), no crash of a half-built object at exit."""
    for stream in (_sys.stdout, _sys.stderr):
        try:
            stream.flush()
        except Exception:  # noqa: BLE001 - a closed pipe: nothing more to say on it
            pass
    if line:
        _os.write(2, b"\nfivelink: interrupted\n" if _os.isatty(2) else b"fivelink: interrupted\n")
    _os._exit(130)


if _started_as_command():  # as early as Python lets any code of the package run
    _signal.signal(_signal.SIGINT, _end_now)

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
