"""The public API, ``import fivelink_drake as fl``: a few thin calls over the package's layers.

* `load_model` -> a `model.spec.ModelSpec`; `load_controllers` -> a `control.sets.ControllerSet`;
* `walk` -> a `records.WalkLog` (either engine: the Drake diagram or the compiled step map);
* `build_mesh` -> a `Mesh` (and the artifact file); `Mesh.load` reads one;
* ``mesh.question(controller, mu, sigma)`` -> a `Question`, whose ``answer()`` is a
  `results.ChainAnswer` (``fivelink analyze --json``'s fields) and whose ``simulate()`` is the
  same question by full simulation;
* `simulate` -> a `results.SimulationResult` (``fivelink montecarlo --json``'s fields).

Units: states in radians and rad/s, slopes (``mu``, ``sigma``) in degrees. A controller is
named the same way everywhere: an id (``2``), its digits (``"2"``) or its name in the set
(``"c2"``; `control.sets.controller_id`), or a policy: ``"random"``, ``"simple"``,
``"optimal"`` (the last two built for the question, `analysis.questions.policies`).
Each call does what the matching ``fivelink`` command does; the command line is parsing and
printing over the same internals.
"""
from __future__ import annotations

import dataclasses
from pathlib import Path
from .errors import UserError

POLICIES = ("random", "simple", "optimal")


# --- models and controllers -----------------------------------------------------------------------
def load_model(name_or_path=None):
    """A model file, read and checked.

    Parameters
    ----------
    name_or_path : str, pathlib.Path or ModelSpec
        A shipped model's name (``"literal"``; ``"paper_fit"``), a fidelity-study variant's name,
        or the path of a model ``.toml`` file (docs/model.md). None: the literal model.

    Returns
    -------
    ModelSpec
        Table I-III and every modelling choice of the file.
    """
    from .model.spec import load_model as _load
    return _load(str(name_or_path) if isinstance(name_or_path, Path) else name_or_path)


def load_controllers(name_or_path="paper", model=None, check: bool = True):
    """A controller-set file, read (under `model`'s convention and gains) and checked.

    Parameters
    ----------
    name_or_path : str, pathlib.Path or ControllerSet
        A shipped set's name (``"paper"``: Table III; ``"family4"``, ``"family8"``) or a file path.
    model : str or ModelSpec, optional
        The model whose angle convention, Table II gains and control options the set is read
        with (default: the literal model).
    check : bool
        Also check that every controller walks on level ground (settled with the compiled step
        map, a few seconds), as ``--controllers`` does.

    Returns
    -------
    ControllerSet
        The named controllers; id i is the i-th of the file.
    """
    from .control.sets import load_controller_set
    from .gaits import load_walking_set
    model = load_model(model)
    if not check:
        return load_controller_set(name_or_path, model=model)
    return load_walking_set(name_or_path, model=model)[0]


def _model_and_set(model, controllers):
    """(ModelSpec, ControllerSet) of a call's `model` and `controllers` (`control.sets.model_and_set`:
    not given, the literal model and the model's own set); a set given is checked to walk."""
    from .control.sets import model_and_set
    from .gaits import check_level_gaits
    model, cset = model_and_set(model, controllers)
    if controllers is not None:
        check_level_gaits(cset, model)
    return model, cset


def _check_given(chain, model, controllers):
    """Refuse a `model` or `controllers` a call on a mesh (`chain`) names unless it is the mesh's
    own (`analysis.mesh.artifact.check_given`; the set read under the mesh's model)."""
    from .analysis.mesh.artifact import check_given
    check_given(chain.meta, model and load_model(model),
                controllers and load_controllers(controllers, chain.model, check=False))


