"""The records both engines produce: the step diagnostics, failure names, a step, a batch, a walk.

Below both engines (`sim`, the Drake diagram, and `fast`, the compiled map): each field is
defined once here and every engine, batch and log derives from it.

* `StepDiagnostics`: the diagnostics of one step (SI units); `DIAG_INDEX` its layout as a flat
  vector of `NDIAG` floats (peak_torque takes 4), the compiled map's ``diag`` rows.
* `FAILURE_NAMES`: every failure code's name, code 0 = ok. The step map's own failures
  (`MAP_FAILURES`, codes 0–7), then the unilateral-contact checks (`CONTACT_FAILURES`) and the
  optional failures of a model's failure set (`MODEL_FAILURES`), appended only so a stored code
  keeps its meaning.
* `StepRecord` (one step), `BatchResult` (N rows of the map: the diagnostics as arrays),
  `WalkLog` (a walk, its summary and the JSON schema of ``fivelink walk --log PATH`` and ``--json``).

State vectors are x = [q1..q5, q̇1..q̇5] in rad and rad/s inside; `WalkLog.to_json` converts
to degrees and deg/s (the schema is documented in the README).
"""
from __future__ import annotations

import dataclasses
import json
import math

import numpy as np

from .errors import UserError
from .model.coordinates import state_range_error

DEG = 180.0 / math.pi
MAP_FAILURES = ("ok", "stance_knee", "swing_knee", "hip", "torso_top", "timeout", "non_finite", "invalid_state")
CONTACT_FAILURES = ("no_liftoff", "stance_liftoff")
MODEL_FAILURES = ("slip", "impact_slip", "scuff")
FAILURE_NAMES = MAP_FAILURES + CONTACT_FAILURES + MODEL_FAILURES
FAILURE_CODES = {name: code for code, name in enumerate(FAILURE_NAMES)}


def check_state(x) -> np.ndarray:
    """A pre-impact state as a float (10,) array, or a ValueError naming the problem.

    x = [q1..q5, q̇1..q̇5] in rad and rad/s, finite and within the physical range of
    `model.coordinates.state_range_error`."""
    try:
        x = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise UserError(f"state must be 10 numbers [q1..q5, q̇1..q̇5], got {x!r}") from None
    if x.shape != (10,):
        raise UserError(f"state must have 10 entries [q1..q5, q̇1..q̇5], got shape {x.shape}")
    if not np.all(np.isfinite(x)):
        raise UserError(f"state has non-finite entries at indices {np.flatnonzero(~np.isfinite(x)).tolist()}")
    problem = state_range_error(x)
    if problem:
        raise UserError(f"state: {problem}")
    return x


@dataclasses.dataclass
class StepDiagnostics:
    duration: float  # s
    length: float  # m, horizontal stance-to-swing-foot distance at the step's end
    peak_torque: np.ndarray  # N m, max |u_i| over the swing (WIDTHS: 4 joints)
    max_friction_ratio: float  # max |Ft/Fn| at the stance foot over the swing
    min_normal_force: float  # N, min Fn at the stance foot over the swing
    impulse_ratio: float  # |Ft/Fn| of the impact impulse that started the step
    liftoff_velocity: float  # m/s, trailing foot's velocity along the ground normal after that impact
    scuff_depth: float  # m, deepest swing-foot penetration before touchdown is armed (0: none)
    cost_of_transport: float = math.nan  # ∫Σ|u_i q̇_i| dt / (m g length) over the swing (`fast.step`; NaN unless length > 0)

    def to_dict(self):
        d = dataclasses.asdict(self)
        d["peak_torque"] = [float(v) for v in self.peak_torque]
        return {k: _finite(v) for k, v in d.items()}

    @classmethod
    def from_vector(cls, d) -> "StepDiagnostics":
        """The diagnostics of a flat (NDIAG,) vector laid out as `DIAG_INDEX`."""
        return cls(**{f: (np.array(d[DIAG_INDEX[f]:DIAG_INDEX[f] + w]) if w > 1 else float(d[DIAG_INDEX[f]]))
                      for f, w in DIAG_WIDTHS.items()})


WIDTHS = {"peak_torque": 4}  # the vector-valued diagnostics and their lengths; the rest are scalars
DIAG_WIDTHS = {f.name: WIDTHS.get(f.name, 1) for f in dataclasses.fields(StepDiagnostics)}
DIAG_FIELDS = tuple(DIAG_WIDTHS)
SCALAR_DIAGNOSTICS = tuple(f for f, w in DIAG_WIDTHS.items() if w == 1)
DIAG_INDEX = {f: sum(list(DIAG_WIDTHS.values())[:i]) for i, f in enumerate(DIAG_FIELDS)}  # offset in the vector
NDIAG = sum(DIAG_WIDTHS.values())
DIAG_NAMES = tuple(n for f, w in DIAG_WIDTHS.items() for n in ([f] if w == 1 else [f"{f}_{j + 1}" for j in range(w)]))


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


