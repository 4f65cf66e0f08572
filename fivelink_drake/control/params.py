"""Controller parameters: Table II (gains) and Table III (reference sets) as data.

Degrees appear only in the tables below and in `ControllerParams.from_degrees`; every field of
`ControllerParams` is in radians (references) or SI (τ in s, k in rad/s² per rad^(2α-1)/s^(2α-1)).
Outputs are ordered as qc = [q2, q3, q4, q5] (eq. 5).
"""
from __future__ import annotations

import dataclasses
import hashlib

import numpy as np

# Table II: per output q2, q3, q4, q5.
TABLE_II = {"tau": (1 / 15, 1 / 5, 1 / 13, 1 / 5), "k": (50.0, 50.0, 50.0, 25.0),
            "alpha": (0.75, 0.75, 0.75, 0.75)}
# Table III (degrees): q2_ref, q3_ref, q4_ref1, q4_ref2, q5_ref.
TABLE_III = {1: (267.5, 0.0, -45.0, 0.0, -60.0), 2: (240.0, 0.0, -45.0, 0.0, -40.0)}


@dataclasses.dataclass(frozen=True)
class ControllerParams:
    """One sliding-mode controller (eqs. 7–10).

    q_ref: [q2_ref, q3_ref, q4_ref1, q5_ref] (rad) used while q2 < q1 (phase 0, swing knee
    retracted); q4_ref2 (rad) replaces q4_ref1 once q2 ≥ q1 (phase 1). tau, k, alpha: (4,)
    time constants (s), gains and exponents of σ = ė + e/τ and v = -k |σ|^(2α-1) sign σ.
    """

    name: str
    q_ref: tuple
    q4_ref2: float
    tau: tuple = TABLE_II["tau"]
    k: tuple = TABLE_II["k"]
    alpha: tuple = TABLE_II["alpha"]

    def __post_init__(self):
        for field, n in (("q_ref", 4), ("tau", 4), ("k", 4), ("alpha", 4)):
            value = np.asarray(getattr(self, field), dtype=float)
            if value.shape != (n,) or not np.all(np.isfinite(value)):
                raise ValueError(f"controller {self.name!r}: {field} must be {n} finite numbers, got {getattr(self, field)!r}")
            object.__setattr__(self, field, tuple(float(v) for v in value))
        if not np.isfinite(self.q4_ref2):
            raise ValueError(f"controller {self.name!r}: q4_ref2 must be finite")
        if min(self.tau) <= 0 or min(self.k) <= 0:
            raise ValueError(f"controller {self.name!r}: tau and k must be positive")
        if not all(0.5 <= a < 1 for a in self.alpha):
            raise ValueError(f"controller {self.name!r}: alpha must lie in [0.5, 1), got {self.alpha}")

    @classmethod
    def from_degrees(cls, name, q2_ref, q3_ref, q4_ref1, q4_ref2, q5_ref, **gains):
        """Build from Table III's columns in degrees."""
        rad = np.deg2rad
        return cls(name, tuple(rad([q2_ref, q3_ref, q4_ref1, q5_ref])), float(rad(q4_ref2)), **gains)

    def reference(self, phase: int) -> np.ndarray:
        """qc_ref (rad) for phase 0 (q2 < q1: q4_ref1) or phase 1 (q4_ref2), eq. 10."""
        ref = np.array(self.q_ref)
        if phase:
            ref[2] = self.q4_ref2
        return ref

    def as_array(self) -> np.ndarray:
        """[q_ref(4), q4_ref2, tau(4), k(4), alpha(4)]: the layout the compiled kernels read."""
        return np.array([*self.q_ref, self.q4_ref2, *self.tau, *self.k, *self.alpha])


CONTROLLERS = {cid: ControllerParams.from_degrees(f"controller {cid}", *refs) for cid, refs in TABLE_III.items()}


def get_controller(cid) -> ControllerParams:
    """The shipped controller with id 1 or 2, or a ValueError naming the bad id."""
    try:
        return CONTROLLERS[int(cid)]
    except (KeyError, ValueError, TypeError):
        raise ValueError(f"unknown controller {cid!r}: choose one of {sorted(CONTROLLERS)}") from None


def controllers_digest(controllers=None) -> str:
    """Hash of the controller set's parameters (artifact provenance)."""
    controllers = CONTROLLERS if controllers is None else controllers
    data = np.concatenate([np.r_[cid, controllers[cid].as_array()] for cid in sorted(controllers)])
    return hashlib.sha256(data.tobytes()).hexdigest()[:16]
