"""Monte Carlo progress counts steps (a life can take thousands), with the lives ended as a
second figure and a total from an estimate of the steps (issue 20, item 3)."""
import re

import pytest

from fivelink_drake.analysis.truth import montecarlo as mcm


@pytest.fixture
def bars(monkeypatch):
    """Every `LifeProgress` made, with the (steps, estimated total, lives ended) after each update."""
    made = []

    class Recorded(mcm.LifeProgress):
        def __init__(self, *args, **kwargs):
            super().__init__(*args, **kwargs)
            self.history = []
            made.append(self)

        def update(self, *args, **kwargs):
            super().update(*args, **kwargs)
            self.history.append((self.bar.n, self.bar.total, self.ended))
    monkeypatch.setattr(mcm, "LifeProgress", Recorded)
    return made


def _nominal():
    from fivelink_drake.engines import make_walker
    from fivelink_drake.nominal import nominal_state
    walker = make_walker("fast")
    return nominal_state(1, walker.step, walker.controllers)


def test_the_bar_counts_steps_and_estimates_the_total(bars, capsys):
    lives = 60
    table = mcm.simulate_lives(_nominal(), lives, mcm.SlopeSampler(0.0, 4.0), 1, walkers=16, max_steps=3000,
                               seed=3, progress="simulation: test")
    bar, = bars
    steps = int(table.steps)
    assert steps > 5 * lives  # lives of many steps: counting lives would crawl
    n, total, ended = bar.history[-1]
    assert (n, total, ended) == (steps, steps, lives)  # the bar ends full, in steps
    assert all(t is None for _, t, e in bar.history if e == 0)  # no total before a life has ended
    estimates = [t for _, t, e in bar.history if lives // 4 <= e <= lives // 2]
    assert estimates and all(steps / 3 < t < 3 * steps for t in estimates), (steps, estimates[:3], estimates[-3:])
    text = capsys.readouterr().err
    assert "simulation: test" in text and "step/s" in text and f"lives {lives}/{lives} ended" in text
    assert "life/s" not in text


def test_chunks_on_an_executor_count_steps_too(bars):
    from fivelink_drake.analysis.executors import make_executor
    table = mcm.simulate_lives(_nominal(), 20, mcm.SlopeSampler(0.0, 4.0), 1, max_steps=500, seed=1,
                               progress=True, executor=make_executor("serial"), chunk=5)
    n, total, ended = bars[0].history[-1]
    assert (n, total, ended) == (table.steps, table.steps, 20) and len(bars[0].history) == 4


def test_no_bar_is_drawn_when_not_asked(bars, capsys):
    mcm.simulate_lives(_nominal(), 3, mcm.SlopeSampler(0.0, 1.0), 1, max_steps=20, seed=0, progress=False)
    assert bars[0].bar.disable and capsys.readouterr().err == ""


# --- off a terminal: a plain line every ~10 s (issue 33, item 7) ------------------------------------
class _Clock:
    def __init__(self):
        self.t = 0.0

    def __call__(self):
        return self.t


def test_off_a_terminal_a_bar_becomes_a_plain_line_every_interval():
    import io

    from tqdm import tqdm

    from fivelink_drake.cli.progress import INTERVAL, PlainProgress
    assert INTERVAL == 10.0
    log, clock = io.StringIO(), _Clock()
    stream = PlainProgress(log, clock=clock)
    bar = tqdm(total=100, unit="step", desc="iteration 1", file=stream, mininterval=0, miniters=1)
    for _ in range(100):  # 100 updates, 0.5 s apart: 50 s
        clock.t += 0.5
        bar.update(1)
    print("fivelink: warning: something else", file=stream)
    bar.close()
    lines = log.getvalue().splitlines()
    assert "\r" not in log.getvalue() and "%|" not in log.getvalue()
    progress = [line for line in lines if line.startswith("iteration 1")]
    assert 5 <= len(progress) <= 7, lines  # the first state, one every 10 s, the last
    assert progress[-1].startswith("iteration 1: 100% 100/100") and "step/s" in progress[-1], progress
    assert re.search(r"\d+% \d+/100 \[\d\d:\d\d<\d\d:\d\d, ", progress[2]), progress  # done/total, eta, rate
    assert "fivelink: warning: something else" in lines


def test_a_long_run_into_a_log_prints_progress_lines(tmp_path):
    import os
    import subprocess
    import sys
    err = tmp_path / "stderr.log"
    with open(err, "w") as f:
        r = subprocess.run([sys.executable, "-m", "fivelink_drake.cli", "montecarlo", "--controller", "2", "--mu", "5",
                            "--sigma", "1.5", "--lives", "60", "--max-steps", "1000"], stdout=subprocess.PIPE,
                           stderr=f, text=True, env={**os.environ, "FIVELINK_PROGRESS_INTERVAL": "0"})
    text = err.read_text()
    assert r.returncode == 0, text
    lines = [line for line in text.splitlines() if line.startswith("simulation: controller 2")]
    assert len(lines) >= 2 and "\r" not in text, text
    assert "lives 60/60 ended" in lines[-1] and "step/s" in lines[-1], lines[-1]
