"""Argument parsing helpers of the ``fivelink`` command: types, path checks, help, errors.

Every bad input ends in one line on stderr, ``fivelink <command>: error: …`` (argparse) or
``fivelink: error: …`` (checks run by the subcommands), that names the option, the value, the
allowed range and the fix, with exit status 2 (`EXIT_BAD_INPUT`). The package's input errors
are `errors.UserError`s; a ValueError the package raises on a value the user gave (accuracy,
slopes, states, seeds, mesh configs) is translated by `blame`, which prefixes the option it
belongs to. Any other exception is a bug (`errors.BUG_LINE`, exit status 1).
"""
from __future__ import annotations

import argparse
import contextlib
import errno
import math
import os
import tempfile
from importlib import metadata
from pathlib import Path

from ..errors import UserError

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
EXIT_CODES = ("exit status: 0 ok; 1 the walker fell or a check failed (or a bug: its traceback is shown); "
              "2 bad input (one line 'fivelink: error: ...' on stderr); 130 interrupted (Ctrl-C)")


class CliError(UserError):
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

    def parse_args(self, args=None, namespace=None):
        """As argparse, but an unknown option is reported by the subcommand it was given to
        (`fivelink analyze: error: ... (see fivelink analyze --help)`), not by `fivelink`."""
        namespace, extras = self.parse_known_args(args, namespace)
        if extras:
            parser = self._chosen(namespace)
            hint = ""
            positional = {a.dest for a in parser._actions if not a.option_strings}
            if "mesh" in positional and any(e == "--mesh" or e.startswith("--mesh=") for e in extras):
                hint = f"; the mesh is a positional argument: {parser.prog} MESH"
            parser.error(f"unrecognized arguments: {' '.join(extras)}{hint}")
        return namespace

    def _chosen(self, namespace) -> "argparse.ArgumentParser":
        """The (sub)parser of the subcommand named in `namespace` (self without one)."""
        for action in self._actions:
            if isinstance(action, argparse._SubParsersAction):
                chosen = action.choices.get(getattr(namespace, action.dest, None) or "")
                if chosen is not None:
                    return chosen._chosen(namespace) if isinstance(chosen, Parser) else chosen
        return self


def version() -> str:
    """The installed package's version (package metadata), or 'unknown' when not installed."""
    try:
        return metadata.version("fivelink-drake")
    except metadata.PackageNotFoundError:
        return "unknown"


def integer(low: int, high: int | None = None):
    """An argparse type: an integer >= low (and <= high when given)."""
    wanted = f"an integer >= {low}" + ("" if high is None else f" and <= {high:,}")

    def parse(text):
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not an integer: give {wanted}") from None
        if value < low:
            raise argparse.ArgumentTypeError(f"{value} is below the allowed minimum: give {wanted}")
        if high is not None and value > high:
            raise argparse.ArgumentTypeError(f"{value:,} is above the allowed maximum: give {wanted}")
        return value
    parse.__name__ = wanted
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
def blame(option: str, value=None):
    """Re-raise a ValueError from the package, raised on the value the user gave, as a `CliError`
    naming the option (and the value, unless None: the message names it already). Only around
    the call that reads or checks that value: a ValueError elsewhere is a bug."""
    try:
        yield
    except ValueError as err:
        raise CliError(f"{option}{'' if value is None else ' ' + str(value)}: {err}") from None


def output_file(option: str, path, suffixes=()) -> Path:
    """Check, before any long work, that a file can be written at `path` (missing folders are
    created when it is written); `suffixes`, if given, are the allowed extensions."""
    path = Path(path)
    if path.is_dir():
        raise CliError(f"{option} {path}: is a directory; give a file name, e.g. {path / 'out'}{''.join(suffixes[:1])}")
    if suffixes and path.suffix.lower() not in suffixes:
        raise CliError(f"{option} {path}: unsupported extension {path.suffix or '(none)'!r}; "
                       f"use one of {', '.join(suffixes)}")
    _check_folder(option, path, path.parent)
    if path.exists() and not os.access(path, os.W_OK):
        raise CliError(f"{option} {path}: the file exists and is not writable; choose another location")
    return path


def output_dir(option: str, path) -> Path:
    """Check, before any long work, that `path` is or can be made a writable directory."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise CliError(f"{option} {path}: exists and is not a directory; give a directory name")
    _check_folder(option, path, path)
    return path


def _check_folder(option: str, path: Path, folder: Path):
    """Try it: create the missing folders down to `folder` and a file in it, then remove what
    was created (the writer creates the folders again). Permission bits alone cannot tell
    (root passes `os.access` everywhere; /proc or a read-only mount refuse anyway)."""
    folder = folder if str(folder) else Path(".")
    missing, probe = [], folder
    while not probe.exists():
        missing.append(probe)
        probe = probe.parent
    if not probe.is_dir():
        raise CliError(f"{option} {path}: cannot create folder {folder}: {probe} is a file, not a directory")
    created = []
    try:
        for step in reversed(missing):
            try:
                step.mkdir()
            except FileExistsError:
                continue
            except OSError as err:
                raise CliError(f"{option} {path}: cannot create folder {step} ({_reason(err)}); "
                               "choose another location") from None
            created.append(step)
        try:
            fd, name = tempfile.mkstemp(dir=folder, prefix=".fivelink-probe-")
        except OSError as err:
            raise CliError(f"{option} {path}: cannot write in folder {folder} ({_reason(err)}); "
                           "choose another location") from None
        os.close(fd)
        os.unlink(name)
    finally:
        for step in reversed(created):
            with contextlib.suppress(OSError):
                step.rmdir()


def _reason(err: OSError) -> str:
    """Why the system refused, in words (ENOENT where the parent exists: /proc and the like)."""
    if err.errno == errno.ENOENT:
        return "the file system there does not allow it"
    return (err.strerror or str(err)).lower()


def show_progress(args) -> bool:
    """Progress unless --quiet: bars on a terminal; into a file or a pipe, `cli.main` has made
    stderr a `progress.PlainProgress`, which writes a plain line every ~10 s instead."""
    return not getattr(args, "quiet", False)


def finite(value, spec: str = ".4g", otherwise: str = "n/a") -> str:
    """`value` formatted with `spec`, or the words `otherwise` when it is nan or infinite (text
    output never prints nan or inf; each caller says what they mean)."""
    try:
        ok = math.isfinite(value)
    except TypeError:
        ok = False
    return format(value, spec) if ok else otherwise


def add_model_option(parser):
    """--model NAME|FILE: the model file every simulation of the command uses."""
    from ..model.spec import available_models
    parser.add_argument("--model", default=None, metavar="NAME|FILE",
                        help=f"model file: a name ({', '.join(available_models())}) or a path to a .toml "
                             "(default: the mesh's model for a mesh command, else literal)")


def load_model_option(args):
    """The `model.spec.ModelSpec` of --model (literal when not given); CliError naming it."""
    from ..model.spec import DEFAULT_MODEL, ModelFileError, load_model
    try:
        return load_model(getattr(args, "model", None) or DEFAULT_MODEL)
    except ModelFileError as err:
        raise CliError(f"--model {args.model}: {err}") from None
