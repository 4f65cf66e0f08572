"""A design's output: the controller-set TOML with its provenance, and the combined shipped set.

The file is an ordinary controller-set file (`control.sets`, read by ``--controllers FILE``):
one controller, the design's best candidate, its references in deg and its 12 gains. The
provenance is in its ``#`` header (the set format has no other keys): the model (name and
digest), the terrain(s), seed, budget (λ, generations, L lives, cap H, the box), the start,
the search's best score and the objective's history (best, median, admissible share per
generation), and the re-measure on fresh seeds when one was made. Wall times are left out, so
a resumed design writes the same bytes as an uninterrupted one.

``python -m fivelink_drake.analysis.design.output OUT IN...`` joins design outputs into one set
(each input's header kept under its controller's name; ``IN`` may be ``FILE:NAME``, one
controller of a set).
"""
from __future__ import annotations

import sys
from pathlib import Path

from ...control.sets import controller_set_from_data, load_controller_set


def provenance(state: dict, model, config, start: str, remeasured=None) -> list:
    """The header lines of a design's output (module docstring)."""
    b = state["best"]
    terr = ", ".join(f"{t.weight:g} x N({t.mu:g}, {t.sigma:g}) deg" for t in config.terrains)
    lines = [f"fivelink design: controller {config.name!r}, designed by CMA-ES (cma package)",
             f"model: {model.name} (digest {model.digest()}); terrain: {terr}; seed {config.seed}",
             f"budget: {config.generations} generations x {config.popsize} candidates, {config.lives} lives capped "
             f"at {config.horizon} steps per candidate and terrain; sigma0 {config.sigma0:g}; margin {config.margin:g}"
             + (f", impact margin {config.impact_margin:g}" if config.impact_margin is not None else ""),
             f"start: {start}; searched: {', '.join(config.params)}",
             *([f"score: life score / (1 + {config.cot_weight:g} x nominal cost of transport)"] if config.cot_weight else []),
             f"search best (generation {b['generation'] + 1}, biased upward by selection): score {b['score']:.6g}",
             "objective history (generation: best, median, admissible/candidates):"]
    lines += [f"  {h['generation'] + 1}: {h['best']:.6g}, {h['median']:.6g}, {h['admissible']}/{h['candidates']}"
              for h in state["history"]]
    d = (b["check"] or {}).get("diagnostics") or {}
    if d:
        lines.append(f"nominal level step: peak torque {d['peak_torque']:.4g} N m, |Ft/Fn| {d['max_friction_ratio']:.4g}, "
                     f"impact |Ft/Fn| {d['impulse_ratio']:.4g}, scuff depth {d['scuff_depth']:.3g} m, "
                     f"speed {d['speed']:.4g} m/s")
    for r in remeasured or ():
        lines.append(f"re-measured on fresh seeds, {r['terrain']} deg, model {r['model']}: mean life {r['mean']:.5g} steps "
                     f"(95% {r['ci95'][0]:.5g}..{r['ci95'][1]:.5g}; {r['lives']} lives capped at {r['cap']}, "
                     f"{r['failures']} failures, {r['estimator']})")
    return lines


def design_toml(state: dict, model, config, start: str, remeasured=None) -> str:
    """The output file's text; reads back (under `model`) to the winner."""
    data = {"name": config.name, "controllers": {config.name: state["best"]["entry"]},
            "description": f"designed by `fivelink design` under model {model.name}"}
    cset = controller_set_from_data(data, "design output", model)
    return cset.to_toml("\n".join(provenance(state, model, config, start, remeasured)))


def _header(path, name=None) -> list:
    """The ``#`` lines of file `path`, without the ``# ``; with `name`, of a combined file only
    those of controller `name`'s section (``--- name (...) ---`` to the next ``--- ``)."""
    lines = [line[2:] if line.startswith("# ") else line.lstrip("#") for line in Path(path).read_text().splitlines()
             if line.startswith("#")]
    starts = [i for i, line in enumerate(lines) if line.startswith("--- ")]
    mine = [i for i in starts if name is not None and line_names(lines[i]) and name in line_names(lines[i])]
    if not mine:
        return lines
    end = next((i for i in starts if i > mine[0]), len(lines))
    return lines[mine[0] + 1:end]


def line_names(marker: str) -> tuple:
    """The controller names of a combined file's section marker ``--- a, b (file) ---``."""
    return tuple(n.strip() for n in marker[4:].split(" (")[0].split(","))


def combine(out, paths, name="designed", description="") -> str:
    """Join controller-set files `paths` into one set at `out` (headers kept); its text. A path
    ``FILE:NAME`` takes only controller NAME of FILE (and its section of FILE's header)."""
    data, header = {"name": name, "controllers": {}}, []
    for item in map(str, paths):
        p, _, pick = item.rpartition(":") if item.rpartition(":")[2] and not item.endswith(".toml") else (item, "", "")
        cset = load_controller_set(p)
        names = [pick] if pick else list(cset.names)
        for n in names:
            i = cset.names.index(n)
            data["controllers"][n] = {**cset.references[i], **cset.gains[i]}
        header += [f"--- {', '.join(names)} ({Path(p).name}) ---"] + _header(p, pick or None)
    if description:
        data["description"] = description
    text = controller_set_from_data(data, str(out)).to_toml("\n".join(header))
    Path(out).write_text(text)
    return text


if __name__ == "__main__":
    combine(sys.argv[1], sys.argv[2:], description="designed under the limits model by `fivelink design`: "
            "level for N(0, 2) deg, up for N(4, 2) deg, down for N(-4, 1.5) deg (docs/design.md)")
