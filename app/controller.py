"""Solve control without widgets: one run at a time, cancel, and stale-run filtering.

Each run gets an id; the worker tags every signal with it, and the controller forwards only
those of the current run, so a cancelled or superseded run can never repaint the panes.
"""

from __future__ import annotations

from typing import Any

from PySide6.QtCore import QObject, Signal

from toonrig.core.config import Config
from toonrig.core.corrections import Corrections
from toonrig.core.drawing import Drawing
from toonrig.core.solver.progress import Progress
from toonrig.core.solver.result import Snapshot, SolveResult
from toonrig.core.solver.reuse import Reuse

from .worker import SolverFn, SolveThread


class SolveController(QObject):
    """Starts, cancels and supersedes solves; re-emits the current run's signals.

    Parameters
    ----------
    solver : callable or None
        ``None`` runs the real solver in a child process; a generator function
        ``solver(reference, deformed, config, cancel)`` is iterated in the worker thread.

    Signals
    -------
    snapshot(object)
        Each ``Snapshot`` of the current run, in order.
    finished(object)
        The ``SolveResult`` of a completed run.
    cancelled()
        The current run ended by a cancel (emitted once, at the moment of cancelling).
    failed(str, str)
        One-line message and details (traceback, empty for a user error).
    """

    snapshot = Signal(object)
    #: A :class:`~toonrig.core.solver.progress.Progress` from inside a stage.
    progressed = Signal(object)
    finished = Signal(object)
    cancelled = Signal()
    failed = Signal(str, str)

    def __init__(self, solver: SolverFn | None = None, parent: QObject | None = None) -> None:
        super().__init__(parent)
        self.solver = solver
        self.run_id = 0
        self._active: SolveThread | None = None
        self._threads: list[SolveThread] = []
        #: what the last solve left for a re-solve of the same drawings and settings
        self.reuse = Reuse()

    @property
    def running(self) -> bool:
        """Whether a run is in progress."""
        return self._active is not None

    def start(self, reference: Drawing, deformed: Drawing, config: Config,
              corrections: Corrections | None = None,
              more_keys: tuple[Drawing, ...] = (), known: Any = None) -> int:
        """Start a run (cancelling the current one); returns its id.

        ``corrections`` (a :class:`~toonrig.core.corrections.Corrections`) constrain it."""
        self.cancel(emit=False)
        self.run_id += 1
        thread = SolveThread(self.run_id, reference, deformed, config, self.solver,
                             parent=self, corrections=corrections, reuse=self.reuse,
                             more_keys=more_keys, known=known)
        thread.snapshot.connect(self._on_snapshot)
        thread.progressed.connect(self._on_progressed)
        thread.solved.connect(self._on_solved)
        thread.failed.connect(self._on_failed)
        thread.finished.connect(lambda t=thread: self._thread_done(t))
        self._active = thread
        self._threads.append(thread)
        thread.start()
        return self.run_id

    def cancel(self, emit: bool = True) -> bool:
        """Stop the current run at once (what it still sends is dropped); ``True`` if one ran."""
        thread = self._active
        if thread is None:
            return False
        thread.cancel()
        self._active = None
        self.run_id += 1  # everything the old run still sends is stale from now on
        if emit:
            self.cancelled.emit()
        return True

    def wait(self, ms: int = 5000) -> bool:
        """Block until every worker thread has ended (shutdown, tests)."""
        return all(t.wait(ms) for t in list(self._threads))

    def _current(self, run_id: int) -> bool:
        return run_id == self.run_id and self._active is not None

    def _thread_done(self, thread: SolveThread) -> None:
        if thread in self._threads:
            self._threads.remove(thread)
        thread.deleteLater()

    def _on_snapshot(self, run_id: int, snap: Snapshot) -> None:
        if self._current(run_id):
            self.snapshot.emit(snap)

    def _on_progressed(self, run_id: int, event: Progress) -> None:
        if self._current(run_id):
            self.progressed.emit(event)

    def _on_solved(self, run_id: int, result: SolveResult | None) -> None:
        if not self._current(run_id):
            return
        self._active = None
        if result is None:
            self.cancelled.emit()
        else:
            self.finished.emit(result)

    def _on_failed(self, run_id: int, message: str, details: str) -> None:
        if self._current(run_id):
            self._active = None
            self.failed.emit(message, details)
