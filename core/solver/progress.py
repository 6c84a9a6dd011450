"""Progress inside the solver's stages, and prompt cancelling, through one small object.

The solver generator yields a :class:`~toonrig.core.solver.result.Snapshot` after every stage;
inside a long stage (candidates, data costs, graph cuts) its loops call a :class:`Watch`
between chunks of work. The watch reports a :class:`Progress` event — a stage name and the
fraction of it done — to a callback at most every ``interval`` seconds, and tells the loop
whether to stop. Chunks are sized so that a check comes well within a second even on a
loaded 2-core machine (``Config.chunk_elements``), which bounds both the progress interval
and the cancel latency.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from time import perf_counter


@dataclass(frozen=True)
class Progress:
    """One progress event.

    Attributes
    ----------
    stage : str
        The stage running (``"candidates"``, ``"data costs"``, ``"forward cut"``, ...).
    fraction : float
        Share of that stage done, 0..1.
    overall : float
        Share of the whole solve done, 0..1 (on the same scale as ``Snapshot.progress``).
    iteration : int
        0-based iteration.
    elapsed : float
        Seconds since the solve started.
    iterations : int
        Iterations of the whole solve (a coarse-to-fine solve's refinement included; 0 while
        not known yet).
    """

    stage: str
    fraction: float
    overall: float
    iteration: int
    elapsed: float
    iterations: int = 0


#: A progress callback: receives every :class:`Progress` event (keep it fast).
ProgressCallback = Callable[[Progress], None]


class Watch(threading.Event):
    """Cancel checks and throttled progress for one solve.

    ``watch.stage(name, lo, hi)`` says which stage runs and which slice ``[lo, hi]`` of the
    overall progress it covers; ``watch(fraction)`` inside it reports and returns ``True`` when
    the solve must stop. A watch *is* a ``threading.Event`` (set when ``cancel`` is, or by its
    own ``set()``), so it goes wherever a cancel event is expected; its ``is_set()`` also sends
    a heartbeat with the last fraction when the interval has passed (e.g. between graph-cut
    cycles).
    """

    def __init__(self, cancel: threading.Event | None = None,
                 callback: ProgressCallback | None = None, interval: float = 0.2) -> None:
        super().__init__()
        self.cancel = cancel
        self.callback = callback
        self.interval = interval
        self.start = perf_counter()
        self._last = -float("inf")
        self._stage = "sampling"
        self._span = (0.0, 0.0)
        self._iteration = 0
        self._fraction = 0.0
        #: Iterations of the whole solve, for the events (set by the solver once it knows).
        self.iterations = 0

    def stage(self, name: str, lo: float, hi: float, iteration: int = 0) -> bool:
        """Enter stage ``name`` covering ``[lo, hi]`` of the solve; ``True`` if cancelled."""
        self._stage, self._span, self._iteration = name, (lo, hi), iteration
        self._last = -float("inf")  # always report a stage's start
        return self(0.0)

    def __call__(self, fraction: float) -> bool:
        """Report ``fraction`` (0..1) of the current stage; ``True`` if the solve must stop."""
        self._fraction = min(max(float(fraction), 0.0), 1.0)
        if self.callback is not None:
            now = perf_counter()
            if now - self._last >= self.interval:
                self._last = now
                lo, hi = self._span
                self.callback(Progress(self._stage, self._fraction,
                                       lo + (hi - lo) * self._fraction, self._iteration,
                                       now - self.start, self.iterations))
        return self._stopped()

    def is_set(self) -> bool:
        """Whether cancel was requested (``threading.Event`` compatible)."""
        if self.callback is not None and perf_counter() - self._last >= self.interval:
            self(self._fraction)  # a heartbeat from inside a long stage (e.g. between cuts)
        return self._stopped()

    def heartbeat(self, fraction: float = 0.0) -> bool:
        """A checkpoint for work between stages (the next pool): :meth:`is_set`, a cancel
        check and a heartbeat at the stage's last fraction; ``fraction`` is not reported."""
        return self.is_set()

    def _stopped(self) -> bool:
        return super().is_set() or (self.cancel is not None and self.cancel.is_set())

    def part(self, lo: float, hi: float) -> Callable[[float], bool]:
        """A checkpoint for a sub-step covering ``[lo, hi]`` of the current stage."""
        return lambda fraction: self(lo + (hi - lo) * fraction)


def checkpoint(cancel: Callable[[float], bool] | threading.Event | None,
               fraction: float) -> bool:
    """Report ``fraction`` of the stage to a :class:`Watch` (or to ``Watch.part``), or just
    check a plain cancel event; ``True`` if the work must stop."""
    if cancel is None:
        return False
    if callable(cancel):
        return bool(cancel(fraction))
    return cancel.is_set()


def sub(cancel: Callable[[float], bool] | threading.Event | None, lo: float, hi: float
        ) -> Callable[[float], bool] | threading.Event | None:
    """The checkpoint of a sub-step covering ``[lo, hi]`` of ``cancel``'s range (a plain
    event, or nothing, passes through)."""
    if cancel is None or not callable(cancel):
        return cancel
    return lambda fraction: bool(cancel(lo + (hi - lo) * fraction))
