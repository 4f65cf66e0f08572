"""Checks of public-API inputs shared by every layer (imports nothing from the package).

Each check returns the value in its canonical type or raises a ValueError whose message names
the input, the value and the allowed range; the CLI prints that message as one line.
"""
from __future__ import annotations

import math

from .errors import UserError

import numpy as np


def is_real(value) -> bool:
    """True for a finite real number (int, float or numpy scalar; not a bool)."""
    return (isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)
            and math.isfinite(value))


def check_seed(seed) -> int:
    """seed as an int, or a ValueError: random streams (numpy's default_rng) take integers >= 0."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise UserError(f"seed must be an integer >= 0, got {seed!r}")
    return int(seed)


ACCURACY_RANGE = (1e-8, 1e-1)  # of the Drake diagram's error-controlled integrator


def check_accuracy(accuracy) -> float:
    """The integrator accuracy as a float within `ACCURACY_RANGE`, or a ValueError (finer takes
    hours per step, 0 never ends, coarser is not a simulation)."""
    low, high = ACCURACY_RANGE
    if not is_real(accuracy) or not low <= accuracy <= high:
        raise UserError(f"accuracy {accuracy!r} is outside [{low:g}, {high:g}] "
                         "(1e-4 is the default, 1e-5 the parity check's)")
    return float(accuracy)
