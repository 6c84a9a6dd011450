"""Event-loop latency probe: a 10 ms timer that records how late it fires."""

from __future__ import annotations

import time

from PySide6.QtCore import QObject, QTimer

#: The probe's timer interval in milliseconds.
PING_MS = 10


class LatencyProbe(QObject):
    """Measures how responsive the main thread is while it runs.

    Each tick records ``delay = (time since the previous tick) - interval``; a frozen event
    loop shows up as a large ``max_delay_ms``.
    """

    def __init__(self, parent: QObject | None = None, interval_ms: int = PING_MS) -> None:
        super().__init__(parent)
        self.interval_ms = interval_ms
        self._timer = QTimer(self)
        self._timer.setInterval(interval_ms)
        self._timer.timeout.connect(self._tick)
        self._last = 0.0
        self.delays_ms: list[float] = []

    def start(self) -> None:
        """Start (or restart) measuring; previous measurements are dropped."""
        self.delays_ms = []
        self._last = time.perf_counter()
        self._timer.start()

    def stop(self) -> None:
        """Stop measuring (measurements are kept)."""
        self._timer.stop()

    @property
    def running(self) -> bool:
        """Whether the probe is measuring."""
        return self._timer.isActive()

    @property
    def max_delay_ms(self) -> float:
        """Worst lateness seen, in milliseconds (0 if no tick yet)."""
        return max(self.delays_ms, default=0.0)

    def percentile_ms(self, q: float) -> float:
        """The ``q``-th percentile (0..100) of the lateness, in milliseconds."""
        if not self.delays_ms:
            return 0.0
        ordered = sorted(self.delays_ms)
        k = min(len(ordered) - 1, max(0, int(round(q / 100.0 * (len(ordered) - 1)))))
        return ordered[k]

    def _tick(self) -> None:
        now = time.perf_counter()
        self.delays_ms.append(max(0.0, (now - self._last) * 1000.0 - self.interval_ms))
        self._last = now
