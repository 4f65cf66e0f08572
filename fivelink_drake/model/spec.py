"""A model variant as data: every choice the paper leaves open, named, in one TOML file.

Saglam & Byl (ICRA 2013) leave several modelling choices open, and the answers (mean steps
before failure, which controller wins) depend on them strongly. A *model file* (`models/*.toml`,
or any path) states each one; `load_model(NAME|PATH)` reads and checks it, and `ModelSpec` gives

* `parameters()`: Table I as `ModelParameters` (COM offsets from each link's proximal joint),
  after applying ``[com_from]`` (which end of the link each tabulated COM distance is measured
  from: the paper's Table I says "Femur / Tip Mass Center" without saying);
* `urdf()`: the URDF of those numbers (`model.urdf_text`), which the Drake diagram parses (the
  compiled map reads `parameters()` itself, without pydrake; the plant's read-back agrees to
  an ulp);
* the controller data, in degrees as tabulated: ``[table_ii]`` (gains and which output each
  Table II column belongs to), ``[table_iii.N]`` (the reference sets), ``[convention]`` (how
  Table III's angles map onto the internal RABBIT coordinates of docs/conventions.md),
  ``[control]`` (the q4-reference switch of eq. 10, actuator saturation);
* ``[failures]``: the failure set (`FailureSet`): the knees, hip and torso top touching the
  ground always fail; optional friction (µs of Table I), scuffing, lift-off and a timeout;
* ``[terrain]``: the slope model;
* ``[contact]`` (optional, `ContactParams`): the compliant-contact engine's numbers
  (`sim.contact`): µk, point-contact stiffness, Hunt–Crossley dissipation, foot radius, time
  step and the slip distance. The rigid engines do not read them, so they enter the digest only
  when they differ from the defaults (every earlier digest stays).

`digest()` hashes everything that changes a step's result (not the name or description);
meshes and Monte Carlo records carry it. `DEFAULT_MODEL` ("literal", models/literal.toml) is
the reading every earlier release used, bit for bit.

Sensitivity studies perturb one named number at a time: `ModelSpec.with_value(NAME, value,
controller=C)` for NAME in `PARAMETERS` (Table I's `ModelParameters` fields, µs, and the
controller's `tau_q2` … `alpha_q5`, `q2_ref` … `q5_ref`, `torque_limit`).
"""
from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import tomllib
from pathlib import Path

import numpy as np

from .parameters import FIELDS as TABLE_I_FIELDS
from ..errors import UserError
from .parameters import MODELS_DIR, ModelParameters

DEFAULT_MODEL = "literal"
OUTPUTS = ("q2", "q3", "q4", "q5")  # the controlled outputs qc of eq. 5, the internal order
REFERENCES = ("q2_ref", "q3_ref", "q4_ref1", "q4_ref2", "q5_ref")  # Table III's columns (deg)
COM_ENDS = {"torso": ("hip", "top"), "femur": ("hip", "knee"), "tip": ("knee", "foot")}
SIGNS = ("ccw", "cw")
Q4_SWITCHES = ("q2_lt_q1", "swing_foot_passes")
SLOPE_MODELS = ("ramp_through_stance_foot",)
TABLE_I_KEYS = ("m_torso", "m_femur", "m_tip", "I_torso", "I_femur", "I_tip", "l_torso", "l_femur", "l_tip",
                "c_torso", "c_femur", "c_tip", "g", "mu_s")
GAINS = tuple(f"{g}_{o}" for g in ("tau", "k", "alpha") for o in OUTPUTS)
PARAMETERS = TABLE_I_FIELDS + ("mu_s",) + GAINS + REFERENCES + ("torque_limit",)
CONTROLLER_PARAMETERS = GAINS + REFERENCES
MAX_STEP_TIME_S = 3.0  # s: the longest step the engines integrate (a failure set's timeout_s is at most this)


class ModelFileError(UserError):
    """A model file that cannot be read or breaks a rule; the message names the file and key."""


