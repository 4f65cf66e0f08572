"""Ctrl-C at random moments of every long command: issue 33's target, measured.

    python scripts/interrupt_trials.py MESH [--tries 20] [--seed 0] [--window 12] [--out out/interrupt]
                                       [--commands report,validate,...]

A terminal's Ctrl-C sends SIGINT to the whole foreground process group. Each try starts
``fivelink ARGS`` in a new session (its own process group), sends SIGINT to that group at a
moment drawn uniformly in [0, WINDOW] s after the start (seeded: ``numpy.random.default_rng([seed,
command's index, try])``), and checks what the docs promise (docs/cli.md, "Ctrl-C"):

* exit status 130;
* the last line of stderr is ``fivelink: interrupted``, printed once, and no traceback (nor
  ``Error``, ``Exception ignored``, ``Fatal Python``, a worker's ``Process ...``: `NOISE`);
* at most 5 s from the signal to the exit;
* no process of the group (a worker, a forked child) alive 3 s after the exit (every
  descendant seen while it ran, and a /proc scan of the process group).

A try in which the command finished before its moment is not a try of the interrupt: it is
counted apart ("finished first") and another moment is drawn, at most TRIES more times.
``--after-first-worker`` counts the moment from the first child process instead (the workers
importing, then computing), for the commands that start any.
Writes OUT/trials.json (every try) and OUT/trials.md (the command x tries table) and prints
the table. ``tests/test_interrupt.py`` reuses `run_once` and `problems` for its few moments.
"""
from __future__ import annotations

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import psutil

LINE = "fivelink: interrupted"
NOISE = r"Traceback|Error|Exception ignored|Fatal Python|^Process "  # a traceback, a worker's, or Python's own
LIMIT_S = 5.0   # the promise: exit within this long after the signal
LINGER_S = 3.0  # a process of the group still alive this long after the exit is "left running"


def commands(mesh: str, out: str) -> dict:
    """The long commands, each sized to outlast the window (name: argv after ``fivelink``),
    writing under `out` (a fresh folder per try: an interrupted mesh or design leaves its
    checkpoint, which the next run would be asked to --resume)."""
    return {"report": ["report", mesh, "--out", f"{out}/report"],
            "validate": ["validate", mesh, "--out", f"{out}/validate", "--workers", "2"],
            "mesh": ["mesh", "--config", "c1", "--out", f"{out}/mesh.npz"],
            "montecarlo": ["montecarlo", mesh, "--executor", "process", "--workers", "2", "--lives", "4000",
                           "--max-steps", "100000"],
            "design": ["design", "--executor", "process", "--workers", "2", "--out", f"{out}/design/d.toml"],
            "sensitivity": ["sensitivity", "--all", "--lives", "2000"],
            "walk": ["walk", "--steps", "500", "--log", f"{out}/walk.json"]}


class _gone:
    """Ignore a process that ended (or cannot be read) while it is looked at."""

    def __enter__(self):
        return self

    def __exit__(self, kind, value, tb):
        return kind is not None and issubclass(kind, (psutil.NoSuchProcess, psutil.AccessDenied, ProcessLookupError))


def _alive(procs) -> list:
    alive = []
    for p in procs:
        with _gone():
            if p.is_running() and p.status() != psutil.STATUS_ZOMBIE:
                alive.append(p)
    return alive


def _group(pgid: int) -> list:
    """Every live process of process group `pgid` (a /proc scan: orphans re-parented to init too)."""
    found = []
    for p in psutil.process_iter():
        with _gone():
            if os.getpgid(p.pid) == pgid and p.status() != psutil.STATUS_ZOMBIE:
                found.append(p)
    return found


def _watch(parent, seen: dict):
    with _gone():
        for child in parent.children(recursive=True):
            seen.setdefault(child.pid, child)