# --- walking ----------------------------------------------------------------------------------------
def walk(controller=1, steps: int = 20, terrain="sine", *, engine: str = "drake", seed: int = 0, mu: float = 0.0,
         sigma: float = 1.0, model=None, controllers=None, x0=None, options=None, progress=None):
    """Walk the robot from a pre-impact state (``fivelink walk``).

    Parameters
    ----------
    controller : int, str or policy
        A controller (an id, ``"2"`` or its name, e.g. ``"c2"``), ``"random"`` (uniform each
        step), ``"simple"`` (the paper's switching between controllers 1 and 2), or a policy
        object (e.g. ``mesh.policy("optimal", mu, sigma)``).
    steps : int
        Steps to walk (the walk ends earlier at a fall).
    terrain : str or Terrain
        ``"flat"``, ``"sine"`` (eq. 11), ``"slopes"`` (a ramp per step, slopes ~ N(mu, sigma)
        deg, drawn from `seed`) or a `model.terrain.Terrain`.
    engine : str
        ``"drake"`` (the Drake diagram: reference, trajectories, playback) or ``"fast"`` (the
        compiled step map).
    seed : int
        Seed of the random choices (controller, policy noise, ``"slopes"`` terrain).
    mu, sigma : float
        Mean and standard deviation (deg) of the ``"slopes"`` terrain.
    model : str or ModelSpec, optional
        The model (default: the literal model).
    controllers : str or ControllerSet, optional
        A controller set (default: the model's own controllers).
    x0 : array_like, optional
        The (10,) pre-impact state to start from (rad, rad/s); default the reference guess of
        the controller (controller 1's for a policy), as the command starts.
    options : WalkerOptions, optional
        The Drake walker's options (accuracy, trajectories); ``engine="drake"`` only.
    progress : callable, optional
        Called with each touchdown's event.

    Returns
    -------
    WalkLog
        One record per step (``records``), ``failure`` (None when every step was taken) and
        ``summary()`` (speed, period, mean pre-impact state), ``to_json()``.
    """
    import numpy as np

    from .engines import make_walker
    from .model.terrain import Terrain, make_terrain
    from .nominal import reference_guess
    model, cset = _model_and_set(model, controllers)
    kw = {"model": model, "controllers": cset}
    if options is not None:
        kw["options"] = options
    walker = make_walker(engine, **kw)
    chosen = _walk_controller(controller, walker.controllers, sigma)
    if not isinstance(terrain, Terrain):
        terrain = make_terrain(terrain, mu=mu, sigma=sigma, seed=seed) if terrain == "slopes" else make_terrain(terrain)
    start = chosen if isinstance(chosen, int) else getattr(chosen, "start", 1)
    x0 = reference_guess(walker.controllers[start]) if x0 is None else np.asarray(x0, float)
    return walker.walk(x0, steps, chosen, terrain, seed, progress=progress)


def _walk_controller(controller, known, sigma):
    """A walk's controller: an id of `known` ({id: ControllerParams}), "random" or a policy object."""
    from .control.sets import controller_id
    if callable(controller) or (isinstance(controller, str) and controller == "random"):
        return controller
    if isinstance(controller, str) and controller in ("simple", "optimal"):
        if controller == "optimal" or sorted(known) != [1, 2]:
            raise UserError(f"controller {controller!r}: that policy is computed on a mesh's chain: pass "
                             f"mesh.policy({controller!r}, mu, sigma) (a Mesh of build_mesh or Mesh.load)")
        from .analysis.questions.policies import make_policy
        return make_policy("simple", None, 0.0, sigma)
    return controller_id(controller, known)