@dataclasses.dataclass(frozen=True)
class FailureSet:
    """What ends a life besides a knee, the hip or the torso top reaching the ground.

    timeout_s: a step longer than this fails (`timeout`; the compiled map stops at 3 s, so
    0 < timeout_s ≤ 3); friction: the stance foot needing |Ft/Fn| > µs during the swing fails
    (`slip`); impact_friction: an impact impulse with |Ft/Fn| > µs fails (`impact_slip`); scuff:
    the swing foot more than scuff_tolerance_m below the ground before touchdown is armed fails
    (`scuff`; before arming the foot is behind the stance foot, over the previous step's ramp on
    per-step ramps: `fast.guards.trailing_ground`); liftoff: the unilateral-contact checks (`stance_liftoff`, `no_liftoff`).
    """

    timeout_s: float = MAX_STEP_TIME_S
    friction: bool = False
    impact_friction: bool = False
    scuff: bool = False
    scuff_tolerance_m: float = 0.0
    liftoff: bool = False

    def __post_init__(self):
        if not 0 < self.timeout_s <= MAX_STEP_TIME_S:
            raise ValueError(f"failures.timeout_s must lie in (0, {MAX_STEP_TIME_S:g}] s, got {self.timeout_s}")
        if not self.scuff_tolerance_m >= 0:
            raise ValueError(f"failures.scuff_tolerance_m must be >= 0 m, got {self.scuff_tolerance_m}")

    @property
    def is_default_but_liftoff(self) -> bool:
        return dataclasses.replace(self, liftoff=False) == FailureSet()


@dataclasses.dataclass(frozen=True)
class ContactParams:
    """The compliant-contact engine's numbers (`sim.contact`), SI units; the defaults are documented
    in docs/contact.md.

    mu_k: kinetic friction coefficient (None: Table I's µs; must not exceed µs; Drake's discrete
    solvers use µk alone); stiffness_N_m: point-contact stiffness of the foot-ground pair (N/m,
    > 0; 1e6 N/m sinks the standing robot ~0.3 mm); dissipation_s_m: Hunt–Crossley dissipation
    (s/m, ≥ 0: Fn = k x (1 + d ẋ)); foot_radius_m: the collision sphere of each point foot (m,
    in (0, 0.05]); time_step_s: the discrete plant's period (s, in (0, 0.005]);
    slip_distance_m: the stance foot sliding more than this (m, > 0) within a step fails
    (``slip``).
    """

    mu_k: float | None = None
    stiffness_N_m: float = 1.0e6
    dissipation_s_m: float = 50.0
    foot_radius_m: float = 0.005
    time_step_s: float = 2.0e-3
    slip_distance_m: float = 0.01

    def __post_init__(self):
        for name, ok, rule in (("stiffness_N_m", self.stiffness_N_m > 0 and math.isfinite(self.stiffness_N_m), "> 0 N/m"),
                               ("dissipation_s_m", 0 <= self.dissipation_s_m < math.inf, ">= 0 s/m"),
                               ("foot_radius_m", 0 < self.foot_radius_m <= 0.05, "in (0, 0.05] m"),
                               ("time_step_s", 0 < self.time_step_s <= 0.005, "in (0, 0.005] s"),
                               ("slip_distance_m", 0 < self.slip_distance_m < math.inf, "> 0 m")):
            if not ok:
                raise ValueError(f"contact.{name} must be {rule}, got {getattr(self, name)}")
        if self.mu_k is not None and not 0 < self.mu_k < math.inf:
            raise ValueError(f"contact.mu_k must be > 0, got {self.mu_k}")

    def kinetic(self, mu_s: float) -> float:
        """µk given Table I's µs (None: µs)."""
        return float(mu_s) if self.mu_k is None else float(self.mu_k)


CONTACT_KEYS = tuple(f.name for f in dataclasses.fields(ContactParams))