def mean_cost_of_transport(records) -> float:
    """The cost of transport of the records' distance, Σ work / (m g Σ length): their CoT's
    length-weighted mean (NaN without a record that has one)."""
    d = [(r.diagnostics.cost_of_transport, r.diagnostics.length) for r in records
         if math.isfinite(r.diagnostics.cost_of_transport)]
    total = sum(length for _, length in d)
    return sum(c * length for c, length in d) / total if total > 0 else math.nan


def _finite(v):
    if isinstance(v, list):
        return v
    v = float(v)
    return v if math.isfinite(v) else None


class _Batch:
    """The methods of `BatchResult` (its fields are derived from `StepDiagnostics`)."""

    @classmethod
    def from_vectors(cls, x_next, x_end, codes, diag, rhs_evals, controllers, slopes_deg):
        """A batch from the compiled map's arrays: diag (N, NDIAG) laid out as `DIAG_INDEX`."""
        cols = {f: diag[:, DIAG_INDEX[f]] if w == 1 else diag[:, DIAG_INDEX[f]:DIAG_INDEX[f] + w]
                for f, w in DIAG_WIDTHS.items()}
        return cls(x_next=x_next, x_end=x_end, codes=codes, rhs_evals=rhs_evals, controllers=controllers,
                   slopes_deg=slopes_deg, **cols)

    @classmethod
    def unknown(cls, X, controllers, slopes_deg):
        """N rows not yet stepped: code 0, x_end = X, NaN everywhere else (filled by `set_row`)."""
        n = len(X)
        nan = {f: np.full((n, w) if w > 1 else n, np.nan) for f, w in DIAG_WIDTHS.items()}
        return cls(x_next=np.full((n, 10), np.nan), x_end=np.array(X, float), codes=np.zeros(n, np.int64),
                   rhs_evals=np.full(n, np.nan), controllers=np.asarray(controllers),
                   slopes_deg=np.asarray(slopes_deg, float), **nan)

    def set_row(self, i: int, record: StepRecord):
        """Row i from one engine's `StepRecord` (its failure name's code; an unknown name, e.g.
        an integrator error, is non_finite's)."""
        name = record.failure.split(":")[0] if record.failure else "ok"
        self.codes[i] = FAILURE_CODES.get(name, FAILURE_CODES["non_finite"])
        self.x_end[i] = record.x_end
        if record.x_pre is not None:
            self.x_next[i] = record.x_pre
        for f in DIAG_FIELDS:
            getattr(self, f)[i] = getattr(record.diagnostics, f)

    @property
    def failure_names(self) -> list:
        return [FAILURE_NAMES[c] for c in self.codes]

    @property
    def ok(self) -> np.ndarray:
        return self.codes == 0

    def __len__(self):
        return len(self.codes)

    def columns(self, fields=("x_next", "codes") + SCALAR_DIAGNOSTICS) -> dict:
        """{field: array} of the given fields (default: the states, codes and scalar diagnostics)."""
        return {f: np.asarray(getattr(self, f)) for f in fields}

    def diagnostics(self, i: int) -> StepDiagnostics:
        return StepDiagnostics(**{f: (getattr(self, f)[i].copy() if w > 1 else float(getattr(self, f)[i]))
                                  for f, w in DIAG_WIDTHS.items()})


BatchResult = dataclasses.make_dataclass(
    "BatchResult", [(f, np.ndarray) for f in ("x_next", "x_end", "codes") + DIAG_FIELDS
                    + ("rhs_evals", "controllers", "slopes_deg")], bases=(_Batch,), namespace={"__module__": __name__})
BatchResult.__doc__ = """N rows of the step map (rad, rad/s, SI), of either engine.

x_next (N, 10): next pre-impact state, NaN where the step failed; x_end (N, 10): where the step
ended (== x_next on success); codes (N,) int: failure code, 0 = ok (`FAILURE_NAMES`); the
`StepDiagnostics` fields as arrays (peak_torque is (N, 4)); rhs_evals (N,) per row (NaN for
the Drake walker's); controllers (N,) ids; slopes_deg (N,)."""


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
                "mean_cost_of_transport": mean_cost_of_transport(ok),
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
