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
from toonrig.core.corrections import Corrections
from toonrig.core.drawing import Drawing
from toonrig.core.errors import ToonrigError
from toonrig.core.solver.result import Snapshot, SolveResult
from toonrig.core.solver.reuse import Kept, Reuse

from . import solve_process

#: How often the worker checks for cancel while waiting on the solver process (s).
POLL_SECONDS = 0.02
#: How long a finished or cancelled solver process gets to exit before it is terminated (s).
CHILD_GRACE_SECONDS = 2.0

#: A solver generator function: yields :class:`Snapshot`\ s, returns the
#: :class:`SolveResult` (``None`` if cancelled).
SolverFn = Callable[..., Generator[Snapshot, None, SolveResult | None]]


def default_thread_solver(more_keys: tuple[Drawing, ...] = (), known: Any = None) -> SolverFn:
    """The real solver iterated in this thread (where child processes are unavailable)."""
    from toonrig.core.solver import iter_solve

    if more_keys:
        from toonrig.core.solver.keys import iter_solve_keys

        def run(reference: Drawing, deformed: Drawing, config: Config,
                cancel: threading.Event, corrections: Any = None) -> Generator[Any, None, Any]:
            return iter_solve_keys(reference, (deformed, *more_keys), config, cancel,
                                   corrections, known=known or ())

        return run
    return iter_solve  # type: ignore[no-any-return]


def _keys_solver(solver: SolverFn | None, more_keys: tuple[Drawing, ...],
                 known: Any) -> SolverFn | None:
    """A solve over the pair and ``more_keys``: the given test solver (called with
    ``more_keys=``), else ``None`` (the real one, in the child process or this thread)."""
    if solver is None:
        return None

    def run(reference: Drawing, deformed: Drawing, config: Config,
            cancel: threading.Event, **extra: Any) -> Generator[Any, None, Any]:
        return solver(reference, deformed, config, cancel,  # type: ignore[call-arg]
                      more_keys=more_keys, known=known, **extra)

    return run


