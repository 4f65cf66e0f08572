"""The ``fivelink`` command line: parsing and printing only; the work lives in the package.

One module per subcommand, each with ``add(sub)`` (its parser) and ``run(args)`` (its work):
``walk`` (simulate and log a walk; playback HTML and plots), ``step`` (the step-to-step map on
a file of rows), ``mesh`` and ``mesh-info`` (`mesh`), ``analyze`` (a question on a mesh's
chain), ``montecarlo`` (the same question by full simulation, or on the chain), ``validate``
(the chain against simulation on many cases), ``safety`` (safe sets for bounded slopes),
``report`` (the paper's results on one page), ``sensitivity`` (elasticities to the model's
parameters). Shared options (``--model``, ``--controllers``: every subcommand) are defined once in
`options`; argument types, path checks and
one-line errors in `args`: bad input (an `errors.UserError`) ends with one line ``fivelink:
error: …`` on stderr and exit status 2; a Ctrl-C with ``fivelink: interrupted`` and status 130;
any other exception is a bug: its traceback and `errors.BUG_LINE`, status 1.
"""
from __future__ import annotations

import logging
import os
import signal
import sys
import traceback

from ..errors import BUG_LINE, UserError, interrupt_handled, is_interrupt, redeliver_swallowed_interrupts
from ..errors import end_now as _end_now, started_as_command as _started_as_command
from .args import EXIT_BAD_INPUT, EXIT_CODES, EXIT_FAILED, Parser, add_model_option, version
from .options import add_controllers_option
from .meshes import resolve_aliases
from .progress import PlainProgress

DESCRIPTION = """\
Simulate the five-link planar biped of Saglam & Byl (ICRA 2013) walking on rough terrain with
its two sliding-mode controllers, and estimate how many steps it takes before it falls.
Start with `fivelink walk --help`. Angles are in degrees at the command line and in files
(radians inside the Python API).
"""
EPILOG = f"""\
examples:
  fivelink walk --controller 1 --steps 8 --html out/walk.html --plots out/plots
  fivelink walk --help

{EXIT_CODES}
"""
COMMANDS = ("walk", "step", "mesh", "analyze", "montecarlo", "validate", "safety", "report", "sensitivity", "design")


def build_parser() -> Parser:
    """The parser of every subcommand (also read by the docs' CLI reference)."""
    from importlib import import_module
    parser = Parser(prog="fivelink", description=DESCRIPTION, epilog=EPILOG)
    parser.add_argument("--version", action="version", version=f"fivelink-drake {version()}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in COMMANDS:
        import_module(f".{name}", __name__).add(sub)
    for name in sub.choices:
        add_model_option(sub.choices[name])
        add_controllers_option(sub.choices[name])
    return parser


TRACKER_QUIET = "ignore:resource_tracker:UserWarning"


def main(argv=None) -> int:
    """Run one subcommand; the exit status (`args.EXIT_CODES`)."""
    logging.getLogger("drake").addFilter(_not_interrupt)
    # multiprocessing's resource tracker (a process of its own, started with this environment)
    # warns at exit about the semaphores of a pool ended by Ctrl-C, after `fivelink: interrupted`:
    # it cleans them up itself, so that warning is not the user's business
    os.environ.setdefault("PYTHONWARNINGS", TRACKER_QUIET)
    stderr = sys.stderr
    if not _isatty(stderr):  # a log or a pipe: progress bars as a plain line every ~10 s
        sys.stderr = PlainProgress(stderr)
    try:
        code = _main(argv)
    finally:
        sys.stderr = stderr
        if _started_as_command():  # the work is over: a Ctrl-C now must not kill the exit (status -2)
            signal.signal(signal.SIGINT, _end_now)
    if code == 130 and _started_as_command():
        # interrupted: the workers are ended and the line printed. Objects the interrupt left
        # half-built (llvmlite's, mid-compilation) can crash in their destructors as the
        # interpreter finalizes (SIGSEGV, status -11): the process ends here instead
        _end_now(None, None, line=False)
    return code


def _main(argv) -> int:
    try:
        if _started_as_command():  # from here a Ctrl-C is handled below (before: `errors.end_now`)
            signal.signal(signal.SIGINT, signal.default_int_handler)
        redeliver_swallowed_interrupts()
        return _run(argv)
    except BrokenPipeError:  # the reader went away (`| head`): end quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except KeyboardInterrupt:
        _interrupted()
        return 130
    except (UserError, OSError) as err:  # OSError: a file named by the user that cannot be read or written
        print(f"fivelink: error: {err}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as err:
        if is_interrupt(err):  # e.g. an import a Ctrl-C broke (``ImportError: initialization failed``)
            _interrupted()
            return 130
        traceback.print_exc()
        print(BUG_LINE, file=sys.stderr)
        return EXIT_FAILED


def _not_interrupt(record) -> bool:
    """pydrake logs a Ctrl-C during its import as CRITICAL ("Could not initialize pydrake:
    KeyboardInterrupt"); the interrupt is reported once, by `_interrupted`."""
    return "KeyboardInterrupt" not in record.getMessage()


def _interrupted():
    """`fivelink: interrupted` on a line of its own: open progress bars are closed (which ends
    their line) and, on a terminal, the echoed ^C is followed by a newline."""
    interrupt_handled()
    closed = 0
    tqdm = sys.modules.get("tqdm")
    if tqdm is not None:
        for bar in list(getattr(tqdm.tqdm, "_instances", ())):
            closed += not bar.disable
            try:
                bar.close()
            except Exception:  # a bar half torn down by the interrupt: its line is ended below
                closed = 0
    try:
        sys.stdout.flush()
    except (OSError, ValueError):
        pass
    fresh = "" if closed or not _isatty(sys.stderr) else "\n"
    print(f"{fresh}fivelink: interrupted", file=sys.stderr)


def _isatty(stream) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


def _run(argv) -> int:
    """Parse and run; stdout is flushed here so that a closed pipe is seen by `main`."""
    try:
        args = build_parser().parse_args(argv)
    except SystemExit as stop:  # --help, --version or a usage error (already printed)
        sys.stdout.flush()
        return stop.code if isinstance(stop.code, int) else EXIT_BAD_INPUT
    resolve_aliases(args)
    code = args.func(args)
    sys.stdout.flush()
    return code


