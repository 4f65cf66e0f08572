"""The search box of `fivelink design`: a controller's 5 references and 12 gains, normalized.

A candidate is u ∈ [0, 1]^d (d ≤ 17, the parameters `--params` names, in `PARAMETERS` order);
parameter p takes lo_p + u_p (hi_p − lo_p) on a linear axis (references in deg, alpha) or
lo_p (hi_p / lo_p)^u_p on a log axis (tau in s, k), so CMA-ES's one step size means the same
relative change on every axis. Parameters not searched keep the start controller's value.

Bounds (`BOUNDS`), each a physical limit rather than a tuning choice (docs/design.md):

* q2_ref ∈ [200°, 290°] (swing hip at the end of swing, relative to the torso; 180° = femur
  along the torso): below 200° the swing femur, with the torso leaning at most 20° back of
  the paper's lean, cannot pass in front of the hip (no forward step); above 290° the hip would
  flex beyond the ≈ 110° RABBIT's hip range allows (the paper's two: 240°, 267.5°).
* q3_ref ∈ [−30°, 5°] (stance knee; 0 straight, < 0 flexed): a knee does not hyperextend more
  than a few degrees; a stance knee bent more than 30° carries the torso on the knee torque.
* q4_ref1 ∈ [−90°, −10°] (swing knee, first part of the swing): it must bend for foot clearance
  (−10° barely lifts the foot), and −90° is a right angle, the deepest fold a shin of RABBIT's
  length swings through in a step.
* q4_ref2 ∈ [−20°, 5°] (swing knee at touchdown): the leg straightens to take the impact.
* q5_ref ∈ [−70°, 10°] (torso from vertical, < 0 leaning forward): beyond 70° forward the torso
  is near horizontal; more than 10° back falls backwards.
* tau ∈ [0.02 s, 0.6 s] (log; Table II: 0.067–0.2 s): the outputs' convergence time; below
  20 ms is faster than the compiled map's sampling of torques resolves and asks for torque
  spikes; above 0.6 s is longer than a step (0.4–0.8 s), so the output never converges.
* k ∈ [2, 200] (log; Table II: 25–50): the sliding-mode gain; 4× Table II's largest is where
  the torques of the paper's controllers already exceed the ±100 N m actuators several times,
  2 is where the sliding surface is reached only within several steps.
* alpha ∈ [0.5, 0.95] (Table II: 0.75): `control.sets` accepts [0.5, 1); at 1 the law
  becomes discontinuous (chattering), 0.95 keeps a margin.
"""
from __future__ import annotations

import dataclasses
import math

import numpy as np

from ...control.sets import GAIN_KEYS, GAINS, OUTPUTS, REFERENCES, controller_set_from_data

PARAMETERS = REFERENCES + GAIN_KEYS  # the names of a controller-set file's keys
_GAIN_BOUNDS = {"tau": (0.02, 0.6, True), "k": (2.0, 200.0, True), "alpha": (0.5, 0.95, False)}
BOUNDS = {"q2_ref": (200.0, 290.0, False), "q3_ref": (-30.0, 5.0, False), "q4_ref1": (-90.0, -10.0, False),
          "q4_ref2": (-20.0, 5.0, False), "q5_ref": (-70.0, 10.0, False),
          **{f"{g}_{o}": _GAIN_BOUNDS[g] for g in GAINS for o in OUTPUTS}}  # (lo, hi, log axis)


class DesignError(ValueError):
    """A design's input that cannot be used (a parameter name, a start outside the box); one line."""


def parse_params(text) -> tuple:
    """`--params`: "all", or comma-separated names of `PARAMETERS`, or the groups "references",
    "tau", "k", "alpha", "gains"; returned in `PARAMETERS` order."""
    groups = {"all": PARAMETERS, "references": REFERENCES, "gains": PARAMETERS[5:],
              **{g: tuple(f"{g}_{o}" for o in OUTPUTS) for g in GAINS}}
    names = set()
    for item in (t.strip() for t in str(text).split(",")):
        if item in groups:
            names |= set(groups[item])
        elif item in PARAMETERS:
            names.add(item)
        else:
            raise DesignError(f"--params: unknown parameter {item!r}: choose from {', '.join(PARAMETERS)} "
                              f"or the groups {', '.join(groups)}")
    return tuple(p for p in PARAMETERS if p in names)


def flat_values(references: dict, gains: dict) -> dict:
    """{parameter: value} of a controller (references in deg, gains as `ControllerParams` holds them)."""
    out = {k: float(references[k]) for k in REFERENCES}
    for g in GAINS:
        for o, v in zip(OUTPUTS, gains[g]):
            out[f"{g}_{o}"] = float(v)
    return out


@dataclasses.dataclass(frozen=True)
class Box:
    """The normalized search box: `params` searched, `base` the start controller's every value."""

    params: tuple
    base: dict

    @property
    def dim(self) -> int:
        return len(self.params)

    def to_unit(self, values: dict) -> np.ndarray:
        """u of the searched parameters' `values`; DesignError if one lies outside its bounds."""
        u = []
        for p in self.params:
            lo, hi, log = BOUNDS[p]
            v = values[p]
            if not lo <= v <= hi:
                raise DesignError(f"the start's {p} = {v:g} lies outside the design box [{lo:g}, {hi:g}]")
            u.append(math.log(v / lo) / math.log(hi / lo) if log else (v - lo) / (hi - lo))
        return np.array(u)

    def values(self, u) -> dict:
        """{parameter: value} of all 17 parameters at u (the unsearched at `base`), u clipped to the box."""
        out = dict(self.base)
        for p, x in zip(self.params, np.clip(np.asarray(u, float), 0.0, 1.0)):
            lo, hi, log = BOUNDS[p]
            out[p] = float(lo * (hi / lo) ** x if log else lo + x * (hi - lo))
        return out

    def entry(self, u) -> dict:
        """The ``[controllers.NAME]`` table of u (references in deg, the 12 per-output gain keys),
        rounded to 1e-9 so the file's text reads back to the same numbers."""
        v = self.values(u)
        return {k: round(v[k], 9) for k in PARAMETERS}


def candidate_set(entry: dict, name: str, model, description: str = ""):
    """A one-controller `ControllerSet` of `entry` read under `model` (its convention and control options)."""
    data = {"name": name, "controllers": {name: entry}, **({"description": description} if description else {})}
    return controller_set_from_data(data, f"design candidate {name}", model)


def start_box(cset, start: str, params: tuple) -> tuple:
    """(Box, u0): the box around controller `start` of `cset` (its references and effective
    gains: the file's, else the model's Table II)."""
    cid = cset.resolve(start)
    p = cset.params[cid - 1]
    gains = {"tau": p.tau, "k": p.k, "alpha": p.alpha}
    box = Box(params, flat_values(cset.references[cid - 1], gains))
    return box, box.to_unit(box.base)
