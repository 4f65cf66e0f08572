"""One command-line convention (docs/cli.md, "Conventions"), checked on every subparser the
parser has, so that a new subcommand (or a new --engine choice) is held to it without editing
this test: help, examples and exit status; the mesh positional; the usage line complete; the
help naming only options that exist; --json a flag printing on stdout; --engine and --executor
the same everywhere."""
import argparse
import re

import pytest

from fivelink_drake.cli import build_parser
from fivelink_drake.cli.args import EXIT_CODES

ENGINES = {"drake", "fast"}  # every --engine offers at least these (others may add more)


def _subparsers():
    parser = build_parser()
    (sub,) = [a for a in parser._actions if isinstance(a, argparse._SubParsersAction)]
    return sub.choices


COMMANDS = _subparsers()


def _visible(parser):
    return [a for a in parser._actions if a.help != argparse.SUPPRESS and not isinstance(a, argparse._HelpAction)]


def _options(parser):
    return {s for a in parser._actions for s in a.option_strings}


@pytest.mark.parametrize("name", sorted(COMMANDS))
def test_every_subcommand_follows_the_convention(name):
    parser = COMMANDS[name]
    problems = []
    # help, examples, exit status
    if not (parser.description or "").strip():
        problems.append("no description")
    if not re.search(rf"^examples?:\n\s+fivelink {re.escape(name)}\b", parser.epilog or "", re.MULTILINE):
        problems.append("no 'examples:' block starting with `fivelink NAME`")
    if EXIT_CODES not in (parser.epilog or ""):
        problems.append("no exit-status footer")
    for action in _visible(parser):
        if not (action.help or "").strip():
            problems.append(f"{action.dest}: no help")
    # the mesh a command reads is the positional MESH; no visible option takes one
    for action in _visible(parser):
        if action.option_strings and (action.metavar == "MESH" or action.dest == "mesh"):
            problems.append(f"{action.option_strings[0]} takes a mesh: make it the positional MESH")
        if not action.option_strings and action.dest == "mesh":
            if action.metavar != "MESH" or "mesh artifact (.npz)" not in action.help:
                problems.append("the positional mesh is not `MESH`, 'a mesh artifact (.npz) ...'")
    # the usage line lists every visible option
    usage = parser.format_usage()
    for action in _visible(parser):
        if action.option_strings and not any(s in usage for s in action.option_strings):
            problems.append(f"usage omits {action.option_strings[0]}")
    # the help names only options this command has (text in `backticks` may quote other commands)
    prose = re.sub(r"`[^`]*`", "", "\n".join(filter(None, [parser.description] + [a.help for a in _visible(parser)])))
    for option in sorted(set(re.findall(r"(?<![\w-])--[a-z][a-z0-9-]*", prose))):
        if option not in _options(parser):
            problems.append(f"its help mentions {option}, which it does not have")
    # --json: a flag printing on stdout, never a file (walk's former --json PATH is --log PATH)
    for action in _visible(parser):
        if "--json" in action.option_strings and (action.nargs != 0 or not (action.help or "").startswith("print")):
            problems.append(f"--json takes {action.nargs!r} values or does not print ({action.help!r}): a flag that "
                            "prints one JSON object on stdout")
    # --engine and --executor: the same choices everywhere, the default named in the help
    for action in _visible(parser):
        if "--engine" in action.option_strings:
            if not ENGINES <= set(action.choices or ()):
                problems.append(f"--engine offers {action.choices}, not at least {sorted(ENGINES)}")
            if action.default not in action.choices or "default" not in parser._get_formatter()._get_help_string(action):
                problems.append("--engine: no default named")
        if "--executor" in action.option_strings:
            if list(action.choices) != ["serial", "process", "dask"]:
                problems.append(f"--executor offers {action.choices}")
    assert not problems, f"fivelink {name}: " + "; ".join(problems)


def test_the_convention_is_written_down():
    from pathlib import Path
    text = (Path(__file__).resolve().parents[1] / "docs" / "cli.md").read_text()
    assert "## Conventions" in text
    for rule in ("positional `MESH`", "--engine", "--executor", "exit status", "deprecated", "`--json` prints"):
        assert rule in text, rule


def test_old_mesh_spellings_still_work_as_deprecated_aliases(capsys):
    parser = build_parser()
    args = parser.parse_args(["montecarlo", "--discrete", "m.npz"])
    assert args.mesh_alias == ("--discrete", "m.npz")
    args = parser.parse_args(["montecarlo", "--mesh", "m.npz"])
    assert args.mesh_alias == ("--mesh", "m.npz")
    args = parser.parse_args(["walk", "--mesh", "m.npz"])
    assert args.mesh_alias == ("--mesh", "m.npz")
    from fivelink_drake.cli.meshes import resolve_aliases
    args = parser.parse_args(["montecarlo", "--mesh", "m.npz"])
    resolve_aliases(args)
    assert args.mesh == "m.npz" and args.chain
    assert "deprecated" in capsys.readouterr().err


@pytest.mark.parametrize("argv, words", [
    (["montecarlo", "--controller", "2", "--band", "-1", "0"], ["--band -1 0", "only --controller simple"]),
    (["montecarlo", "--controller", "1", "--sigma-n", "2"], ["--sigma-n 2", "simple or optimal"]),
    (["walk", "--controller", "2", "--band", "0", "1"], ["--band 0 1", "only --controller simple"]),
    (["walk", "--html", "w.png", "--steps", "1"], ["--html w.png", "'.png'", ".html"]),
    (["montecarlo", "--chain"], ["--chain", "MESH"]),
])
def test_options_that_do_not_apply_are_refused(argv, words, capsys, tmp_path, monkeypatch):
    from fivelink_drake import cli
    monkeypatch.chdir(tmp_path)
    code = cli.main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    for word in words:
        assert word in err[0], (word, err)
