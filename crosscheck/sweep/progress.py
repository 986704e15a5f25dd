"""How far a sweep or a Monte Carlo study has come, on the terminal and off it.

One :class:`Progress` per study (a Monte Carlo study that stops by accuracy runs in several
batches, under one bar): on a terminal a tqdm bar; elsewhere (a log file, a CI job, a pipe)
a line whenever another 10 % of the runs has finished or :data:`LINE_EVERY` seconds have
passed since the last line, whichever comes first, and one at the end.  The bar and the lines
carry the same words: the runs done of the total, the failures, and what the caller adds
(a study's current half-width against its target).

:func:`expected_time` says, before a study starts, how long it should take when a backend
is slow (:data:`SECONDS_PER_RUN`: a typical run of the opening scenario on one core of the
development machine, by backend; an estimate to plan by, never measured here).
"""

from __future__ import annotations

import math
import sys
import threading
import time
from collections.abc import Callable, Sequence
from typing import TextIO

__all__ = [
    "LINE_EVERY",
    "LINE_FRACTION",
    "SECONDS_PER_RUN",
    "SLOW_RUN",
    "Progress",
    "expected_time",
    "duration_text",
]

LINE_EVERY = 30.0  # s: the longest silence off a terminal
LINE_FRACTION = 0.10  # a line at every further tenth of the runs
#: typical seconds of one run of the opening scenario (one core, compiled), by backend:
#: ``benchmarks/sweep_throughput.py --costs`` on the shared development machine, scaled so
#: that mujoco takes the 4 s it takes on a quiet one (the ratios between backends measured)
SECONDS_PER_RUN: dict[str, float] = {
    "lagrange": 0.2,
    "symbolic": 5.0,
    "newton": 0.1,
    "point-mass": 0.05,
    "exudyn": 2.0,
    "exudyn-tree": 1.4,
    "pymunk": 5.0,
    "mujoco": 4.0,
}
SLOW_RUN = 1.0  # s a run: a backend this slow gets the expected time said before the start


def duration_text(seconds: float) -> str:
    """``45 s``, ``12 min``, ``2 h 10 min``."""
    if seconds < 90:
        return f"{max(1, round(seconds))} s"
    minutes = round(seconds / 60)
    if minutes < 90:
        return f"{minutes} min"
    return f"{minutes // 60} h {minutes % 60:02d} min"


def expected_time(backends: Sequence[str], cases: int, workers: int) -> str | None:
    """One line with the expected time of ``cases`` cases on ``workers`` workers when one of
    ``backends`` is slow (:data:`SLOW_RUN`), else None."""
    slow = [b for b in backends if SECONDS_PER_RUN.get(b, 0.0) >= SLOW_RUN]
    if not slow or cases <= 0:
        return None
    per_case = sum(SECONDS_PER_RUN.get(b, 0.0) for b in backends)
    total = cases * per_case / max(1, workers)
    each = ", ".join(f"{b} ~{SECONDS_PER_RUN[b]:g} s" for b in slow)
    return (
        f"expected time: about {duration_text(total)} ({cases} cases × {per_case:.2g} s a "
        f"case on {workers} worker{'s' * (workers != 1)}; {each} a run), "
        "the start-up and compilation aside"
    )


class Progress:
    """Runs done of ``total`` (see the module docstring).

    ``stream`` None: standard error.  ``mode``: ``"bar"`` (tqdm), ``"lines"`` or ``"off"``;
    None chooses the bar on a terminal and lines elsewhere.  ``clock`` gives seconds (the
    tests pass their own, so nothing depends on the machine's speed); with the real clock a
    daemon thread prints the line when :data:`LINE_EVERY` seconds pass without a finished
    run (a slow backend's case can take longer than that).
    """

    def __init__(
        self,
        total: int,
        initial: int = 0,
        desc: str = "sweep",
        *,
        mode: str | None = None,
        stream: TextIO | None = None,
        clock: Callable[[], float] = time.monotonic,
    ):
        self.stream = stream if stream is not None else sys.stderr
        if mode is None:
            isatty = getattr(self.stream, "isatty", None)
            mode = "bar" if isatty is not None and isatty() else "lines"
        self.mode, self.total, self.done, self.desc = mode, int(total), int(initial), desc
        self.failed = 0
        self.note = ""
        self._clock = clock
        self._start = self._last = clock()
        self._tenth = self._tenths(self.done)
        self._bar = None
        self._printed: tuple[int, str] | None = None  # the count and note last shown
        self._lock = threading.Lock()
        self._stop = threading.Event()
        if mode == "lines" and clock is time.monotonic:
            threading.Thread(target=self._tick, name="crosscheck-progress", daemon=True).start()
        if mode == "bar":
            from tqdm import tqdm

            self._bar = tqdm(
                total=self.total,
                initial=self.done,
                unit="run",
                desc=desc,
                file=self.stream,
                smoothing=0.1,
                dynamic_ncols=True,
            )

    def _tenths(self, done: int) -> int:
        return math.floor(done / self.total / LINE_FRACTION) if self.total else 0

    def text(self) -> str:
        """The line off a terminal: ``sweep: 120/1000 runs (12 %), 3 failed, 45 s; …``."""
        percent = 100.0 * self.done / self.total if self.total else 100.0
        line = (
            f"{self.desc}: {self.done}/{self.total} runs ({percent:.0f} %), {self.failed} "
            f"failed, {duration_text(self._clock() - self._start)}"
        )
        return line + (f"; {self.note}" if self.note else "")

    def _line(self) -> None:
        with self._lock:
            print(self.text(), file=self.stream, flush=True)
            self._last = self._clock()
            self._printed = (self.done, self.note)

    def _tick(self) -> None:
        """Off a terminal: the line again after :data:`LINE_EVERY` s of silence."""
        while not self._stop.wait(LINE_EVERY / 3):
            if self.mode == "lines" and self._clock() - self._last >= LINE_EVERY:
                self._line()

    def update(self, runs: int, failed: int = 0) -> None:
        """``runs`` more finished, ``failed`` of them failed."""
        self.done += runs
        self.failed += failed
        if self._bar is not None:
            self._bar.update(runs)
            self._bar.set_postfix_str(self._postfix(), refresh=False)
        elif self.mode == "lines":
            tenth = self._tenths(self.done)
            if tenth > self._tenth or self._clock() - self._last >= LINE_EVERY:
                self._tenth = max(tenth, self._tenth)
                self._line()

    def _postfix(self) -> str:
        return f"failed={self.failed}" + (f", {self.note}" if self.note else "")

    def set_note(self, note: str) -> None:
        """What the caller adds after the counts (a study's half-width against its target)."""
        self.note = note
        if self._bar is not None:
            self._bar.set_postfix_str(self._postfix())

    def close(self) -> None:
        """The bar closed, or the last line printed (off a terminal)."""
        if self._bar is not None:
            self._bar.close()
            self._bar = None
        elif self.mode == "lines":
            self._stop.set()
            if (self.done, self.note) != self._printed:  # the last count and note, once
                self._line()
            self.mode = "closed"  # a second close prints nothing
