"""Per-step records of a walk, their summary, and the JSON schema of ``fivelink walk --json``.

State vectors are x = [q1..q5, q̇1..q̇5] in rad and rad/s inside; `WalkLog.to_json` converts
to degrees and deg/s (the schema is documented in the README).
"""
from __future__ import annotations

import dataclasses
import json
import math

import numpy as np

from ..model.coordinates import state_range_error

DEG = 180.0 / math.pi


def check_state(x) -> np.ndarray:
    """A pre-impact state as a float (10,) array, or a ValueError naming the problem.

    x = [q1..q5, q̇1..q̇5] in rad and rad/s, finite and within the physical range of
    `model.coordinates.state_range_error`."""
    try:
        x = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"state must be 10 numbers [q1..q5, q̇1..q̇5], got {x!r}") from None
    if x.shape != (10,):
        raise ValueError(f"state must have 10 entries [q1..q5, q̇1..q̇5], got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise ValueError(f"state has non-finite entries at indices {np.flatnonzero(~np.isfinite(x)).tolist()}")
    problem = state_range_error(x)
    if problem:
        raise ValueError(f"state: {problem}")
    return x


@dataclasses.dataclass
class StepDiagnostics:
    duration: float  # s
    length: float  # m, horizontal stance-to-swing-foot distance at the step's end
    peak_torque: np.ndarray  # N m, max |u_i| over the swing
    max_friction_ratio: float  # max |Ft/Fn| at the stance foot over the swing
    min_normal_force: float  # N, min Fn at the stance foot over the swing
    impulse_ratio: float  # |Ft/Fn| of the impact impulse that started the step
    liftoff_velocity: float  # m/s, trailing foot's velocity along the ground normal after that impact
    scuff_depth: float  # m, deepest swing-foot penetration before touchdown is armed (0: none)

    def to_dict(self):
        d = dataclasses.asdict(self)
        d["peak_torque"] = [float(v) for v in self.peak_torque]
        return {k: _finite(v) for k, v in d.items()}


@dataclasses.dataclass
class StepRecord:
    index: int
    controller: int
    slope_deg: float
    x_pre: np.ndarray | None  # the pre-impact state ending the step; None if it failed
    failure: str | None
    x_end: np.ndarray  # the state where the step ended (== x_pre unless it failed)
    t_end: float
    foot: tuple  # the stance foot in the world (m)
    diagnostics: StepDiagnostics

    def to_dict(self):
        x = self.x_end * DEG
        return {"step": self.index, "controller": self.controller, "slope_deg": _finite(self.slope_deg),
                "failure": self.failure, "t_end": self.t_end, "stance_foot": list(self.foot),
                "q_deg": x[:5].tolist(), "qdot_deg_s": x[5:].tolist(), "diagnostics": self.diagnostics.to_dict()}


def _finite(v):
    if isinstance(v, list):
        return v
    v = float(v)
    return v if math.isfinite(v) else None


@dataclasses.dataclass
class WalkLog:
    records: list = dataclasses.field(default_factory=list)
    failure: str | None = None
    record_trajectory: bool = False
    samples: list = dataclasses.field(default_factory=list)

    def add_sample(self, t, x, mode, u):
        self.samples.append((t, np.array(x), mode.step, mode.foot, mode.stance_leg, np.array(u),
                             mode.ground))

    @property
    def steps(self) -> list:
        """The successful steps."""
        return [r for r in self.records if r.failure is None]

    def pre_impact_states(self) -> np.ndarray:
        return np.array([r.x_pre for r in self.steps]).reshape(-1, 10)

    def summary(self) -> dict:
        ok = self.steps
        x = self.pre_impact_states()
        t = sum(r.diagnostics.duration for r in ok)
        dist = sum(r.diagnostics.length for r in ok)
        return {"steps": len(ok), "failure": self.failure,
                "failed_at_step": self.records[-1].index if self.failure else None,
                "speed_m_s": dist / t if t > 0 else math.nan,
                "period_s": t / len(ok) if ok else math.nan,
                "mean_pre_impact_q_deg": (x[:, :5].mean(0) * DEG).tolist() if len(x) else None,
                "mean_pre_impact_qdot_deg_s": (x[:, 5:].mean(0) * DEG).tolist() if len(x) else None}

    def to_json(self, path=None, **meta) -> str:
        doc = {"schema": "fivelink-walk/1", **meta, "summary": self.summary(),
               "steps": [r.to_dict() for r in self.records]}
        text = json.dumps(doc, indent=1)
        if path is not None:
            with open(path, "w") as f:
                f.write(text)
        return text
