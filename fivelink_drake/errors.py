"""The user's mistakes and the user's Ctrl-C: what the command line reports in one line.

`UserError` is a bad input (a wrong parameter, a corrupt or foreign file, an unknown controller):
the command line prints its message as one line and exits with status 2. Every exception that
is not a `UserError` (nor an `OSError` naming a file) is a bug of the package: its traceback is
shown with `BUG_LINE` (exit status 1), so that an internal error never reads as the user's.
`UserError` derives from `ValueError`, so code that catches ValueError keeps catching the
package's input errors (`ModelFileError`, `ControllerSetError`, `ArtifactError`, ...).

`children_spared_sigint` starts worker processes that never see Ctrl-C: a terminal sends SIGINT
to the whole process group, and a worker interrupted while importing (pydrake, numba) or
computing printed its own traceback or died half-initialised; only the parent handles it (ends
its workers, prints ``fivelink: interrupted``, exit status 130).
"""
from __future__ import annotations

import contextlib
import signal
import sys
import threading

BUG_LINE = ("fivelink: this is a bug in fivelink-drake, not a mistake in your input: please report it as an "
            "issue of the fivelink-drake project, with the command you ran and the traceback above")


class UserError(ValueError):
    """A bad input, reported as one line naming the problem and its fix (CLI exit status 2)."""


def is_interrupt(err: BaseException) -> bool:
    """Whether `err` is a KeyboardInterrupt or was raised while handling one (an import that a
    Ctrl-C broke ends in ``ImportError: initialization failed``)."""
    seen = set()
    while err is not None and id(err) not in seen:
        if isinstance(err, KeyboardInterrupt):
            return True
        seen.add(id(err))
        err = err.__cause__ or err.__context__
    return False


def redeliver_swallowed_interrupts():
    """A Ctrl-C that lands in Python code called back from C that swallows exceptions (ctypes
    callbacks: llvmlite's, while numba compiles; ``__del__``) is printed as "Exception ignored
    ..." and lost: the command went on as if never interrupted. From this call on, such a
    KeyboardInterrupt is delivered again to the main thread (`_thread.interrupt_main`, from a
    thread, 10 ms later; again if a callback swallows that one too), where the command handles
    it; other unraisable exceptions are printed as before."""
    previous = sys.unraisablehook
    if getattr(previous, "redelivers", False):  # already installed (`cli.main` run again in one process)
        return

    def hook(unraisable):
        if isinstance(unraisable.exc_value, KeyboardInterrupt):  # from another thread, once this hook returned
            threading.Thread(target=_interrupt_main_soon, daemon=True).start()
        else:
            previous(unraisable)
    hook.redelivers = True
    sys.unraisablehook = hook


def _interrupt_main_soon(delay_s: float = 0.01):
    import _thread
    import time
    time.sleep(delay_s)  # the main thread leaves the callback (else it would swallow this one too)
    _thread.interrupt_main()


def interrupt_handled():
    """Tell CPython that the KeyboardInterrupt was handled. When the Ctrl-C lands while an
    extension runs Python code through ``PyRun_String`` (imports of compiled packages do), CPython
    sets its flag ``_Py_UnhandledKeyboardInterrupt`` even though the exception is caught later,
    and at exit kills the process with SIGINT instead of returning its exit status (130); the
    flag is cleared here (nothing happens where it does not exist). Objects the interrupt left
    half-built (llvmlite's, mid-compilation) may fail in their destructors as the process ends;
    those messages ("Exception ignored in ...") are not printed."""
    sys.unraisablehook = _quiet
    try:
        import ctypes
        ctypes.c_int.in_dll(ctypes.pythonapi, "_Py_UnhandledKeyboardInterrupt").value = 0
    except (ImportError, AttributeError, ValueError, OSError):
        pass


def _quiet(unraisable):
    """An unraisable exception after an interrupt: dropped (see `interrupt_handled`)."""


@contextlib.contextmanager
def children_spared_sigint():
    """Processes (and threads) started inside start with SIGINT blocked, so a Ctrl-C reaches only
    this process: the signal mask is inherited through fork and exec (`multiprocessing`'s fork
    and spawn), and Python never unblocks it. Here a SIGINT sent meanwhile stays pending and
    is delivered (KeyboardInterrupt) as the block ends. Off the main thread, or where
    `pthread_sigmask` is missing, nothing changes."""
    if not hasattr(signal, "pthread_sigmask") or threading.current_thread() is not threading.main_thread():
        yield
        return
    before = signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})
    try:
        yield
    finally:
        signal.pthread_sigmask(signal.SIG_SETMASK, before)


# --- Ctrl-C before and after the command's own handling (`cli.main`): the package's first
# statements (fivelink_drake/__init__.py, which may import nothing before them)
from . import _end_now as end_now, _started_as_command as started_as_command  # noqa: E402,F401
