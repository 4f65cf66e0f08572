"""Controller parameters (eqs. 7–10): `ControllerParams`, and the literal model's controllers.

Table II (gains) and Table III (reference sets) live in one place, models/literal.toml:
`CONTROLLERS` (the literal model's controllers, for tests and examples: no code path defaults
to it) and `TABLE_II` are read from it (`controllers_from_model`). Degrees appear only
in the model file and in `ControllerParams.from_degrees`; every field of `ControllerParams` is
in radians (references) or SI (τ in s, k in rad/s² per rad^(2α-1)/s^(2α-1)). Outputs are
ordered as qc = [q2, q3, q4, q5] (eq. 5).
"""
from __future__ import annotations

import dataclasses
import hashlib
import math

import numpy as np

from ..errors import UserError
from ..model.spec import load_model

LITERAL = load_model()  # models/literal.toml: Tables I-III of the paper's literal reading
TABLE_II = LITERAL.gains()  # {"tau", "k", "alpha"}: per output q2, q3, q4, q5


@dataclasses.dataclass(frozen=True)
class ControllerParams:
    """One sliding-mode controller (eqs. 7–10).

    q_ref: [q2_ref, q3_ref, q4_ref1, q5_ref] (rad) used in phase 0 (swing knee retracted);
    q4_ref2 (rad) replaces q4_ref1 in phase 1. tau, k, alpha: (4,) time constants (s), gains
    and exponents of σ = ė + e/τ and v = -k |σ|^(2α-1) sign σ.

    Options (the defaults are the paper's controller, bit for bit):

    * q4_switch: when eq. 10 latches phase 0 → 1. "q2_lt_q1" (default): once q2 ≥ q1 (the
      swing femur passes the stance femur); "swing_foot_passes": once the swing foot passes the
      stance foot horizontally (swing foot x ≥ 0, the touchdown-arming condition, so the switch
      coincides with arming). A step starts in phase 1 if the rule's condition already holds
      after the impact.
    * torque_limit (N m, > 0, default inf = none): actuator saturation, each u_i clipped to
      [-limit, limit] and the dynamics driven by the clipped torque.
    """

    name: str
    q_ref: tuple
    q4_ref2: float
    tau: tuple = TABLE_II["tau"]
    k: tuple = TABLE_II["k"]
    alpha: tuple = TABLE_II["alpha"]
    q4_switch: str = "q2_lt_q1"
    torque_limit: float = math.inf

    Q4_SWITCHES = ("q2_lt_q1", "swing_foot_passes")  # codes 0, 1 in `as_array` (not a field)

    def __post_init__(self):
        for field, n in (("q_ref", 4), ("tau", 4), ("k", 4), ("alpha", 4)):
            value = np.asarray(getattr(self, field), dtype=float)
            if value.shape != (n,) or not np.all(np.isfinite(value)):
                raise UserError(f"controller {self.name!r}: {field} must be {n} finite numbers, got {getattr(self, field)!r}")
            object.__setattr__(self, field, tuple(float(v) for v in value))
        if not np.isfinite(self.q4_ref2):
            raise UserError(f"controller {self.name!r}: q4_ref2 must be finite")
        if min(self.tau) <= 0 or min(self.k) <= 0:
            raise UserError(f"controller {self.name!r}: tau and k must be positive")
        if not all(0.5 <= a < 1 for a in self.alpha):
            raise UserError(f"controller {self.name!r}: alpha must lie in [0.5, 1), got {self.alpha}")
        if not isinstance(self.q4_switch, str) or self.q4_switch not in self.Q4_SWITCHES:
            raise UserError(f"controller {self.name!r}: unknown q4_switch {self.q4_switch!r}: "
                             f"choose one of {self.Q4_SWITCHES}")
        limit = self.torque_limit
        try:
            ok = not isinstance(limit, (bool, str)) and float(limit) > 0  # NaN fails too
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise UserError(f"controller {self.name!r}: torque_limit must be a number > 0 N m "
                             f"(inf for no limit), got {limit!r}")
        object.__setattr__(self, "torque_limit", float(limit))

    @classmethod
    def from_degrees(cls, name, q2_ref, q3_ref, q4_ref1, q4_ref2, q5_ref, **gains):
        """Build from Table III's columns in degrees."""
        rad = np.deg2rad
        return cls(name, tuple(rad([q2_ref, q3_ref, q4_ref1, q5_ref])), float(rad(q4_ref2)), **gains)

    def reference(self, phase: int) -> np.ndarray:
        """qc_ref (rad) for phase 0 (q4_ref1) or phase 1 (q4_ref2), eq. 10 (`q4_switch`)."""
        ref = np.array(self.q_ref)
        if phase:
            ref[2] = self.q4_ref2
        return ref

    @property
    def default_options(self) -> bool:
        """Whether q4_switch and torque_limit are the defaults (the paper's controller)."""
        return self.q4_switch == self.Q4_SWITCHES[0] and self.torque_limit == math.inf

    def as_array(self) -> np.ndarray:
        """[q_ref(4), q4_ref2, tau(4), k(4), alpha(4), q4_switch code, torque_limit]: the layout
        the compiled kernels read (`fast.control_law`; code 0 = q2_lt_q1, 1 = swing_foot_passes;
        the limit in N m, inf for none)."""
        return np.array([*self.q_ref, self.q4_ref2, *self.tau, *self.k, *self.alpha,
                         float(self.Q4_SWITCHES.index(self.q4_switch)), self.torque_limit])

    def digest_array(self) -> np.ndarray:
        """What provenance hashes (`controllers_digest`): `as_array`, options included."""
        return self.as_array()


def controllers_digest(controllers) -> str:
    """Hash of the controllers' ids and parameters, {id: ControllerParams} (artifact provenance)."""
    data = np.concatenate([np.r_[cid, controllers[cid].digest_array()] for cid in sorted(controllers)])
    return hashlib.sha256(data.tobytes()).hexdigest()[:16]


def controllers_from_model(model) -> dict:
    """{id: ControllerParams} of a model file (`model.spec.ModelSpec`): Table III's sets in its
    angle convention, Table II's gains on the outputs its columns name, its q4 switch and torque
    limit."""
    gains = model.gains()
    options = {}
    if model.q4_switch != "q2_lt_q1":
        options["q4_switch"] = model.q4_switch
    if model.torque_limit != float("inf"):
        options["torque_limit"] = model.torque_limit
    out = {}
    for cid in model.controller_ids:
        r = model.references_internal(cid)
        out[cid] = ControllerParams.from_degrees(f"controller {cid}", r["q2_ref"], r["q3_ref"], r["q4_ref1"],
                                                 r["q4_ref2"], r["q5_ref"], **gains, **options)
    return out


CONTROLLERS = controllers_from_model(LITERAL)  # the literal model's: Table III's sets 1 and 2