class SolveThread(QThread):
    """One solve, off the main thread.

    With ``solver=None`` the real solver runs in a child process (see :mod:`.solve_process`)
    and this thread relays its messages; with a solver function (tests, benchmarks) the
    generator ``solver(reference, deformed, config, cancel)`` is iterated in this thread.

    The samples the labels refer to come with the solver's first snapshot
    (``Snapshot.ref_samples``/``def_samples``): the app never samples a second time.

    Signals
    -------
    snapshot(int, object)
        Run id and one ``Snapshot``, in the order the solver yields them.
    solved(int, object)
        Run id and the ``SolveResult`` (``None`` if the run was cancelled).
    failed(int, str, str)
        Run id, a one-line message and the traceback (empty for a ``ToonrigError``).
    """

    snapshot = Signal(int, object)
    #: ``(run id, Progress)``: a stage's progress from inside it (child-process solves).
    progressed = Signal(int, object)
    solved = Signal(int, object)
    failed = Signal(int, str, str)

    def __init__(self, run_id: int, reference: Drawing, deformed: Drawing, config: Config,
                 solver: SolverFn | None, parent: QObject | None = None,
                 corrections: Corrections | None = None,
                 reuse: Reuse | None = None, more_keys: tuple[Drawing, ...] = (),
                 known: Any = None) -> None:
        super().__init__(parent)
        self.run_id = run_id
        self.reference, self.deformed, self.config = reference, deformed, config
        self.solver = solver
        # keys 2 ... N-1 of a solve over many keys (issue 14), and reusable pairwise solves
        self.more_keys, self.known = tuple(more_keys), known
        if self.more_keys:
            self.solver = _keys_solver(solver, self.more_keys, known)
        # the animator's corrections (issue 13); passed on only when there are some, so test
        # solvers with the plain (reference, deformed, config, cancel) signature still work
        self.extra: dict[str, Corrections | Reuse] = (
            {} if corrections is None or corrections.is_empty else {"corrections": corrections})
        # what the previous solve of these drawings left (core/solver/reuse.py): a re-solve
        # after a correction skips the sampling, the candidates and most data costs
        self.reuse = reuse
        self.cancel_event = threading.Event()

    def cancel(self) -> None:
        """Ask the solver to stop (it checks the event inside long stages too)."""
        self.cancel_event.set()

    def run(self) -> None:  # the thread's body
        try:
            if self.solver is not None:
                self._run_in_thread(self.solver)
            elif not solve_process.available():
                self._run_in_thread(default_thread_solver(self.more_keys, self.known))
            else:
                self._run_in_process()
        except ToonrigError as error:
            self.failed.emit(self.run_id, str(error), "")
        except Exception as error:  # a solver bug must not kill the app
            message = f"{type(error).__name__}: {error}".splitlines()[0]
            self.failed.emit(self.run_id, message, traceback.format_exc())

    def _run_in_thread(self, solver: SolverFn) -> None:
        extra = dict(self.extra)
        box: Reuse | None = None
        if self.reuse is not None and solver is default_thread_solver():
            # only the real solver takes it (not test solvers); a box of its own, so a
            # cancelled run still winding down never touches the next run's
            box = extra["reuse"] = Reuse(self.reuse.kept)
        gen = solver(self.reference, self.deformed, self.config, self.cancel_event, **extra)
        result = None
        while not self.cancel_event.is_set():
            try:
                snap = next(gen)
            except StopIteration as stop:
                result = stop.value
                break
            self.snapshot.emit(self.run_id, snap)  # never waits: the display throttles itself
        else:
            gen.close()
        if box is not None and result is not None and self.reuse is not None:
            self.reuse.kept = box.kept
        self.solved.emit(self.run_id, None if self.cancel_event.is_set() else result)

    def _kept(self) -> Kept | None:
        """The kept state to send to the child, if it is for these drawings and settings."""
        if self.reuse is None or not self.reuse.matches(self.reference, self.deformed,
                                                       self.config):
            return None
        return self.reuse.kept

    def _run_in_process(self) -> None:
        ctx = solve_process.context()
        receiver, sender = ctx.Pipe(duplex=False)
        child_cancel = ctx.Event()
        proc = ctx.Process(target=solve_process.child_main, daemon=True, name="toonrig-solve",
                           args=(sender, child_cancel, solve_process.portable(self.reference),
                                 solve_process.portable(self.deformed), self.config,
                                 self.extra.get("corrections"),
                                 None if self.more_keys else self._kept(),
                                 tuple(solve_process.portable(k) for k in self.more_keys),
                                 self.known))
        try:
            proc.start()
        except (OSError, RuntimeError) as error:  # no child processes here: solve in this thread
            receiver.close()
            sender.close()
            solve_process.mark_unavailable(f"{type(error).__name__}: {error}")
            self._run_in_thread(default_thread_solver(self.more_keys, self.known))
            return
        sender.close()
        try:
            while True:
                if self.cancel_event.is_set():
                    child_cancel.set()
                    self.solved.emit(self.run_id, None)
                    return
                if not receiver.poll(POLL_SECONDS):
                    if not proc.is_alive() and not receiver.poll(0):
                        self.failed.emit(self.run_id, "The solver stopped unexpectedly "
                                         f"(exit code {proc.exitcode}).", "")
                        return
                    continue
                try:
                    message = receiver.recv()
                except EOFError:
                    continue  # the child is gone; the liveness check above reports it
                kind = message[0]
                if kind == "snapshot":
                    self.snapshot.emit(self.run_id, message[1])
                elif kind == "progress":
                    self.progressed.emit(self.run_id, message[1])
                elif kind == "kept":
                    if self.reuse is not None:
                        self.reuse.kept = message[1]
                elif kind == "result":
                    self.solved.emit(self.run_id, None if self.cancel_event.is_set()
                                     else message[1])
                    return
                else:
                    _, user_error, text, details = message
                    self.failed.emit(self.run_id, text, "" if user_error else details)
                    return
        finally:
            receiver.close()
            proc.join(CHILD_GRACE_SECONDS)
            if proc.is_alive():  # a cancel the solver did not notice in time
                proc.terminate()
                proc.join(CHILD_GRACE_SECONDS)
