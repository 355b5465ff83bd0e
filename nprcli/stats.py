"""Stage timings and counters for ``--stats``: which stages ran, how long, and what they made."""

from __future__ import annotations

import time
from contextlib import contextmanager


class Stats:
    """``stages``: name -> seconds (insertion order = run order); ``counts``: name -> int."""

    def __init__(self):
        self.stages: dict[str, float] = {}
        self.counts: dict[str, int] = {}
        self._child: list[float] = []  # time spent in nested stages, per open stage

    @contextmanager
    def stage(self, name: str):
        """Time a stage exclusive of the stages it pulls in (so the split adds up)."""
        t0 = time.perf_counter()
        self._child.append(0.0)
        try:
            yield
        finally:
            total = time.perf_counter() - t0
            own = total - self._child.pop()
            if self._child:
                self._child[-1] += total
            self.stages[name] = self.stages.get(name, 0.0) + own

    def count(self, name: str, value: int) -> None:
        self.counts[name] = self.counts.get(name, 0) + int(value)

    def as_dict(self) -> dict:
        return {"stages": {k: round(v, 6) for k, v in self.stages.items()},
                "counts": dict(self.counts)}
