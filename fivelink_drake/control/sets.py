"""Controller sets as data: named sliding-mode controllers in a TOML file.

A *controller-set file* (`configs/controllers/*.toml`, or any path) names one or more
controllers, each a set of Table III references in degrees; Table II's gains are used unless a
controller gives its own::

    name = "mine"                  # optional (default: the file's stem)
    description = "..."            # optional

    [controllers.c3]
    q2_ref = 255.0                 # deg, each of Table III's five columns is required
    q3_ref = 0.0
    q4_ref1 = -45.0
    q4_ref2 = 0.0
    q5_ref = -50.0
    k_q2 = 25.0                    # optional per-output gains (eqs. 7-9): tau_q2 .. tau_q5 (s, > 0),
    alpha_q5 = 0.6                 # k_q2 .. k_q5 (> 0), alpha_q2 .. alpha_q5 (in [0.5, 1))

Each gain of Table II not given is the model's Table II value for that output. A whole row may
also be given as one array, ``tau = [...]``, ``k = [...]`` or ``alpha = [...]`` (4 numbers in
the output order q2, q3, q4, q5); a controller gives a row either as the array or as per-output
keys, not both. `ControllerSet.gains` holds, per controller, the per-output keys the file set
(an array is read as its four keys), and `to_toml` writes them so.

The file's order is the controllers' order: the i-th controller has id i (1-based), the id
the step map, meshes, rows files and policies use (`by_id`); name it `cI` to keep name and id
aligned, as the shipped files do. Degrees in the file, radians inside (`ControllerParams`).

With `model=` (a `model.spec.ModelSpec`) a set is read like that model's ``[table_iii]``: its
``[convention]`` maps the references onto the internal coordinates, its Table II gains are the
default and its ``[control]`` options (q4 switch, torque limit) apply; without one, the literal
model's (Table II, the RABBIT convention, no options). So `paper.toml` read with any model whose
Table III is the paper's gives exactly `control.params.controllers_from_model(model)`.

`digest()` hashes every number and id of every controller, not the names (as a model digest
leaves out the model's name): `paper.toml`'s digest is that of the literal model's own set
(`model_controllers`). Errors are `ControllerSetError`, one line naming the file and the key.
Whether each controller walks on level ground is checked above the step map
(`fivelink_drake.gaits`), not here.
"""
from __future__ import annotations

import dataclasses
import math
import re
import tomllib
from pathlib import Path

import numpy as np

from ..errors import UserError
from ..resources import controller_sets_dir
from .params import TABLE_II, ControllerParams, controllers_digest

SETS_DIR = controller_sets_dir()
REFERENCES = ("q2_ref", "q3_ref", "q4_ref1", "q4_ref2", "q5_ref")  # Table III's columns (deg)
GAINS = ("tau", "k", "alpha")
OUTPUTS = ("q2", "q3", "q4", "q5")  # the controlled outputs, in the order of Table II's rows
GAIN_KEYS = tuple(f"{g}_{o}" for g in GAINS for o in OUTPUTS)  # tau_q2 .. alpha_q5
REFERENCE_RANGES = {"q2_ref": (0.0, 360.0), "q3_ref": (-180.0, 180.0), "q4_ref1": (-180.0, 180.0),
                    "q4_ref2": (-180.0, 180.0), "q5_ref": (-180.0, 180.0)}  # deg, docs/conventions.md
RESERVED = ("random", "simple", "optimal")  # the CLI's policy names
_NAME = re.compile(r"^[A-Za-z][A-Za-z0-9_-]*$")


class ControllerSetError(UserError):
    """A controller-set file that cannot be read or breaks a rule; one line naming file and key."""


