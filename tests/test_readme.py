"""Every command and the Python example of the README run as written (on the CI mesh), so the
README cannot drift from the code. The commands that take minutes or build the default mesh are
listed in `SKIPPED` with the reason; a new command in the README must be run here or listed."""
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text()

SKIPPED = {  # command as written in the README -> why it is not run here
    "make demo": "creates .venv and runs the tour's commands, which are run here one by one",
    "make test": "runs this test suite",
    "make bench": "minutes: the engines' speed",
    "make parity": "minutes: 500 rows on the Drake diagram",
    "make mesh": "builds the default mesh, 10 min 42 s",
    "make mesh-c1": "builds a scoped mesh, ~40 s plus the compile; its recipe is make mesh's",
    "make mesh-c2": "builds a scoped mesh, ~11 min",
    "make validate-c1": "needs make mesh-c1 and make validate",
    "make validate-c2": "needs make mesh-c2 and make validate",
    "make validate": "half an hour on the default mesh",
    "make mesh-paper": "the paper's recipe, stopped by its guard after minutes",
    "make fidelity": "hours: the fidelity study",
    "make mesh-family4": "builds the 4-controller mesh, 10 min",
    "make validate-family4": "needs make mesh-family4; 6 min",
    "make validate-family8": "needs make mesh-family8; 6 min",
    "make mesh-family8": "builds the 8-controller mesh, 25 min",
    "make how-many": "needs make mesh-family8; 30 min in one process",
    "make mesh-designed": "builds the designed set's mesh under the limits, minutes (docs/design.md); "
                          "tests/test_designed_mesh.py builds a tiny one",
    "make validate-designed": "needs make mesh-designed; minutes (docs/design.md)",
    "make docs": "builds the documentation site; tests/test_docs.py builds it",
    "fivelink sensitivity --controller 1 --mu 0 --sigma 3 --param p_tip --rel 0.05 --lives 2000":
        "8 min on 2 cores (3 x 2000 lives); tests/test_cli_honest.py runs sensitivity on 2 lives",
}
FRAGMENTS = {  # code spans that name a command or an option in prose, not commands to run
    "fivelink safety --margin R": "R is a placeholder (docs/safety-policies.md has the command)",
}
COMMAND = re.compile(r"^(fivelink|make|\.venv/bin/\S+)( |$)")
FENCED = re.compile(r"^[ \t]*```(\w*)\n(.*?)^[ \t]*```", re.M | re.S)  # also those indented in a list item
PROSE = FENCED.sub("", README)  # code spans pair up only outside the fenced blocks


def _commands() -> list:
    """The README's shell commands, in order: inline code spans (which may wrap lines) and the
    lines of its plain fenced blocks, with comments dropped and whitespace collapsed."""
    found = []
    for lang, body in FENCED.findall(README):
        if lang == "":
            found += [line.split("#")[0].strip() for line in body.splitlines()]
    found += [" ".join(span.split()) for span in re.findall(r"`([^`]+)`", PROSE)]
    out = []
    for c in found:
        c = re.sub(r"^\.venv/bin/fivelink\b", "fivelink", c)
        named = re.fullmatch(r"fivelink( [a-z][a-z-]*)?", c)  # `fivelink walk`: a command's name in prose
        if COMMAND.match(c) and not named and c not in FRAGMENTS and c not in out:
            out.append(c)
    return out


def _python_example() -> str:
    blocks = re.findall(r"^```python\n(.*?)^```", README, re.M | re.S)
    assert len(blocks) == 1, "the README has one Python example"
    return blocks[0]


def _example_row() -> str:
    rows = [s for s in re.findall(r"`([^`]+)`", PROSE) if re.fullmatch(r"\d(,-?[\d.]+){11}", s)]
    assert rows, "the README's example row of `fivelink step`"
    return rows[0]


def test_the_readme_is_one_page_with_its_commands_listed():
    assert len(README.splitlines()) <= 250
    commands = _commands()
    assert "fivelink step --in rows.csv --out results.csv" in commands and "make mesh" in commands
    stale = (set(SKIPPED) - set(commands)) | {f for f in FRAGMENTS if f"`{f}`" not in " ".join(PROSE.split())}
    assert not stale, f"SKIPPED or FRAGMENTS list commands the README no longer has: {stale}"


@pytest.fixture(scope="module")
def workdir(tmp_path_factory, ci_mesh):
    """A working directory like a fresh clone's after `make demo`'s mesh: out/mesh_ci.npz (the
    tour's mesh command builds it again) and the tour's rows.csv holding the README's example row."""
    work = tmp_path_factory.mktemp("readme")
    (work / "out").mkdir()
    shutil.copyfile(ci_mesh, work / "out" / "mesh_ci.npz")
    (work / "rows.csv").write_text(_example_row() + "\n")
    return work


def _run(command: str, cwd: Path):
    argv = shlex.split(command)
    assert argv[0] == "fivelink", command
    return subprocess.run([sys.executable, "-m", "fivelink_drake.cli", *argv[1:]], cwd=cwd, capture_output=True,
                          text=True, timeout=900)


@pytest.mark.parametrize("command", [c for c in _commands() if c not in SKIPPED])
def test_every_readme_command_runs_as_written(command, workdir):
    assert not command.startswith("make "), f"{command}: run it here or list it in SKIPPED"
    r = _run(command, workdir)
    assert r.returncode == 0, (command, r.stdout[-2000:], r.stderr[-2000:])
    assert "Traceback" not in r.stderr and "warning" not in r.stderr, (command, r.stderr[-2000:])
    for path in re.findall(r"--(?:out|html|json|plots) (\S+)", command):
        assert (workdir / path).exists(), (command, path)


def test_the_readme_python_example_runs_as_written(workdir):
    env = dict(os.environ)
    r = subprocess.run([sys.executable, "-c", _python_example()], cwd=workdir, capture_output=True, text=True,
                       timeout=600, env=env)
    assert r.returncode == 0, r.stderr[-2000:]
    after = README[README.index("```python"):]  # what the example prints is said right after it
    printed = re.search(r"^```\nprints `([^`]+)`", after, re.M)
    assert printed, "the README says what the example prints"
    shape = re.sub(r"\d+(\.\d+)?", "N", printed.group(1))
    assert re.sub(r"\d+(\.\d+)?", "N", r.stdout.strip()) == shape, (r.stdout, printed.group(1))