def run_once(args, at_s: float, stderr_path, after_first_worker: bool = False, wait_s: float = 90.0) -> dict:
    """Start ``fivelink ARGS`` in its own process group and SIGINT the group `at_s` seconds after
    the start (or after its first child process appeared, `after_first_worker`).

    Returns
    -------
    dict
        ``sent`` (False: the command ended first, or no worker within `wait_s`), ``code``,
        ``took_s`` (signal to exit), ``stderr``, ``children`` (how many seen), ``left`` (pids of
        the group or of those children alive `LINGER_S` after the exit; they are then killed).
    """
    with open(stderr_path, "wb") as err:
        # a launcher that ignores SIGINT (GNU time, nohup) would pass that on: restore the default
        proc = subprocess.Popen([sys.executable, "-m", "fivelink_drake.cli", *args], stdin=subprocess.DEVNULL,
                                stdout=subprocess.DEVNULL, stderr=err, start_new_session=True,
                                preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    parent, seen, start = psutil.Process(proc.pid), {}, time.monotonic()
    clock = None if after_first_worker else start  # the moment counts from here
    sent, took = False, None
    try:
        while proc.poll() is None and time.monotonic() - start < wait_s:
            _watch(parent, seen)
            if clock is None and seen:
                clock = time.monotonic()
            if clock is not None and time.monotonic() - clock >= at_s:
                break
            time.sleep(0.02)
        if proc.poll() is None and clock is not None:
            sent_at = time.monotonic()
            os.killpg(proc.pid, signal.SIGINT)
            sent = True
            while proc.poll() is None and time.monotonic() - sent_at < 2 * LIMIT_S:
                _watch(parent, seen)
                time.sleep(0.02)
            took = time.monotonic() - sent_at
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    deadline = time.monotonic() + LINGER_S
    while (_alive(seen.values()) or _group(proc.pid)) and time.monotonic() < deadline:
        time.sleep(0.05)
    left = {p.pid: p for p in _alive(seen.values()) + _group(proc.pid)}
    for p in left.values():  # do not leave them to the machine
        with _gone():
            p.kill()
    return {"sent": sent, "code": proc.returncode, "took_s": took, "children": len(seen), "left": sorted(left),
            "stderr": Path(stderr_path).read_text(errors="replace")}


def problems(result: dict) -> list:
    """What a try broke of the promise (module docstring): [] when it kept it."""
    err, bad = result["stderr"], []
    if result["code"] != 130:
        bad.append(f"exit {result['code']}")
    if re.search(NOISE, err, re.MULTILINE):
        bad.append("traceback")
    lines = err.strip().splitlines()
    if not lines or lines[-1] != LINE or err.count(LINE) != 1:
        bad.append("not the one line")
    if result["took_s"] is None or result["took_s"] > LIMIT_S:
        bad.append(f"took {result['took_s'] or float('nan'):.1f} s")
    if result["left"]:
        bad.append(f"{len(result['left'])} left running")
    return bad


def in_python_startup(result: dict) -> bool:
    """A failed try whose signal came during Python's own start-up, before any code of the
    package ran: the interpreter dies of the signal with nothing printed (its handler not yet
    installed), or prints a KeyboardInterrupt traceback with no frame in fivelink_drake (while
    importing its site module, ``Fatal Python error: init_import_site``, or while runpy looks
    for the package). No code of the package can catch those."""
    err = result["stderr"]
    return (result["code"] == -signal.SIGINT and not err.strip()) or (
        "KeyboardInterrupt" in err and f"fivelink_drake{os.sep}" not in err)


def trials(name, mesh: str, tries: int, seed: int, window: float, tmp: Path, say=print,
           after_first_worker: bool = False) -> list:
    """`tries` interrupted runs of command `name` of `commands`, moment k drawn from
    ``default_rng([seed, its index in commands, k])``."""
    stream = list(commands(mesh, "")).index(name)
    rows, k = [], 0
    while sum(r["sent"] for r in rows) < tries and k < 2 * tries:
        at = float(np.random.default_rng([seed, stream, k]).uniform(0.0, window))
        res = run_once(commands(mesh, str(tmp / f"{name}-{k}"))[name], at, tmp / f"{name}-{k}.err",
                       after_first_worker=after_first_worker)
        res.update(command=name, try_=k, at_s=round(at, 3), problems=problems(res) if res["sent"] else [])
        rows.append(res)
        say(f"{name} #{k}: SIGINT at {at:.2f} s: " + ("finished first" if not res["sent"] else
            f"exit {res['code']} after {res['took_s']:.2f} s, {res['children']} children"
            + (f"; FAILED: {', '.join(res['problems'])}" + (" (in Python's start-up)" if in_python_startup(res) else "")
               if res["problems"] else "; ok")))
        k += 1
    return rows


def table(rows: list, names) -> str:
    head = ("| command | tries | kept the promise | exit ≠ 130 | traceback / other text | > 5 s | left running "
            "| of the misses: in Python's start-up | finished first | slowest exit (s) |\n"
            "|---|---|---|---|---|---|---|---|---|---|")
    lines = [head]
    for n in names:
        r = [x for x in rows if x["command"] == n and x["sent"]]
        late = [x["took_s"] for x in r]
        lines.append(f"| `{n}` | {len(r)} | {sum(not x['problems'] for x in r)} "
                     f"| {sum(x['code'] != 130 for x in r)} "
                     f"| {sum(any(p in ('traceback', 'not the one line') for p in x['problems']) for x in r)} "
                     f"| {sum(x['took_s'] > LIMIT_S for x in r)} | {sum(bool(x['left']) for x in r)} "
                     f"| {sum(bool(x['problems']) and in_python_startup(x) for x in r)} "
                     f"| {sum(not x['sent'] for x in rows if x['command'] == n)} "
                     f"| {max(late):.2f} |" if late else f"| `{n}` | 0 | | | | | | | | |")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mesh")
    ap.add_argument("--tries", type=int, default=20)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--window", type=float, default=12.0, help="SIGINT uniform in [0, WINDOW] s after the start")
    ap.add_argument("--out", default="out/interrupt")
    ap.add_argument("--commands", default="", help="comma list (default: all)")
    ap.add_argument("--after-first-worker", action="store_true",
                    help="count the moment from the command's first child process (its workers computing), not "
                         "from the start (imports); a run that starts no child within 90 s is not a try")
    args = ap.parse_args()
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(1))  # killed: `run_once`'s finally still ends its run
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix="interrupt-"))
    mesh = str(Path(args.mesh).resolve())
    names = [n for n in args.commands.split(",") if n] or list(commands(mesh, ""))
    rows = []
    for n in names:
        rows += trials(n, mesh, args.tries, args.seed, args.window, work, say=lambda s: print(s, flush=True),
                       after_first_worker=args.after_first_worker)
        (out / "trials.json").write_text(json.dumps(rows, indent=1))
    since = "its first child process appeared" if args.after_first_worker else "the start"
    text = (f"SIGINT to the process group at a uniform moment in [0, {args.window:g}] s after {since}, "
            f"seed {args.seed}, load average {os.getloadavg()[0]:.1f} at the end:\n\n" + table(rows, names))
    (out / "trials.md").write_text(text + "\n")
    print(text)


if __name__ == "__main__":
    main()