@dataclasses.dataclass(frozen=True)
class ControllerSet:
    """Ordered named controllers (module docstring); build with `load_controller_set`.

    names: the controllers' names in file order; params: their `ControllerParams` (rad, s);
    references: per controller the five Table III references as written (deg); gains: per
    controller the gains the file gave, {tau_q2 .. alpha_q5: value} ({} for the defaults).
    """

    name: str
    names: tuple
    params: tuple
    references: tuple
    gains: tuple = ()
    description: str = ""
    source: str = dataclasses.field(default="", compare=False)

    def __len__(self):
        return len(self.names)

    def __iter__(self):
        return iter(self.names)

    def __contains__(self, name):
        return name in self.names

    def __getitem__(self, name) -> ControllerParams:
        return self.params[self.names.index(self._name(name))]

    def id_of(self, name) -> int:
        """The id (1-based position) of controller `name`."""
        return self.names.index(self._name(name)) + 1

    def name_of(self, cid) -> str:
        """The name of controller id `cid` (1-based)."""
        if isinstance(cid, bool) or not isinstance(cid, (int, np.integer)) or not 1 <= cid <= len(self):
            raise ControllerSetError(f"controller set {self.name}: no controller id {cid!r} (ids 1..{len(self)})")
        return self.names[int(cid) - 1]

    def resolve(self, text) -> int:
        """The id of `text`, a controller's name or its id as an integer or digit string
        (what `--controller NAME` gives); ControllerSetError naming the choices."""
        s = str(text)
        if s in self.names:
            return self.id_of(s)
        if s.isdigit() and 1 <= int(s) <= len(self):
            return int(s)
        raise ControllerSetError(f"controller set {self.name}: no controller {s!r}: choose one of "
                                 f"{', '.join(self.names)} (or an id 1..{len(self)})")

    def by_id(self) -> dict:
        """{id: ControllerParams}, ids 1..K in file order: what `FastStepMap(controllers=...)`,
        `Walker(controllers=...)` and `nominal_state(..., controllers=...)` take."""
        return {i + 1: p for i, p in enumerate(self.params)}

    def digest(self) -> str:
        """Hash of every controller's id and numbers (`control.params.controllers_digest`)."""
        return controllers_digest(self.by_id())

    def summary(self) -> dict:
        """{name, digest, source, controllers: [names]}: what an artifact records of its set."""
        return {"name": self.name, "digest": self.digest(), "source": self.source, "controllers": list(self.names)}

    def subset(self, names, name=None) -> "ControllerSet":
        """The controllers `names` (in that order) as a set of their own (ids renumbered)."""
        idx = [self.names.index(self._name(n)) for n in names]
        if not idx:
            raise ControllerSetError(f"controller set {self.name}: a subset needs at least one controller")
        pick = lambda seq: tuple(seq[i] for i in idx) if seq else ()  # noqa: E731
        return dataclasses.replace(self, name=name or self.name, names=pick(self.names), params=pick(self.params),
                                   references=pick(self.references), gains=pick(self.gains))

    def to_toml(self, header: str = "") -> str:
        """The file's text (`header` lines become `#` comments); reading it back gives an equal set."""
        lines = [f"# {h}".rstrip() for h in header.splitlines()] if header else []
        lines += [f"name = {_str(self.name)}"] + ([f"description = {_str(self.description)}"] if self.description else [])
        for i, n in enumerate(self.names):
            lines += ["", f"[controllers.{n}]"] + [f"{k} = {_num(self.references[i][k])}" for k in REFERENCES]
            given = self.gains[i] if self.gains else {}
            lines += [f"{k} = {_num(given[k])}" for k in GAIN_KEYS if k in given]
        return "\n".join(lines) + "\n"

    def _name(self, name) -> str:
        if name not in self.names:
            raise ControllerSetError(f"controller set {self.name}: no controller {name!r}: choose one of "
                                     f"{', '.join(self.names)}")
        return name


def _num(v) -> str:
    return repr(float(v))


def _str(s) -> str:
    return '"' + str(s).replace("\\", "\\\\").replace('"', '\\"') + '"'


