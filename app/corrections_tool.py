"""The Corrections mode: the Qt layer over :class:`~toonrig.app.corrections_model.CorrectionsModel`.

Widgets here render the model and forward gestures to it; the state lives in the model.

* Click a point on the reference pane (it also selects the curve under it; Shift adds), then
  the point it should match on the deformed pane: a **pin**, drawn as a numbered pair of
  markers. Drag a marker to move that end; select one (click it) and press Delete.
* Drag on empty reference space: a box selects the curves inside it; ``Ctrl``-drag (or any
  drag with the panel's **Lasso** on) draws a freehand **lasso** and selects the curves most of
  whose points fall inside it (``Shift`` adds to the selection; each is an undo step).
  **Merge** makes the selection one handle; **Split** splits it off its handle.
* On the deformed pane (the deformed key with each handle's disc at its solved pivot): drag a
  disc onto another to hang it from that one; double-click a disc to **name** it; the disc
  nearest the cursor is picked (predictable where two handles sit together).
* **Next alternative** (Tab) on the selected handle cycles the solver's usual ambiguities
  (its half-turn, its mirror image, the other places its candidates fit: the other arm's) as
  a lock, re-skinned at once.
* **Re-solve** solves again with every correction.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import TYPE_CHECKING, Any

import numpy as np
from PySide6.QtCore import QEvent, QObject, QPointF, QRectF, Qt
from PySide6.QtGui import (
    QAction,
    QColor,
    QKeySequence,
    QPainterPath,
    QPen,
    QPolygonF,
)
from PySide6.QtWidgets import (
    QDockWidget,
    QGraphicsPathItem,
    QGraphicsRectItem,
    QGridLayout,
    QInputDialog,
    QLabel,
    QListWidget,
    QListWidgetItem,
    QPushButton,
    QVBoxLayout,
    QWidget,
)

from toonrig.core.corrections import CurveRef, curve_name
from toonrig.core.geometry import apply, bezier_points
from toonrig.core.rig import Rig

from .alternatives import alternatives
from .colouring import rig_colours
from .corrections_model import CorrectionsModel, curves_in_lasso, describe, preview_rig
from .markers import LABEL_GAP_PX, SELECT_COLOUR, Marker, label_offsets, label_width, pick
from .palette import curve_majority, sample_colours
from .pane import DrawingPane
from .style import curves_path

if TYPE_CHECKING:
    from .window import MainWindow

#: Screen radius (pixels) of pin markers and handle discs, and the pick distance.
MARKER_PX, DISC_PX, PICK_PX = 8.0, 9.0, 12.0
#: A press that moves less than this (pixels) is a click, not a drag.
CLICK_PX = 4.0
REF_COLOUR, DEF_COLOUR = "#1f6fd1", "#d1601f"


def _polygon_path(points: list[np.ndarray]) -> QPainterPath:
    """A closed path through ``points`` (the lasso as drawn so far)."""
    path = QPainterPath()
    path.addPolygon(QPolygonF([QPointF(float(p[0]), float(p[1])) for p in points]))
    path.closeSubpath()
    return path


class CorrectionsPanel(QWidget):
    """The dock's buttons, the list of corrections and what the last solve did not satisfy."""

    def __init__(self) -> None:
        super().__init__()
        lay = QVBoxLayout(self)
        self.mode = QPushButton("Corrections mode")
        self.mode.setCheckable(True)
        self.mode.setToolTip("Click reference then deformed: a pin. Lasso/click curves, then "
                             "Merge or Split. Drag a handle onto another: its parent. "
                             "Double-click a handle: name it.")
        lay.addWidget(self.mode)
        grid = QGridLayout()
        self.merge, self.split = QPushButton("Merge"), QPushButton("Split")
        self.next_alt, self.resolve = QPushButton("Next alternative (Tab)"), QPushButton(
            "Re-solve")
        self.undo, self.redo = QPushButton("Undo"), QPushButton("Redo")
        self.delete = QPushButton("Delete")
        self.lasso = QPushButton("Lasso")
        self.lasso.setCheckable(True)
        self.lasso.setToolTip("Drag a freehand lasso around curves to select them (or Ctrl-drag "
                              "with this off); Shift adds to the selection.")
        for k, b in enumerate((self.merge, self.split, self.next_alt, self.resolve, self.undo,
                               self.redo, self.delete, self.lasso)):
            grid.addWidget(b, k // 2, k % 2)
        lay.addLayout(grid)
        self.hint = QLabel("")
        self.hint.setWordWrap(True)
        lay.addWidget(self.hint)
        self.items = QListWidget()
        lay.addWidget(self.items, 1)
        self.unsatisfied = QLabel("")
        self.unsatisfied.setWordWrap(True)
        self.unsatisfied.setStyleSheet("color: #b03020;")
        lay.addWidget(self.unsatisfied)


class CorrectionsTool(QObject):
    """Corrections mode of a :class:`MainWindow`: renders :attr:`model`, forwards gestures."""

    def __init__(self, window: MainWindow) -> None:
        super().__init__(window)
        self.window = window
        self.model = CorrectionsModel()
        self.panel = CorrectionsPanel()
        self.dock = QDockWidget("Corrections", window)
        self.dock.setObjectName("corrections_dock")
        self.dock.setWidget(self.panel)
        window.addDockWidget(Qt.DockWidgetArea.RightDockWidgetArea, self.dock)
        solve_dock = window.findChild(QDockWidget, "solve_dock")
        if solve_dock is not None:  # a tab beside the Solve panel: the panes keep their size
            window.tabifyDockWidget(solve_dock, self.dock)
            solve_dock.raise_()
        self.dock.hide()  # shown by Edit ▸ Corrections Mode (C): the panes keep their size
        self.active = False
        self.base: Rig | None = None  # the rig as solved (before previewed corrections)
        self.selected_handle: int | None = None
        self.selected_pin: int | None = None
        self._alternative: dict[int, int] = {}
        self._options: dict[int, list[tuple[str, np.ndarray]]] = {}
        self._ref_markers: list[Marker] = []
        self._def_markers: list[Marker] = []
        self._discs: list[Marker] = []
        self._pending_marker: Marker | None = None
        #: The last pick (which list, where, which item): a click on that spot cycles ties.
        self._last_pick: dict[str, tuple[tuple[float, float], int | None]] = {}
        self._selection = QGraphicsPathItem()  # the selected curves on the reference
        self._selection_placed = QGraphicsPathItem()  # ... and as the rig places them
        self._lasso = QGraphicsRectItem()  # the box being dragged
        self._freehand = QGraphicsPathItem()  # the lasso being drawn
        self._press: dict[str, Any] | None = None
        self._curve_points: np.ndarray | None = None
        self._saved_shortcuts: dict[str, list[QKeySequence]] = {}
        pen = QPen(QColor("#333333"), 1.0, Qt.PenStyle.DashLine)
        pen.setCosmetic(True)
        for item in (self._lasso, self._freehand):
            item.setPen(pen)
            item.setZValue(30.0)
            item.setVisible(False)
            window.ref_pane.scene().addItem(item)
        self._freehand.setBrush(QColor(40, 40, 40, 25))
        p = self.panel
        p.mode.toggled.connect(self.set_active)
        p.merge.clicked.connect(self.merge)
        p.split.clicked.connect(self.split)
        p.next_alt.clicked.connect(self.next_alternative)
        p.resolve.clicked.connect(self.resolve)
        p.undo.clicked.connect(self.model.undo)
        p.redo.clicked.connect(self.model.redo)
        p.delete.clicked.connect(self.delete_selected)
        self.actions: dict[str, QAction] = {}
        mode = QAction("&Corrections Mode", window)
        mode.setObjectName("corrections_mode")
        mode.setCheckable(True)
        mode.setShortcut(QKeySequence("C"))
        mode.setShortcutContext(Qt.ShortcutContext.WindowShortcut)
        mode.toggled.connect(self.set_active)
        p.mode.toggled.connect(mode.setChecked)
        window.actions_by_name["corrections_mode"] = mode
        self.mode_action = mode
        for name, keys, slot in (("corr_undo", ["Ctrl+Z"], self.model.undo),
                                 ("corr_redo", ["Ctrl+Shift+Z", "Ctrl+Y"], self.model.redo),
                                 ("corr_next", ["Tab"], self.next_alternative),
                                 ("corr_delete", ["Delete", "Backspace"], self.delete_selected)):
            act = QAction(name, window)
            act.setObjectName(name)
            act.setShortcuts([QKeySequence(k) for k in keys])
            act.setShortcutContext(Qt.ShortcutContext.WindowShortcut)
            act.triggered.connect(slot)
            act.setEnabled(False)
            window.addAction(act)
            self.actions[name] = act
        self.model.changed.connect(self._on_model_changed)
        self.model.selection_changed.connect(self._on_selection_changed)
        self.model.pending_changed.connect(self._on_pending_changed)
        self._viewports = (window.ref_pane.viewport(), window.def_pane.viewport())
        for viewport in self._viewports:
            viewport.installEventFilter(self)
        self._refresh_panel()

    # --- the rig ---------------------------------------------------------------------------
    @property
    def rig(self) -> Rig | None:
        """The rig on screen (with the previewed corrections)."""
        return self.window.model.rig

    @property
    def key(self) -> int:
        """The key the right pane shows in this mode (1 for a pair): over many keys, the one
        selected in the key strip (key 1 when the reference is selected). Pins made now
        name it."""
        keys_ui = getattr(self.window, "keys_ui", None)
        if keys_ui is None or not keys_ui.multi:
            return 1
        return max(int(keys_ui.model.selected), 1)

    def key_drawing(self) -> Any:
        """The drawing of :attr:`key` (the rig's, else the open key's)."""
        rig = self.rig
        k = self.key
        if rig is not None and k < rig.n_keys:
            return rig.drawings[k]
        keys_ui = getattr(self.window, "keys_ui", None)
        if keys_ui is not None and keys_ui.multi and k < len(keys_ui.model):
            return keys_ui.model.keys[k]
        return self.window.deformed

    def key_changed(self) -> None:
        """Another key was selected in the strip: show it (its pins and discs) here."""
        if self.active:
            self.model.start_pin(None)
            self._show_deformed()
            self._refresh()
            self.window.studio.update_titles()

    def rig_ready(self, rig: Rig | None) -> None:
        """A rig was solved or opened: it is the new base; its corrections are the model's."""
        self.base = rig.with_pose(None) if rig is not None else None
        if rig is not None and rig.corrections != self.model.corrections:
            self.model.reset(rig.corrections)
        self._alternative.clear()
        self._options.clear()
        self._curve_points = None
        self.selected_handle = None
        self._preview()
        if self.active and rig is not None:
            self.window.studio.timeline.setEnabled(False)
            self._show_deformed()
            self.window.studio.update_titles()
        self._refresh()
        self._refresh_panel()

    def drawings_changed(self) -> None:
        """New key frames: corrections made for the old ones are dropped."""
        self.base = None
        self._curve_points = None
        self.model.reset()
        self._refresh()

    def cleared(self) -> None:
        """The rig went away (a solve started): drop the handle discs, keep the pins."""
        for disc in self._discs:
            disc.scene().removeItem(disc)
        self._discs = []

    # --- mode -----------------------------------------------------------------------------
    def set_active(self, on: bool) -> None:
        """Enter or leave Corrections mode."""
        if on == self.active:
            return
        w = self.window
        self.active = on
        if self.panel.mode.isChecked() != on:
            self.panel.mode.setChecked(on)
        if self.mode_action.isChecked() != on:
            self.mode_action.setChecked(on)
        if on:
            self.dock.show()
            self.dock.raise_()
        for act in self.actions.values():
            act.setEnabled(on)
        for name in ("undo", "redo"):  # the pose undo gives its keys to the corrections'
            pose_act = w.actions_by_name.get(name)
            if pose_act is None:
                continue
            if on:
                self._saved_shortcuts[name] = pose_act.shortcuts()
                pose_act.setShortcuts([])
            else:
                pose_act.setShortcuts(self._saved_shortcuts.get(name, []))
        studio = w.studio
        studio.timeline.setEnabled(not on and studio.editor.rig is not None)
        if on:
            self._show_deformed()
        else:
            if studio.editor.rig is not None:
                studio.editor.set_rig(studio.editor.rig, studio.editor.colours)
                studio.editor.set_time(studio.timeline.t)
        self._refresh()
        self._refresh_panel()
        studio.update_titles()

    def _show_deformed(self) -> None:
        """The right pane shows the deformed key (cluster colours), where pins end."""
        w = self.window
        editor = w.studio.editor
        rig, k = self.rig, self.key
        if editor.rig is not None:
            editor.set_time(float(k) if editor.keys_mode else 1.0)
        drawing = self.key_drawing()
        w.def_pane.set_drawing(drawing)
        if k > 1 and rig is not None and k < rig.n_keys:  # key k's clusters, as solved
            key = rig.keys[k - 1]
            colours = sample_colours(key.labels, rig_colours(rig))
            w.def_pane.set_clusters(curve_majority(key.samples.curve, colours,
                                                   drawing.n_curves), key.samples.xy, colours)
        elif drawing is w.deformed:
            w.clusters.paint()  # the colouring model's picture on the bare deformed key
        for item in editor.handles:
            item.setVisible(False)

    # --- rendering --------------------------------------------------------------------------
    def _refresh(self) -> None:
        w = self.window
        for item in self._ref_markers + self._def_markers + self._discs:
            if item.scene() is not None:
                item.scene().removeItem(item)
        self._ref_markers, self._def_markers, self._discs = [], [], []
        if not self.active:
            self._on_pending_changed()
            self._on_selection_changed()
            return
        shown = self.key
        for k, pin in enumerate(self.model.corrections.pins):
            for pane, xy, colour, out in ((w.ref_pane, pin.ref, REF_COLOUR, self._ref_markers),
                                          (w.def_pane, pin.deformed, DEF_COLOUR,
                                           self._def_markers)):
                m = Marker(colour, str(k + 1), MARKER_PX)
                m.setPos(*xy)
                m.set_selected(k == self.selected_pin)
                m.setVisible(pin.key == shown)  # another key's pin: shown with that key
                pane.scene().addItem(m)
                out.append(m)
        rig = self.rig
        if rig is not None and shown < rig.n_keys and w.def_pane.drawing is rig.drawings[shown]:
            where = apply(rig.key_pose(shown).transforms, rig.pivots)
            colours = w.studio.editor.colours
            for h in range(rig.n_handles):
                disc = Marker(colours[h % len(colours)] if colours else "#4e79a7", "",
                              DISC_PX, rig.handle_label(h))
                disc.setPos(*where[h])
                disc.setToolTip(f"{rig.handle_label(h)}: drag onto another handle to hang it "
                                "there; double-click to name it")
                disc.set_selected(h == self.selected_handle)
                w.def_pane.scene().addItem(disc)
                self._discs.append(disc)
            px = np.array([[w.def_pane.mapFromScene(float(x), float(y)).x(),
                            w.def_pane.mapFromScene(float(x), float(y)).y()] for x, y in where])
            widths = np.array([DISC_PX + LABEL_GAP_PX + label_width(d.label, DISC_PX)
                               for d in self._discs])
            pins = [w.def_pane.mapFromScene(m.pos()) for m in self._def_markers if m.isVisible()]
            others = np.array([[p.x(), p.y()] for p in pins], float).reshape(-1, 2)
            offsets = label_offsets(px.reshape(-1, 2), widths, 1.6 * DISC_PX, others, DISC_PX)
            for disc, dy in zip(self._discs, offsets, strict=True):
                disc.prepareGeometryChange()
                disc.label_dy = float(dy)
        self._on_pending_changed()
        self._on_selection_changed()

    def _on_pending_changed(self) -> None:
        if self._pending_marker is not None and self._pending_marker.scene() is not None:
            self._pending_marker.scene().removeItem(self._pending_marker)
        self._pending_marker = None
        pending = self.model.pending
        if self.active and pending is not None:
            m = Marker(REF_COLOUR, str(len(self.model.corrections.pins) + 1), MARKER_PX)
            m.setOpacity(0.55)
            m.setPos(*pending)
            self.window.ref_pane.scene().addItem(m)
            self._pending_marker = m
        self._hint()

    def _on_selection_changed(self) -> None:
        w = self.window
        for old in (self._selection, self._selection_placed):
            if old.scene() is not None:
                old.scene().removeItem(old)
        sel = list(self.model.selected)
        if self.active and sel and w.reference is not None:
            self._selection = self._outline(w.reference.curves[sel], w.ref_pane, solid=True)
            rig, k = self.rig, self.key
            if rig is not None and k < rig.n_keys and w.def_pane.drawing is rig.drawings[k]:
                # ... and where the solved rig puts them on the shown key: a wrong match
                # shows at a glance (dashed, over that key's drawing)
                self._selection_placed = self._outline(rig.frame(float(k))[sel], w.def_pane,
                                                       solid=False)
        self._hint()

    @staticmethod
    def _outline(curves: np.ndarray, pane: DrawingPane, solid: bool) -> QGraphicsPathItem:
        """The selected curves ``(k, 4, 2)`` outlined on ``pane`` (above the clusters)."""
        item = QGraphicsPathItem(curves_path(curves))
        pen = QPen(QColor(SELECT_COLOUR), 4.0 if solid else 2.5)
        if not solid:
            pen.setStyle(Qt.PenStyle.DashLine)
        pen.setCosmetic(True)
        item.setPen(pen)
        item.setZValue(15.0)
        pane.scene().addItem(item)
        return item

    def _hint(self) -> None:
        if not self.active:
            self.panel.hint.setText("Turn on Corrections mode to pin, merge, split, re-parent "
                                    "and name.")
        elif self.model.pending is not None:
            self.panel.hint.setText("Now click the matching point on the deformed pane.")
        else:
            n = len(self.model.selected)
            self.panel.hint.setText(f"{n} curve{'s' if n != 1 else ''} selected. Click a "
                                    "reference point to start a pin.")

    def _on_model_changed(self, text: str) -> None:
        self._preview()
        if self.selected_pin is not None and self.selected_pin >= len(
                self.model.corrections.pins):
            self.selected_pin = None
        self._refresh()
        self._refresh_panel()
        self.window.statusBar().showMessage(text, 4000)

    def _preview(self) -> None:
        """Show the locks, tree and names at once (no solve needed for those)."""
        if self.base is None:
            return
        session = self.window.model
        if session.rig is None:
            return
        rig = preview_rig(self.base, self.model.corrections).with_pose(session.pose)
        if self.active:
            session.rig = rig  # what Save writes; the posed pane is redrawn on leaving the mode
        else:
            editor = self.window.studio.editor
            editor.set_rig(rig, editor.colours)

    def _refresh_panel(self) -> None:
        p = self.panel
        p.items.clear()
        for kind, index, text in describe(self.model.corrections):
            item = QListWidgetItem(text)
            item.setData(Qt.ItemDataRole.UserRole, (kind, index))
            p.items.addItem(item)
        p.undo.setEnabled(self.model.can_undo)
        p.redo.setEnabled(self.model.can_redo)
        p.undo.setToolTip(self.model.undo_text())
        rig = self.rig
        lines = tuple(rig.result.unsatisfied) if rig is not None else ()
        solved = getattr(getattr(self.window, "keys_ui", None), "solved", None)
        if rig is not None and rig.n_keys > 2 and solved is not None:  # every key's, named
            lines = tuple(f"key {k}: {line}" for k, r in enumerate(solved.results, start=1)
                          for line in r.unsatisfied)
        p.unsatisfied.setText("" if not lines else "Not satisfied by the last solve:\n• "
                              + "\n• ".join(lines))
        has_rig = rig is not None
        for b in (p.merge, p.split):
            b.setEnabled(self.active and self.window.reference is not None)
        p.next_alt.setEnabled(self.active and has_rig)
        p.resolve.setEnabled(self.window.reference is not None
                             and self.window.deformed is not None)
        self._hint()

    # --- gestures ---------------------------------------------------------------------------
    def eventFilter(self, obj: QObject, event: QEvent) -> bool:  # noqa: N802 (Qt API)
        if not self.active or obj not in self._viewports:
            return False
        try:
            return self._gesture(obj is self._viewports[0], event)
        except RuntimeError:  # the window is being destroyed
            return False

    def _gesture(self, on_reference: bool, event: QEvent) -> bool:
        w = self.window
        pane = w.ref_pane if on_reference else w.def_pane
        kind = event.type()
        if kind not in (QEvent.Type.MouseButtonPress, QEvent.Type.MouseMove,
                        QEvent.Type.MouseButtonRelease, QEvent.Type.MouseButtonDblClick):
            return False
        if event.button() not in (Qt.MouseButton.LeftButton, Qt.MouseButton.NoButton):  # type: ignore[attr-defined]
            return False
        pos = event.position()  # type: ignore[attr-defined]
        scene = pane.mapToScene(pos.toPoint())
        xy = np.array([scene.x(), scene.y()])
        mods = event.modifiers()  # type: ignore[attr-defined]
        shift = bool(mods & Qt.KeyboardModifier.ShiftModifier)
        lasso = bool(mods & Qt.KeyboardModifier.ControlModifier) or self.panel.lasso.isChecked()
        side = "ref" if pane is w.ref_pane else "deformed"
        if kind == QEvent.Type.MouseButtonDblClick:
            if side == "deformed":
                h = self._pick(self._discs, pane, xy)
                if h is not None:
                    self.name_handle(h)
            return True
        if kind == QEvent.Type.MouseButtonPress:
            markers = self._ref_markers if side == "ref" else self._def_markers
            pin = self._pick(markers, pane, xy, cycle=True)
            disc = self._pick(self._discs, pane, xy, cycle=True) if side == "deformed" else None
            self._press = {"side": side, "xy": xy, "px": (pos.x(), pos.y()), "pin": pin,
                           "disc": disc, "moved": False, "shift": shift,
                           "lasso": [xy] if lasso and side == "ref" else None}
            return True
        press = self._press
        if press is None or press["side"] != side:
            return False
        if kind == QEvent.Type.MouseMove:
            if math.hypot(pos.x() - press["px"][0], pos.y() - press["px"][1]) > CLICK_PX:
                press["moved"] = True
            if not press["moved"]:
                return True
            if press["pin"] is not None:
                markers = self._ref_markers if side == "ref" else self._def_markers
                markers[press["pin"]].setPos(*xy)
            elif press["disc"] is not None:
                self._discs[press["disc"]].setPos(*xy)
            elif press["lasso"] is not None:
                press["lasso"].append(xy)
                self._freehand.setPath(_polygon_path(press["lasso"]))
                self._freehand.setVisible(True)
            elif side == "ref":
                a = press["xy"]
                self._lasso.setRect(QRectF(QPointF(min(a[0], xy[0]), min(a[1], xy[1])),
                                           QPointF(max(a[0], xy[0]), max(a[1], xy[1]))))
                self._lasso.setVisible(True)
            return True
        # release
        self._press = None
        self._lasso.setVisible(False)
        self._freehand.setVisible(False)
        if press["pin"] is not None:
            self.selected_pin = press["pin"]
            if press["moved"]:
                self.model.move_pin(press["pin"], side, (float(xy[0]), float(xy[1])))
            else:
                self._refresh()
            return True
        if press["disc"] is not None:
            h = press["disc"]
            target = self._pick(self._discs, pane, xy, exclude=h) if press["moved"] else None
            if target is not None:
                self.set_parent(h, target)
            else:
                self.selected_handle = h
                self._refresh()
            return True
        if side == "ref":
            if press["moved"] and press["lasso"] is not None:
                self.select_in_lasso(np.array(press["lasso"] + [xy]), press["shift"])
            elif press["moved"]:
                self.select_in_box(press["xy"], xy, press["shift"])
            else:
                curve = self.curve_at(xy, pane)
                self.model.select([] if curve is None else [curve], add=press["shift"])
                self.model.start_pin((float(xy[0]), float(xy[1])))
        elif not press["moved"] and self.model.pending is not None:
            self.model.finish_pin((float(xy[0]), float(xy[1])), self.key)
        return True

    def _pick(self, items: list[Marker], pane: DrawingPane, xy: np.ndarray,
              exclude: int | None = None, cycle: bool = False) -> int | None:
        """The item whose centre is nearest ``xy`` within ``PICK_PX``; clicking again on the
        same spot cycles the items whose centres tie (:func:`~toonrig.app.markers.pick`)."""
        scale = pane.transform().m11() or 1.0
        d = [math.inf if k == exclude or not item.isVisible() else
             math.hypot(item.pos().x() - xy[0], item.pos().y() - xy[1]) * scale
             for k, item in enumerate(items)]
        kind = "discs" if items is self._discs else "ref" if items is self._ref_markers else "def"
        last = self._last_pick.get(kind)
        again = last is not None and math.hypot(
            (last[0][0] - xy[0]) * scale, (last[0][1] - xy[1]) * scale) <= CLICK_PX
        previous = last[1] if again and last is not None else None
        if not cycle:  # a drop target, or the double-click that follows a pick: no cycling
            if exclude is None and previous is not None and previous < len(items):
                return previous
            return pick(d, PICK_PX)
        chosen = pick(d, PICK_PX, previous, again)
        self._last_pick[kind] = ((float(xy[0]), float(xy[1])), chosen)
        return chosen

    def _points(self) -> np.ndarray:
        if self._curve_points is None:
            ref = self.window.reference
            t = np.linspace(0.0, 1.0, 17)
            self._curve_points = (bezier_points(ref.curves, np.tile(t, (ref.n_curves, 1)))
                                  if ref is not None else np.zeros((0, 17, 2)))
        return self._curve_points

    def curve_at(self, xy: np.ndarray, pane: DrawingPane) -> int | None:
        """The reference curve nearest ``xy`` within ``PICK_PX`` screen pixels."""
        pts = self._points()
        if pts.size == 0:
            return None
        d = np.linalg.norm(pts - xy, axis=2).min(1)
        c = int(np.argmin(d))
        return c if d[c] * (pane.transform().m11() or 1.0) <= PICK_PX else None

    def select_in_box(self, a: np.ndarray, b: np.ndarray, add: bool) -> None:
        """Select the reference curves lying wholly inside the box with corners ``a``, ``b``."""
        lo, hi = np.minimum(a, b), np.maximum(a, b)
        pts = self._points()
        inside = np.all((pts >= lo) & (pts <= hi), axis=(1, 2))
        self.model.select_region(np.flatnonzero(inside).tolist(), add=add)

    def select_in_lasso(self, polygon: np.ndarray, add: bool) -> None:
        """Select the reference curves most of whose points lie inside the freehand
        ``polygon`` ``(M, 2)`` (scene units; closed from its last point to its first)."""
        chosen = curves_in_lasso(self._points(), polygon)
        self.model.select_region(chosen.tolist(), add=add,
                                 text=f"Lasso {len(chosen)} curve{'s' if len(chosen) != 1 else ''}")

    # --- actions ----------------------------------------------------------------------------
    def _names(self, curves: Iterable[int]) -> list[CurveRef]:
        ref = self.window.reference
        assert ref is not None
        return [curve_name(ref, int(c)) for c in curves]

    def merge(self) -> bool:
        """Merge: the selected curves move as one handle."""
        return self.model.merge(self._names(self.model.selected))

    def split(self) -> bool:
        """Split: the selection leaves its handle (the rest stays together)."""
        sel = list(self.model.selected)
        if not sel:
            return False
        rest: list[int] = []
        rig = self.rig
        if rig is not None:
            ch = rig.curve_handles()
            mine = np.isin(ch, ch[sel])
            mine[sel] = False
            others = np.flatnonzero(mine)
            if others.size:
                centre = self._points()[sel].reshape(-1, 2).mean(0)
                dist = np.linalg.norm(self._points()[others].mean(1) - centre, axis=1)
                rest = [int(others[int(np.argmin(dist))])]
        return self.model.split(self._names(sel), self._names(rest))

    def _solved_rig(self) -> Rig:
        """The rig on screen (the gestures that need one run only when there is one)."""
        rig = self.rig
        assert rig is not None
        return rig

    def _handle_curve(self, h: int) -> CurveRef:
        """A curve that stands for handle ``h`` (its heaviest one)."""
        rig = self._solved_rig()
        weight = rig.control_weights[:, :, h].mean(1)
        return curve_name(rig.reference, int(np.argmax(weight)))

    def set_parent(self, child: int, parent: int) -> None:
        """Hang handle ``child`` from handle ``parent`` (dragged disc onto disc)."""
        rig = self._solved_rig()
        self.model.set_parent(self._handle_curve(child), self._handle_curve(parent),
                              f"Hang {rig.handle_label(child)} from {rig.handle_label(parent)}")

    def ask_text(self, title: str, label: str, text: str) -> str | None:
        """A one-line question (replaced in tests)."""
        value, ok = QInputDialog.getText(self.window, title, label, text=text)
        return value if ok else None

    def name_handle(self, h: int) -> None:
        """Double-click: name handle ``h``."""
        rig = self._solved_rig()
        current = rig.names[h] or ""
        name = self.ask_text("Name handle", f"Part name for {rig.handle_label(h)}:", current)
        if name is None or name.strip() == current:
            return
        self.model.set_name(self._handle_curve(h), name.strip()[:200],
                            f"Name {rig.handle_label(h)} “{name.strip()}”")

    def alternatives(self, h: int) -> list[tuple[str, np.ndarray]]:
        """Handle ``h``'s solved transform and its look-alikes (root user space), named:
        half-turn, mirror image and the other places its cluster fits (the other arm's),
        ranked by the data costs the last solve kept (:mod:`.alternatives`)."""
        assert self.base is not None
        box = getattr(getattr(self.window, "solver", None), "reuse", None)
        if h not in self._options:  # the candidates are ranked once per handle and rig
            self._options[h] = alternatives(self.base, h, box)
        return self._options[h]

    def next_alternative(self) -> bool:
        """Tab: the selected handle (or the selected curves' handle) takes its next
        alternative, kept as a lock and shown at once."""
        rig = self.rig
        if rig is None or self.base is None:
            return False
        if self.key != 1:  # alternatives and locks are key 1's transforms
            self.window.statusBar().showMessage(
                "Next alternative works on key 1 (its transforms are what a lock keeps); "
                "select key 1 in the key strip, or pin this key's points.", 5000)
            return False
        h = self.selected_handle
        if h is None and self.model.selected:
            h = int(np.bincount(rig.curve_handles()[list(self.model.selected)]).argmax())
        if h is None:
            self.window.statusBar().showMessage("Select a handle (click its disc) or its "
                                                "curves first.", 4000)
            return False
        options = self.alternatives(h)
        k = (self._alternative.get(h, 0) + 1) % len(options)
        self._alternative[h] = k
        curves = self._names(np.flatnonzero(self.base.curve_handles() == h))
        name, matrix = options[k]
        self.model.lock(curves, matrix, f"{rig.handle_label(h)}: {name} alternative")
        self.window.statusBar().showMessage(
            f"{rig.handle_label(h)}: {name} ({k + 1} of {len(options)}; Tab for the next)", 4000)
        return True

    def delete_selected(self) -> bool:
        """Delete: the selected pin, else the correction selected in the list."""
        if self.selected_pin is not None:
            k, self.selected_pin = self.selected_pin, None
            self.model.delete_pin(k)
            return True
        item = self.panel.items.currentItem()
        if item is None:
            return False
        kind, index = item.data(Qt.ItemDataRole.UserRole)
        self.model.remove(kind, index)
        return True

    def resolve(self) -> bool:
        """Solve again with every correction."""
        return bool(self.window.run_solve())
