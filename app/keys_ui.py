"""Many keys in the window (issue 14): the key strip dock, opening several keys, the solve over
all of them, and what the panes show.

:class:`KeysUi` is created by the main window. It owns the Qt-free
:class:`~toonrig.app.keylist.KeyList` (key 0 the reference) and its
:class:`~toonrig.app.keystrip.KeyStrip` in a dock, and keeps the window's two panes in step
with it: the left pane shows the reference, the right pane the key selected in the strip
(before a rig exists; with a rig, selecting key ``k`` scrubs the timeline to ``t = k``).

* **Opening**: File ▸ Open Keys… (a multi-select dialog), dropping three or more SVGs on a
  pane, dropping SVGs on the strip (added after the last key), and ``toonrig REF K1 K2 …``.
  Opening a pair the old ways gives a two-key list.
* **Solving**: with more than two keys the solve runs over all of them (one rig, one set of
  handles); its snapshots say which key they are about, and the panes are coloured live: the
  reference pane always, the right pane while its key is being solved.
* **Re-solving** after adding, removing or reordering keys: the pairwise solves of keys that
  kept their reference and settings are reused, only new pairs are solved, then the keys are
  combined again (``iter_solve_keys(..., known=...)``; :mod:`toonrig.app.keys_solve`).
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import TYPE_CHECKING, Any, cast

import numpy as np
from PySide6.QtCore import QObject, Qt, Signal
from PySide6.QtGui import QAction, QKeySequence
from PySide6.QtWidgets import QDockWidget, QFileDialog, QMenu

from toonrig.core.drawing import Drawing

from .files import SVG_FILTER
from .keylist import KeyList
from .keys_solve import PairwiseCache
from .keystrip import KeyStrip
from .palette import PALETTE, assign_colours, curve_majority, sample_colours

if TYPE_CHECKING:
    from .window import MainWindow


def natural_key(path: str) -> list[object]:
    """Sort key for file names with numbers in them (``walk2`` before ``walk10``)."""
    return [int(p) if p.isdigit() else p.lower() for p in re.split(r"(\d+)", Path(path).name)]


def order_keys(paths: list[str]) -> list[str]:
    """Keys in the order a dialog or a drop gives them: a name with "ref" first, then the
    rest in natural name order."""
    ordered = sorted(paths, key=natural_key)
    refs = [p for p in ordered if "ref" in Path(p).stem.lower()]
    if refs:
        ordered.remove(refs[0])
        ordered.insert(0, refs[0])
    return ordered


class KeysUi(QObject):
    """The window's keys: model, strip dock, open / solve / show hooks.

    Signals
    -------
    keys_changed()
        The list of keys changed (opened, added, removed, moved, undone).
    """

    keys_changed = Signal()

    def __init__(self, window: MainWindow) -> None:
        super().__init__(window)
        self.window = window
        self.model = KeyList()
        self.strip = KeyStrip(self.model, self.ask_for_files, self.add_files)
        self.dock = QDockWidget("Keys", window)
        self.dock.setObjectName("keys_dock")
        self.dock.setWidget(self.strip)
        self.dock.setFeatures(QDockWidget.DockWidgetFeature.DockWidgetMovable
                              | QDockWidget.DockWidgetFeature.DockWidgetFloatable)
        window.addDockWidget(Qt.DockWidgetArea.BottomDockWidgetArea, self.dock)
        timeline = getattr(getattr(window, "studio", None), "dock", None)
        if timeline is not None:  # the strip above the timeline, both full width
            window.splitDockWidget(self.dock, timeline, Qt.Orientation.Vertical)
        #: The last solve over all keys (``KeysResult``) and the keys it was made from.
        self.solved: Any = None
        self.solved_keys: tuple[Drawing, ...] = ()
        #: Pairwise solves kept for re-solving (what the next solve can reuse).
        self.pairwise = PairwiseCache()
        #: Per key of the solve running (or last run): its pair was reused.
        self.reused: tuple[bool, ...] = ()
        self._solving: tuple[Any, Any] | None = None  # (config, corrections) of that solve
        self._ref_prev: np.ndarray | None = None  # reference colours of the last snapshot
        self._syncing = False
        self.model.changed.connect(self._on_keys_changed)
        self.strip.key_clicked.connect(self._on_key_clicked)
        self._add_actions()

    # --- menus ---------------------------------------------------------------------------------

    def _add_actions(self) -> None:
        w = self.window
        file_menu = cast(QMenu, next(a.menu() for a in w.menuBar().actions()
                                     if a.text().replace("&", "") == "File"))
        act = QAction("Open &Keys…", w)
        act.setShortcut(QKeySequence("Ctrl+Alt+K"))
        act.setShortcutContext(Qt.ShortcutContext.WindowShortcut)
        act.setObjectName("open_keys")
        act.triggered.connect(self.open_dialog)
        before = w.actions_by_name.get("open_pair")
        actions = file_menu.actions()
        index = actions.index(before) + 1 if before in actions else 0
        if index < len(actions):
            file_menu.insertAction(actions[index], act)
        else:
            file_menu.addAction(act)
        w.actions_by_name["open_keys"] = act
        edit_menu = cast(QMenu | None, next((a.menu() for a in w.menuBar().actions()
                                             if a.text().replace("&", "") == "Edit"), None))
        for name, text, keys, slot in (
                ("undo_keys", "Undo Key Change", "Ctrl+Alt+Z", self.model.undo),
                ("redo_keys", "Redo Key Change", "Ctrl+Alt+Shift+Z", self.model.redo)):
            action = QAction(text, w)
            action.setShortcut(QKeySequence(keys))
            action.setShortcutContext(Qt.ShortcutContext.WindowShortcut)
            action.setObjectName(name)
            action.triggered.connect(slot)
            (edit_menu if edit_menu is not None else w).addAction(action)
            w.actions_by_name[name] = action

    # --- opening -------------------------------------------------------------------------------

    @property
    def multi(self) -> bool:
        """More than two keys are open."""
        return len(self.model) > 2

    def ask_for_files(self) -> list[str]:
        start = str(self.window.settings.value("last_dir", str(Path.home())))
        paths, _ = QFileDialog.getOpenFileNames(self.window, "Add key frames (SVG)", start,
                                                SVG_FILTER)
        return order_keys(list(paths))

    def open_dialog(self) -> None:
        """File ▸ Open Keys…: choose the reference and every further key at once."""
        start = str(self.window.settings.value("last_dir", str(Path.home())))
        paths, _ = QFileDialog.getOpenFileNames(
            self.window, "Open key frames (reference first, by name)", start, SVG_FILTER)
        if paths:
            self.window.settings.setValue("last_dir", str(Path(paths[0]).parent))
            self.open_paths(order_keys(list(paths)))

    def _load(self, paths: list[str]) -> list[Drawing] | None:
        drawings = []
        for path in paths:
            drawing = self.window.load_drawing(path)
            if drawing is None:  # the window showed why; nothing changes
                return None
            drawings.append(drawing)
        return drawings

    def open_paths(self, paths: list[str]) -> bool:
        """Open these SVGs as the keys, in this order (the first is the reference)."""
        if len(paths) <= 2:
            return self.window.open_pair(paths[0], paths[1] if len(paths) > 1 else None)
        if not self.window.studio.session.maybe_discard():
            return False
        drawings = self._load(paths)
        if drawings is None:
            return False
        self.model.replace_all(drawings, f"Open {len(drawings)} keys")
        for drawing in drawings:
            if drawing.warnings:
                self.window.statusBar().showMessage(drawing.warnings[0], 8000)
        return True

    def add_files(self, paths: list[str], at: int | None = None) -> bool:
        """Load SVGs and add them as keys (after the last, or before position ``at``)."""
        drawings = self._load([p for p in paths if p])
        if not drawings:
            return False
        if len(self.model) == 0:
            self.model.replace_all(drawings)
        else:
            self.model.add(drawings, at)
        return True

    def pair_opened(self) -> None:
        """The window opened a pair the two-key way: the strip shows those two."""
        w = self.window
        keys = [d for d in (w.reference, w.deformed) if d is not None]
        if list(self.model.keys) == keys:
            return
        self._syncing = True
        try:
            self.model.replace_all(keys, "Open pair")
        finally:
            self._syncing = False
        self.solved, self.solved_keys = None, ()

    def rig_opened(self, rig: Any) -> None:
        """A rig file opened: the strip shows its keys (a re-solve solves them again)."""
        keys = list(getattr(rig, "drawings", (rig.reference, rig.deformed)))
        self._syncing = True
        try:
            self.model.replace_all(keys, "Open rig")
        finally:
            self._syncing = False
        self.solved, self.solved_keys = None, ()

    # --- model -> window -----------------------------------------------------------------------

    def shown_key(self) -> Drawing | None:
        """The key the right pane shows before a rig: the selected one (key 1 if the
        reference is selected)."""
        keys = self.model.keys
        if len(keys) < 2:
            return None
        return keys[self.model.selected] if self.model.selected > 0 else keys[1]

    def _on_keys_changed(self, kind: str) -> None:
        if self._syncing:
            return
        w = self.window
        if kind == "selected":
            self._on_selected_changed()
            return
        w.cancel_solve(quiet=True)
        w.solve_view.reset()
        self.solved, self.solved_keys = None, ()
        self._ref_prev = None
        w.model.open_drawings(self.model.reference, self.shown_key())
        if self.shown_key() is None:
            w.model.deformed = None
        w.ref_pane.set_drawing(w.reference)
        w.def_pane.set_drawing(w.deformed)
        w.corrections.drawings_changed()
        w.panel.progress.setFormat("Ready" if w.model.both_open else "Idle")
        w.update_title()
        if self.multi:
            names = ", ".join(d.name for d in self.model.keys)
            w.statusBar().showMessage(f"{len(self.model)} keys: {names}. Press Ctrl+R to solve "
                                      "one rig over all of them.")
        self.keys_changed.emit()

    def _on_key_clicked(self, k: int) -> None:
        """A click on a chip (even the selected one) shows that key on the posed pane."""
        corrections = getattr(self.window, "corrections", None)
        if corrections is not None and corrections.active:
            if self.multi:
                corrections.key_changed()
            return
        rig = self.window.studio.editor.rig
        if rig is not None and getattr(rig, "n_keys", 2) == len(self.model) > 2:
            self.window.studio.timeline.set_time(float(k))

    def _on_selected_changed(self) -> None:
        w = self.window
        rig = w.studio.editor.rig
        sel = self.model.selected
        corrections = getattr(w, "corrections", None)
        if corrections is not None and corrections.active and self.multi:
            if rig is None and not w.running:  # before a solve: the shown key, as usual
                w.deformed = self.shown_key()
            corrections.key_changed()  # Corrections mode works on the selected key
            w.update_title()
            return
        if rig is not None and getattr(rig, "n_keys", 2) == len(self.model):
            w.studio.timeline.set_time(float(sel))  # the posed pane shows key `sel`
            w.studio.sync_timeline()  # its "Target posed"
            return
        if w.running or rig is not None:
            return
        w.deformed = self.shown_key()
        w.def_pane.set_drawing(w.deformed)
        w.update_title()
        if self.solved is not None and w.deformed is not None and w.reference is not None:
            w.colouring.show_result(self.result_for(self.model.selected),
                                    w.reference.n_curves, w.deformed.n_curves)

    # --- solving -------------------------------------------------------------------------------

    def more_keys(self) -> tuple[Drawing, ...]:
        """Keys 2 … N-1 (empty for a pair): what the solve takes besides the pair."""
        return tuple(self.model.keys[2:]) if self.multi else ()

    def solve_keys(self) -> tuple[Drawing, ...]:
        """Keys 1 … N-1 to solve against the reference."""
        return tuple(self.model.keys[1:])

    def reusable(self, config: Any, corrections: Any) -> list[Any]:
        """Pairwise results of earlier solves this solve can reuse (``None``: solve it): same
        reference, same key, same effective settings, same corrections."""
        known = self.pairwise.known(self.model.reference, self.solve_keys(),  # type: ignore
                                    config, corrections)
        self.reused = tuple(k is not None for k in known)
        self._solving = (config, corrections)
        return known

    def result_for(self, k: int) -> Any:
        """The ``SolveResult`` of key ``k`` (``k >= 1``; 0 gives key 1's) of the last solve."""
        results = self.solved.results
        return results[max(k, 1) - 1]

    def finished(self, result: Any) -> Any:
        """A solve ended: keep a solve over many keys, give the window the selected key's."""
        if not hasattr(result, "results"):
            self.solved, self.solved_keys = None, ()
            return result
        self.solved, self.solved_keys = result, self.solve_keys()
        pairwise = getattr(result, "pairwise", None)
        solving, self._solving = self._solving, None
        if pairwise and solving is not None:
            self.pairwise.remember(self.model.reference, self.solve_keys(),  # type: ignore
                                   solving[0], solving[1], pairwise)
            reused = sum(self.reused)
            if reused:
                self.window.statusBar().showMessage(
                    f"Re-solved: {reused} of {len(pairwise)} keys reused from the last solve.",
                    8000)
        sel = self.model.selected
        self.window.deformed = self.shown_key()
        self.window.def_pane.set_drawing(self.window.deformed)
        return self.result_for(sel)

    def intercept_snapshot(self, snap: Any) -> bool:
        """A snapshot of a many-key solve about a key the right pane does not show: colour
        the reference pane only (and move the progress bar); ``True`` if handled here."""
        key = int(getattr(snap, "key", 1))
        shown = max(self.model.selected, 1)
        if not self.multi or key == shown:
            return False
        w = self.window
        w.panel.progress.setValue(int(round(1000 * snap.progress)))
        w.panel.progress.setFormat(f"key {key}/{len(self.model) - 1}: {snap.stage} — iteration "
                                   f"{snap.iteration + 1}/{snap.iterations}  (%p%)")
        if snap.ref_samples is not None:
            self._ref_samples = snap.ref_samples
        samples = getattr(self, "_ref_samples", None)
        if samples is not None and len(samples) == len(snap.ref_labels) and w.reference:
            labels = np.asarray(snap.ref_labels, dtype=np.int64)
            prev = self._ref_prev if self._ref_prev is not None and \
                len(self._ref_prev) == len(labels) else None
            colours = sample_colours(labels, assign_colours(labels, prev, len(PALETTE)))
            self._ref_prev = colours
            curves = curve_majority(samples.curve, colours, w.reference.n_curves)
            w.ref_pane.set_clusters(curves, samples.xy, colours)
        return True

    def rig_inputs(self) -> tuple[tuple[Drawing, ...], Any] | None:
        """Keys 1 … N-1 and the combined solve, for building a rig over many keys
        (``None``: a pair)."""
        if self.solved is None or len(self.solved_keys) < 2:
            return None
        return self.solved_keys, self.solved
