"""The main window: reference | deformed panes, the solver panel and the live solve."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from PySide6.QtCore import QSettings, Qt, QTimer, Signal
from PySide6.QtGui import QAction, QCloseEvent
from PySide6.QtWidgets import (
    QDockWidget,
    QFileDialog,
    QLabel,
    QMainWindow,
    QMenu,
    QMessageBox,
    QSplitter,
    QVBoxLayout,
    QWidget,
)

from toonrig.core.config import Config
from toonrig.core.drawing import Drawing
from toonrig.core.errors import ToonrigError

from .colouring import handles_in_use, paint_labels
from .config_panel import ConfigPanel
from .controller import SolveController
from .corrections_tool import CorrectionsTool
from .dialogs import ask_allow_outside, ask_recover, ask_unsaved
from .files import SVG_FILTER, LoaderFn, add_recent, default_loader, order_pair, recent_entries
from .help_menu import build_help_menu
from .keys_ui import KeysUi, order_keys
from .latency import LatencyProbe
from .menus import build_menus, refresh_recent_menu
from .pane import DrawingPane
from .studio import Studio
from .window_settings import restore_window_settings, save_window_settings
from .worker import SolverFn


class MainWindow(QMainWindow):
    """toonrig's main window.

    Signals
    -------
    snapshot_received(object)
        Each accepted solver ``Snapshot`` of the current run, in order.
    solve_finished(object)
        The ``SolveResult`` of a run that completed (also kept as :attr:`result`).
    solve_cancelled()
        The current run was cancelled.
    solve_failed(str)
        The current run raised; the one-line message.
    """

    snapshot_received = Signal(object)
    solve_finished = Signal(object)
    solve_cancelled = Signal()
    solve_failed = Signal(str)

    def __init__(self, settings: QSettings | None = None, loader: LoaderFn | None = None,
                 solver: SolverFn | None = None,
                 parent: QWidget | None = None, autosave_path: Path | None = None) -> None:
        super().__init__(parent)
        self.settings = settings if settings is not None else QSettings("toonrig", "toonrig")
        self._loader = loader
        self.reference: Drawing | None = None
        self.deformed: Drawing | None = None
        self.result: Any = None  # the last SolveResult
        self.config = Config()
        self.solver = SolveController(solver, self)
        self.solver.snapshot.connect(self._on_snapshot)
        self.solver.progressed.connect(self._on_progressed)
        self.solver.finished.connect(self._on_solved)
        self.solver.cancelled.connect(self._on_cancelled)
        self.solver.failed.connect(self._on_failed)
        self._samples: tuple[Any, Any] | None = None
        self._prev_colours: np.ndarray | None = None
        self._pending: Any = None
        self.latency = LatencyProbe(self)

        self.ref_pane = DrawingPane("Reference key frame\n\nDrop an SVG here or use File ▸ Open")
        self.def_pane = DrawingPane("Deformed key frame\n\nDrop an SVG here or use File ▸ Open")
        self.ref_title, self.def_title = QLabel("Reference"), QLabel("Deformed")
        splitter = QSplitter(Qt.Orientation.Horizontal)
        for title, pane in ((self.ref_title, self.ref_pane), (self.def_title, self.def_pane)):
            box = QWidget()
            lay = QVBoxLayout(box)
            lay.setContentsMargins(2, 2, 2, 2)
            title.setStyleSheet("font-weight: bold; padding: 2px;")
            lay.addWidget(title)
            lay.addWidget(pane, 1)
            splitter.addWidget(box)
        self.setCentralWidget(splitter)
        self.ref_pane.files_dropped.connect(lambda p: self._dropped(p, "reference"))
        self.def_pane.files_dropped.connect(lambda p: self._dropped(p, "deformed"))

        self.panel = ConfigPanel()
        dock = QDockWidget("Solve", self)
        dock.setObjectName("solve_dock")
        dock.setWidget(self.panel)
        dock.setFeatures(QDockWidget.DockWidgetFeature.DockWidgetMovable
                         | QDockWidget.DockWidgetFeature.DockWidgetFloatable)
        self.addDockWidget(Qt.DockWidgetArea.RightDockWidgetArea, dock)
        self.panel.run_button.clicked.connect(self.run_solve)
        self.panel.cancel_button.clicked.connect(self.cancel_solve)

        self.solve_label = QLabel("")
        self.statusBar().addPermanentWidget(self.solve_label)
        self.actions_by_name: dict[str, QAction] = {}
        self.recent_menu: QMenu
        self.examples_menu: QMenu
        build_menus(self)
        self.studio = Studio(self, autosave_path)  # posing, timeline, undo, export, rig files
        self.corrections = CorrectionsTool(self)  # pins, merge/split, parents, names
        self.studio.rig_ready.connect(self.corrections.rig_ready)
        for action in self.menuBar().actions():
            if action.text().replace("&", "") == "Edit" and action.menu() is not None:
                action.menu().addAction(self.corrections.mode_action)  # type: ignore
        build_help_menu(self)
        self.keys_ui = KeysUi(self)  # many keys (issue 14): the key strip, open / solve hooks
        self._solve_corrections = self.corrections.model.corrections
        self._restore_settings()
        self._update_title()
        self.resize(1280, 720)

    # --- dialogs (one place, so tests can replace it) ------------------------------------------

    def show_error(self, title: str, message: str, details: str = "") -> None:
        """Tell the user something went wrong (a modal message box)."""
        box = QMessageBox(QMessageBox.Icon.Critical, title, message,
                          QMessageBox.StandardButton.Ok, self)
        if details:
            box.setDetailedText(details)
        box.exec()

    def ask_unsaved(self) -> str:
        """Unsaved pose edits: ``"save"``, ``"discard"`` or ``"cancel"`` (a modal question)."""
        return ask_unsaved(self)

    def ask_recover(self, when: str) -> bool:
        """Offer to recover the autosave written at ``when`` (a modal question)."""
        return ask_recover(self, when)

    def ask_allow_outside(self, message: str) -> bool:
        """A rig names drawings outside its folder: open them anyway? (a modal question)."""
        return ask_allow_outside(self, message)

    # --- opening files -------------------------------------------------------------------------

    def load_drawing(self, path: str | Path) -> Drawing | None:
        """Read one SVG; a bad file becomes an error dialog and ``None``."""
        loader = self._loader or default_loader()
        try:
            return loader(Path(path), self.panel_config_or_default())
        except ToonrigError as error:
            self.show_error("Cannot open file", str(error))
        except OSError as error:  # a reader that let one through: still the user's file
            self.show_error("Cannot open file", f"{path}: {error.strerror or error}")
        return None

    def open_reference(self, path: str | Path) -> bool:
        """Open the reference key frame; returns whether it loaded."""
        return self.open_pair(path, None)

    def open_deformed(self, path: str | Path) -> bool:
        """Open the deformed key frame; returns whether it loaded."""
        return self.open_pair(None, path)

    def open_pair(self, ref_path: str | Path | None, def_path: str | Path | None) -> bool:
        """Open either or both key frames (``None`` keeps that pane); ``True`` if all loaded."""
        if not self.studio.session.maybe_discard():
            return False
        ok = True
        loaded: dict[str, Drawing] = {}
        for key, path in (("reference", ref_path), ("deformed", def_path)):
            if path is None:
                continue
            drawing = self.load_drawing(path)
            if drawing is None:
                ok = False
            else:
                loaded[key] = drawing
        if not loaded:
            return False
        self.cancel_solve(quiet=True)
        self._reset_solve_state()
        if "reference" in loaded:
            self.reference = loaded["reference"]
            self.ref_pane.set_drawing(self.reference)
        if "deformed" in loaded:
            self.deformed = loaded["deformed"]
            self.def_pane.set_drawing(self.deformed)
        self.ref_pane.clear_clusters()
        self.def_pane.clear_clusters()
        self.corrections.drawings_changed()
        self.panel.progress.setFormat("Ready" if self._both_open() else "Idle")
        self._add_recent()
        self._update_title()
        for drawing in loaded.values():
            if drawing.warnings:
                self.statusBar().showMessage(drawing.warnings[0], 8000)  # names the file
        self.keys_ui.pair_opened()
        return ok

    def _dropped(self, paths: list[str], pane: str) -> None:
        if len(paths) >= 3:  # several keys at once
            self.keys_ui.open_paths(order_keys(paths))
        elif len(paths) >= 2:
            self.open_pair(*order_pair(paths))
        elif pane == "reference":
            self.open_reference(paths[0])
        else:
            self.open_deformed(paths[0])

    def open_dialog(self, which: str) -> None:
        """File dialogs behind File > Open Reference / Open Deformed / Open Pair."""
        start = str(self.settings.value("last_dir", str(Path.home())))
        if which == "pair":
            paths, _ = QFileDialog.getOpenFileNames(self, "Open reference and deformed SVGs",
                                                    start, SVG_FILTER)
            if len(paths) == 1:
                self.open_reference(paths[0])
            elif len(paths) >= 2:
                self.open_pair(*order_pair(paths))
            chosen = paths[0] if paths else ""
        else:
            title = "Open reference SVG" if which == "reference" else "Open deformed SVG"
            chosen, _ = QFileDialog.getOpenFileName(self, title, start, SVG_FILTER)
            if chosen:
                self.open_pair(chosen, None) if which == "reference" else self.open_pair(None,
                                                                                       chosen)
        if chosen:
            self.settings.setValue("last_dir", str(Path(chosen).parent))

    def _both_open(self) -> bool:
        return self.reference is not None and self.deformed is not None

    def _update_title(self) -> None:
        ref = self.reference.name if self.reference else "no reference"
        dfm = self.deformed.name if self.deformed else "no deformed frame"
        self.setWindowTitle(f"{ref} ↔ {dfm} — toonrig")
        self.ref_title.setText(f"Reference — {self._describe(self.reference)}")
        self.def_title.setText(f"Deformed — {self._describe(self.deformed)}")
        if self._both_open():
            self.statusBar().showMessage(
                f"Opened {ref} ({self.reference.n_curves} curves) and {dfm} "  # type: ignore
                f"({self.deformed.n_curves} curves). Press Ctrl+R to solve.")  # type: ignore
        else:
            self.statusBar().showMessage("Open a reference and a deformed key frame.")

    @staticmethod
    def _describe(drawing: Drawing | None) -> str:
        if drawing is None:
            return "(none)"
        return f"{drawing.name}, {drawing.n_curves} curves"

    # --- recent files ----------------------------------------------------------------------------

    def recent(self) -> list[tuple[str, str]]:
        """Recent (reference, deformed) pairs, newest first (``""`` for a missing side)."""
        return recent_entries(self.settings)

    def _add_recent(self) -> None:
        ref = str(self.reference.source) if self.reference and self.reference.source else ""
        dfm = str(self.deformed.source) if self.deformed and self.deformed.source else ""
        add_recent(self.settings, ref, dfm)
        refresh_recent_menu(self)

    # --- solving ---------------------------------------------------------------------------------

    def panel_config_or_default(self) -> Config:
        """The panel's config if valid, else the last good one."""
        try:
            return self.panel.config()
        except ValueError:
            return self.config

    @property
    def running(self) -> bool:
        """Whether a solve is in progress."""
        return self.solver.running

    def run_solve(self) -> bool:
        """Start solving the open pair (superseding any run in progress)."""
        if not self._both_open():
            self.show_error("Nothing to solve", "Open a reference and a deformed key frame first.")
            return False
        try:
            self.config = self.panel.config()
        except ValueError as error:
            self.show_error("Invalid settings", str(error))
            return False
        if not self.studio.session.maybe_discard():
            return False
        self.solver.cancel(emit=False)
        keep = self._prev_colours  # a re-solve of the same pair keeps the clusters' colours
        self._reset_solve_state()
        self._prev_colours = keep
        self.ref_pane.clear_clusters()  # no stale colours until the new solve paints its own
        self.def_pane.clear_clusters()
        self.panel.set_running(True)
        self.panel.progress.setFormat("Sampling and finding candidate transforms…")
        self.statusBar().showMessage("Solving… (Esc cancels)")
        self.latency.start()
        self._solve_corrections = self.corrections.model.corrections
        more = self.keys_ui.more_keys()  # keys 2 ... N-1 (none for a pair)
        known = self.keys_ui.reusable(self.config, self._solve_corrections) if more else None
        self.solver.start(self.reference if not more else self.keys_ui.model.reference,
                          self.deformed if not more else self.keys_ui.model[1],  # type: ignore
                          self.config, self.panel.step_delay.value() / 1000.0,
                          corrections=self._solve_corrections, more_keys=more, known=known)
        return True

    def cancel_solve(self, quiet: bool = False) -> None:
        """Stop the run in progress; whatever it still sends is ignored."""
        if self.solver.cancel(emit=not quiet):  # emitting calls _on_cancelled
            self._pending = None
            self._run_ended("Cancelled")

    def _reset_solve_state(self) -> None:
        self.result = None
        self._samples = None
        self._prev_colours = None
        self._pending = None
        self.panel.progress.setValue(0)
        self.panel.summary.setText("")
        self.solve_label.setText("")
        self.studio.clear()

    def _run_ended(self, state: str) -> None:
        self.latency.stop()
        self.panel.set_running(False)
        self.panel.progress.setFormat(state)

    def wait_for_threads(self, ms: int = 5000) -> bool:
        """Block until every worker thread has ended (for shutdown and tests)."""
        return self.solver.wait(ms)

    def _on_progressed(self, event: Any) -> None:
        """Progress from inside a stage: the bar moves and names the stage between snapshots."""
        self.panel.progress.setValue(max(self.panel.progress.value(),
                                         int(round(1000 * event.overall))))
        self.panel.progress.setFormat(
            f"{event.stage} {event.fraction:.0%} — iteration {event.iteration + 1}  (%p%)")

    def _on_snapshot(self, snap: Any) -> None:
        if self.keys_ui.intercept_snapshot(snap):  # a key the right pane does not show
            self.snapshot_received.emit(snap)
            return
        if getattr(snap, "ref_samples", None) is not None:
            # the solver's own samples (first snapshot): the labels of every later one
            self._samples = (snap.ref_samples, snap.def_samples)
        self.snapshot_received.emit(snap)
        self.panel.progress.setValue(int(round(1000 * snap.progress)))
        self.panel.progress.setFormat(
            f"{snap.stage} — iteration {snap.iteration + 1}/{snap.iterations}  (%p%)")
        n_handles = handles_in_use(snap.ref_labels, snap.def_labels)
        energy = "—" if not np.isfinite(snap.energy) else f"{snap.energy:,.1f}"
        self.solve_label.setText(f"energy {energy} · {n_handles} handles · "
                                 f"{snap.elapsed:.2f} s")
        # Paint at most once per event-loop pass: if snapshots queue up, show the newest.
        if self._pending is None:
            QTimer.singleShot(0, self._paint_pending)
        self._pending = snap

    def _paint_pending(self) -> None:
        snap, self._pending = self._pending, None
        if snap is not None and self._samples is not None:
            self._paint_labels(self._samples[0], self._samples[1], snap.ref_labels,
                               snap.def_labels)

    def _paint_labels(self, ref_samples: Any, def_samples: Any, ref_labels: np.ndarray,
                      def_labels: np.ndarray) -> None:
        """Recolour both panes: one palette colour per handle, shared by the two frames."""
        paint_labels(self, ref_samples, def_samples, ref_labels, def_labels)

    def _on_solved(self, result: Any) -> None:
        result = self.keys_ui.finished(result)  # many keys: the shown key's result
        self.result = result
        self._pending = None
        self._run_ended(f"Done — {result.n_handles} handles")
        self.panel.progress.setValue(1000)
        self._paint_labels(result.ref_samples, result.def_samples, result.ref_labels,
                           result.def_labels)
        total = sum(getattr(result, "timings", {}).values())
        self.panel.summary.setText(f"{result.n_handles} handles from {len(result.ref_samples)} + "
                                   f"{len(result.def_samples)} samples in {total:.2f} s.")
        energy = result.energies[-1] if result.energies else float("nan")
        self.solve_label.setText(f"energy {energy:,.1f} · {result.n_handles} handles")
        self.statusBar().showMessage(f"Solved: {result.n_handles} handles in {total:.1f} s.",
                                     10000)
        self.solve_finished.emit(result)
        self.studio.solved(result)

    def _on_cancelled(self) -> None:
        self._pending = None
        self._run_ended("Cancelled")
        self.statusBar().showMessage("Solve cancelled.", 5000)
        self.solve_cancelled.emit()

    def _on_failed(self, message: str, details: str) -> None:
        self._run_ended("Failed")
        self.statusBar().showMessage(f"Solve failed: {message}", 10000)
        self.solve_failed.emit(message)
        self.show_error("Solve failed", message, details)

    # --- view ------------------------------------------------------------------------------------

    def fit_all(self) -> None:
        """Fit both drawings to their panes."""
        self.ref_pane.fit()
        self.def_pane.fit()

    def set_show_samples(self, show: bool) -> None:
        """Show or hide sample dots in both panes."""
        self.ref_pane.set_show_samples(show)
        self.def_pane.set_show_samples(show)
        self.settings.setValue("show_samples", show)

    # --- settings --------------------------------------------------------------------------------

    def _restore_settings(self) -> None:
        restore_window_settings(self)

    def save_settings(self) -> None:
        """Remember the solver settings and window geometry."""
        save_window_settings(self)

    def closeEvent(self, event: QCloseEvent) -> None:  # noqa: N802 (Qt API)
        if not self.studio.close_requested():
            event.ignore()
            return
        self.cancel_solve(quiet=True)
        self.studio.shutdown()
        self.save_settings()
        self.wait_for_threads(3000)
        super().closeEvent(event)

