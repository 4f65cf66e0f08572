"""A built mesh as the questions see it: the artifact's arrays and meta, loaded and checked once.

`Mesh.load(path)` reads an artifact of `analysis.mesh.build` (lazily: an array is read when
first used), checks it against the code (its model hash, `mesh.artifact.check_model_hash`) and
against a model and controller set the caller names (`mesh.artifact.check_given`), and keeps what every
question needs, each computed once and read from the object:

* ``P`` (n, 10) points (rad, rad/s), ``M`` (n, ncol) the map (n: the failure state),
  ``columns`` (ncol, 2) (controller id, slope deg), ``controllers`` (ids), ``slopes`` (deg);
* ``model`` (the `model.spec.ModelSpec` it was built with), ``controller_set`` (the
  `control.sets.ControllerSet` whose ids its columns name), ``own_controllers`` (whether that
  is the model's own set: then its controllers are named by id), `controller_name`,
  ``check_liftoff`` (its failure set), ``config``;
* `nominal_point` / `nominal_state`: the point and state a question starts from (the
  controller's level-ground pre-impact state; controller 1's for "random" and the switching
  policies), `nominal_points` for every controller;
* `policy`: a controller choice by name (`policies.make_policy`), one object per question, so
  that the same question asked twice is the same `Question`;
* `question`: the `question.Question` of (controller or policy, µ, σ), built once.

A `Mesh` is also a read-only mapping of its arrays (``mesh["P"]``), which is what the array-level
functions of `analysis.chain` and `policies` read.
"""
from __future__ import annotations

import functools
from collections.abc import Mapping
from pathlib import Path

import numpy as np

from ..chain.markov import mesh_controllers, start_controller
from ..mesh.artifact import check_given, check_model_hash, load_mesh, mesh_controller_set, mesh_model
from ..executors import settled_nominal


