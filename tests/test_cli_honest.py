"""The command line tells the truth (issue "A newcomer's first day"): output paths are checked
before any work with the option named, text output never prints nan or inf, progress bars only
on a terminal and labelled, one consistent command line, and `walk --help`'s examples walk."""
import argparse
import os
import re
import select
import signal
import struct
import subprocess
import sys
import time

import pytest

from fivelink_drake.cli import build_parser

NAN_OR_INF = re.compile(r"(?<![\w.])-?(nan|inf)(?![\w])", re.IGNORECASE)
PROC = pytest.mark.skipif(not os.path.isdir("/proc/self"), reason="needs /proc (Linux)")


def run(*args, cwd=None, timeout=600):
    return subprocess.run([sys.executable, "-m", "fivelink_drake.cli", *args], capture_output=True, text=True,
                          cwd=cwd, timeout=timeout)


def one_error_line(r) -> str:
    assert r.returncode == 2, (r.stdout, r.stderr)
    assert "Traceback" not in r.stderr and r.stdout == "", (r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1, r.stderr
    return lines[0]


# --- 1. output paths, before any simulation, with the option named ---------------------------------
# /proc exists and root passes os.access there, yet no folder can be made in it: the check must try.
UNWRITABLE = [
    ("walk --steps 10 --log /proc/x/y.json", "--log /proc/x/y.json"),
    ("walk --steps 10 --html /proc/x/y.html", "--html /proc/x/y.html"),
    ("walk --steps 10 --plots /proc/x/plots", "--plots /proc/x/plots"),
    ("walk --engine fast --steps 10 --log /proc/x/y.json", "--log /proc/x/y.json"),
    ("walk --engine fast --steps 10 --plots /proc/x/plots", "--plots /proc/x/plots"),
    ("step --in {rows} --out /proc/x/r.csv", "--out /proc/x/r.csv"),
    ("mesh --config ci --executor serial --out /proc/x/m.npz", "--out /proc/x/m.npz"),
    ("validate {mesh} --out /proc/x/v", "--out /proc/x/v"),
    ("report {mesh} --out /proc/x/r", "--out /proc/x/r"),
    ("safety {mesh} --plots /proc/x/p", "--plots /proc/x/p"),
    ("sensitivity --controller 1 --param p_tip --lives 2 --plot /proc/x/t.png", "--plot /proc/x/t.png"),
]


@pytest.fixture(scope="module")
def rows_file(tmp_path_factory):
    path = tmp_path_factory.mktemp("rows") / "rows.csv"
    path.write_text("1,0,212.73,267.5,0,0,-60.1,-130.8,0,0.24,0.05,0.5\n" * 3)
    return path


@PROC
@pytest.mark.parametrize("args, named", UNWRITABLE, ids=[a for a, _ in UNWRITABLE])
def test_unwritable_output_fails_before_any_work_naming_the_option(args, named, rows_file, ci_mesh):
    t0 = time.perf_counter()
    r = run(*args.format(rows=rows_file, mesh=ci_mesh).split())
    line = one_error_line(r)
    assert line.startswith(f"fivelink: error: {named}: cannot create folder /proc/x"), line
    assert "Errno" not in line and "choose another location" in line
    assert time.perf_counter() - t0 < 60  # no walk, no rows, no mesh: only the start-up


def test_output_checks_leave_no_trace(tmp_path):
    from fivelink_drake.cli.args import output_dir, output_file
    assert output_file("--json", tmp_path / "a" / "b" / "w.json") == tmp_path / "a" / "b" / "w.json"
    assert output_dir("--plots", tmp_path / "c" / "d") == tmp_path / "c" / "d"
    assert list(tmp_path.iterdir()) == []  # the folders made to try are removed again, no probe file left


@PROC
def test_an_existing_file_in_a_folder_that_refuses_writes(tmp_path):
    line = one_error_line(run("walk", "--steps", "1", "--log", "/proc/version"))
    assert line.startswith("fivelink: error: --log /proc/version: cannot write in folder /proc"), line


def test_mesh_out_must_be_npz(tmp_path):
    line = one_error_line(run("mesh", "--config", "ci", "--out", str(tmp_path / "x.json")))
    assert "--out" in line and "x.json" in line and ".npz" in line
    assert not (tmp_path / "x.json").exists() and not (tmp_path / "x.json.ckpt").exists()


# --- 2. no nan or inf in text output ---------------------------------------------------------------
def test_montecarlo_says_no_life_outlived_the_burn_in():
    r = run("montecarlo", "--controller", "2", "--mu", "8", "--sigma", "1", "--lives", "20")
    assert r.returncode == 0, r.stderr
    assert not NAN_OR_INF.search(r.stdout), r.stdout
    assert "mean residual life after 10 steps: none: no life outlived the burn-in (all 20 ended within 10 steps)" \
        in r.stdout


def test_montecarlo_all_censored_is_unbounded_not_inf():
    r = run("montecarlo", "--controller", "1", "--mu", "0", "--sigma", "0", "--lives", "3", "--max-steps", "50",
            "--burn-in", "49")
    assert r.returncode == 0, r.stderr
    assert not NAN_OR_INF.search(r.stdout), r.stdout
    assert "mean steps before failure unbounded (no life failed within --max-steps 50)" in r.stdout


def test_analyze_and_the_chain_in_words(ci_mesh):
    dead = run("analyze", str(ci_mesh), "--controller", "2", "--mu", "8", "--sigma", "0")
    assert dead.returncode == 0, dead.stderr
    assert not NAN_OR_INF.search(dead.stdout), dead.stdout
    assert "after 10 steps from the nominal state: none: no life outlives the burn-in" in dead.stdout
    immortal = run("analyze", str(ci_mesh), "--controller", "1", "--mu", "0", "--sigma", "0")
    assert immortal.returncode == 0, immortal.stderr
    assert not NAN_OR_INF.search(immortal.stdout), immortal.stdout
    assert "from the nominal state infinite" in immortal.stdout
    chain = run("montecarlo", str(ci_mesh), "--chain", "--controller", "1", "--mu", "0", "--sigma", "0", "--lives", "5")
    assert chain.returncode == 0, chain.stderr
    assert not NAN_OR_INF.search(chain.stdout), chain.stdout
    assert "infinite (some lives entered states of the chain from which failure is unreachable)" in chain.stdout
    assert "causes: failure 0" not in chain.stdout


def test_sensitivity_text_has_no_nan(capsys):
    from fivelink_drake.cli.sensitivity import _print
    inf, nan = float("inf"), float("nan")
    result = {"question": {"controller": "1", "mu_deg": 0.0, "sigma_deg": 3.0, "lives": 4, "rel": 0.05,
                           "max_steps": 100, "model": {"name": "literal", "digest": "abc"},
                           "base": {"mean": inf, "ci95": [inf, inf], "censored": 4}},
              "parameters": {"p_tip": {"value": 0.2, "minus": {"mean": 12.0}, "plus": {"mean": inf},
                                       "elasticity": inf, "elasticity_ci95": [nan, nan]},
                             "m_tip": {"value": 3.0, "minus": {"mean": inf}, "plus": {"mean": inf},
                                       "elasticity": nan, "elasticity_ci95": [nan, nan]}}}
    _print(result)
    out = capsys.readouterr().out
    assert not NAN_OR_INF.search(out), out
    assert "unbounded (no life failed within --max-steps 100)" in out and "no fall" in out


# --- 3. progress bars only on a terminal, labelled; `interrupted` on its own line; safety's text ----
def test_no_progress_bars_into_a_pipe_or_a_log(tmp_path, ci_mesh):
    for args in (["montecarlo", "--controller", "2", "--mu", "8", "--sigma", "1", "--lives", "20"],
                 ["walk", "--engine", "fast", "--steps", "5", "--terrain", "flat"],
                 ["validate", str(ci_mesh), "--out", str(tmp_path / "v"), "--cases", "2:0:3", "--budget", "2000",
                  "--no-continuous"]):
        r = run(*args)
        assert r.returncode == 0, r.stderr
        assert "\r" not in r.stderr and "%|" not in r.stderr, (args, r.stderr)


def _pty_run(args, interrupt_after: str | None = None, timeout=300):
    """Run the CLI with stderr on a pseudo-terminal (120 columns); (exit status, stderr text).
    With `interrupt_after`, SIGINT is sent once that text appeared on the terminal."""
    import fcntl
    import pty
    import termios
    master, slave = pty.openpty()
    fcntl.ioctl(slave, termios.TIOCSWINSZ, struct.pack("HHHH", 40, 120, 0, 0))
    # A terminal's Ctrl-C reaches a process whose SIGINT is not ignored; a test run under a
    # launcher that ignores it (GNU time does) would pass the ignoring on to the child, and
    # Python started so never raises KeyboardInterrupt: restore the default in the child.
    proc = subprocess.Popen([sys.executable, "-m", "fivelink_drake.cli", *args], stdin=subprocess.DEVNULL,
                            stdout=subprocess.DEVNULL, stderr=slave,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    os.close(slave)
    seen, sent, t0 = b"", False, time.monotonic()
    try:
        while time.monotonic() - t0 < timeout:
            ready, _, _ = select.select([master], [], [], 0.2)
            if ready:
                try:
                    chunk = os.read(master, 4096)
                except OSError:  # EIO: the child closed the terminal
                    break
                if not chunk:
                    break
                seen += chunk
            if interrupt_after and not sent and interrupt_after.encode() in seen:
                time.sleep(0.5)
                proc.send_signal(signal.SIGINT)
                sent = True
            if proc.poll() is not None and not ready:
                break
        code = proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
        os.close(master)
    return code, seen.decode(errors="replace")


@pytest.mark.skipif(sys.platform == "win32", reason="needs a pseudo-terminal")
def test_bars_on_a_terminal_are_labelled_and_interrupted_starts_a_line():
    code, text = _pty_run(["montecarlo", "--controller", "2", "--mu", "0", "--sigma", "1", "--lives", "100000"],
                          interrupt_after="simulation: controller 2")
    assert code == 130, text
    assert "simulation: controller 2, N(0, 1) deg, continuous:" in text and "step/s" in text  # steps, not lives
    assert re.search(r"lives [\d,]+/100,000 ended", text), text[-300:]
    assert re.search(r"\n(\r)?fivelink: interrupted", text.replace("\r\n", "\n")), repr(text[-300:])


def test_interrupted_ends_an_open_bar_first(capsys):
    from tqdm import tqdm

    from fivelink_drake import cli
    bar = tqdm(total=10, desc="walk (fast)", file=sys.stderr)
    bar.update(3)
    cli._interrupted()
    err = capsys.readouterr().err
    assert "walk (fast)" in err and "\nfivelink: interrupted\n" in err, repr(err)
    assert err.endswith("\nfivelink: interrupted\n")


def test_safety_text_says_lives_of_steps_and_where_they_fell(ci_mesh):
    r = run("safety", str(ci_mesh), "--simulate", "--lives", "5", "--steps", "20")
    assert r.returncode in (0, 1), r.stderr
    sims = [line for line in r.stdout.splitlines() if "simulation," in line]
    assert sims and not any("{" in line for line in sims), sims
    for line in sims:
        per = 2 if "unsafe" in line else 20
        assert re.search(rf": \d+ (life|lives) of up to {per} steps \(\d+ steps in all\), \d+ fell", line), line
        if not line.endswith(" 0 fell"):
            assert re.search(r"\(at step \d+: \d+ (life|lives)(; at step \d+: \d+ (life|lives))*\)$", line), line


# --- 4. one consistent command line ----------------------------------------------------------------
def _commands():
    parser = build_parser()
    return next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices


def test_mesh_info_takes_the_mesh_as_positional_and_names_its_model(ci_mesh):
    r = run("mesh-info", str(ci_mesh))
    assert r.returncode == 0, r.stderr
    from fivelink_drake.model.spec import load_model
    assert f"model: literal ({load_model().digest()})" in r.stdout
    old = run("mesh-info", "--mesh", str(ci_mesh))  # the former spelling still works, deprecated
    assert old.returncode == 0 and old.stdout == r.stdout, old.stderr
    assert "--mesh MESH is deprecated" in old.stderr
    same = run("mesh-info", str(ci_mesh), "--model", "literal")
    assert same.returncode == 0, same.stderr
    line = one_error_line(run("mesh-info", str(ci_mesh), "--model", "paper_fit"))
    assert "--model paper_fit" in line and "not the mesh's model literal" in line
    usage = run("mesh-info", "--help").stdout
    assert "fivelink mesh-info [-h] [--model NAME|FILE] [--controllers FILE|NAME] [MESH]" in " ".join(usage.split())
    assert "--mesh" not in usage
    assert "fivelink mesh-info out/mesh_ci.npz" in usage
    assert "MESH" in one_error_line(run("mesh-info"))


def test_every_option_of_every_command_has_help_and_lists_what_it_takes():
    from fivelink_drake.analysis.mesh.config import names
    from fivelink_drake.model.spec import available_models
    commands = _commands()
    for name, parser in commands.items():
        for action in parser._actions:
            assert action.help, (name, action.dest)
        model = next((a for a in parser._actions if a.dest == "model"), None)
        assert model is not None, f"{name} has no --model"
        for known in available_models():
            assert known in model.help, (name, known)
    for name in ("validate", "safety", "report"):
        seed = next(a for a in commands[name]._actions if a.dest == "seed")
        assert "seed" in seed.help and len(seed.help) > 20, name
    mesh_help = " ".join(run("mesh", "--help").stdout.split())
    for config in names():
        assert config in mesh_help, config
    assert "c1" in names()


@pytest.mark.parametrize("command", ["analyze", "safety", "validate", "report"])
def test_an_unknown_option_points_to_the_commands_help(command, tmp_path):
    out = ["--out", str(tmp_path / "o")] if command in ("validate", "report") else []
    line = one_error_line(run(command, "X", "--mesh", "Y", "--bogus", *out))
    assert line.startswith(f"fivelink {command}: error: unrecognized arguments: --mesh Y --bogus"), line
    assert f"(see fivelink {command} --help)" in line and "MESH" in line


def test_a_missing_mesh_says_how_to_build_it(tmp_path):
    line = one_error_line(run("analyze", "out/mesh.npz", cwd=tmp_path))
    assert "out/mesh.npz" in line and "does not exist" in line
    assert "`make mesh`" in line and "`fivelink mesh --config default --out out/mesh.npz`" in line
    line = one_error_line(run("safety", "out/mesh_c1.npz", cwd=tmp_path))
    assert "`make mesh-c1`" in line and "--config c1" in line
    line = one_error_line(run("montecarlo", str(tmp_path / "m.npz"), cwd=tmp_path))
    assert line.startswith(f"fivelink: error: MESH {tmp_path / 'm.npz'}: does not exist")
    assert "fivelink mesh --config default --out" in line


def test_walk_steps_has_an_upper_bound():
    line = one_error_line(run("walk", "--steps", "1000001", timeout=120))  # before: a million Drake steps
    assert "--steps" in line and "1,000,001" in line and "maximum" in line and "1,000,000" in line
    assert "at most 1,000,000" in " ".join(run("walk", "--help").stdout.split())


# --- 5. walk --help's examples walk -------------------------------------------------------------------
def test_walk_help_examples_walk_all_their_steps(tmp_path):
    examples = [line.strip() for line in run("walk", "--help").stdout.splitlines()
                if line.startswith("  fivelink walk ")]
    assert len(examples) == 3
    for example in examples:
        args = example.split()[1:]
        r = run(*args, "--quiet", cwd=tmp_path)
        steps = args[args.index("--steps") + 1]
        assert r.returncode == 0, (example, r.stdout, r.stderr)
        assert f"steps taken: {steps} of {steps}; no fall" in r.stdout, (example, r.stdout)
    assert (tmp_path / "out" / "plots_fast" / "fig4.png").is_file()
    assert (tmp_path / "out" / "walk.html").is_file()


def test_analyze_slope_columns_of_a_policy_sum_to_one(ci_mesh):
    """A policy's chain has (controller, slope) columns: the slope line gives each slope's
    probability (summed over the controllers), a second line the controller's (issue 33, item 4)."""
    for controller in (["2"], ["random"], ["simple", "--mu", "4", "--sigma", "2"]):
        r = run("analyze", str(ci_mesh), "--controller", *controller, "--mu", "4", "--sigma", "2")
        assert r.returncode == 0, r.stderr
        lines = r.stdout.splitlines()
        slopes = next(line for line in lines if line.startswith("slope columns"))
        total = sum(float(v) for v in re.findall(r": ([\d.e-]+)(?:,|$)", slopes.split("probability): ")[1]))
        assert abs(total - 1) < 2e-3, slopes
        choice = [line for line in lines if line.startswith("controller of a step")]
        assert bool(choice) == (controller[0] != "2"), lines
        if choice:
            shares = [float(v) for v in re.findall(r": ([\d.e-]+)(?:,|$)", choice[0].split("probability): ")[1])]
            assert abs(sum(shares) - 1) < 2e-3, choice