# --- meshes and questions -----------------------------------------------------------------------------
def build_mesh(config, out, *, executor: str = "serial", workers=None, resume: bool = False,
               progress: bool = False, model=None, controllers=None) -> "Mesh":
    """Grow a mesh of the reachable pre-impact states and write its artifact (``fivelink mesh``).

    Parameters
    ----------
    config : str, pathlib.Path or MeshConfig
        A shipped config's name (``"ci"``: seconds; ``"default"``, ``"c1"``, ``"c2"``, ...), a
        config ``.toml`` path, or a `analysis.mesh.config.MeshConfig`.
    out : str or pathlib.Path
        The artifact (``.npz``); checkpoints go to ``OUT.ckpt/``.
    executor : str
        Where the steps run: ``"serial"`` (this process), ``"process"`` (local processes) or
        ``"dask"``; `workers` processes.
    resume : bool
        Continue from the checkpoints of an interrupted build.
    progress : bool
        Show a progress bar.
    model : str or ModelSpec, optional
        The model (default: the literal model).
    controllers : str or ControllerSet, optional
        A controller set: a config naming controllers [1, 2] (as the shipped ones do) meshes
        every controller of the set; another list names a subset by id (the build refuses an id
        the set does not have).

    Returns
    -------
    Mesh
        The mesh just written, loaded; ``mesh.build`` is the build's summary
        (`analysis.mesh.build.MeshResult`: points, iterations, failures, wall time).
    """
    from .analysis.mesh.build import build_mesh as _build
    from .analysis.mesh.config import MeshConfig
    from .analysis.mesh.executors import make_executor
    if not str(out).lower().endswith(".npz"):
        raise UserError(f"out={str(out)!r}: the mesh artifact is a .npz file (a numpy archive)")
    model, cset = _model_and_set(model, controllers)
    config = config if isinstance(config, MeshConfig) else MeshConfig.named(str(config))
    if config.controllers == (1, 2):  # the paper's pair, as the shipped configs name it:
        config = dataclasses.replace(config, controllers=tuple(range(1, len(cset) + 1)))  # every one of the set
    Path(out).parent.mkdir(parents=True, exist_ok=True)
    run = make_executor(executor, workers)
    try:
        result = _build(config, str(out), run, resume=resume, progress=progress, model=model, controllers=cset)
    finally:
        run.close()
    mesh = Mesh.load(result.path)
    mesh.build = result
    return mesh


class Mesh:
    """A built mesh and its questions (from `build_mesh` or `Mesh.load`).

    Attributes
    ----------
    path : pathlib.Path
        The artifact.
    points : int
        Number of mesh points.
    controllers : list of int
        The controller ids its columns hold.
    closed : bool
        Whether every point's successors are in the mesh (else frontier-closed or stopped).
    model : ModelSpec
        The model it was built with.
    controller_set : ControllerSet
        The set its ids name (the model's own, ``c1``..``cK``, unless it was built with another).
    build : MeshResult or None
        The build's summary when it was just built (`build_mesh`), else None.
    chain : analysis.questions.mesh.Mesh
        The mesh of the analysis layer (arrays ``P``, ``M``, ``columns``; for the array-level
        functions of `analysis`).
    """

    def __init__(self, chain, build=None):
        self.chain, self.build = chain, build
        self._questions = {}

    @classmethod
    def load(cls, path, model=None, controllers=None) -> "Mesh":
        """Read and check a mesh artifact (``fivelink mesh``'s ``.npz``).

        Parameters
        ----------
        path : str or pathlib.Path
            The artifact.
        model : str or ModelSpec, optional
            A model the caller means to use: refused unless it is the mesh's own.
        controllers : str or ControllerSet, optional
            A controller set the caller means to use: refused unless it is the mesh's own.

        Returns
        -------
        Mesh
        """
        from .analysis.questions.mesh import Mesh as Chain
        if not Path(path).is_file():
            raise FileNotFoundError(f"mesh {path}: no such file (build one with fivelink_drake.build_mesh)")
        chain = Chain.load(path)
        _check_given(chain, model, controllers)
        return cls(chain)

    path = property(lambda self: self.chain.path)
    points = property(lambda self: self.chain.points)
    controllers = property(lambda self: list(self.chain.controllers))
    closed = property(lambda self: self.chain.closed)
    model = property(lambda self: self.chain.model)
    controller_set = property(lambda self: self.chain.controller_set)

    def controller_name(self, controller) -> str:
        """The name of a controller of the mesh.

        Parameters
        ----------
        controller : int or str
            An id or a name (`control.sets.controller_id`).

        Returns
        -------
        str
            Its name in the mesh's set (its id as text for the model's own controllers).
        """
        return self.chain.controller_name(self.chain.controller_id(controller))

    def policy(self, spec, mu: float = 0.0, sigma: float = 1.0, sigma_n=None, band=None, among=None):
        """A controller choice for the question N(mu, sigma) on this mesh (``--controller``).

        Parameters
        ----------
        spec : int or str
            A controller (id or name, returned as its id), ``"random"``, ``"simple"`` (the
            paper's switching; over a set, the best fixed controller for the estimated slope) or
            ``"optimal"`` (policy iteration on this mesh's chain for N(mu, sigma)).
        mu, sigma : float
            The question's slope distribution (deg).
        sigma_n : float, optional
            Std (deg) of the noise of the policies' slope estimate (default 0.5).
        band : tuple of float, optional
            The simple switching's band (deg).
        among : iterable of int or str, optional
            The controllers the policy may choose (ids or names).

        Returns
        -------
        int, str or Policy
            What `question`, `walk` and `simulate` take.
        """
        if not isinstance(spec, str) or spec not in POLICIES:
            return self.chain.controller_id(spec)
        among = None if among is None else [self.chain.controller_id(c) for c in among]
        return self.chain.policy(spec, mu, sigma, sigma_n, band, among)

    def question(self, controller, mu: float, sigma: float, **policy) -> "Question":
        """The question: steps before failure of `controller` on per-step slopes ~ N(mu, sigma) deg.

        Parameters
        ----------
        controller : int, str or Policy
            A controller (id or name), ``"random"``, ``"simple"``, ``"optimal"`` (see `policy`;
            its keyword arguments `sigma_n`, `band`, `among` may be given here) or a policy.
        mu, sigma : float
            Mean and standard deviation (deg) of the per-step slope.

        Returns
        -------
        Question
            The same object for the same question asked twice.
        """
        chosen = controller if callable(controller) else self.policy(controller, mu, sigma, **policy)
        inner = self.chain.question(chosen, mu, sigma)  # built once per question (and kept) by the chain's mesh
        if id(inner) not in self._questions:
            self._questions[id(inner)] = Question(self, inner, chosen)
        return self._questions[id(inner)]

    def __repr__(self):
        return f"fivelink_drake.Mesh({self.path}: {self.points} points, controllers {self.controllers})"


