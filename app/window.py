"""The main window: reference | deformed panes, the solver panel and the live solve."""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import QSettings, Qt, Signal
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
from toonrig.core.solver.result import SolveResult

from .cluster_view import ClusterView
from .colouring import ColouringModel
from .config_panel import ConfigPanel
from .controller import SolveController
from .corrections_tool import CorrectionsTool
from .dialogs import ask_allow_outside, ask_recover, ask_unsaved
from .files import SVG_FILTER, LoaderFn, add_recent, default_loader, order_pair, recent_entries
from .help_menu import build_help_menu
from .keys_ui import KeysUi, order_keys
from .latency import LatencyProbe
from .menus import MenuCommands, Menus
from .pane import DrawingPane
from .session_model import SessionModel
from .solve_view import SolveView
from .studio import Studio
from .window_settings import restore_window_settings, save_window_settings
from .worker import SolverFn


class MainWindow(QMainWindow):
    """toonrig's main window: lays out the panes and docks and wires them to the models.

    The state lives in Qt-free models: :attr:`model` (a
    :class:`~toonrig.app.session_model.SessionModel`: drawings, solve, rig, pose, time, file)
    and :attr:`colouring` (a :class:`~toonrig.app.colouring.ColouringModel`); the widgets
    render them. :attr:`solve_view` runs solves and shows them, :attr:`studio` poses,
    plays, exports and saves, :attr:`corrections` edits corrections.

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
        self.model = SessionModel()
        self.colouring = ColouringModel()
        self.solver = SolveController(solver, self)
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

        self.clusters = ClusterView(self.colouring, self.ref_pane, self.def_pane)
        self.solve_view = SolveView(self)
        self.solve_label = self.solve_view.label
        self.actions_by_name: dict[str, QAction] = {}
        self.menus = Menus(self.menuBar(), self, MenuCommands(
            open_dialog=self.open_dialog, open_pair=self.open_pair,
            open_rig=lambda path: self.studio.session.open(path), quit=self.close,
            fit_all=self.fit_all, zoom=self.zoom, set_show_samples=self.set_show_samples,
            run_solve=self.run_solve, cancel_solve=lambda: self.cancel_solve(),
            settings=self.settings), self.actions_by_name)
        self.recent_menu: QMenu = self.menus.recent_menu
        self.studio = Studio(self, autosave_path)  # posing, timeline, undo, export, rig files
        self.corrections = CorrectionsTool(self)  # pins, merge/split, parents, names
        self.studio.rig_ready.connect(self.corrections.rig_ready)
        for action in self.menuBar().actions():
            if action.text().replace("&", "") == "Edit" and action.menu() is not None:
                action.menu().addAction(self.corrections.mode_action)  # type: ignore
        build_help_menu(self)
        self.keys_ui = KeysUi(self)  # many keys (issue 14): the key strip, open / solve hooks
        self._restore_settings()
        self.update_title()
        self.resize(1280, 720)

    # --- the session model's state, by its old names ------------------------------------------

    @property
    def reference(self) -> Drawing | None:
        return self.model.reference

    @reference.setter
    def reference(self, drawing: Drawing | None) -> None:
        self.model.reference = drawing

    @property
    def deformed(self) -> Drawing | None:
        return self.model.deformed

    @deformed.setter
    def deformed(self, drawing: Drawing | None) -> None:
        self.model.deformed = drawing

    @property
    def result(self) -> SolveResult | None:
        """The last completed solve (or the opened rig's)."""
        return self.model.result

    @property
    def config(self) -> Config:
        return self.model.config

    @config.setter
    def config(self, config: Config) -> None:
        self.model.config = config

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
        self.solve_view.reset()
        self.model.open_drawings(loaded.get("reference"), loaded.get("deformed"))
        if "reference" in loaded:
            self.ref_pane.set_drawing(self.reference)
        if "deformed" in loaded:
            self.def_pane.set_drawing(self.deformed)
        self.corrections.drawings_changed()
        self.panel.progress.setFormat("Ready" if self.model.both_open else "Idle")
        self._add_recent()
        self.update_title()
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
            elif len(paths) >= 3:  # several keys chosen: one rig over all of them
                self.keys_ui.open_paths(order_keys(paths))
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

    def update_title(self) -> None:
        """Window and pane titles for the open drawings (before a rig is on screen)."""
        ref = self.reference.name if self.reference else "no reference"
        dfm = self.deformed.name if self.deformed else "no deformed frame"
        self.setWindowTitle(f"{ref} ↔ {dfm} — toonrig")
        self.ref_title.setText(f"Reference — {self.describe(self.reference)}")
        self.def_title.setText(f"Deformed — {self.describe(self.deformed)}")
        if self.model.both_open:
            self.statusBar().showMessage(
                f"Opened {ref} ({self.reference.n_curves} curves) and {dfm} "  # type: ignore
                f"({self.deformed.n_curves} curves). Press Ctrl+R to solve.")  # type: ignore
        else:
            self.statusBar().showMessage("Open a reference and a deformed key frame.")

    @staticmethod
    def describe(drawing: Drawing | None) -> str:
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
        self.menus.refresh_recent()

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
        return self.solve_view.start()

    def cancel_solve(self, quiet: bool = False) -> None:
        """Stop the run in progress; whatever it still sends is ignored."""
        self.solve_view.cancel(quiet)

    def wait_for_threads(self, ms: int = 5000) -> bool:
        """Block until every worker thread has ended (for shutdown and tests)."""
        return self.solver.wait(ms)

    # --- view ------------------------------------------------------------------------------------

    def fit_all(self) -> None:
        """Fit both drawings to their panes."""
        self.ref_pane.fit()
        self.def_pane.fit()

    def zoom(self, factor: float) -> None:
        """Zoom both panes by ``factor``."""
        self.ref_pane.zoom_by(factor)
        self.def_pane.zoom_by(factor)

    def set_show_samples(self, show: bool) -> None:
        """Show or hide sample dots in both panes."""
        self.ref_pane.set_show_samples(show)
        self.def_pane.set_show_samples(show)
        self.settings.setValue("show_samples", show)

    # --- settings --------------------------------------------------------------------------------

    def _restore_settings(self) -> None:
        restore_window_settings(self.settings, self.panel, self)

    def save_settings(self) -> None:
        """Remember the solver settings and window geometry."""
        save_window_settings(self.settings, self.panel, self)

    def closeEvent(self, event: QCloseEvent) -> None:  # noqa: N802 (Qt API)
        if not self.studio.close_requested():
            event.ignore()
            return
        self.cancel_solve(quiet=True)
        self.studio.shutdown()
        self.save_settings()
        self.wait_for_threads(3000)
        super().closeEvent(event)

