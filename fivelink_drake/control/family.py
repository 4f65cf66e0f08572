"""Candidate controller families: a grid or a Latin hypercube over Table III's references.

`grid_family` and `lhs_family` return a `ControllerSet` of candidates (degrees in, radians
inside, like a file), named `{prefix}{i}` from `start`; the references not varied are `base`'s
(default q3_ref = 0, q4_ref1 = -45, q4_ref2 = 0, the paper's). Values are rounded to `step`
degrees (default 0.5°) so a candidate reads the same in a file. The Latin hypercube is
reproducible: the same seed gives the same set. Whether each candidate walks is decided above
the step map (`fivelink_drake.gaits.settle_family`).
"""
from __future__ import annotations

import numpy as np

from ..errors import UserError
from .sets import REFERENCES, controller_set_from_data

BASE = {"q3_ref": 0.0, "q4_ref1": -45.0, "q4_ref2": 0.0}  # deg
DEFAULT_RANGES = {"q2_ref": (235.0, 275.0), "q5_ref": (-65.0, -35.0), "q4_ref1": (-60.0, -30.0)}  # deg


def grid_family(ranges: dict, counts, *, base=None, step: float = 0.5, prefix: str = "g", start: int = 1,
                name: str = "grid", model=None):
    """The full grid over `ranges` ({reference: (lo, hi)} deg, `sets.REFERENCES` keys), `counts`
    points per range (an int for all, or {reference: n}); the last range varies fastest."""
    keys = _check_ranges(ranges)
    counts = {k: (counts[k] if isinstance(counts, dict) else counts) for k in keys}
    axes = [np.linspace(*ranges[k], int(counts[k])) if counts[k] > 1 else np.array([np.mean(ranges[k])]) for k in keys]
    points = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, len(keys))
    return _family(keys, points, base, step, prefix, start, name, f"grid over {ranges}, counts {counts}", model)


def lhs_family(ranges: dict, n: int, seed: int = 0, *, base=None, step: float = 0.5, prefix: str = "h",
               start: int = 1, name: str = "lhs", model=None):
    """`n` points of a Latin hypercube over `ranges` ({reference: (lo, hi)} deg): each range cut
    in n equal strata, one point uniformly in each, strata paired by independent permutations
    (`numpy.random.default_rng(seed)`)."""
    keys = _check_ranges(ranges)
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise UserError(f"n must be a positive integer, got {n!r}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise UserError(f"seed must be an integer >= 0, got {seed!r}")
    rng = np.random.default_rng(int(seed))
    u = (np.stack([rng.permutation(n) for _ in keys], 1) + rng.random((n, len(keys)))) / n
    lo = np.array([ranges[k][0] for k in keys]); hi = np.array([ranges[k][1] for k in keys])
    return _family(keys, lo + u * (hi - lo), base, step, prefix, start, name,
                   f"Latin hypercube over {ranges}, n = {n}, seed {seed}", model)


def _check_ranges(ranges) -> list:
    if not ranges:
        raise UserError("ranges must name at least one reference")
    for k, r in ranges.items():
        if k not in REFERENCES:
            raise UserError(f"unknown reference {k!r}: choose among {', '.join(REFERENCES)}")
        if len(r) != 2 or not np.all(np.isfinite(r)) or r[0] > r[1]:
            raise UserError(f"range of {k} must be (lo, hi) in deg with lo <= hi, got {r!r}")
    return list(ranges)


def _family(keys, points, base, step, prefix, start, name, how, model):
    base = {**BASE, "q2_ref": 255.0, "q5_ref": -50.0, **(base or {})}
    if step:
        points = np.round(points / step) * step
    controllers, seen = {}, set()
    for row in points:
        refs = {**base, **{k: float(v) + 0.0 for k, v in zip(keys, row)}}  # + 0.0: no -0.0
        key = tuple(refs[k] for k in REFERENCES)
        if key in seen:  # rounding merged two points
            continue
        seen.add(key)
        controllers[f"{prefix}{start + len(controllers)}"] = {k: refs[k] for k in REFERENCES}
    return controller_set_from_data({"name": name, "description": how, "controllers": controllers},
                                    f"generated {name}", model)