def controller_id(spec, controllers=None) -> int:
    """The id a controller is named by, the same way everywhere (`Walker.step`, `Mesh.question`,
    ``fivelink_drake.walk``).

    Parameters
    ----------
    spec : int or str
        An id (``2``, ``"2"``), a controller's name in `controllers` (``"c2"``, ``"controller 2"``)
        or, where no controller has a name of that form, ``"cN"`` for id N.
    controllers : ControllerSet, dict or iterable of int, optional
        The controllers to name from: a `ControllerSet`, ``{id: ControllerParams}`` (names from
        each ``ControllerParams.name``) or ids. None: parse only (any id >= 1, checked later).

    Returns
    -------
    int
        The controller's id (1-based).

    Raises
    ------
    ControllerSetError
        The name or id is not one of `controllers` (the message lists the choices).
    """
    if isinstance(controllers, ControllerSet):
        names = {n: i for i, n in enumerate(controllers.names, start=1)}
    elif isinstance(controllers, dict):
        names = {getattr(p, "name", str(i)): int(i) for i, p in controllers.items()}
    else:
        names = {} if controllers is None else {str(int(i)): int(i) for i in controllers}
    ids = sorted(set(names.values()))
    text = str(spec).strip() if isinstance(spec, str) else None
    cid = None
    if isinstance(spec, (int, np.integer)) and not isinstance(spec, bool):
        cid = int(spec)
    elif text is not None and text in names:
        cid = names[text]
    elif text is not None and text.isdigit():
        cid = int(text)
    elif text is not None and re.fullmatch(r"c\d+", text) and not any(re.fullmatch(r"c\d+", n) for n in names):
        cid = int(text[1:])
    if cid is None or cid < 1 or (controllers is not None and cid not in ids):
        choices = ", ".join(n for n in names if not n.isdigit()) if names else ""
        raise ControllerSetError(f"unknown controller {spec!r}: choose one of ids {ids}"
                                 + (f" or names {choices}" if choices else "") if controllers is not None
                                 else f"unknown controller {spec!r}: an id (1, 2, ...) or a name such as c1")
    return cid


# --- reading ------------------------------------------------------------------------------------
def controller_set_path(name_or_path) -> Path:
    """configs/controllers/NAME.toml for a bare name, else the path itself; a clear error if missing."""
    text = str(name_or_path)
    path = Path(text)
    if path.suffix != ".toml" and "/" not in text:
        path = SETS_DIR / f"{text}.toml"
    if not path.is_file():
        raise ControllerSetError(f"controller set {text!r} not found ({path}): give one of "
                                 f"{', '.join(available_controller_sets())} or a controller-set file path")
    return path


def available_controller_sets() -> list:
    """The names `load_controller_set` knows: ``configs/controllers/*.toml``."""
    return sorted(p.stem for p in SETS_DIR.glob("*.toml"))


def load_controller_set(name_or_path, model=None) -> ControllerSet:
    """The controller-set file NAME (configs/controllers/NAME.toml) or PATH, read and checked
    (`ControllerSetError`); `model`: a `model.spec.ModelSpec` whose convention, gains and
    options apply (module docstring; None: the literal model's)."""
    if isinstance(name_or_path, ControllerSet):
        return name_or_path
    path = controller_set_path(name_or_path)
    try:
        text = path.read_text()
    except (OSError, UnicodeDecodeError) as err:
        raise ControllerSetError(f"controller file {path}: cannot be read ({err})") from None
    return parse_controller_set(text, source=str(path), model=model)