class Mesh(Mapping):
    """The arrays and meta of one mesh artifact, with its questions (module docstring)."""

    def __init__(self, arrays, meta: dict, path=None):
        self.arrays, self.meta = arrays, meta
        self.path = None if path is None else Path(path)
        self._questions, self._policies, self._nominal = {}, {}, {}

    @classmethod
    def load(cls, path, model=None, lazy: bool = True, controllers=None) -> "Mesh":
        """Read and check the artifact at `path`; `model` (a ModelSpec) and `controllers` (a
        ControllerSet) must be the mesh's own."""
        from ..mesh.build import model_hash
        from ..mesh.config import MeshConfig
        arrays, meta = load_mesh(path, lazy=lazy)
        check_model_hash(path, meta, model_hash(MeshConfig(**meta["config"]), mesh_model(meta),
                                                mesh_controller_set(meta)))
        check_given(meta, model, controllers)
        return cls(arrays, meta, path)

    # --- the artifact ---------------------------------------------------------------------------
    def __getitem__(self, name):
        return self.arrays[name]

    def __iter__(self):
        return iter(self.arrays)

    def __len__(self):
        return len(self.arrays)

    @property
    def P(self) -> np.ndarray:
        return self.arrays["P"]

    @property
    def M(self) -> np.ndarray:
        return self.arrays["M"]

    @property
    def columns(self) -> np.ndarray:
        return self.arrays["columns"]

    @property
    def points(self) -> int:
        return int(len(self.arrays["P"]))

    @property
    def config(self) -> dict:
        return self.meta["config"]

    @functools.cached_property
    def controllers(self) -> list:
        return mesh_controllers(self.columns)

    @functools.cached_property
    def slopes(self) -> np.ndarray:
        return np.unique(np.asarray(self.columns)[:, 1])

    @functools.cached_property
    def model(self):
        """The mesh's `model.spec.ModelSpec` (`mesh.artifact.mesh_model`)."""
        return mesh_model(self.meta)

    @functools.cached_property
    def controller_set(self):
        """The mesh's `control.sets.ControllerSet` (`mesh.artifact.mesh_controller_set`)."""
        return mesh_controller_set(self.meta)

    @functools.cached_property
    def own_controllers(self) -> bool:
        """Whether the mesh's set is its model's own (`control.sets.is_model_set`)."""
        from ...control.sets import is_model_set
        return is_model_set(self.controller_set, self.model)

    def controller_name(self, cid) -> str:
        """The name of controller id `cid` in the mesh's set (its id as text for the model's own)."""
        return str(cid) if self.own_controllers else self.controller_set.name_of(int(cid))

    def controller_id(self, spec) -> int:
        """The id `spec` names (`control.sets.controller_id`): a name of the mesh's set, or for the
        model's own set an id or ``cN`` (checked against the mesh's columns by the question)."""
        from ...control.sets import controller_id
        return controller_id(spec) if self.own_controllers else controller_id(spec, self.controller_set)

    @property
    def check_liftoff(self) -> bool:
        return bool(self.config.get("check_liftoff", False))

    @property
    def closed(self) -> bool:
        return bool(self.meta.get("closed", True))

    # --- the nominal start ------------------------------------------------------------------------
    def nominal_point(self, controller) -> int:
        """The mesh point of the nominal state of `controller` (an id, "random" or a policy)."""
        c = start_controller(controller, self.controllers)
        if c not in self._nominal:
            known = self.meta.get("nominal_points") or {}
            if str(c) in known:
                self._nominal[c] = int(known[str(c)])
            else:
                x = settled_nominal(c, self.model, self.controller_set)
                L = self.arrays["metric"] if "metric" in self.arrays else np.diag(1.0 / self._radii())
                self._nominal[c] = int(np.argmin(np.sum(((self.P - x) @ L.T) ** 2, axis=1)))
        return self._nominal[c]

    def nominal_state(self, controller) -> np.ndarray:
        """The nominal pre-impact state a simulation of the question starts from: the mesh's own
        point when the mesh was seeded with it (chain and simulation then start from the same
        state), else settled with the compiled map (`nominal`)."""
        c = start_controller(controller, self.controllers)
        known = self.meta.get("nominal_points") or {}
        if str(c) in known:
            return np.array(self.P[int(known[str(c)])])
        return settled_nominal(c, self.model, self.controller_set)

    def nominal_points(self) -> dict:
        """{controller: the mesh point of its nominal state}."""
        return {c: self.nominal_point(c) for c in self.controllers}

    def _radii(self) -> np.ndarray:
        return np.asarray(self.config["radii_e3"]) * 1e-3 * self.config["radius_scale"]

    # --- questions --------------------------------------------------------------------------------
    def policy(self, spec, mu: float = 0.0, sigma: float = 1.0, sigma_n=None, band=None, among=None):
        """`policies.make_policy` for this mesh: an id or "random" as is; "simple" and "optimal"
        built once per (µ, σ, σn, band, among) they depend on (the simple policy over K
        controllers, `policies.BestFixed`, depends on σ; `among`: the ids they may choose)."""
        from .policies import BAND, SIGMA_N, make_policy
        sigma_n = SIGMA_N if sigma_n is None else float(sigma_n)
        band = tuple(BAND if band is None else band)
        key = (str(spec), float(mu), float(sigma), sigma_n, band) if spec == "optimal" else (str(spec), sigma_n, band)
        among = None if among is None else tuple(sorted({int(c) for c in among}))
        if spec == "simple" and (self.controllers != [1, 2] or not self.own_controllers or among):  # BestFixed
            key += (float(sigma),)
        key += (among,)
        if key not in self._policies:
            self._policies[key] = make_policy(spec, self, mu, sigma, sigma_n, band, among)
        return self._policies[key]

    def question(self, controller, mu: float, sigma: float):
        """The `question.Question` of `controller` (an id, "random" or a policy object) on slopes
        ~ N(mu, sigma) deg, built (and checked) once."""
        from .question import Question
        if not (callable(controller) or (isinstance(controller, str) and controller == "random")):
            controller = self.controller_id(controller)  # "c2", "2", 2: the same question
        key = (controller if isinstance(controller, str) else
               str(controller) if isinstance(controller, (int, np.integer)) else id(controller), float(mu), float(sigma))
        if key not in self._questions:
            self._questions[key] = (Question(self, controller, mu, sigma), controller)  # keeps the policy alive
        return self._questions[key][0]

    def answer(self, controller, mu: float, sigma: float, what="steps_exact_nominal"):
        """One answer of `question` (an attribute of `question.Question`: "steps_exact_nominal",
        "steps_eq15", ..., or a function of the question, e.g. ``lambda q: q.steps_within(H)``),
        its matrices released after (a sweep or study asks hundreds; each question keeps its
        answers)."""
        q = self.question(controller, mu, sigma)
        value = what(q) if callable(what) else getattr(q, what)
        q.release()
        return value

    def __repr__(self):
        return f"Mesh({self.path or '<arrays>'}: {self.points} points, controllers {self.controllers})"

    __hash__ = object.__hash__  # a mesh is equal only to itself (not to a dict of the same arrays)

    def __eq__(self, other):
        return self is other
