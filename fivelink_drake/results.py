"""Typed results of the public API (`fivelink_drake.api`): small frozen dataclasses with the
fields of the command line's JSON, so a script and ``--json`` read the same names.

* `ChainAnswer`: a question answered on a mesh's Markov chain (eqs. 14-15), the object of
  ``fivelink analyze --json`` (`analysis.questions.question` documents each field);
* `SimulationResult`: a question answered by Monte Carlo (full simulation, or lives walked on a
  mesh's chain), the object of ``fivelink montecarlo --json`` (`analysis.truth.montecarlo`).

Units as in the JSON: slopes in degrees (``mu_deg``, ``sigma_deg``, ``columns``), steps counted
including the failing one. Infinite answers are ``math.inf`` here and ``null`` in JSON. Lists of
the JSON are tuples here; ``to_dict()`` gives the JSON object back (optional fields that do not
apply are left out, as the command leaves them out).
"""
from __future__ import annotations

import dataclasses
import json


def _frozen(v):
    """Lists as tuples (nested), so that a result cannot be changed through its fields."""
    return tuple(_frozen(x) for x in v) if isinstance(v, (list, tuple)) else v


def _plain(v):
    if isinstance(v, tuple):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {k: _plain(x) for k, x in v.items()}
    return v


class _Result:
    """What both results share: built from the JSON object, back to it."""

    OPTIONAL: tuple = ()  # fields the command writes only where they apply (None here otherwise)

    @classmethod
    def from_dict(cls, d: dict):
        """The result of a JSON object of the command (every key a field; a key the result does
        not know is a bug, TypeError)."""
        return cls(**{k: _frozen(v) for k, v in d.items()})

    def to_dict(self) -> dict:
        """The JSON object of the command (tuples as lists, optional fields only where set)."""
        return {f.name: _plain(getattr(self, f.name)) for f in dataclasses.fields(self)
                if not (f.name in self.OPTIONAL and getattr(self, f.name) is None)}

    def to_json(self, indent: int = 1) -> str:
        """``to_dict()`` as the command prints it (infinite and NaN values as ``null``)."""
        from .analysis.mesh.artifact import json_ready
        return json.dumps(json_ready(self.to_dict()), indent=indent)


@dataclasses.dataclass(frozen=True)
class ChainAnswer(_Result):
    """Expected steps before failure on a mesh's chain (``fivelink analyze --json``).

    The main answers: ``steps_exact_nominal`` (the exact solve from the nominal state: compare
    with a simulation from the nominal state), ``steps_eq15`` = 1/(1 - ``lambda2``) (eq. 15, the
    life from the quasi-stationary distribution, = ``steps_exact_qsd``) and ``steps_residual``
    (the mean residual life after ``burn_in`` steps). ``warnings`` says where the chain is not to
    be trusted; the other fields are described in `analysis.questions.question`.
    """

    controller: str
    mu_deg: float
    sigma_deg: float
    points: int
    lambda2: float
    steps_eq15: float
    steps_exact_nominal: float
    nominal_point: int
    reachable_points: int
    steps_exact_qsd: float
    burn_in: int
    steps_residual: float
    failure_reachable: bool
    immortal_points: int
    columns: tuple
    probabilities: tuple
    mass_outside: float
    frontier_per_life: float
    frontier_qsd_per_life: float
    warnings: tuple
    closed: bool
    frontier_closed: bool
    solve_s: float
    controller_set: dict | None = None  # a mesh of a set other than the model's own controllers:
    controller_name: str | None = None  # the set and the controller's name in it,
    policy_uses: dict | None = None     # a switching policy's share of each controller (by name)
    policy_text: str | None = None      # and what it does, in words

    OPTIONAL = ("controller_set", "controller_name", "policy_uses", "policy_text")


@dataclasses.dataclass(frozen=True)
class SimulationResult(_Result):
    """Steps before failure by Monte Carlo (``fivelink montecarlo --json``).

    ``mean`` with its 95% interval ``ci95`` over ``lives`` lives, of which ``failures`` failed and
    ``censored`` were stopped at ``max_steps``; ``estimator`` names the estimator ("sample mean"
    when every life ran to its fall; with censored lives the exponential maximum-likelihood
    mean). ``residual_*``: the same for the life left after ``burn_in`` steps (to compare with
    eq. 15); ``causes``: failures by name; ``kind``: "simulation" or "chain"; ``slopes``:
    "continuous" or "mesh columns"; ``model``: the model's name, digest and source; ``engine``:
    "fast" (the compiled map), "drake" or "contact"; ``short_steps``: the walker engines' completed
    steps shorter than 10 cm (a shuffle, docs/contact.md).
    """

    mean: float
    ci95: tuple
    median: float
    lives: int
    failures: int
    censored: int
    estimator: str
    causes: dict
    burn_in: int
    residual_mean: float
    residual_ci95: tuple
    residual_lives: int
    steps: int
    wall_s: float
    steps_per_s: float
    controller: str
    mu_deg: float
    sigma_deg: float
    kind: str
    slopes: str
    start: str | tuple
    check_liftoff: bool
    seed: int
    warnings: tuple
    model: dict
    engine: str = "fast"                # the engine that walked the lives
    gaps: dict | None = None            # the footstep task's gaps, for its policies
    controller_set: dict | None = None  # a set other than the model's own controllers,
    controller_name: str | None = None  # and the controller's name in it
    mean_cost_of_transport: float | None = None  # Σ work / (m g Σ length) of the steps walked (simulation)
    short_steps: int | None = None      # the drake and contact engines' steps shorter than 10 cm

    OPTIONAL = ("gaps", "controller_set", "controller_name", "mean_cost_of_transport", "short_steps")