def parse_controller_set(text: str, source: str = "<text>", model=None) -> ControllerSet:
    """A controller-set file's text, read and checked (`ControllerSetError` naming the key)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as err:
        raise ControllerSetError(f"controller file {source}: not valid TOML ({err})") from None
    return controller_set_from_data(data, source, model)


def controller_set_from_data(data: dict, source: str = "<data>", model=None) -> ControllerSet:
    """A set from the file's data ({"name", "description", "controllers": {name: {key: value}}})."""
    def fail(key, message):
        raise ControllerSetError(f"controller file {source}: {key}: {message}")

    extra = sorted(set(data) - {"name", "description", "controllers"})
    if extra:
        fail(extra[0], "unknown key at the top level; known keys: name, description, [controllers.NAME]")
    for key in ("name", "description"):
        if key in data and not isinstance(data[key], str):
            fail(key, f"must be a string, got {data[key]!r}")
    block = data.get("controllers")
    if not isinstance(block, dict) or not block:
        fail("controllers", "needs at least one controller [controllers.NAME]")
    base, options, flip = _model_defaults(model)
    names, params, refs, gains, seen = [], [], [], [], {}
    for name, entry in block.items():
        where = f"controllers.{name}"
        if not _NAME.match(name) or name.lower() in RESERVED:
            fail(where, f"a controller's name starts with a letter, has only letters, digits, _ and -, and is "
                        f"not one of {', '.join(RESERVED)}")
        if name.lower() in {n.lower() for n in names}:
            fail(where, "a second controller of that name (names are compared ignoring case)")
        if not isinstance(entry, dict):
            fail(where, "must be a table of Table III references")
        unknown = sorted(set(entry) - set(REFERENCES) - set(GAINS) - set(GAIN_KEYS))
        if unknown:
            fail(f"{where}.{unknown[0]}", f"unknown key; known keys: {', '.join(REFERENCES + GAIN_KEYS + GAINS)}")
        r = {k: _reference(entry, k, where, fail) for k in REFERENCES}
        g = _gain_keys(entry, where, fail)
        internal = {k: (-v if k in flip else v) for k, v in r.items()}
        rows = {gain: tuple(g.get(f"{gain}_{o}", base[gain][i]) for i, o in enumerate(OUTPUTS)) for gain in GAINS}
        try:
            p = ControllerParams.from_degrees(name, *(internal[k] for k in REFERENCES), **rows, **options)
        except ValueError as err:
            fail(where, str(err))
        key = tuple(p.digest_array().tolist())
        if key in seen:
            fail(where, f"the same controller as {seen[key]} (every number equal)")
        seen[key] = name
        names.append(name); params.append(p); refs.append(r); gains.append(g)
    return ControllerSet(name=data.get("name", Path(source).stem), names=tuple(names), params=tuple(params),
                         references=tuple(refs), gains=tuple(gains), description=data.get("description", ""),
                         source=source)


