"""Everything after the solve: the rig, posing, timeline, undo, export and the session.

:class:`Studio` is created by the main window and owns the parts of app part 2: the
:class:`~toonrig.app.posing.PoseEditor` on the posed (right) pane, the timeline dock, the undo
stack, the export dialog and the :class:`~toonrig.app.session.Session`. After a solve it builds
the rig (skinning weights, a sparse QP) in a worker thread under a busy cursor.
"""

from __future__ import annotations

import contextlib
import threading
import time
import traceback
from dataclasses import asdict, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any

from PySide6.QtCore import QObject, Qt, QThread, QTimer, Signal
from PySide6.QtGui import QGuiApplication, QUndoStack
from PySide6.QtWidgets import QDockWidget, QSizePolicy

from toonrig.core.pose import Pose
from toonrig.core.rig import Rig, build_rig
from toonrig.core.solver.result import SolveResult

from .colouring import rig_colours
from .export_dialog import ExportDialog, ExportSettings
from .palette import PALETTE
from .posing import PoseEditor, same_pose
from .session import Session
from .session_model import SessionModel
from .studio_menus import build_studio_menus
from .timeline import Timeline
from .undo import KeyPosesCommand, PoseCommand

if TYPE_CHECKING:
    from .window import MainWindow


class RigThread(QThread):
    """Builds the rig (``build_rig``) off the main thread."""

    built = Signal(int, object)
    failed = Signal(int, str, str)

    def __init__(self, run_id: int, model: SessionModel, result: SolveResult,
                 keys: tuple[Any, Any] | None = None) -> None:
        super().__init__()
        self.run_id = run_id
        assert model.reference is not None and model.deformed is not None
        self.args = (model.reference, model.deformed, result, model.config,
                     model.solve_corrections)
        #: keys 1 ... N-1 and their combined solve, for a rig over many keys (issue 14)
        self.keys = keys

    def run(self) -> None:
        try:
            if self.keys is not None:
                from toonrig.core.rig import build_key_rig

                keys, solved = self.keys
                self.built.emit(self.run_id, build_key_rig(
                    self.args[0], keys, solved, self.args[3], self.args[4]))
                return
            self.built.emit(self.run_id, build_rig(*self.args))
        except Exception as error:  # noqa: BLE001 (becomes a dialog)
            self.failed.emit(self.run_id, f"{type(error).__name__}: {error}",
                             traceback.format_exc())


def warm_up_weights() -> threading.Thread:
    """Import the weights QP's solver in the background, so the first rig builds quickly."""

    def work() -> None:
        import contextlib

        with contextlib.suppress(Exception):
            import clarabel  # noqa: F401
            import scipy.sparse.linalg  # noqa: F401

    thread = threading.Thread(target=work, name="toonrig-warm-weights", daemon=True)
    thread.start()
    return thread


