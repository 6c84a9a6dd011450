"""The live solve on screen: starts and cancels runs, shows their progress, and hands the
labels to the colouring model — at most one picture per "Show each step" interval.

:class:`SolveView` sits between the :class:`~toonrig.app.controller.SolveController` (the
runs), the :class:`~toonrig.app.session_model.SessionModel` (what is solved) and the
:class:`~toonrig.app.colouring.ColouringModel` (what the panes show). The solver never waits
for the display: snapshots it sends faster than the interval are dropped, except the newest,
which is shown when the interval has passed (:class:`~toonrig.app.throttle.DisplayThrottle`),
and the finished result is always shown.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from PySide6.QtCore import QObject, QTimer
from PySide6.QtWidgets import QLabel

from toonrig.core.solver.progress import Progress
from toonrig.core.solver.result import Snapshot, SolveResult

from .colouring import handles_in_use
from .throttle import DisplayThrottle

if TYPE_CHECKING:
    from .window import MainWindow


#: Solver stages that label one frame with new candidate labels (the other keeps the last).
ONE_SIDED_STAGES = frozenset({"forward", "reverse"})


class SolveView(QObject):
    """Run / Cancel, the progress bar and status, and the throttled live colouring."""

    def __init__(self, window: MainWindow) -> None:
        super().__init__(window)
        self.window = window
        self.model = window.model
        self.colouring = window.colouring
        self.panel = window.panel
        self.controller = window.solver
        self.label = QLabel("")
        window.statusBar().addPermanentWidget(self.label)
        self.throttle: DisplayThrottle[Snapshot] = DisplayThrottle()
        self._to_paint: Snapshot | None = None
        self._timer = QTimer(self)
        self._timer.setSingleShot(True)
        self._timer.timeout.connect(self._on_throttle_timeout)
        c = self.controller
        c.snapshot.connect(self._on_snapshot)
        c.progressed.connect(self._on_progressed)
        c.finished.connect(self.show_solved)
        c.cancelled.connect(self._on_cancelled)
        c.failed.connect(self._on_failed)

    # --- runs ----------------------------------------------------------------------------------

    def start(self) -> bool:
        """Start solving the open pair (superseding any run in progress)."""
        w, m = self.window, self.model
        if not m.both_open:
            w.show_error("Nothing to solve", "Open a reference and a deformed key frame first.")
            return False
        try:
            config = self.panel.config()
        except ValueError as error:
            w.show_error("Invalid settings", str(error))
            return False
        if not w.studio.session.maybe_discard():
            return False
        m.config = config
        self.controller.cancel(emit=False)
        self.reset(keep_colours=True)  # a re-solve of the same pair keeps the clusters' colours
        self.panel.set_running(True)
        self.panel.progress.setFormat("Sampling and finding candidate transforms…")
        w.statusBar().showMessage("Solving… (Esc cancels)")
        w.latency.start()
        m.solve_corrections = w.corrections.model.corrections
        self.throttle.reset(self.panel.step_delay.value() / 1000.0)
        assert m.reference is not None and m.deformed is not None
        keys = w.keys_ui  # many keys (issue 14): keys 2 ... N-1, reusable pairwise solves
        more = keys.more_keys()
        known = keys.reusable(config, m.solve_corrections) if more else None
        self.controller.start(keys.model.reference if more else m.reference,
                              keys.model[1] if more else m.deformed, config,
                              corrections=m.solve_corrections, more_keys=more, known=known)
        return True

    def cancel(self, quiet: bool = False) -> None:
        """Stop the run in progress; whatever it still sends is ignored."""
        if self.controller.cancel(emit=not quiet):  # emitting calls _on_cancelled
            self._drop_waiting()
            self._run_ended("Cancelled")

    def reset(self, keep_colours: bool = False) -> None:
        """No solve on screen (new drawings, a new run, an opened rig)."""
        self.model.drop_solve()
        self.colouring.clear(keep=keep_colours)  # no stale colours until the next picture
        self._drop_waiting()
        self.panel.progress.setValue(0)
        self.panel.summary.setText("")
        self.label.setText("")
        self.window.studio.clear()

    def _drop_waiting(self) -> None:
        self._timer.stop()
        self.throttle.pending = None
        self._to_paint = None

    def _run_ended(self, state: str) -> None:
        self.window.latency.stop()
        self.panel.set_running(False)
        self.panel.progress.setFormat(state)

    # --- what the run sends ----------------------------------------------------------------------

    def _on_progressed(self, event: Progress) -> None:
        """Progress from inside a stage: the bar moves and names the stage between snapshots."""
        self.panel.progress.setValue(max(self.panel.progress.value(),
                                         int(round(1000 * event.overall))))
        self.panel.progress.setFormat(
            f"{event.stage} {event.fraction:.0%} — iteration {event.iteration + 1}  (%p%)")

    def _on_snapshot(self, snap: Snapshot) -> None:
        if self.window.keys_ui.intercept_snapshot(snap):  # a key the right pane does not show
            self.window.snapshot_received.emit(snap)
            return
        if snap.ref_samples is not None and snap.def_samples is not None:
            # the solver's own samples (first snapshot): the labels of every later one
            self.colouring.set_samples(snap.ref_samples, snap.def_samples)
        self.window.snapshot_received.emit(snap)
        self.panel.progress.setValue(int(round(1000 * snap.progress)))
        self.panel.progress.setFormat(
            f"{snap.stage} — iteration {snap.iteration + 1}/{snap.iterations}  (%p%)")
        n_handles = handles_in_use(snap.ref_labels, snap.def_labels)
        energy = "—" if not np.isfinite(snap.energy) else f"{snap.energy:,.1f}"
        self.label.setText(f"energy {energy} · {n_handles} handles · {snap.elapsed:.2f} s")
        shown = self.throttle.offer(snap)
        if shown is not None:
            self._paint_soon(shown)
        elif not self._timer.isActive():
            self._timer.start(max(int(np.ceil(1000 * self.throttle.due())), 1))

    def _on_throttle_timeout(self) -> None:
        snap = self.throttle.take()
        if snap is None and self.throttle.pending is not None:  # not quite due: wait on
            self._timer.start(max(int(np.ceil(1000 * self.throttle.due())), 1))
            return
        if snap is not None:
            self._paint_soon(snap)

    def _paint_soon(self, snap: Snapshot) -> None:
        # Paint at most once per event-loop pass: if snapshots queue up, show the newest.
        if self._to_paint is None:
            QTimer.singleShot(0, self._paint_waiting)
        self._to_paint = snap

    def _paint_waiting(self) -> None:
        snap, self._to_paint = self._to_paint, None
        m = self.model
        if snap is None or self.colouring.ref_samples is None or m.reference is None \
                or m.deformed is None:
            return
        # forward / reverse label one frame anew while the other keeps the last labels: they
        # are shown, but colours are matched against the last coherent (two-sided) picture
        self.colouring.show_labels(snap.ref_labels, snap.def_labels, m.reference.n_curves,
                                   m.deformed.n_curves,
                                   as_base=snap.stage not in ONE_SIDED_STAGES)

    def show_solved(self, result: SolveResult) -> None:
        """A completed solve: its colours, summary and rig (also for a solve made elsewhere)."""
        m, w = self.model, self.window
        result = w.keys_ui.finished(result)  # many keys: the shown key's result
        self._drop_waiting()  # the result is the last picture
        m.result = result
        self._run_ended(f"Done — {result.n_handles} handles")
        self.panel.progress.setValue(1000)
        if m.reference is not None and m.deformed is not None:
            self.colouring.show_result(result, m.reference.n_curves, m.deformed.n_curves)
        total = sum(result.timings.values())
        self.panel.summary.setText(f"{result.n_handles} handles from {len(result.ref_samples)} + "
                                   f"{len(result.def_samples)} samples in {total:.2f} s.")
        energy = result.energies[-1] if result.energies else float("nan")
        self.label.setText(f"energy {energy:,.1f} · {result.n_handles} handles")
        w.statusBar().showMessage(f"Solved: {result.n_handles} handles in {total:.1f} s.", 10000)
        w.solve_finished.emit(result)
        w.studio.solved(result)

    def _on_cancelled(self) -> None:
        self._drop_waiting()
        self._run_ended("Cancelled")
        self.window.statusBar().showMessage("Solve cancelled.", 5000)
        self.window.solve_cancelled.emit()

    def _on_failed(self, message: str, details: str) -> None:
        self._drop_waiting()
        self._run_ended("Failed")
        self.window.statusBar().showMessage(f"Solve failed: {message}", 10000)
        self.window.solve_failed.emit(message)
        self.window.show_error("Solve failed", message, details)
