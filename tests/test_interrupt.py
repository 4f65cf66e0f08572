"""Ctrl-C during the commands that run worker processes: `report` (forked Fig. 9 children) and
`validate` (a pool of spawned workers). A terminal's Ctrl-C sends SIGINT to the whole process
group; the command must end within 5 s with the one line ``fivelink: interrupted`` and exit
status 130, no traceback from the parent or a worker, and no worker left running.

The signal is sent at several moments: as the first worker appears (workers still importing),
and later while they compute; each command is run a few times.
"""
import os
import signal
import subprocess
import sys
import time

import psutil
import pytest

pytestmark = pytest.mark.skipif(sys.platform == "win32", reason="POSIX process groups and signals")


def _alive(procs):
    alive = []
    for p in procs:
        try:
            if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                alive.append(p)
        except psutil.NoSuchProcess:
            pass
    return alive


def _interrupt(args, after_first_worker_s, tmp_path, wait_workers_s=90):
    """Start `fivelink ARGS` in its own process group, send SIGINT to the group
    `after_first_worker_s` after its first child process appeared; (exit status, seconds from
    the signal to the exit, stderr, the children seen, those still alive 3 s after the exit)."""
    err_path = tmp_path / f"stderr-{time.monotonic_ns()}"
    with open(err_path, "wb") as err:
        # a launcher that ignores SIGINT (GNU time, nohup) would pass that on: restore the default
        proc = subprocess.Popen([sys.executable, "-m", "fivelink_drake.cli", *args], stdin=subprocess.DEVNULL,
                                stdout=subprocess.DEVNULL, stderr=err, start_new_session=True,
                                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    parent, seen, first = psutil.Process(proc.pid), {}, None
    try:
        t0 = time.monotonic()
        while proc.poll() is None and time.monotonic() - t0 < wait_workers_s:
            with _suppressed():
                for child in parent.children(recursive=True):
                    seen.setdefault(child.pid, child)
            if seen and first is None:
                first = time.monotonic()
            if first is not None and time.monotonic() - first >= after_first_worker_s:
                break
            time.sleep(0.02)
        assert proc.poll() is None, f"{args} ended before the interrupt: {err_path.read_text()[-2000:]}"
        assert seen, f"{args}: no worker process within {wait_workers_s} s"
        sent = time.monotonic()
        os.killpg(proc.pid, signal.SIGINT)
        while proc.poll() is None and time.monotonic() - sent < 10:
            with _suppressed():
                for child in parent.children(recursive=True):
                    seen.setdefault(child.pid, child)
            time.sleep(0.02)
        took = time.monotonic() - sent
        code = proc.poll()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
    deadline = time.monotonic() + 3
    while _alive(seen.values()) and time.monotonic() < deadline:
        time.sleep(0.05)
    left = _alive(seen.values())
    for p in left:  # do not leave them to the machine
        with _suppressed():
            p.kill()
    return code, took, err_path.read_text(), seen, left


class _suppressed:
    def __enter__(self):
        return self

    def __exit__(self, kind, value, tb):
        return kind is not None and issubclass(kind, (psutil.NoSuchProcess, psutil.AccessDenied))


def _check(args, moments, tmp_path):
    for after in moments:
        code, took, err, seen, left = _interrupt(args, after, tmp_path)
        what = f"{args[0]}, SIGINT {after} s after the first worker: exit {code} after {took:.1f} s\n{err[-3000:]}"
        assert code == 130, what
        assert took < 5, what
        assert "Traceback" not in err and "Error" not in err and "Process " not in err, what
        lines = err.strip().splitlines()
        assert lines[-1] == "fivelink: interrupted" and err.count("fivelink: interrupted") == 1, what
        assert not left, f"{what}\nworkers left running: {[p.pid for p in left]}"


def test_ctrl_c_during_report_ends_its_forked_workers(ci_mesh, tmp_path):
    _check(["report", str(ci_mesh), "--out", str(tmp_path / "report")], (0.0, 0.7, 2.5), tmp_path)


def test_ctrl_c_during_validate_ends_its_spawned_workers(ci_mesh, tmp_path):
    _check(["validate", str(ci_mesh), "--out", str(tmp_path / "validate"), "--workers", "2"], (0.0, 1.0, 4.0),
           tmp_path)