@dataclasses.dataclass(frozen=True)
class ModelSpec:
    """One model variant (module docstring); build it with `load_model` or `parse_model`."""

    name: str
    description: str
    table_i: dict          # TABLE_I_KEYS -> float (SI; c_* as tabulated, from the end in com_from)
    com_from: dict         # "torso" | "femur" | "tip" -> an end of COM_ENDS
    convention: dict       # "torso_sign", "knee_sign" -> "ccw" | "cw"
    table_ii: dict         # "columns" (4 outputs), "tau", "k", "alpha" (4 each, in column order)
    table_iii: dict        # controller id -> {REFERENCES: deg}
    q4_switch: str = "q2_lt_q1"
    torque_limit: float = math.inf
    failures: FailureSet = FailureSet()
    slope_model: str = "ramp_through_stance_foot"
    contact: ContactParams = ContactParams()
    source: str = dataclasses.field(default="", compare=False)  # the file it was read from

    # --- Table I ----------------------------------------------------------------------------------
    def parameters(self) -> ModelParameters:
        """Table I with every COM offset from its link's proximal joint (what the kernels read)."""
        t = self.table_i
        prox = {link: t[f"c_{link}"] if self.com_from[link] == COM_ENDS[link][0] else t[f"l_{link}"] - t[f"c_{link}"]
                for link in COM_ENDS}
        return ModelParameters(t["m_torso"], t["m_femur"], t["m_tip"], t["I_torso"], t["I_femur"], t["I_tip"],
                               t["l_torso"], t["l_femur"], t["l_tip"], prox["torso"], prox["femur"], prox["tip"],
                               t["g"])

    @property
    def mu_s(self) -> float:
        return self.table_i["mu_s"]

    def urdf(self) -> str:
        from .urdf_text import render_urdf
        return render_urdf(self.parameters(), self.name)

    # --- controllers (degrees, as tabulated) ------------------------------------------------------
    @property
    def controller_ids(self) -> tuple:
        return tuple(sorted(self.table_iii))

    def gains(self) -> dict:
        """{"tau", "k", "alpha"} -> 4 values in the internal output order q2, q3, q4, q5."""
        cols = list(self.table_ii["columns"])
        return {g: tuple(self.table_ii[g][cols.index(o)] for o in OUTPUTS) for g in ("tau", "k", "alpha")}

    def references_internal(self, cid) -> dict:
        """Table III's set `cid` in internal coordinates (deg): the conventions applied."""
        r = dict(self.table_iii[int(cid)])
        if self.convention["torso_sign"] == "cw":
            r["q5_ref"] = -r["q5_ref"]
        if self.convention["knee_sign"] == "cw":
            for k in ("q3_ref", "q4_ref1", "q4_ref2"):
                r[k] = -r[k]
        return r

    # --- identity ---------------------------------------------------------------------------------
    def physics(self) -> dict:
        """Everything that changes a step's result, as plain JSON data (the digest's input)."""
        return {"parameters": self.parameters().as_array().tolist(), "mu_s": self.mu_s,
                "gains": self.gains(), "references": {str(c): self.references_internal(c) for c in self.controller_ids},
                "q4_switch": self.q4_switch, "torque_limit": repr(self.torque_limit),
                "failures": dataclasses.asdict(self.failures), "slope_model": self.slope_model,
                **({} if self.contact == ContactParams() else {"contact": dataclasses.asdict(self.contact)})}

    def digest(self) -> str:
        return hashlib.sha256(json.dumps(self.physics(), sort_keys=True).encode()).hexdigest()[:16]

    def summary(self) -> dict:
        """{name, digest, source}: what an artifact records of its model."""
        return {"name": self.name, "digest": self.digest(), "source": self.source}

    # --- variants ---------------------------------------------------------------------------------
    def value(self, name: str, controller=None) -> float:
        """The current value of parameter `name` (`PARAMETERS`; SI, degrees for references)."""
        _check_parameter(name)
        if name in TABLE_I_FIELDS:
            return float(getattr(self.parameters(), name))
        if name == "mu_s":
            return self.mu_s
        if name == "torque_limit":
            return self.torque_limit
        if name in REFERENCES:
            return float(self.table_iii[self._cid(controller)][name])
        gain, output = name.split("_")
        return float(self.table_ii[gain][list(self.table_ii["columns"]).index(output)])

    def with_value(self, name: str, value: float, controller=None) -> "ModelSpec":
        """This model with parameter `name` set to `value`; Table I fields are set on the
        internal (proximal-joint) reading, the other internal fields held fixed; a reference or
        gain changes controller `controller` only (every controller's gain if None)."""
        _check_parameter(name)
        value = float(value)
        if name in TABLE_I_FIELDS:
            p = dataclasses.replace(self.parameters(), **{name: value})
            return dataclasses.replace(self, table_i=_tabulated(p, self.com_from, self.mu_s), name=self.name + "*")
        if name == "mu_s":
            return dataclasses.replace(self, table_i={**self.table_i, "mu_s": value}, name=self.name + "*")
        if name == "torque_limit":
            return dataclasses.replace(self, torque_limit=value, name=self.name + "*")
        if name in REFERENCES:
            cid = self._cid(controller)
            sets = {c: dict(r) for c, r in self.table_iii.items()}
            sets[cid][name] = value
            return dataclasses.replace(self, table_iii=sets, name=self.name + "*")
        if controller is not None:
            raise ModelFileError(f"parameter {name}: Table II's gains are shared by every controller; "
                                 "perturb them without a controller")
        gain, output = name.split("_")
        t2 = {k: list(v) for k, v in self.table_ii.items()}
        t2[gain][t2["columns"].index(output)] = value
        return dataclasses.replace(self, table_ii={k: tuple(v) for k, v in t2.items()}, name=self.name + "*")

    def _cid(self, controller):
        if controller is None or int(controller) not in self.table_iii:
            raise ModelFileError(f"a Table III reference needs one of the model's controllers {list(self.controller_ids)}, "
                                 f"got {controller!r}")
        return int(controller)

    # --- the file ---------------------------------------------------------------------------------
    def to_toml(self) -> str:
        """The model file's text; `parse_model(spec.to_toml())` gives back an equal spec."""
        lines = [f"name = {json.dumps(self.name)}", f"description = {json.dumps(self.description)}", "",
                 "[table_i]"]
        lines += [f"{k} = {_num(self.table_i[k])}" for k in TABLE_I_KEYS]
        lines += ["", "[com_from]"] + [f'{k} = "{self.com_from[k]}"' for k in COM_ENDS]
        lines += ["", "[convention]"] + [f'{k} = "{self.convention[k]}"' for k in ("torso_sign", "knee_sign")]
        lines += ["", "[table_ii]", "columns = [" + ", ".join(f'"{c}"' for c in self.table_ii["columns"]) + "]"]
        lines += [f"{g} = [" + ", ".join(_num(v) for v in self.table_ii[g]) + "]" for g in ("tau", "k", "alpha")]
        for cid in self.controller_ids:
            lines += ["", f"[table_iii.{cid}]"] + [f"{k} = {_num(self.table_iii[cid][k])}" for k in REFERENCES]
        lines += ["", "[control]", f'q4_switch = "{self.q4_switch}"', f"torque_limit = {_num(self.torque_limit)}",
                  "", "[failures]"]
        for f in dataclasses.fields(FailureSet):
            v = getattr(self.failures, f.name)
            lines.append(f"{f.name} = {str(v).lower() if isinstance(v, bool) else _num(v)}")
        lines += ["", "[terrain]", f'slope_model = "{self.slope_model}"', "", "[contact]"]
        lines += [f"{k} = {_num(getattr(self.contact, k))}" for k in CONTACT_KEYS if getattr(self.contact, k) is not None]
        lines.append("")
        return "\n".join(lines)


