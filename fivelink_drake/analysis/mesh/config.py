"""Mesh configuration (TOML) — the meshing recipe of Section IV-B as data.

``[mesh]`` holds what determines the mesh (and enters its hash); ``[run]`` holds how it is
computed (batch size), which never changes the result. See configs/paper.toml.
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import tomllib
from pathlib import Path

import numpy as np

from ...checks import is_real
from ...resources import configs_dir

TABLE_IV_E3 = (3.5, 12.6, 2.6, 4.7, 1.4, 36.0, 2.4, 15.4, 66.6, 2.4)
CONFIG_DIR = configs_dir()


# Bumped when the guided growth selects differently for the same settings (2: the
# quasi-stationary indicator, `analysis.mesh.guide.qsd_uses`), so an older checkpoint is not resumed.
GUIDE_VERSION = 2


@dataclasses.dataclass(frozen=True)
class MeshConfig:
    controllers: tuple = (1, 2)
    slope_min_deg: float = -10.0
    slope_max_deg: float = 10.0
    slope_step_deg: float = 1.0
    threshold: float = 2.89
    radius_scale: float = 1.0
    radii_e3: tuple = TABLE_IV_E3
    seed_states: int = 100
    seed: int = 0
    max_iterations: int = 0
    max_points: int = 0
    max_points_strict: bool = False
    check_liftoff: bool = False
    metric: str = "table_iv"
    metric_regularization: float = 1e-2
    metric_samples: int = 300
    metric_walkers: int = 64
    metric_steps: int = 8
    metric_columns_per_state: int = 3
    metric_horizon: int = 1
    metric_clip: float = 0.0
    nominal_seeds: bool = False
    frontier_closure: bool = False
    frontier_far: float = 0.0
    frontier_self_fails: bool = False
    guide_tolerance: float = 0.0
    guide_coverage: float = 0.9
    guide_mu_deg: tuple = ()
    guide_sigma_deg: tuple = ()
    guide_max_points: int = 0
    guide_refine_points: int = 0
    guide_refine_threshold: float = 0.25
    guide_walk_lives: int = 0
    guide_walk_steps: int = 64
    guide_column_weight: float = 0.0
    guide_repair_points: int = 0
    batch_rows: int = 16384

    RUN_FIELDS = ("batch_rows",)  # how the mesh is computed, never what it is: not in mesh_dict or the digest

    def __post_init__(self):
        for field in dataclasses.fields(self):
            problem = _type_problem(getattr(self, field.name), field.default)
            if problem:
                raise ValueError(f"setting {field.name} must be {problem}, got {getattr(self, field.name)!r}")
        object.__setattr__(self, "controllers", tuple(int(c) for c in self.controllers))
        for name in ("radii_e3", "guide_mu_deg", "guide_sigma_deg"):
            object.__setattr__(self, name, tuple(float(r) for r in getattr(self, name)))
        if not self.controllers or len(set(self.controllers)) != len(self.controllers):
            raise ValueError(f"mesh config: controllers must be distinct ids, got {self.controllers}")
        if len(self.radii_e3) != 10 or min(self.radii_e3) <= 0:
            raise ValueError("mesh config: radii_e3 must be 10 positive numbers (Table IV)")
        if not (self.slope_step_deg > 0 and self.slope_max_deg >= self.slope_min_deg):
            raise ValueError("mesh config: need slope_step_deg > 0 and slope_max_deg >= slope_min_deg")
        if max(abs(self.slope_min_deg), abs(self.slope_max_deg)) >= 45:
            raise ValueError("mesh config: slopes must lie within (-45, 45) deg")
        from .metric import METRICS
        if self.metric not in METRICS:
            raise ValueError(f"mesh config: metric must be one of {METRICS}, got {self.metric!r}")
        if self.metric_clip and not self.metric_clip >= 1:
            raise ValueError(f"mesh config: metric_clip must be 0 (off) or >= 1 (a multiple of the median), "
                             f"got {self.metric_clip:g}")
        for name in ("threshold", "radius_scale", "metric_regularization"):
            if not getattr(self, name) > 0:
                raise ValueError(f"mesh config: {name} must be positive")
        for name, low in (("seed_states", 1), ("max_iterations", 0), ("max_points", 0), ("batch_rows", 1),
                          ("metric_samples", 10), ("metric_walkers", 1), ("metric_steps", 1),
                          ("metric_columns_per_state", 1), ("metric_horizon", 1)):
            if int(getattr(self, name)) < low:
                raise ValueError(f"mesh config: {name} must be >= {low}")
        if self.max_points_strict and not self.max_points:
            raise ValueError("mesh config: max_points_strict caps the breadth-first growth at max_points, "
                             "so it needs max_points > 0")
        self._check_guide()

    def _check_guide(self):
        if self.guide_tolerance < 0 or self.guide_max_points < 0 or self.frontier_far < 0:
            raise ValueError("mesh config: guide_tolerance, guide_max_points and frontier_far must be >= 0")
        if self.frontier_far and self.frontier_far <= self.threshold:
            raise ValueError(f"mesh config: frontier_far ({self.frontier_far:g}) must exceed the threshold "
                             f"({self.threshold:g}), or be 0 (off)")
        if not self.guided:
            return
        if not (self.nominal_seeds and self.frontier_closure):
            raise ValueError("mesh config: guided growth (guide_tolerance > 0) needs nominal_seeds = true "
                             "(the probes start at the nominal points) and frontier_closure = true")
        if not (self.guide_mu_deg and self.guide_sigma_deg and min(self.guide_sigma_deg) > 0):
            raise ValueError("mesh config: guided growth needs guide_mu_deg and guide_sigma_deg "
                             "(lists of probe slopes, deg; sigmas > 0)")
        if not 0 < self.guide_coverage <= 1:
            raise ValueError(f"mesh config: guide_coverage must lie in (0, 1], got {self.guide_coverage}")
        if self.guide_repair_points < 0 or (self.guide_repair_points and not self.guide_max_points):
            raise ValueError("mesh config: guide_repair_points must be >= 0, and needs guide_max_points (the "
                             f"repair rounds come after that budget), got {self.guide_repair_points}")
        if not 0 <= self.guide_column_weight < 1:
            raise ValueError("mesh config: guide_column_weight must lie in [0, 1) (0: every guided point is "
                             f"stepped on every column), got {self.guide_column_weight:g}")
        if self.guide_walk_lives < 0 or self.guide_walk_steps < 1:
            raise ValueError("mesh config: guide_walk_lives must be >= 0 and guide_walk_steps >= 1, got "
                             f"{self.guide_walk_lives}, {self.guide_walk_steps}")
        if self.guide_refine_points < 0 or not 0 < self.guide_refine_threshold < self.threshold:
            raise ValueError("mesh config: guide_refine_points must be >= 0 and guide_refine_threshold in "
                             f"(0, threshold = {self.threshold:g}), got {self.guide_refine_points}, "
                             f"{self.guide_refine_threshold:g}")

    @property
    def guided(self) -> bool:
        return self.guide_tolerance > 0

    @property
    def slopes_deg(self) -> np.ndarray:
        n = int(round((self.slope_max_deg - self.slope_min_deg) / self.slope_step_deg)) + 1
        return self.slope_min_deg + self.slope_step_deg * np.arange(n)

    @property
    def columns(self) -> np.ndarray:
        """(n_columns, 2): column -> (controller id, slope deg), controller-major (eq. 14)."""
        s = self.slopes_deg
        return np.array([(c, v) for c in self.controllers for v in s], dtype=float)

    @property
    def radii(self) -> np.ndarray:
        return np.asarray(self.radii_e3) * 1e-3 * self.radius_scale

    @property
    def seed_count(self) -> int:
        """Seed states of the mesh: the observed ones, plus each controller's nominal state."""
        return self.seed_states + (len(self.controllers) if self.nominal_seeds else 0)

    def mesh_dict(self) -> dict:
        """Every setting that determines the mesh (all but `RUN_FIELDS`): the artifact's record
        and the digest's input."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self) if f.name not in self.RUN_FIELDS}

    def digest(self) -> str:
        """Hash of the settings (and, for a guided mesh, of the guidance's algorithm version):
        a checkpoint resumes only under the same digest."""
        doc = self.mesh_dict() | ({"guide_version": GUIDE_VERSION} if self.guided else {})
        return hashlib.sha256(json.dumps(doc, sort_keys=True).encode()).hexdigest()[:16]

    @classmethod
    def load(cls, path, _seen=()) -> "MeshConfig":
        """A TOML file's config; with a top-level ``extends = "NAME"`` (a config name or a path,
        as `named` takes), that config's settings with this file's on top."""
        path = Path(path)
        try:
            doc = tomllib.loads(path.read_text())
        except (OSError, tomllib.TOMLDecodeError) as err:
            raise ValueError(f"cannot read mesh config {path}: {err}") from None
        fields = {**doc.get("mesh", {}), **doc.get("run", {})}
        unknown = set(fields) - {f.name for f in dataclasses.fields(cls)}
        if unknown:
            raise ValueError(f"mesh config {path}: unknown setting(s) {sorted(unknown)}")
        if "extends" in doc:
            base = doc["extends"]
            if not isinstance(base, str) or base in _seen or len(_seen) > 8:
                raise ValueError(f"mesh config {path}: extends must name another config (not in a loop), got {base!r}")
            fields = {**dataclasses.asdict(cls.named(base, (*_seen, base))), **fields}
        try:
            return cls(**fields)
        except (TypeError, ValueError) as err:
            raise ValueError(f"mesh config {path}: {err}") from None

    @classmethod
    def named(cls, name: str, _seen=()) -> "MeshConfig":
        """A config of configs/ by name (`names()`: paper, ci, ...), or a path to a TOML file."""
        path = CONFIG_DIR / f"{name}.toml"
        if path.exists():
            return cls.load(path, _seen)
        if not Path(name).is_file():
            raise ValueError(f"mesh config {name!r} is neither a config name ({', '.join(names())}) "
                             "nor an existing TOML file")
        return cls.load(name, _seen)


def names() -> list[str]:
    """The config names shipped in configs/ (file stems)."""
    return sorted(p.stem for p in CONFIG_DIR.glob("*.toml"))


def _type_problem(value, default) -> str | None:
    """What `value` must be (a phrase) when its type does not match the field's default, else None."""
    if isinstance(default, bool):
        return None if isinstance(value, bool) else "true or false"
    if isinstance(default, int):
        ok = isinstance(value, (int, np.integer)) and not isinstance(value, bool)
        return None if ok else "an integer"
    if isinstance(default, float):
        return None if is_real(value) else "a finite number"
    if isinstance(default, tuple):
        ok = isinstance(value, (list, tuple)) and all(is_real(v) for v in value)
        return None if ok else "a list of numbers"
    return None
