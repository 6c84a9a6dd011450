"""The solve worker: runs the solver generator in a QThread and reports through queued signals.

Every signal carries the run's id, so the window can drop whatever a superseded or cancelled
run still sends. Widgets are never touched here.
"""

from __future__ import annotations

import threading
import traceback
from collections.abc import Callable, Generator
from typing import Any

from PySide6.QtCore import QObject, QThread, Signal
from toonrig.core.config import Config
from toonrig.core.drawing import Drawing
from toonrig.core.errors import ToonrigError

SolverFn = Callable[[Drawing, Drawing, Config, threading.Event], Generator[Any, None, Any]]
SamplerFn = Callable[[Drawing, Config], Any]


def default_solver() -> SolverFn:
    """The real solver generator, imported on first use (keeps app start fast)."""
    from toonrig.core.solver import iter_solve

    return iter_solve  # type: ignore[no-any-return]


def default_sampler() -> SamplerFn:
    """Samples the solver labels: ``sample_curves(drawing.curves, config)``."""
    from toonrig.core import sampling

    if hasattr(sampling, "sample_drawing"):
        return sampling.sample_drawing  # type: ignore[no-any-return]
    return lambda drawing, config: sampling.sample_curves(drawing.curves, config)


class SolveThread(QThread):
    """One solve, iterating ``solver(reference, deformed, config, cancel)`` off the main thread.

    Signals
    -------
    samples_ready(int, object, object)
        Run id, reference and deformed ``Samples`` (the points snapshot labels refer to).
    snapshot(int, object)
        Run id and one ``Snapshot``, in the order the solver yields them.
    solved(int, object)
        Run id and the ``SolveResult`` (``None`` if the run was cancelled).
    failed(int, str, str)
        Run id, a one-line message and the traceback (empty for a ``ToonrigError``).
    """

    samples_ready = Signal(int, object, object)
    snapshot = Signal(int, object)
    solved = Signal(int, object)
    failed = Signal(int, str, str)

    def __init__(self, run_id: int, reference: Drawing, deformed: Drawing, config: Config,
                 solver: SolverFn, sampler: SamplerFn | None = None, step_delay: float = 0.0,
                 parent: QObject | None = None) -> None:
        super().__init__(parent)
        self.run_id = run_id
        self.reference, self.deformed, self.config = reference, deformed, config
        self.solver, self.sampler = solver, sampler
        self.step_delay = step_delay
        self.cancel_event = threading.Event()

    def cancel(self) -> None:
        """Ask the solver to stop (it checks the event inside long stages too)."""
        self.cancel_event.set()

    def run(self) -> None:  # the thread's body
        rid = self.run_id
        try:
            if self.sampler is not None:
                self.samples_ready.emit(rid, self.sampler(self.reference, self.config),
                                        self.sampler(self.deformed, self.config))
            gen = self.solver(self.reference, self.deformed, self.config, self.cancel_event)
            result = None
            while True:
                if self.cancel_event.is_set():
                    gen.close()
                    result = None
                    break
                try:
                    snap = next(gen)
                except StopIteration as stop:
                    result = stop.value
                    break
                self.snapshot.emit(rid, snap)
                if self.step_delay > 0.0:
                    # Pause so the animator can watch each step; a cancel ends the pause at once.
                    self.cancel_event.wait(self.step_delay)
            if self.cancel_event.is_set():
                result = None
            self.solved.emit(rid, result)
        except ToonrigError as error:
            self.failed.emit(rid, str(error), "")
        except Exception as error:  # a solver bug must not kill the app
            message = f"{type(error).__name__}: {error}".splitlines()[0]
            self.failed.emit(rid, message, traceback.format_exc())
