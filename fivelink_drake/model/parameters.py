"""Table I as numbers: `ModelParameters`, the walker's masses, inertias, lengths and COM offsets.

Plain data (no pydrake), in SI units: masses (kg), rotational inertias about each link's COM
about y (kg m²), link lengths (m), COM offsets from each link's proximal joint (m: the torso's
above the hip, the femur's below the hip, the tip's below the knee) and gravity (m/s²). The
field order is the layout P (13 numbers) the compiled kernels read (`fast.dynamics`).

`model.urdf.parameters_from_plant` reads them back from a Drake plant; `model.spec.ModelSpec`
builds them from a model file, where each tabulated COM distance may be measured from either
end of its link.
"""
from __future__ import annotations

import dataclasses
import hashlib

import numpy as np

from ..resources import models_dir

MODELS_DIR = models_dir()
URDF_PATH = MODELS_DIR / "rabbit.urdf"  # the literal reading's URDF (generated from models/literal.toml)


@dataclasses.dataclass(frozen=True)
class ModelParameters:
    """Table I (SI units: kg, kg m², m, m/s²); COM offsets from each link's proximal joint."""

    m_torso: float
    m_femur: float
    m_tip: float
    I_torso: float
    I_femur: float
    I_tip: float
    l_torso: float
    l_femur: float
    l_tip: float
    p_torso: float  # COM distance above the hip
    p_femur: float  # COM distance below the hip
    p_tip: float  # COM distance below the knee
    g: float

    def __post_init__(self):
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if not (isinstance(v, (int, float, np.floating)) and np.isfinite(v)):
                raise ValueError(f"model parameter {f.name} must be a finite number, got {v!r}")
            object.__setattr__(self, f.name, float(v))
        bad = [f.name for f in dataclasses.fields(self) if getattr(self, f.name) <= 0
               and not f.name.startswith("p_")]
        if bad:
            raise ValueError(f"model parameter(s) {', '.join(bad)} must be positive")
        for name, link in (("p_torso", "l_torso"), ("p_femur", "l_femur"), ("p_tip", "l_tip")):
            if not 0 <= getattr(self, name) <= getattr(self, link):
                raise ValueError(f"model parameter {name} = {getattr(self, name):g} m must lie on its link "
                                 f"(0 … {link} = {getattr(self, link):g} m)")

    @property
    def total_mass(self) -> float:
        return self.m_torso + 2 * (self.m_femur + self.m_tip)

    def as_array(self) -> np.ndarray:
        return np.array(dataclasses.astuple(self), dtype=float)

    def digest(self) -> str:
        return hashlib.sha256(self.as_array().tobytes()).hexdigest()[:16]


FIELDS = tuple(f.name for f in dataclasses.fields(ModelParameters))
