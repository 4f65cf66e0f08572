"""Progress off a terminal: a log gets a plain line every ~10 s instead of nothing.

On a terminal the package's tqdm bars redraw themselves in place. When stderr is a file or a
pipe, `fivelink` wraps it in `PlainProgress` (`cli.main`): each bar's redraws (``\\r`` and the
bar's text) become one line ending in a newline at most every `INTERVAL` seconds, plus the
bar's last state when it ends (or is interrupted), without the bar's graphic, e.g.::

    iteration 3 (28 points): 45% 75/168 [00:10<00:12, 7.2step/s]
    simulation: controller 2, N(5, 1.5) deg, continuous: 12.3k step [00:20, 615 step/s, lives 3/100 ended]

(done/total, elapsed<remaining, rate). Everything else written to stderr passes through as it
is. ``FIVELINK_PROGRESS_INTERVAL`` (seconds) overrides the interval.
"""
from __future__ import annotations

import io
import os
import re
import time

INTERVAL = 10.0  # seconds between two plain progress lines of a running bar
_ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")
_GRAPHIC = re.compile(r"(\d+%)\|[^|]*\|")  # " 45%|████▌     | 75/168" -> " 45% 75/168"


def interval() -> float:
    """`INTERVAL`, or FIVELINK_PROGRESS_INTERVAL when set to a number >= 0."""
    try:
        value = float(os.environ.get("FIVELINK_PROGRESS_INTERVAL", INTERVAL))
    except ValueError:
        return INTERVAL
    return value if value >= 0 else INTERVAL


class PlainProgress(io.TextIOBase):
    """A text stream that turns tqdm's in-place redraws into plain lines (module docstring);
    `stream` receives the lines and everything else; `clock` (seconds) for tests."""

    def __init__(self, stream, every: float | None = None, clock=time.monotonic):
        super().__init__()
        self.stream, self.every, self.clock = stream, interval() if every is None else every, clock
        self.last, self.pending, self.in_bar = -float("inf"), None, False

    def write(self, text: str) -> int:
        if text.startswith("\r"):  # a bar's redraw
            status = _GRAPHIC.sub(r"\1", _ANSI.sub("", text).replace("\r", "")).strip()
            if status:
                self.in_bar, self.pending = True, status
                if self.clock() - self.last >= self.every:
                    self._emit()
            return len(text)
        if self.in_bar and not _ANSI.sub("", text).strip():  # a bar ends (or moves its cursor)
            self._emit()
            self.in_bar = False
            return len(text)
        self.in_bar = False
        return self.stream.write(text)

    def _emit(self):
        if self.pending:
            self.stream.write(self.pending + "\n")
            self.stream.flush()
            self.last, self.pending = self.clock(), None

    def flush(self):
        self.stream.flush()

    def isatty(self) -> bool:
        return False

    def writable(self) -> bool:
        return True

    def fileno(self) -> int:
        return self.stream.fileno()

    @property
    def encoding(self):
        return getattr(self.stream, "encoding", "utf-8")

    def __getattr__(self, name):
        return getattr(self.stream, name)