class Studio(QObject):
    """Posing, timeline, undo, export and session for a :class:`MainWindow`.

    Signals
    -------
    rig_ready(object)
        A rig is on screen (after a solve, or opened from a file).
    rig_failed(str)
        Building the rig failed (the message; a dialog was shown).
    """

    rig_ready = Signal(object)
    rig_failed = Signal(str)

    def __init__(self, window: MainWindow, autosave_path: Path | None = None) -> None:
        super().__init__(window)
        self.window = window
        self.model = window.model
        self.undo = QUndoStack(self)
        self.editor = PoseEditor(window.def_pane, self, window.model)
        self.timeline = Timeline()
        self.timeline.setEnabled(False)
        self.dock = QDockWidget("Timeline", window)
        self.dock.setObjectName("timeline_dock")
        self.dock.setWidget(self.timeline)
        self.dock.setFeatures(QDockWidget.DockWidgetFeature.DockWidgetMovable
                              | QDockWidget.DockWidgetFeature.DockWidgetFloatable)
        window.addDockWidget(Qt.DockWidgetArea.BottomDockWidgetArea, self.dock)
        for label in (window.ref_title, window.def_title):  # long names never resize panes
            label.setSizePolicy(QSizePolicy.Policy.Ignored, QSizePolicy.Policy.Preferred)
        self.session = Session(self, autosave_path)
        self.export_settings = self._load_export_settings()
        self._build_id = 0
        self._threads: list[RigThread] = []
        self._busy = False
        self._t0 = 0.0
        self.last_build_s = float("nan")
        self.editor.pose_edited.connect(self._pose_edited)
        self.editor.key_poses_edited.connect(self._key_poses_edited)
        self.editor.state_changed.connect(self.sync_timeline)
        tl = self.timeline
        tl.time_changed.connect(self.editor.set_time)
        tl.easing_changed.connect(self.editor.set_easing)
        tl.target_changed.connect(self._target_changed)
        tl.onion_changed.connect(self.editor.set_onion)
        tl.loop_changed.connect(self.editor.set_loop)
        tl.inbetweens_changed.connect(lambda k: setattr(self.export_settings, "inbetweens", k))
        self.undo.cleanChanged.connect(self._clean_changed)
        for name in ("path", "dirty"):
            self.model.events[name].connect(self._on_file_state_changed)
        self._restore_timeline()
        build_studio_menus(self)

    # --- the rig -------------------------------------------------------------------------------

    @property
    def rig(self) -> Rig | None:
        """The current rig with the animator's pose (``None`` before a solve)."""
        return self.editor.current_rig()

    def clear(self) -> None:
        """Drop the rig (new drawings or a new solve); a rig still being built is ignored."""
        self._build_id += 1
        self._set_busy(False)
        if self.editor.rig is not None:
            self.editor.set_rig(None)
            self.window.def_pane.set_drawing(self.window.deformed)
        corrections = getattr(self.window, "corrections", None)
        if corrections is not None:
            corrections.cleared()
        self.undo.clear()
        self.model.drop_rig()
        self.timeline.set_playing(False)
        self.timeline.setEnabled(False)
        self.timeline.set_keys(2)
        self.update_titles()

    def solved(self, result: SolveResult) -> None:
        """A solve finished: build its rig in a worker thread."""
        self._build_id += 1
        keys_ui = getattr(self.window, "keys_ui", None)  # a rig over many keys (issue 14)
        thread = RigThread(self._build_id, self.model, result,
                           keys_ui.rig_inputs() if keys_ui is not None else None)
        thread.built.connect(self._built)
        thread.failed.connect(self._build_failed)
        thread.finished.connect(lambda t=thread: self._threads.remove(t)
                                if t in self._threads else None)
        self._threads.append(thread)
        self._set_busy(True)
        self.window.statusBar().showMessage("Computing skinning weights…")
        self._t0 = time.perf_counter()
        thread.start()

    def _built(self, run_id: int, rig: Rig) -> None:
        if run_id != self._build_id:
            return
        self.last_build_s = time.perf_counter() - self._t0
        self._set_busy(False)
        # the handles keep the colours their clusters had on screen (saved with the rig)
        rig = replace(rig, colours=self.window.colouring.handle_names(rig.n_handles))
        self.set_rig(rig)
        if rig.warnings:  # e.g. the weights QP failed: say so, the rig still works
            self.window.statusBar().showMessage(f"Rig ready, but {rig.warnings[0]}", 15000)
            return
        self.window.statusBar().showMessage(
            f"Rig ready: drag a handle to pose ({rig.n_handles} handles); press C to "
            "correct what the solver got wrong.", 10000)

    def _build_failed(self, run_id: int, message: str, details: str) -> None:
        if run_id != self._build_id:
            return
        self._set_busy(False)
        self.rig_failed.emit(message)
        self.window.show_error("Cannot build the rig", message, details)

    def _set_busy(self, busy: bool) -> None:
        if busy and not self._busy:
            QGuiApplication.setOverrideCursor(Qt.CursorShape.BusyCursor)
        elif not busy and self._busy:
            QGuiApplication.restoreOverrideCursor()
        self._busy = busy

    @property
    def building(self) -> bool:
        return self._busy

    def set_rig(self, rig: Rig) -> None:
        """Show ``rig`` on the posed pane with its handles (and its saved pose)."""
        colours = [PALETTE[c] for c in rig_colours(rig)]
        self.undo.clear()
        n_keys = getattr(rig, "n_keys", 2)
        self.editor.loop = n_keys > 2 and self.timeline.loop.isChecked()
        self.editor.set_rig(rig, colours)
        self.timeline.set_keys(n_keys)  # over many keys: 0 ... N-1, a tick per key
        self._sync_dirty()
        self.timeline.setEnabled(True)
        self.timeline.set_time(1.0, emit=False)
        self.editor.set_easing(self.timeline.easing.currentText())
        self.editor.set_onion(self.timeline.onion.isChecked())
        self.sync_timeline()
        self.update_titles()
        self.rig_ready.emit(rig)

    def load_session(self, rig: Rig) -> None:
        """Show an opened rig file: both drawings, the clusters, the handles and the pose."""
        w = self.window
        w.cancel_solve(quiet=True)
        w.solve_view.reset()
        if not rig.colours:  # a rig made elsewhere: its colours from now on (saved with it)
            rig = replace(rig, colours=tuple(PALETTE[c] for c in rig_colours(rig)))
        self.model.load(rig)
        w.ref_pane.set_drawing(rig.reference)
        w.def_pane.set_drawing(rig.deformed)
        w.panel.set_values(rig.config.to_dict())
        w.colouring.show_rig(rig)
        w.update_title()
        w.panel.progress.setFormat(f"Rig — {rig.n_handles} handles")
        keys_ui = getattr(w, "keys_ui", None)
        if keys_ui is not None:  # the strip shows every key of the rig
            keys_ui.rig_opened(rig)
        self.set_rig(rig)

    def mark_recovered(self) -> None:
        """After recovering an autosave: the session is unsaved (one undo step)."""
        ed = self.editor
        if ed.keys_mode:
            from toonrig.core.keyposes import EMPTY_POSES

            self.undo.push(KeyPosesCommand(ed, EMPTY_POSES, ed.key_poses, ed.t,
                                           "Recover autosave"))
            return
        pose, posed = ed.pose, ed.target_posed
        self.undo.push(PoseCommand(ed, None, False, pose, posed, "Recover autosave"))

    # --- posing --------------------------------------------------------------------------------

    def _pose_edited(self, before: Pose | None, before_posed: bool, after: Pose | None,
                     text: str) -> None:
        self.undo.push(PoseCommand(self.editor, before, before_posed, after, True, text))
        QTimer.singleShot(0, self.session.autosave)

    def _key_poses_edited(self, before: Any, after: Any, t: float, text: str) -> None:
        self.undo.push(KeyPosesCommand(self.editor, before, after, t, text))
        QTimer.singleShot(0, self.session.autosave)

    def target_key(self) -> int:
        """Over many keys: the key "Target posed" is about — the key shown when the time is
        a key's (a chip of the strip scrubs there), else the one selected in the key strip."""
        keys_ui = getattr(self.window, "keys_ui", None)
        rig = self.editor.rig
        n = rig.n_keys if rig is not None else 2
        t = self.editor.t
        if float(t).is_integer() and 0 < t < n:
            return int(t)
        sel = keys_ui.model.selected if keys_ui is not None and len(keys_ui.model) == n else -1
        return int(sel) if 0 <= sel < n else int(round(self.editor.t)) % n

    def _target_changed(self, posed: bool) -> None:
        """The timeline's Target: over many keys, for the key selected in the strip."""
        ed = self.editor
        if not ed.keys_mode:
            ed.set_target_posed(posed)
            return
        k = self.target_key()
        kp = ed.key_poses
        if k == 0 or kp.at(float(k)) is None or kp.is_posed(k) == posed:
            self.sync_timeline()
            return
        word = "posed" if posed else "solved"
        self.undo.push(KeyPosesCommand(ed, kp, kp.set_posed(k, posed), float(k),
                                       f"Key {k}: target {word}"))

    def reset_pose(self) -> None:
        """Back to the solved pose (an undo step)."""
        ed = self.editor
        if ed.keys_mode:  # every posed key and breakdown goes
            if ed.key_poses.is_empty and not ed.key_poses.solved:
                return
            from toonrig.core.keyposes import EMPTY_POSES

            self.undo.push(KeyPosesCommand(ed, ed.key_poses, EMPTY_POSES, ed.t, "Reset poses"))
            return
        if ed.rig is None or (ed.pose is None and not ed.target_posed):
            return
        if same_pose(ed.pose, None) and not ed.target_posed:
            return
        self.undo.push(PoseCommand(ed, ed.pose, ed.target_posed, None, False, "Reset pose"))

    def sync_timeline(self) -> None:
        """The timeline shows the editor's time and target (over many keys: the selected
        key's)."""
        tl, ed = self.timeline, self.editor
        tl.set_time(ed.t, emit=False)
        if ed.keys_mode:  # the selected key's target: posed only if the animator posed it
            k = self.target_key()
            tl.set_target_posed(ed.key_poses.is_posed(k))
            tl.target.setEnabled(k > 0 and ed.key_poses.at(float(k)) is not None)
            tl.target.setToolTip(f"Key {k}: animate through the solved key or the pose you "
                                 "made of it")
            return
        tl.target.setEnabled(True)
        tl.set_target_posed(ed.target_posed)

    # --- export --------------------------------------------------------------------------------

    def export_dialog(self, run: bool = True) -> ExportDialog | None:
        """File ▸ Export… (``run=False`` returns the dialog unshown, for tests)."""
        ed = self.editor
        rig = self.rig
        if rig is None:
            self.window.show_error("Nothing to export", "Solve first: there is no rig yet.")
            return None
        s = self.export_settings
        s.inbetweens = self.timeline.inbetweens.value()
        s.easing = self.timeline.easing.currentText()
        s.folder = ExportDialog.default_folder(s.folder, rig)
        # over many keys the export runs through every key (target None: the keys' timeline)
        target = None if ed.keys_mode else rig.target(ed.target_posed)
        if ed.keys_mode and rig.timing.loop != ed.loop:  # the timeline's Loop: a cycle
            rig = replace(rig, timing=replace(rig.timing, loop=ed.loop))
        dialog = ExportDialog(rig, target, s, self.window.show_error, self.window)
        dialog.finished_export.connect(lambda files: self._exported(dialog, files))
        if run:
            dialog.exec()
        return dialog

    def _exported(self, dialog: ExportDialog, files: list) -> None:
        s = dialog.settings()
        self.export_settings = s
        self.timeline.inbetweens.setValue(s.inbetweens)
        self.timeline.easing.setCurrentText(s.easing)
        self.window.settings.setValue("export", asdict(s))
        folder = Path(files[0]).parent if files else s.folder
        self.window.statusBar().showMessage(f"Exported {len(files)} files to {folder}", 10000)

    def _load_export_settings(self) -> ExportSettings:
        raw = self.window.settings.value("export")
        s = ExportSettings()
        if isinstance(raw, dict):
            for key, value in raw.items():
                if hasattr(s, key):
                    try:
                        setattr(s, key, type(getattr(s, key))(value))
                    except (TypeError, ValueError):
                        continue
        return s

    # --- titles and settings -------------------------------------------------------------------

    def _sync_dirty(self) -> None:
        """Unsaved changes: pose edits since the last save (the undo stack is not clean)."""
        self.model.dirty = self.editor.rig is not None and not self.undo.isClean()

    def _clean_changed(self, _clean: bool) -> None:
        with contextlib.suppress(RuntimeError):  # the window is being destroyed
            self._sync_dirty()
            self.update_titles()

    def _on_file_state_changed(self, _value: object) -> None:
        with contextlib.suppress(RuntimeError):
            self.update_titles()

    def update_titles(self) -> None:
        w = self.window
        rig = self.editor.rig
        if rig is None:  # no rig (yet): no stale "Posed — … N handles" / "unsaved rig"
            w.def_title.setText(f"Deformed — {w.describe(w.deformed)}")
            w.def_title.setToolTip("")
            ref = w.reference.name if w.reference else "no reference"
            dfm = w.deformed.name if w.deformed else "no deformed frame"
            w.setWindowTitle(f"{ref} ↔ {dfm} — toonrig")
            return
        corrections = getattr(w, "corrections", None)
        if corrections is not None and corrections.active:
            k = corrections.key
            drawing = rig.drawings[k] if k < rig.n_keys else rig.deformed
            which = f"Key {k}" if rig.n_keys > 2 else "Deformed"
            w.def_title.setText(f"{which} — {drawing.name} · Corrections")
            w.def_title.setToolTip("")
        else:
            w.def_title.setText(f"Posed — {rig.reference.name}, {rig.n_handles} handles")
            w.def_title.setToolTip("Drag a handle to move it; drag its ring (or Shift-drag) "
                                   "to rotate it")
        name = self.model.path.name if self.model.path else "unsaved rig"
        mark = "*" if self.model.dirty else ""
        w.setWindowTitle(f"{mark}{name} — {rig.reference.name} ↔ {rig.deformed.name} — toonrig")

    def _restore_timeline(self) -> None:
        st, tl = self.window.settings, self.timeline
        tl.inbetweens.setValue(int(self.export_settings.inbetweens))
        for key, widget in (("timeline/fps", tl.fps),):
            value = st.value(key)
            if value is not None:
                widget.setValue(float(value))
        tl.loop.setChecked(st.value("timeline/loop", False) in (True, "true"))
        tl.onion.setChecked(st.value("timeline/onion", False) in (True, "true"))
        easing = st.value("timeline/easing")
        if easing:
            tl.easing.setCurrentText(str(easing))

    def save_settings(self) -> None:
        st, tl = self.window.settings, self.timeline
        st.setValue("timeline/fps", tl.fps.value())
        st.setValue("timeline/loop", tl.loop.isChecked())
        st.setValue("timeline/onion", tl.onion.isChecked())
        st.setValue("timeline/easing", tl.easing.currentText())
        self.export_settings.inbetweens = tl.inbetweens.value()
        st.setValue("export", asdict(self.export_settings))

    def close_requested(self) -> bool:
        """Quit / close: ``False`` if the animator cancelled at the unsaved-changes prompt."""
        return self.session.maybe_discard()

    def shutdown(self) -> None:
        """A clean quit: remember settings, delete the autosave, stop threads."""
        self.timeline.set_playing(False)
        self.save_settings()
        self.session.timer.stop()
        self.session.clear_autosave()
        self._build_id += 1
        self._set_busy(False)
        for thread in list(self._threads):
            thread.wait(10000)