def _num(v: float) -> str:
    v = float(v)
    return "inf" if v == math.inf else repr(v)


def _tabulated(p: ModelParameters, com_from: dict, mu_s: float) -> dict:
    t = {k: float(getattr(p, k)) for k in TABLE_I_FIELDS if not k.startswith("p_")}
    for link in COM_ENDS:
        prox = getattr(p, f"p_{link}")
        t[f"c_{link}"] = prox if com_from[link] == COM_ENDS[link][0] else getattr(p, f"l_{link}") - prox
    t["mu_s"] = float(mu_s)
    return t


def _check_parameter(name):
    if name not in PARAMETERS:
        raise ModelFileError(f"unknown parameter {name!r}: choose among {', '.join(PARAMETERS)}")


# --- reading ----------------------------------------------------------------------------------------
def model_path(name_or_path) -> Path:
    """models/NAME.toml for a bare name, else the path itself; a clear error if missing."""
    text = str(name_or_path)
    path = Path(text)
    if path.suffix != ".toml" and "/" not in text:
        path = MODELS_DIR / f"{text}.toml"
    if not path.is_file():
        known = ", ".join(available_models())
        raise ModelFileError(f"model {text!r} not found ({path}): give one of {known} or a model file path")
    return path


def available_models() -> list:
    """The names `load_model` knows: ``models/*.toml`` and the fidelity study's variants."""
    from .variants import VARIANTS
    return sorted({p.stem for p in MODELS_DIR.glob("*.toml")} | set(VARIANTS))