def _reference(entry, key, where, fail) -> float:
    if key not in entry:
        fail(f"{where}.{key}", "missing (each of " + ", ".join(REFERENCES) + " is required, in deg)")
    v = entry[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        fail(f"{where}.{key}", f"must be a finite number of degrees, got {v!r}")
    lo, hi = REFERENCE_RANGES[key]
    if not lo <= v <= hi:
        fail(f"{where}.{key}", f"{v!r} deg is outside [{lo:g}, {hi:g}] deg")
    return float(v)


def _gain_keys(entry, where, fail) -> dict:
    """{tau_q2 .. alpha_q5: value} the controller's entry gives, as per-output keys or as
    4-number rows (`tau = [...]`), each checked: tau > 0 (s), k > 0, alpha in [0.5, 1)."""
    out = {}
    for gain in GAINS:
        keys = [f"{gain}_{o}" for o in OUTPUTS]
        if gain in entry:
            both = [k for k in keys if k in entry]
            if both:
                fail(f"{where}.{both[0]}", f"given twice: as {both[0]} and in the array {gain} = [...]; use one form")
            v = entry[gain]
            ok = isinstance(v, list) and len(v) == 4 and all(_finite_number(x) for x in v)
            if not ok:
                fail(f"{where}.{gain}", f"must be a list of 4 finite numbers (outputs q2, q3, q4, q5), got {v!r}")
            bad = [x for x in v if not _gain_ok(gain, x)]
            if bad:
                fail(f"{where}.{gain}", f"each {gain} must {_GAIN_RULE[gain]}, got {list(v)}")
            out.update(zip(keys, (float(x) for x in v)))
        for k in keys:
            if k in entry:
                v = entry[k]
                if not _finite_number(v):
                    fail(f"{where}.{k}", f"must be a finite number, got {v!r}")
                if not _gain_ok(gain, v):
                    fail(f"{where}.{k}", f"must {_GAIN_RULE[gain]}, got {v!r}")
                out[k] = float(v)
    return out


_GAIN_RULE = {"tau": "be > 0 (s)", "k": "be > 0", "alpha": "lie in [0.5, 1)"}


def _gain_ok(gain, v) -> bool:
    return 0.5 <= v < 1 if gain == "alpha" else v > 0


def _finite_number(v) -> bool:
    return not isinstance(v, bool) and isinstance(v, (int, float)) and math.isfinite(v)


def _model_defaults(model):
    """(Table II gains, control options, references whose sign the convention flips) of `model`."""
    if model is None:
        return dict(TABLE_II), {}, ()
    from ..model.spec import load_model
    model = load_model(model)
    options = {}
    if model.q4_switch != "q2_lt_q1":
        options["q4_switch"] = model.q4_switch
    if model.torque_limit != math.inf:
        options["torque_limit"] = model.torque_limit
    flip = (("q5_ref",) if model.convention["torso_sign"] == "cw" else ()) + \
           (("q3_ref", "q4_ref1", "q4_ref2") if model.convention["knee_sign"] == "cw" else ())
    return model.gains(), options, flip


# --- the model's own set ---------------------------------------------------------------------------
_MODEL_SETS = {}  # model digest -> its own ControllerSet


def model_controllers(model) -> ControllerSet:
    """The model's own controllers as a set: Table III of the model file under its Table II gains
    and control options (`control.params.controllers_from_model`), ids 1..K named c1..cK, the set
    named after the model. What every walker, step map, mesh and command uses when no set is
    given (`as_params`, the CLI's and the API's edges)."""
    key = model.digest()
    if key not in _MODEL_SETS:
        from .params import controllers_from_model
        params = controllers_from_model(model)
        ids = tuple(params)
        if ids != tuple(range(1, len(ids) + 1)):
            raise ControllerSetError(f"model {model.name}: Table III's sets are numbered {list(ids)}; "
                                     "a model's controllers are numbered 1..K")
        _MODEL_SETS[key] = ControllerSet(name=model.name, names=tuple(f"c{i}" for i in ids),
                                         params=tuple(params.values()),
                                         references=tuple(dict(model.table_iii[i]) for i in ids),
                                         source=model.source)
    return _MODEL_SETS[key]


def is_model_set(cset: ControllerSet, model) -> bool:
    """Whether `cset` holds exactly `model`'s own controllers (the same ids and numbers, e.g.
    paper.toml under the literal model). The one place the model's own set is told apart: its
    meshes carry no controller-set record and its digest does not enter `model_hash` (so the
    digests of meshes built before sets were data still hold), and answers name no set."""
    if not isinstance(cset, ControllerSet):
        raise TypeError(f"a controller set is a ControllerSet (load_controller_set), got {type(cset).__name__}")
    return cset.digest() == model_controllers(model).digest()


def model_and_set(model=None, controllers=None) -> tuple:
    """(ModelSpec, ControllerSet): `model` read (`model.spec.load_model`: a name, path or spec;
    None the literal model) and `controllers` (a `ControllerSet`, a set file's name or path read
    under that model; None the model's own, `model_controllers`). The one place a Python entry
    point (`analysis.mesh.build.build_mesh`, `observe_seed_states`, the CLI's and the API's
    options) turns "not given" into objects; everything below takes both as objects."""
    from ..model.spec import load_model
    model = load_model(model)
    if controllers is None:
        return model, model_controllers(model)
    return model, load_controller_set(controllers, model=model)


def as_params(controllers, model) -> dict:
    """{id: ControllerParams} of `controllers` for an engine of `model`: a `ControllerSet` (its
    `by_id`), a dict as given, or None for the model's own (`model_controllers`): the engines'
    constructors (`Walker`, `FastStepMap`, `ContactWalker`) resolve their argument here."""
    if controllers is None:
        controllers = model_controllers(model)
    return controllers.by_id() if isinstance(controllers, ControllerSet) else dict(controllers)
