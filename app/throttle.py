"""Throttle what is shown, never what is computed: at most one picture per interval (no Qt).

The solver sends a snapshot after every stage; drawing each one can cost more than the stage
itself on a big drawing, and pausing the solver so the animator can watch ("Show each step")
made the whole solve several times slower. :class:`DisplayThrottle` decides instead which
snapshots are drawn: the first at once, then at most one per ``interval`` seconds, dropping
the ones in between, and always the last one (:meth:`flush` at the end of the solve). The
caller owns the timer: :meth:`offer` says whether to draw now, else how long until the newest
waiting snapshot is due (:meth:`due`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Generic, TypeVar

T = TypeVar("T")


class DisplayThrottle(Generic[T]):
    """Which of a stream of items to show, at most one per ``interval`` seconds.

    Parameters
    ----------
    interval : float
        Seconds between two items shown (``0``: show every item).
    clock : callable
        Monotonic seconds (replaced in tests).
    """

    def __init__(self, interval: float = 0.0,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.interval = max(float(interval), 0.0)
        self.clock = clock
        self.pending: T | None = None
        self._last_shown = -float("inf")
        self.offered = 0
        self.shown = 0

    def reset(self, interval: float | None = None) -> None:
        """A new stream (a new solve): nothing waiting, the next item is shown at once."""
        if interval is not None:
            self.interval = max(float(interval), 0.0)
        self.pending = None
        self._last_shown = -float("inf")
        self.offered = self.shown = 0

    def offer(self, item: T) -> T | None:
        """A new item: returns it if it is to be shown now, else keeps it as the newest
        waiting one (replacing an older waiting item, which is dropped) and returns ``None``."""
        self.offered += 1
        now = self.clock()
        if now - self._last_shown >= self.interval:
            self.pending = None
            return self._show(item, now)
        self.pending = item
        return None

    def due(self) -> float:
        """Seconds until the waiting item may be shown (``0``: now; ``inf``: none waits)."""
        if self.pending is None:
            return float("inf")
        return max(self._last_shown + self.interval - self.clock(), 0.0)

    def take(self) -> T | None:
        """The waiting item if it is due now (it counts as shown), else ``None``."""
        if self.pending is None or self.due() > 0.0:
            return None
        item, self.pending = self.pending, None
        return self._show(item, self.clock())

    def flush(self) -> T | None:
        """The waiting item now, whatever the time (the stream ended: show the last one)."""
        item, self.pending = self.pending, None
        return None if item is None else self._show(item, self.clock())

    def _show(self, item: T, now: float) -> T:
        self._last_shown = now
        self.shown += 1
        return item