def load_model(name_or_path=DEFAULT_MODEL) -> ModelSpec:
    """The model file NAME (models/NAME.toml) or PATH, read and checked (`ModelFileError`); a
    `ModelSpec` as it is; None: the default (literal) model."""
    if isinstance(name_or_path, ModelSpec):
        return name_or_path
    if name_or_path is None:
        name_or_path = DEFAULT_MODEL
    from .variants import VARIANTS
    text = str(name_or_path)
    if text in VARIANTS and not (MODELS_DIR / f"{text}.toml").is_file():
        return variant_model(text)
    path = model_path(name_or_path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as err:
        raise ModelFileError(f"model file {path}: cannot be read ({err})") from None
    return parse_model(text, source=str(path))


def parse_model(text: str, source: str = "<text>") -> ModelSpec:
    """A model file's text, read and checked (`ModelFileError` naming the key)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ModelFileError(f"model file {source}: not valid TOML ({err})") from None
    return model_from_data(data, source)


def patched(spec: ModelSpec, changes: dict, name: str, description: str = "") -> ModelSpec:
    """`spec` with the model-file keys in `changes` replaced, e.g. {"com_from.tip": "foot",
    "table_iii.1": {...}}: the variant is checked like a file."""
    data = tomllib.loads(spec.to_toml())
    for key, value in changes.items():
        section, _, leaf = key.rpartition(".")
        block = data
        for part in section.split(".") if section else []:
            block = block.setdefault(part, {})
        block[leaf] = value
    data["name"], data["description"] = name, description or f"{spec.name} with {changes}"
    return model_from_data(data, f"variant {name}")


def model_from_data(data: dict, source: str) -> ModelSpec:
    r = _Reader(data, source)
    table_i = {k: r.number("table_i", k) for k in TABLE_I_KEYS}
    com_from = {k: r.choice("com_from", k, COM_ENDS[k]) for k in COM_ENDS}
    convention = {k: r.choice("convention", k, SIGNS) for k in ("torso_sign", "knee_sign")}
    columns = tuple(r.get("table_ii", "columns"))
    if sorted(columns) != sorted(OUTPUTS):
        r.fail("table_ii.columns", f"must list each of {list(OUTPUTS)} once, got {list(columns)}")
    table_ii = {"columns": columns}
    for g in ("tau", "k", "alpha"):
        table_ii[g] = tuple(r.numbers("table_ii", g, 4))
    sets = r.get("table_iii", None)
    if not isinstance(sets, dict) or not sets:
        r.fail("table_iii", "needs at least one reference set [table_iii.N]")
    table_iii = {}
    for cid, refs in sets.items():
        if not (str(cid).isdigit() and int(cid) >= 1):
            r.fail(f"table_iii.{cid}", "controller ids are positive integers")
        table_iii[int(cid)] = {k: r.number(f"table_iii.{cid}", k, refs) for k in REFERENCES}
        _known(r, f"table_iii.{cid}", refs, REFERENCES)
    failures_data = data.get("failures", {})
    _known(r, "failures", failures_data, [f.name for f in dataclasses.fields(FailureSet)])
    try:
        failures = FailureSet(**{k: (bool(v) if isinstance(v, bool) else r.number("failures", k))
                                 for k, v in failures_data.items()})
    except (TypeError, ValueError) as err:
        raise ModelFileError(f"model file {source}: {err}") from None
    contact_data = data.get("contact", {})
    _known(r, "contact", contact_data, CONTACT_KEYS)
    try:
        contact = ContactParams(**{k: r.number("contact", k) for k in contact_data})
    except ValueError as err:
        raise ModelFileError(f"model file {source}: {err}") from None
    spec = ModelSpec(name=str(data.get("name", Path(source).stem)), description=str(data.get("description", "")),
                     table_i=table_i, com_from=com_from, convention=convention, table_ii=table_ii,
                     table_iii=table_iii, q4_switch=r.choice("control", "q4_switch", Q4_SWITCHES),
                     torque_limit=r.number("control", "torque_limit"), failures=failures,
                     slope_model=r.choice("terrain", "slope_model", SLOPE_MODELS), contact=contact, source=source)
    for section, keys in (("table_i", TABLE_I_KEYS), ("com_from", COM_ENDS), ("convention", ("torso_sign", "knee_sign")),
                          ("table_ii", ("columns", "tau", "k", "alpha")), ("control", ("q4_switch", "torque_limit")),
                          ("terrain", ("slope_model",))):
        _known(r, section, data.get(section, {}), keys)
    _known(r, "", data, ("name", "description", "table_i", "com_from", "convention", "table_ii", "table_iii",
                         "control", "failures", "terrain", "contact"))
    check_physical(spec)
    return spec


def check_physical(spec: ModelSpec):
    """Refuse numbers no walker has (ModelFileError naming them)."""
    try:
        spec.parameters()
    except ValueError as err:
        raise ModelFileError(f"model {spec.name}: {err}") from None
    if not spec.mu_s > 0:
        raise ModelFileError(f"model {spec.name}: table_i.mu_s must be positive, got {spec.mu_s}")
    if not spec.contact.kinetic(spec.mu_s) <= spec.mu_s:
        raise ModelFileError(f"model {spec.name}: contact.mu_k = {spec.contact.mu_k} exceeds table_i.mu_s = {spec.mu_s} "
                             "(kinetic friction cannot exceed static)")
    if not spec.torque_limit > 0:
        raise ModelFileError(f"model {spec.name}: control.torque_limit must be positive (inf: no limit)")
    g = spec.table_ii
    if min(g["tau"]) <= 0 or min(g["k"]) <= 0 or not all(0.5 <= a < 1 for a in g["alpha"]):
        raise ModelFileError(f"model {spec.name}: table_ii needs tau > 0, k > 0 and alpha in [0.5, 1)")


def _known(r, section, data, keys):
    extra = sorted(set(data) - set(keys)) if isinstance(data, dict) else []
    if extra:
        where = f"[{section}]" if section else "the top level"
        r.fail(f"{section}.{extra[0]}" if section else extra[0],
               f"unknown key in {where}; known keys: {', '.join(keys)}")


class _Reader:
    def __init__(self, data, source):
        self.data, self.source = data, source

    def fail(self, key, message):
        raise ModelFileError(f"model file {self.source}: {key}: {message}")

    def get(self, section, key):
        block = self.data.get(section)
        if not isinstance(block, dict):
            self.fail(section, "missing section")
        if key is None:
            return block
        if key not in block:
            self.fail(f"{section}.{key}", "missing")
        return block[key]

    def number(self, section, key, block=None):
        v = (block if block is not None else self.get(section, None)).get(key) if block is not None else self.get(section, key)
        if v is None:
            self.fail(f"{section}.{key}", "missing")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or math.isnan(v) or v == -math.inf:
            self.fail(f"{section}.{key}", f"must be a number, got {v!r}")
        return float(v)

    def numbers(self, section, key, n):
        v = self.get(section, key)
        if not (isinstance(v, list) and len(v) == n):
            self.fail(f"{section}.{key}", f"must be a list of {n} numbers, got {v!r}")
        return [self.number(section, key, {key: x}) for x in v]

    def choice(self, section, key, choices):
        v = self.get(section, key)
        if v not in choices:
            self.fail(f"{section}.{key}", f"{v!r} is not one of {', '.join(choices)}")
        return v


def variant_model(name: str, base=None):
    """The ModelSpec of study variant `name` (on the literal model, or `base`)."""
    from .variants import VARIANTS
    if name not in VARIANTS:
        raise ValueError(f"unknown variant {name!r}: choose among {', '.join(VARIANTS)}")
    changes, why = VARIANTS[name]
    base = base or load_model()
    return base if not changes else patched(base, changes, name, why)


if __name__ == "__main__":  # rewrite models/rabbit.urdf from models/literal.toml
    from .parameters import URDF_PATH
    URDF_PATH.write_text(load_model("literal").urdf())
    print(f"wrote {URDF_PATH}")