class Question:
    """One question on a mesh (`Mesh.question`): its chain's answer and its simulation.

    Attributes
    ----------
    mesh : Mesh
    controller : int or Policy
        The controller id, ``"random"`` or the policy the question is about.
    mu, sigma : float
        The per-step slope distribution (deg).
    chain : analysis.questions.question.Question
        The question of the analysis layer (its matrices, the quasi-stationary distribution...).
    """

    def __init__(self, mesh: Mesh, chain, controller):
        self.mesh, self.chain, self.controller = mesh, chain, controller
        self.mu, self.sigma = chain.mu, chain.sigma

    def answer(self, burn_in: int = 10):
        """The chain's answer (eqs. 14-15), computed once (``fivelink analyze --json``).

        Parameters
        ----------
        burn_in : int
            K of the mean residual life after K steps (``steps_residual``).

        Returns
        -------
        ChainAnswer
        """
        from .results import ChainAnswer
        d = self.chain.answer(burn_in)
        cset = self.mesh.controller_set
        if not self.mesh.chain.own_controllers:  # as analyze: the set, the controller's name, what a policy uses
            from .cli.analyze import set_use
            d.update(controller_set=cset.summary(), **set_use(self.controller, self.mesh.chain))
            if isinstance(self.controller, int):
                d["controller_name"] = cset.name_of(self.controller)
        return ChainAnswer.from_dict(d)

    def simulate(self, lives: int = 1000, *, seed: int = 0, **kwargs):
        """The same question by full simulation on the mesh's slope columns and failure set
        (``fivelink montecarlo MESH``): `simulate` with this mesh and question.

        Parameters
        ----------
        lives : int
            Lives, each run to its fall (or `max_steps`).
        seed : int
            Life i draws from ``default_rng([seed, i])``.
        **kwargs
            Further arguments of `simulate` (start, max_steps, burn_in, chain, ...).

        Returns
        -------
        SimulationResult
        """
        return simulate(self.controller, self.mu, self.sigma, lives, mesh=self.mesh, seed=seed, **kwargs)

    def __repr__(self):
        return f"fivelink_drake.Question({self.chain!r})"


