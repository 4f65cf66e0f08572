"""The package's layers, read from its import statements (module level and inside functions):
imports flow one way, from the command line down to the model, never back up; there is no
import cycle between modules; and no module of `analysis` or `cli` outgrows its budget."""
import ast
import subprocess
import sys
from pathlib import Path

import pytest

PKG = Path(__file__).resolve().parents[1] / "fivelink_drake"
# lowest first: a module may import only from its own layer or the layers before it
LAYERS = ["errors", "resources", "checks", "model", "control", "records", "policy", "nominal", "sim", "fast", "engines", "gaits",
          "analysis.executors", "analysis.chain", "analysis.mesh",
          "analysis.questions", "analysis.truth", "plots", "report", "results", "cli", "api"]


def _name(path: Path) -> str:
    parts = list(path.relative_to(PKG.parent).with_suffix("").parts)
    return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)


def _imports(path: Path) -> set:
    mod, out = _name(path), set()
    package = mod if path.name == "__init__.py" else mod.rsplit(".", 1)[0]
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom):
            base = package.split(".")
            if node.level:
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.startswith("fivelink_drake"):
                out.add(target)
                out.update(f"{target}.{a.name}" for a in node.names if (PKG.parent / f"{target}.{a.name}".replace(".", "/")).with_suffix(".py").exists()
                           or (PKG.parent / f"{target}.{a.name}".replace(".", "/")).is_dir())
        elif isinstance(node, ast.Import):
            out.update(a.name for a in node.names if a.name.startswith("fivelink_drake"))
    return out


MODULES = {_name(p): p for p in PKG.rglob("*.py")}


def _layer(mod: str) -> int:
    rel = mod[len("fivelink_drake."):] if mod != "fivelink_drake" else ""
    best = None
    for i, layer in enumerate(LAYERS):
        if rel == layer or rel.startswith(layer + "."):
            best = i
    return best


@pytest.mark.parametrize("mod", sorted(m for m in MODULES if _layer(m) is not None))
def test_imports_flow_down_the_layers(mod):
    up = sorted(t for t in _imports(MODULES[mod]) if (_layer(t) or -1) > _layer(mod))
    assert not up, f"{mod} ({LAYERS[_layer(mod)]}) imports from a higher layer: {up}"


def test_no_import_cycles():
    graph = {m: {t for t in _imports(p) if t in MODULES and t != m} for m, p in MODULES.items()}
    # a package's __init__ importing its own submodules is not a cycle of modules
    graph = {m: {t for t in ts if not m == t.rsplit(".", 1)[0]} for m, ts in graph.items()}
    seen, stack, cycles = {}, [], []

    def visit(m):
        seen[m] = 1
        stack.append(m)
        for t in graph[m]:
            if seen.get(t) == 1:
                cycles.append(stack[stack.index(t):] + [t])
            elif t not in seen:
                visit(t)
        stack.pop()
        seen[m] = 2
    for m in sorted(graph):
        if m not in seen:
            visit(m)
    assert not cycles, cycles[:3]


@pytest.mark.parametrize("folder,limit", [("analysis", 400), ("cli", 250)])
def test_module_sizes(folder, limit):
    big = {str(p.relative_to(PKG)): n for p in (PKG / folder).rglob("*.py")
           if (n := len(p.read_text().splitlines())) > limit}
    assert not big, f"modules over {limit} lines: {big}"


def test_the_compiled_engine_stands_apart_from_the_drake_one():
    """`fast` imports nothing of `sim` (the Drake layer), read from its import statements, and
    importing it loads no pydrake (read from ``python -X importtime``, which lists every module
    loaded): the shared records and policies live below both engines."""
    fast = sorted(m for m in MODULES if m == "fivelink_drake.fast" or m.startswith("fivelink_drake.fast."))
    into_sim = {m: sorted(t for t in _imports(MODULES[m]) if t.startswith("fivelink_drake.sim")) for m in fast}
    assert not any(into_sim.values()), {m: t for m, t in into_sim.items() if t}
    r = subprocess.run([sys.executable, "-X", "importtime", "-c", "import fivelink_drake.fast"],
                       capture_output=True, text=True, check=True)
    loaded = [line.rsplit("|", 1)[-1].strip() for line in r.stderr.splitlines() if line.startswith("import time:")]
    assert "fivelink_drake.fast" in loaded  # the listing is read right
    assert not [m for m in loaded if m.split(".")[0] == "pydrake" or m.startswith("fivelink_drake.sim")]
