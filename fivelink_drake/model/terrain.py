"""Terrains: the ground each step walks on (Section IV).

A `Terrain` hands out, at the start of every step, a `Ground`: the height ``h(x)`` (m) and
slope ``h'(x)`` of the surface under that step, plus the step's nominal slope (deg, for
policies and the mesh's column). Height-field terrains give the same ground every step;
per-step ramps give a straight line through the stance foot.

* `Level`: h = 0.
* `SineTerrain`: eq. 11, ``g(x) = 1e-3 (3 sin(√80 x) + 1.5 sin(√270 x) + 1.5 sin(√531 x))``.
* `HeightFunction`: any h(x), with h'(x) given or by central differences.
* `Ramps`: step k's ground is the line of slope ``slopes[k]`` (deg, positive uphill) through
  the stance foot.
* `RandomSlopes`: ramps with slopes drawn from N(µ, σ) (deg); step k's slope depends only on
  (seed, k), so any prefix of a walk is reproducible.
"""
from __future__ import annotations

import dataclasses
import math
from typing import Callable, Sequence

import numpy as np

from ..errors import UserError
from ..checks import check_seed, is_real

MAX_SLOPE_DEG = 45.0
CLIP_DEG = 30.0  # default clip of RandomSlopes (deg)


@dataclasses.dataclass(frozen=True)
class Ground:
    """The surface under one step. For a ramp, anchor is the stance foot (x, z)."""

    height_fn: Callable[[float], float] | None = None
    slope_fn: Callable[[float], float] | None = None
    slope_deg: float = 0.0
    anchor: tuple = (0.0, 0.0)
    is_ramp: bool = False

    def height(self, x: float) -> float:
        if self.is_ramp:
            return self.anchor[1] + math.tan(math.radians(self.slope_deg)) * (x - self.anchor[0])
        return float(self.height_fn(x))

    def slope(self, x: float) -> float:
        """dh/dx at x."""
        if self.is_ramp:
            return math.tan(math.radians(self.slope_deg))
        return float(self.slope_fn(x))

    def frame(self, x: float) -> tuple[np.ndarray, np.ndarray]:
        """Unit tangent (forward) and normal (up) of the surface at x."""
        s = self.slope(x)
        t = np.array([1.0, s]) / math.hypot(1.0, s)
        return t, np.array([-t[1], t[0]])


def ramp(slope_deg: float, anchor=(0.0, 0.0)) -> Ground:
    check_slope(slope_deg)
    return Ground(slope_deg=float(slope_deg), anchor=(float(anchor[0]), float(anchor[1])), is_ramp=True)


def check_slope(slope_deg) -> float:
    """slope_deg as a float, or a ValueError if it is not a number within ±`MAX_SLOPE_DEG`."""
    if not is_real(slope_deg) or abs(slope_deg) >= MAX_SLOPE_DEG:
        raise UserError(f"slope {slope_deg!r} deg is outside the supported range (-{MAX_SLOPE_DEG}, {MAX_SLOPE_DEG})")
    return float(slope_deg)


class Terrain:
    """Base class: `ground_for_step(k, stance_foot)` gives step k's `Ground`."""

    name = "terrain"

    def ground_for_step(self, step: int, stance_foot) -> Ground:
        raise NotImplementedError


class HeightFunction(Terrain):
    """Any height profile h(x) (m); dh/dx by central differences unless given."""

    name = "height"

    def __init__(self, h: Callable[[float], float], dh: Callable[[float], float] | None = None):
        self.h = h
        self.dh = dh if dh is not None else (lambda x, e=1e-6: (h(x + e) - h(x - e)) / (2 * e))
        self._ground = Ground(self.h, self.dh, 0.0)

    def ground_for_step(self, step, stance_foot) -> Ground:
        s = math.degrees(math.atan(self._ground.slope(stance_foot[0])))
        return dataclasses.replace(self._ground, slope_deg=s)


class Level(HeightFunction):
    name = "flat"

    def __init__(self):
        super().__init__(lambda x: 0.0, lambda x: 0.0)


SINE_TERMS = ((3e-3, math.sqrt(80.0)), (1.5e-3, math.sqrt(270.0)), (1.5e-3, math.sqrt(531.0)))


class SineTerrain(HeightFunction):
    """Eq. 11 (amplitudes in m, wavenumbers in rad/m)."""

    name = "sine"

    def __init__(self, terms=SINE_TERMS):
        self.terms = tuple(terms)
        super().__init__(lambda x: sum(a * math.sin(w * x) for a, w in self.terms),
                         lambda x: sum(a * w * math.cos(w * x) for a, w in self.terms))


class Ramps(Terrain):
    """Per-step ramps with the given slopes (deg); the last slope repeats."""

    name = "ramps"

    def __init__(self, slopes_deg: Sequence[float]):
        if len(slopes_deg) == 0:
            raise UserError("Ramps needs at least one slope")
        self.slopes = [check_slope(s) for s in slopes_deg]

    def ground_for_step(self, step, stance_foot) -> Ground:
        return ramp(self.slopes[min(step, len(self.slopes) - 1)], stance_foot)


class RandomSlopes(Terrain):
    """Per-step ramps with slopes ~ N(mu, sigma) (deg), clipped to ±clip_deg.

    clip_deg lies in (0, 45) (`MAX_SLOPE_DEG`, the supported slope range); mu within ±clip_deg
    (a mean beyond the clip would make every slope the clip); sigma >= 0; seed an integer >= 0.
    """

    name = "slopes"

    def __init__(self, mu: float = 0.0, sigma: float = 1.0, seed: int = 0, clip_deg: float = CLIP_DEG):
        if not (is_real(clip_deg) and 0 < clip_deg < MAX_SLOPE_DEG):
            raise UserError(f"clip_deg {clip_deg!r} is outside (0, {MAX_SLOPE_DEG:g}) deg")
        if not (is_real(mu) and abs(mu) <= clip_deg):
            raise UserError(f"mean slope mu {mu!r} deg is outside [-{clip_deg:g}, {clip_deg:g}] "
                             f"(slopes are clipped to ±{clip_deg:g} deg)")
        if not (is_real(sigma) and sigma >= 0):
            raise UserError(f"slope std sigma {sigma!r} deg must be a finite number >= 0")
        self.mu, self.sigma, self.seed, self.clip = float(mu), float(sigma), check_seed(seed), float(clip_deg)

    def slope(self, step: int) -> float:
        z = np.random.default_rng([self.seed, step]).standard_normal()
        return float(np.clip(self.mu + self.sigma * z, -self.clip, self.clip))

    def ground_for_step(self, step, stance_foot) -> Ground:
        return ramp(self.slope(step), stance_foot)


TERRAINS = {"flat": Level, "sine": SineTerrain, "slopes": RandomSlopes}


def make_terrain(name: str, **kwargs) -> Terrain:
    """Terrain by CLI name: flat, sine, or slopes (kwargs mu, sigma, seed)."""
    if name not in TERRAINS:
        raise UserError(f"unknown terrain {name!r}: choose one of {sorted(TERRAINS)}")
    return TERRAINS[name](**kwargs) if name == "slopes" else TERRAINS[name]()
