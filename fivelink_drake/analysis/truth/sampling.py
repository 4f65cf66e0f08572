"""What a simulated life draws each step: its slope (`SlopeSampler`: N(µ, σ) in degrees, optionally
rounded to a mesh's slope columns as eq. 14 does, or alternating uphill and downhill stretches) and
its controller (`controller_chooser`: a fixed id, "random", or a policy callable). Used by
`montecarlo.simulate_lives` and everything that runs lives on the compiled map.
"""
from __future__ import annotations

import dataclasses
import math

from ...errors import UserError

import numpy as np

@dataclasses.dataclass(frozen=True)
class SlopeSampler:
    """Per-step slopes (deg) ~ N(mu, sigma); with ``columns`` (sorted slopes of a mesh) each draw
    is rounded to the nearest column slope and clipped to the set (eq. 14). With ``stretch`` L > 0
    the terrain alternates: steps 0..L-1 of a life ~ N(+mu, sigma), the next L ~ N(-mu, sigma),
    and so on (long uphill and downhill stretches for mu > 0)."""

    mu: float
    sigma: float
    columns: tuple | None = None
    stretch: int = 0

    def __post_init__(self):
        if not (math.isfinite(self.mu) and math.isfinite(self.sigma)) or self.sigma < 0:
            raise UserError(f"slope distribution needs finite mu and sigma >= 0 (deg), got "
                             f"mu={self.mu}, sigma={self.sigma}")
        if int(self.stretch) != self.stretch or self.stretch < 0:
            raise UserError(f"an alternating terrain's stretch is a number of steps >= 1 (0: i.i.d.), "
                             f"got {self.stretch}")

    def mean(self, step: int = 0) -> float:
        """The mean slope (deg) of a life's step `step` (0-based)."""
        return self.mu if not self.stretch or (step // self.stretch) % 2 == 0 else -self.mu

    def draw(self, rng: np.random.Generator, n: int = 1, step: int = 0) -> np.ndarray:
        s = self.mean(step) + self.sigma * rng.standard_normal(n)
        if self.columns is None:
            return s
        c = np.asarray(self.columns, float)
        return c[np.abs(s[:, None] - c[None, :]).argmin(axis=1)]


def controller_chooser(spec, ids):
    """``f(rng, x, slope_deg, gap=None) -> id``: the controller for the coming step, given the
    life's generator, the pre-impact state (rad, rad/s), the coming step's true slope (deg; a
    policy with a look-ahead sees it only through its own noisy estimate) and, on the footstep
    task, its gap's near edge (m; only a policy with ``sees_gap`` is given it). `spec`: a fixed controller
    id, ``"random"`` (uniform each step), or such a callable (checked at each call)."""
    from ...policy import checked_choice
    ids = sorted(int(i) for i in ids)
    if callable(spec) and getattr(spec, "sees_gap", False):  # the footstep task's policies see the gap too
        return lambda rng, x, slope, gap=None: checked_choice(spec(rng, x, slope, gap), ids)
    if callable(spec):
        return lambda rng, x, slope, gap=None: checked_choice(spec(rng, x, slope), ids)
    if isinstance(spec, str) and spec == "random":
        return lambda rng, x, slope, gap=None: ids[int(rng.integers(len(ids)))]
    try:
        cid = int(spec)
    except (TypeError, ValueError):
        raise UserError(f"unknown controller {spec!r}: choose one of {ids} or 'random'") from None
    if cid not in ids:
        raise UserError(f"unknown controller {spec!r}: choose one of {ids} or 'random'")
    return lambda rng, x, slope, gap=None: cid