# --- Monte Carlo ------------------------------------------------------------------------------------------
def simulate(controller, mu: float, sigma: float, lives: int = 1000, *, mesh=None, start="nominal",
             chain: bool = False, seed: int = 0, max_steps: int = 1_000_000, burn_in: int = 10,
             check_liftoff: bool = False, walkers: int = 512, executor: str = "serial", workers=None,
             progress: bool = False, model=None, controllers=None):
    """Mean steps before failure by Monte Carlo (``fivelink montecarlo``).

    Every life runs to its fall; lives still walking at `max_steps` are censored and the mean is
    then the exponential (constant hazard) maximum-likelihood estimate, named in ``estimator``.

    Parameters
    ----------
    controller : int, str or Policy
        A controller (id or name), ``"random"``, ``"simple"``, ``"optimal"`` (needs `mesh`) or
        a policy (`Mesh.policy`).
    mu, sigma : float
        Mean and standard deviation (deg) of the per-step slope.
    lives : int
        Number of lives.
    mesh : Mesh, str or pathlib.Path, optional
        With a mesh: slopes rounded to its columns (eq. 14) and its failure set, like the
        chain's answer (``fivelink montecarlo MESH``); without: continuous slopes.
    start : str or array_like
        ``"nominal"`` (the controller's level-ground pre-impact state), ``"qsd"`` (drawn from the
        chain's quasi-stationary distribution; needs `mesh`) or a (10,) state (rad, rad/s).
    chain : bool
        Walk the mesh's chain instead of simulating (the mesh Monte Carlo of eq. 14).
    seed : int
        Life i draws from ``default_rng([seed, i])`` (results do not depend on `walkers`).
    max_steps : int
        Censor a life at this many steps.
    burn_in : int
        K of the residual life after K steps (``residual_mean``).
    check_liftoff : bool
        Also fail on no trailing-foot lift-off or a pulling stance foot (default: the mesh's).
    walkers : int
        Lives stepped together as one batch.
    executor : str
        ``"serial"``, ``"process"`` or ``"dask"`` (chunks of lives as tasks; same result).
    workers : int, optional
        Processes of the executor.
    progress : bool
        Show a progress bar.
    model : str or ModelSpec, optional
        The model (default: the mesh's, else the literal model).
    controllers : str or ControllerSet, optional
        The controller set `controller` names (default: the mesh's, else the model's own).

    Returns
    -------
    SimulationResult
    """
    import numpy as np

    from .analysis.mesh.executors import make_executor
    from .analysis.truth.montecarlo import run_question
    from .results import SimulationResult
    if mesh is None:
        model, cset = _model_and_set(model, controllers)
        chain_mesh = None
    else:
        mesh = mesh if isinstance(mesh, Mesh) else Mesh.load(mesh)
        _check_given(mesh.chain, model, controllers)
        model, cset, chain_mesh = mesh.model, mesh.controller_set, mesh.chain
    chosen = _simulated_controller(controller, mesh, cset, mu, sigma)
    start = start if isinstance(start, str) else np.asarray(start, float)
    run = None if executor == "serial" else make_executor(executor, workers)
    try:
        d = run_question(chosen, mu, sigma, lives, start=start, mesh=chain_mesh,
                         chain=chain, check_liftoff=check_liftoff, burn_in=burn_in, max_steps=max_steps,
                         walkers=walkers, seed=seed, progress=progress, executor=run, model=model, controllers=cset)
    finally:
        if run is not None:
            run.close()
    return SimulationResult.from_dict(d)


def _simulated_controller(controller, mesh, cset, mu, sigma):
    """A simulation's controller: an id, "random" or a policy (on the mesh when there is one)."""
    from .control.sets import controller_id
    if callable(controller) or (isinstance(controller, str) and controller == "random"):
        return controller
    if mesh is not None:
        return mesh.policy(controller, mu, sigma)
    if isinstance(controller, str) and controller in ("simple", "optimal"):
        from .analysis.questions.policies import make_policy
        return make_policy(controller, None, mu, sigma)
    return controller_id(controller, cset)
