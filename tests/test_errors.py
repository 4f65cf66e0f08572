"""User errors and bugs are told apart (issue 32, deliverable 6): a bad input is an
`errors.UserError` (one line, exit status 2); any other exception is a bug of the package, shown
with its traceback and a line saying so and where to report it (exit status 1); an import broken
by a Ctrl-C is an interrupt (130), not a bug."""
import sys

import pytest

from fivelink_drake import cli
from fivelink_drake.errors import BUG_LINE, UserError, is_interrupt


def test_the_packages_input_errors_are_user_errors():
    from fivelink_drake.analysis.mesh.artifact import ArtifactError
    from fivelink_drake.cli.args import CliError
    from fivelink_drake.control.sets import ControllerSetError
    from fivelink_drake.model.spec import ModelFileError
    for kind in (ArtifactError, CliError, ControllerSetError, ModelFileError):
        assert issubclass(kind, UserError), kind
    assert issubclass(UserError, ValueError)  # callers catching ValueError still catch them


def _main_raising(monkeypatch, capsys, error):
    from fivelink_drake.cli import walk

    def broken(args):
        raise error
    monkeypatch.setattr(walk, "run", broken)  # read by walk.add when the parser is built
    code = cli.main(["walk", "--steps", "1"])
    return code, capsys.readouterr().err


def test_an_internal_value_error_is_a_bug_with_its_traceback(monkeypatch, capsys):
    code, err = _main_raising(monkeypatch, capsys, ValueError("index 7 is out of bounds for axis 0"))
    assert code == 1, err
    assert "Traceback (most recent call last)" in err and "ValueError: index 7 is out of bounds" in err
    assert err.strip().endswith(BUG_LINE) and "report it" in BUG_LINE
    assert "fivelink: error:" not in err  # not dressed up as the user's mistake


@pytest.mark.parametrize("error", [KeyError("q9"), RuntimeError("solver diverged"), ZeroDivisionError()])
def test_any_other_exception_is_a_bug_too(monkeypatch, capsys, error):
    code, err = _main_raising(monkeypatch, capsys, error)
    assert code == 1 and "Traceback" in err and BUG_LINE in err, err


def test_a_user_error_is_one_line_and_exit_2(monkeypatch, capsys):
    from fivelink_drake.control.sets import ControllerSetError
    code, err = _main_raising(monkeypatch, capsys, ControllerSetError("unknown controller c9: choose c1..c4"))
    assert code == 2 and err == "fivelink: error: unknown controller c9: choose c1..c4\n", err


def test_an_import_broken_by_ctrl_c_is_an_interrupt(monkeypatch, capsys):
    try:
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt:
            raise ImportError("initialization failed")
    except ImportError as err:
        broken = err
    assert is_interrupt(broken) and not is_interrupt(ImportError("no module named x"))
    code, err = _main_raising(monkeypatch, capsys, broken)
    assert code == 130 and err.strip() == "fivelink: interrupted" and "Traceback" not in err, err


def test_pydrakes_log_of_an_interrupted_import_is_not_printed(monkeypatch, capsys):
    import logging
    code, err = _main_raising(monkeypatch, capsys, KeyboardInterrupt())
    logging.getLogger("drake").critical("Could not initialize pydrake: KeyboardInterrupt")
    err += capsys.readouterr().err
    assert code == 130 and "Could not initialize" not in err, err


def test_a_handled_interrupt_clears_cpythons_unhandled_flag():
    """Else CPython kills itself with SIGINT at exit (status -2, not 130) when the Ctrl-C came
    while an extension ran code through PyRun_String."""
    ctypes = pytest.importorskip("ctypes")
    from fivelink_drake.errors import interrupt_handled
    try:
        flag = ctypes.c_int.in_dll(ctypes.pythonapi, "_Py_UnhandledKeyboardInterrupt")
    except ValueError:
        pytest.skip("not CPython's flag here")
    flag.value = 1
    interrupt_handled()
    assert flag.value == 0


def test_an_interrupt_that_a_ctypes_callback_swallowed_is_delivered_again(monkeypatch):
    """A Ctrl-C landing in Python code called back from C (llvmlite's callbacks while numba
    compiles) is "Exception ignored" by ctypes: after `redeliver_swallowed_interrupts` the main
    thread receives it again (the interrupt was lost: `report` went on, issue 33's trials)."""
    import ctypes
    import time

    from fivelink_drake.errors import redeliver_swallowed_interrupts
    monkeypatch.setattr(sys, "unraisablehook", sys.__unraisablehook__)
    redeliver_swallowed_interrupts()

    def body():
        raise KeyboardInterrupt

    callback = ctypes.CFUNCTYPE(None)(body)
    with pytest.raises(KeyboardInterrupt):
        callback()  # ctypes swallows it here
        for _ in range(200):
            time.sleep(0.005)
