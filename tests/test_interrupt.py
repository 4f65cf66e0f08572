"""Ctrl-C during the commands that run worker processes: `report` (forked Fig. 9 children) and
`validate` (a pool of spawned workers). A terminal's Ctrl-C sends SIGINT to the whole process
group; the command must end within 5 s with the one line ``fivelink: interrupted`` and exit
status 130, no traceback from the parent or a worker, and no worker left running.

The signal is sent at a few moments: as the first worker appears (workers still importing), and
later while they compute. The harness is ``scripts/interrupt_trials.py``'s (`run_once`,
`problems`), which measures the same promise at random moments of every long command, 20 tries
each (docs/cli.md, "Ctrl-C"); this test stays small (CI time).
"""
import importlib.util
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX process groups and signals")

_spec = importlib.util.spec_from_file_location(
    "interrupt_trials", Path(__file__).resolve().parents[1] / "scripts" / "interrupt_trials.py")
trials = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(trials)


def _check(args, moments, tmp_path):
    for after in moments:
        res = trials.run_once(args, after, tmp_path / f"stderr-{after}", after_first_worker=True)
        what = (f"{args[0]}, SIGINT {after} s after the first worker: exit {res['code']} after {res['took_s']} s, "
                f"{res['children']} children seen\n{res['stderr'][-3000:]}")
        assert res["sent"], f"{args[0]} ended (or started no worker) before the interrupt: {what}"
        assert res["children"], what
        assert not trials.problems(res), f"{trials.problems(res)}: {what}"


def test_ctrl_c_during_report_ends_its_forked_workers(ci_mesh, tmp_path):
    _check(["report", str(ci_mesh), "--out", str(tmp_path / "report")], (0.0, 0.7, 2.5), tmp_path)


def test_ctrl_c_during_validate_ends_its_spawned_workers(ci_mesh, tmp_path):
    _check(["validate", str(ci_mesh), "--out", str(tmp_path / "validate"), "--workers", "2"], (0.0, 1.0, 4.0),
           tmp_path)


def test_a_try_that_breaks_the_promise_is_reported():
    """The harness's verdict can fail: each broken promise is named."""
    ok = {"code": 130, "took_s": 0.4, "left": [], "stderr": "progress\nfivelink: interrupted\n"}
    assert trials.problems(ok) == []
    assert trials.problems({**ok, "code": -11}) == ["exit -11"]
    assert trials.problems({**ok, "stderr": "Traceback (most recent call last):\nfivelink: interrupted\n"}) == \
        ["traceback"]
    assert trials.problems({**ok, "stderr": "fivelink: interrupted\nException ignored in ...\n"}) == \
        ["traceback", "not the one line"]
    assert trials.problems({**ok, "stderr": "fivelink: interrupted\nfivelink: interrupted\n"}) == ["not the one line"]
    assert trials.problems({**ok, "took_s": 6.0}) == ["took 6.0 s"]
    assert trials.problems({**ok, "left": [123]}) == ["1 left running"]
