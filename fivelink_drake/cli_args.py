"""Argument parsing helpers of the ``fivelink`` command: types, path checks, help, errors.

Every bad input ends in one line on stderr, ``fivelink <command>: error: …`` (argparse) or
``fivelink: error: …`` (checks run by the subcommands), that names the option, the value, the
allowed range and the fix, with exit status 2 (`EXIT_BAD_INPUT`). The package's own ValueErrors
(accuracy, slopes, states, seeds, mesh configs) are translated by `blame`, which prefixes the
option they belong to.
"""
from __future__ import annotations

import argparse
import contextlib
import math
import os
from importlib import metadata
from pathlib import Path

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
EXIT_CODES = ("exit status: 0 ok; 1 the walker fell or a check failed; 2 bad input "
              "(one line 'fivelink: error: ...' on stderr)")


class CliError(Exception):
    """A bad input found by a subcommand; its message is printed as one line (exit 2)."""


class HelpFormatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """Keeps descriptions and epilogs as written and shows every option's default, except
    for flags and options whose default is None (their help says what happens instead)."""

    def _get_help_string(self, action):
        if any(action.default is v for v in (None, False, argparse.SUPPRESS)) or "%(default)" in (action.help or ""):
            return action.help
        return super()._get_help_string(action)


class Parser(argparse.ArgumentParser):
    """argparse with `HelpFormatter` and one-line errors (no usage block), exit status 2."""

    def __init__(self, *args, **kwargs):
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)

    def error(self, message):
        self.exit(EXIT_BAD_INPUT, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def version() -> str:
    """The installed package's version (package metadata), or 'unknown' when not installed."""
    try:
        return metadata.version("fivelink-drake")
    except metadata.PackageNotFoundError:
        return "unknown"


def integer(low: int):
    """An argparse type: an integer >= low."""
    def parse(text):
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer: give an integer >= {low}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"{value} is below the allowed minimum: give an integer >= {low}")
        return value
    parse.__name__ = f"integer >= {low}"
    return parse


def number(low: float = -math.inf, high: float = math.inf, unit: str = ""):
    """An argparse type: a finite float within [low, high]."""
    bounded = math.isfinite(low) or math.isfinite(high)
    wanted = f"a number in [{low:g}, {high:g}]{' ' + unit if unit else ''}" if bounded else "a finite number"

    def parse(text):
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number: give {wanted}") from None
        if not (math.isfinite(value) and low <= value <= high):
            raise argparse.ArgumentTypeError(f"{text} is outside the allowed range: give {wanted}")
        return value
    parse.__name__ = wanted
    return parse


@contextlib.contextmanager
def blame(option: str, value):
    """Re-raise a ValueError from the package as a `CliError` naming the option and value."""
    try:
        yield
    except ValueError as err:
        raise CliError(f"{option} {value}: {err}") from None


def output_file(option: str, path, suffixes=()) -> Path:
    """Check, before any long work, that a file can be written at `path` (missing folders are
    created when it is written); `suffixes`, if given, are the allowed extensions."""
    path = Path(path)
    if suffixes and path.suffix.lower() not in suffixes:
        raise CliError(f"{option} {path}: unsupported extension {path.suffix or '(none)'!r}; "
                       f"use one of {', '.join(suffixes)}")
    if path.is_dir():
        raise CliError(f"{option} {path}: is a directory; give a file name, e.g. {path / 'out'}{''.join(suffixes[:1])}")
    _writable_ancestor(option, path.parent)
    return path


def output_dir(option: str, path) -> Path:
    """Check, before any long work, that `path` is or can be made a writable directory."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise CliError(f"{option} {path}: exists and is not a directory; give a directory name")
    _writable_ancestor(option, path)
    return path


def _writable_ancestor(option: str, folder: Path):
    folder = folder if str(folder) else Path(".")
    probe = folder
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise CliError(f"{option}: cannot create folder {folder}: {probe} is a file, not a directory")
    if not os.access(probe, os.W_OK | os.X_OK):
        raise CliError(f"{option}: folder {probe} is not writable; choose another location")


def add_model_option(parser):
    """--model NAME|FILE: the model file every simulation of the command uses."""
    parser.add_argument("--model", default=None, metavar="NAME|FILE",
                        help="model file: a name in models/ (literal, ...) or a path to a .toml "
                             "(default: the mesh's model for a mesh command, else literal)")


def load_model_option(args):
    """The `model.spec.ModelSpec` of --model (literal when not given); CliError naming it."""
    from .model.spec import DEFAULT_MODEL, ModelFileError, load_model
    try:
        return load_model(getattr(args, "model", None) or DEFAULT_MODEL)
    except ModelFileError as err:
        raise CliError(f"--model {args.model}: {err}") from None
