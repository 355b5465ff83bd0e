"""What a render is doing, on stderr while it runs: each stage's name and time as it finishes
(verbose), and on a terminal, for a render that takes a while, one line showing the current
stage, rewritten in place and cleared at the end.

Fed by the pipeline's stage hooks: every stage is timed in a :class:`~nprcli.stats.Stats`
(``with stats.stage(name)``), and :class:`ReportingStats` is one that tells a
:class:`StageReporter` when each stage starts and ends.
"""

from __future__ import annotations

import os
import shutil
import threading
import time
from contextlib import contextmanager

from nprcli.stats import Stats

PROGRESS_DELAY = 3.0   # seconds: a render that ends sooner shows no progress line
TICK = 0.25            # seconds between redraws of the progress line (its clock)


def progress_delay(environ=os.environ) -> float:
    """The progress line's delay: NPR_PROGRESS_DELAY seconds when set to a number >= 0, else
    PROGRESS_DELAY."""
    try:
        value = float(environ.get("NPR_PROGRESS_DELAY", ""))
    except ValueError:
        return PROGRESS_DELAY
    return value if value >= 0 else PROGRESS_DELAY


class ReportingStats(Stats):
    """Stats that tell ``reporter`` (``started(name)``, ``finished(name, seconds, ok)``) about
    every stage; ``seconds`` is the stage's own time, as ``--stats`` counts it."""

    def __init__(self, reporter: StageReporter):
        super().__init__()
        self.reporter = reporter

    @contextmanager
    def stage(self, name: str):
        self.reporter.started(name)
        before = self.stages.get(name, 0.0)
        ok = False
        try:
            with super().stage(name):
                yield
            ok = True
        finally:
            self.reporter.finished(name, self.stages.get(name, 0.0) - before, ok)


class StageReporter:
    """Stage lines and the progress line on ``stream`` (text). ``verbose``: one line per
    finished stage, ``npr: NAME 0.123 s``. ``progress``: the progress line, shown only when
    ``stream`` is a terminal and only once ``delay`` seconds have passed; a clock thread
    redraws it while a long stage runs. Use as a context manager around the work: leaving it
    stops the clock and clears the line (before an error is printed)."""

    def __init__(self, stream, *, verbose: bool = False, progress: bool = False, label: str = "",
                 delay: float = PROGRESS_DELAY):
        self.stream = stream
        self.verbose = verbose
        self.progress = progress and _is_terminal(stream)
        self.label = label
        self.delay = delay
        self._stack: list[str] = []    # the stages running, innermost last
        self._current = ""             # what the line shows: the innermost stage, or the last one
        self._shown = 0                # characters of the progress line on screen
        self._text = ""                # ... and the line itself
        self._t0 = time.monotonic()
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._clock: threading.Thread | None = None

    # --- the stage hooks ------------------------------------------------------------------
    def started(self, name: str) -> None:
        with self._lock:
            self._stack.append(name)
            self._current = name
            self._draw()

    def finished(self, name: str, seconds: float, ok: bool = True) -> None:
        with self._lock:
            if name in self._stack:
                del self._stack[len(self._stack) - 1 - self._stack[::-1].index(name)]
            if self._stack:
                self._current = self._stack[-1]
            if self.verbose and ok:
                self._line(f"npr: {name} {seconds:.3f} s")
            self._draw()

    def message(self, text: str) -> None:
        """A line of its own (verbose output), under the progress line's place."""
        with self._lock:
            self._line(text)
            self._draw()

    # --- the progress line ----------------------------------------------------------------
    def __enter__(self) -> StageReporter:
        self._t0 = time.monotonic()
        if self.progress:
            self._clock = threading.Thread(target=self._tick, name="npr-progress", daemon=True)
            self._clock.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        if self._clock is not None:
            self._clock.join()
        with self._lock:
            self._clear()

    def _tick(self) -> None:
        while not self._stop.wait(TICK):
            with self._lock:
                self._draw()

    def _draw(self) -> None:
        elapsed = time.monotonic() - self._t0
        if not self.progress or not self._current or elapsed < self.delay or self._stop.is_set():
            return
        text = f"npr: {self.label}{self._current} ({elapsed:.0f} s)"
        text = text[:max(10, _columns(self.stream) - 1)]   # a wrapped line cannot be rewritten
        if text == self._text and self._shown:
            return
        self.stream.write("\r" + text + " " * max(0, self._shown - len(text)))
        self.stream.flush()
        self._shown, self._text = len(text), text

    def _clear(self) -> None:
        if self._shown:
            self.stream.write("\r" + " " * self._shown + "\r")
            self.stream.flush()
            self._shown, self._text = 0, ""

    def _line(self, text: str) -> None:
        self._clear()
        self.stream.write(text + "\n")
        self.stream.flush()


def _is_terminal(stream) -> bool:
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):   # no isatty, or closed
        return False


def _columns(stream) -> int:
    try:
        return os.get_terminal_size(stream.fileno()).columns or 80
    except (AttributeError, ValueError, OSError):
        return shutil.get_terminal_size().columns
