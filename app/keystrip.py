"""The key strip: a row of thumbnail chips to see, select, reorder, add and remove keys.

It renders a :class:`~toonrig.app.keylist.KeyList` (key 0, the reference, first, marked
"ref") and forwards gestures to it: a click selects a key (the right pane shows it), dragging
a chip along the strip or ◀ / ▶ (``Ctrl+Left`` / ``Ctrl+Right``) moves it, ✕ (``Delete``)
removes it, **+** asks for more SVGs (the window's dialog). Dropping SVG files on the strip
adds them. The strip owns no data: after every model change it is rebuilt from the model.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from PySide6.QtCore import QRectF, QSize, Qt, Signal
from PySide6.QtGui import QColor, QIcon, QImage, QKeySequence, QPainter, QPixmap, QShortcut
from PySide6.QtWidgets import (
    QAbstractItemView,
    QHBoxLayout,
    QListView,
    QListWidget,
    QListWidgetItem,
    QToolButton,
    QVBoxLayout,
    QWidget,
)

from toonrig.core.drawing import Drawing

from .keylist import KeyList
from .style import element_paths

#: Thumbnail size in pixels (square).
THUMB_PX = 72
_KEY_ROLE = Qt.ItemDataRole.UserRole


def thumbnail(drawing: Drawing, size: int = THUMB_PX) -> QPixmap:
    """The drawing rendered into a ``size`` × ``size`` pixmap (aspect kept, white ground)."""
    image = QImage(size, size, QImage.Format.Format_ARGB32_Premultiplied)
    image.fill(QColor("#ffffff"))
    if drawing.n_curves:
        x0, y0, x1, y1 = (float(v) for v in drawing.bbox())
        w, h = max(x1 - x0, 1e-6), max(y1 - y0, 1e-6)
        scale = (size - 6) / max(w, h)
        painter = QPainter(image)
        painter.setRenderHint(QPainter.RenderHint.Antialiasing)
        painter.translate(size / 2.0, size / 2.0)
        painter.scale(scale, scale)
        painter.translate(-(x0 + w / 2.0), -(y0 + h / 2.0))
        for path, pen, brush in element_paths(drawing):
            pen.setCosmetic(True)
            painter.setPen(pen)
            painter.setBrush(brush)
            painter.drawPath(path)
        painter.end()
    return QPixmap.fromImage(image)


class _Chips(QListWidget):
    """The chips themselves: a horizontal icon list whose drag-to-reorder and file drops
    are reported, never applied here (the model decides)."""

    moved = Signal(int, int)
    files_dropped = Signal(list)

    def __init__(self, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.setViewMode(QListView.ViewMode.IconMode)
        self.setFlow(QListView.Flow.LeftToRight)
        self.setWrapping(False)
        self.setMovement(QListView.Movement.Snap)
        self.setIconSize(QSize(THUMB_PX, THUMB_PX))
        self.setGridSize(QSize(THUMB_PX + 28, THUMB_PX + 34))
        self.setSelectionMode(QAbstractItemView.SelectionMode.SingleSelection)
        self.setDragDropMode(QAbstractItemView.DragDropMode.DragDrop)
        self.setDefaultDropAction(Qt.DropAction.MoveAction)
        self.setAcceptDrops(True)
        self.setFixedHeight(THUMB_PX + 52)
        self.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAsNeeded)
        self.setVerticalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)

    @staticmethod
    def _svgs(event) -> list[str]:  # type: ignore[no-untyped-def]
        mime = event.mimeData()
        if not mime.hasUrls():
            return []
        return [u.toLocalFile() for u in mime.urls()
                if u.isLocalFile() and Path(u.toLocalFile()).suffix.lower() in (".svg", ".svgz")]

    def dragEnterEvent(self, event) -> None:  # noqa: N802 (Qt API)
        if self._svgs(event) or event.source() is self:
            event.acceptProposedAction()
        else:
            event.ignore()

    def dragMoveEvent(self, event) -> None:  # noqa: N802 (Qt API)
        event.acceptProposedAction()

    def drop_index(self, x: float) -> int:
        """The position a chip dropped at widget x-coordinate ``x`` goes to."""
        grid = self.gridSize().width()
        return max(0, min(self.count() - 1, int((x + self.horizontalOffset()) // grid)))

    def dropEvent(self, event) -> None:  # noqa: N802 (Qt API)
        files = self._svgs(event)
        if files:
            event.acceptProposedAction()
            self.files_dropped.emit(files)
            return
        if event.source() is self and self.currentRow() >= 0:
            event.setDropAction(Qt.DropAction.IgnoreAction)  # the model moves, not the view
            event.accept()
            self.moved.emit(self.currentRow(), self.drop_index(event.position().x()))


class KeyStrip(QWidget):
    """Chips of every key plus add / remove / move buttons, over a :class:`KeyList`.

    Signals
    -------
    key_clicked(int)
        A chip was clicked (also when its key was already selected).

    Parameters
    ----------
    model : KeyList
    ask_for_files : callable
        Called by **+**; returns the SVG paths the animator chose (the window's dialog).
    open_files : callable
        ``open_files(paths, at)`` loads SVGs and adds them to the model at position ``at``
        (``None``: at the end); the window's loader, so a bad file becomes its dialog.
    """

    key_clicked = Signal(int)

    def __init__(self, model: KeyList, ask_for_files: Callable[[], list[str]],
                 open_files: Callable[[list[str], int | None], object],
                 parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.model = model
        self._ask = ask_for_files
        self._open = open_files
        self.chips = _Chips()
        self.add_button = self._button("+", "Add keys… (SVG files, appended after the last key)")
        self.remove_button = self._button("✕", "Remove the selected key (Delete)")
        self.left_button = self._button("◀", "Move the selected key earlier (Ctrl+Left)")
        self.right_button = self._button("▶", "Move the selected key later (Ctrl+Right)")
        buttons = QVBoxLayout()
        buttons.setContentsMargins(0, 0, 0, 0)
        buttons.setSpacing(2)
        row1, row2 = QHBoxLayout(), QHBoxLayout()
        row1.addWidget(self.add_button)
        row1.addWidget(self.remove_button)
        row2.addWidget(self.left_button)
        row2.addWidget(self.right_button)
        buttons.addLayout(row1)
        buttons.addLayout(row2)
        buttons.addStretch(1)
        lay = QHBoxLayout(self)
        lay.setContentsMargins(4, 2, 4, 2)
        lay.addWidget(self.chips, 1)
        lay.addLayout(buttons)
        self.add_button.clicked.connect(self.add_dialog)
        self.remove_button.clicked.connect(self.remove_selected)
        self.left_button.clicked.connect(lambda: self.move_selected(-1))
        self.right_button.clicked.connect(lambda: self.move_selected(+1))
        self.chips.currentRowChanged.connect(self._on_row_changed)
        self.chips.itemClicked.connect(lambda item: self.key_clicked.emit(self.chips.row(item)))
        self.chips.moved.connect(self._on_chip_moved)
        self.chips.files_dropped.connect(lambda paths: self._open(paths, None))
        for keys, slot in ((QKeySequence.StandardKey.Delete, self.remove_selected),
                           ("Ctrl+Left", lambda: self.move_selected(-1)),
                           ("Ctrl+Right", lambda: self.move_selected(+1))):
            shortcut = QShortcut(QKeySequence(keys), self.chips)
            shortcut.setContext(Qt.ShortcutContext.WidgetShortcut)
            shortcut.activated.connect(slot)
        self._icons: dict[int, QIcon] = {}
        model.changed.connect(self._on_model_changed)
        self._rebuild()

    def _button(self, text: str, tip: str) -> QToolButton:
        button = QToolButton()
        button.setText(text)
        button.setToolTip(tip)
        button.setAutoRaise(True)
        return button

    # --- gestures -> model ---------------------------------------------------------------------

    def add_dialog(self) -> None:
        paths = self._ask()
        if paths:
            self._open(list(paths), None)

    def remove_selected(self) -> None:
        if len(self.model) > 1:
            self.model.remove(self.model.selected)

    def move_selected(self, step: int) -> None:
        i = self.model.selected
        j = i + step
        if 0 <= j < len(self.model):
            self.model.move(i, j)

    def _on_row_changed(self, row: int) -> None:
        if 0 <= row < len(self.model):
            self.model.select(row)

    def _on_chip_moved(self, src: int, dst: int) -> None:
        if src != dst:
            self.model.move(src, dst)

    # --- model -> view -------------------------------------------------------------------------

    def _on_model_changed(self, kind: str) -> None:
        if kind == "selected":
            self._sync_selection()
        else:
            self._rebuild()

    def _icon(self, drawing: Drawing) -> QIcon:
        key = id(drawing)
        if key not in self._icons:
            self._icons[key] = QIcon(thumbnail(drawing))
        return self._icons[key]

    def _rebuild(self) -> None:
        keys = self.model.keys
        alive = {id(d) for d in keys}
        self._icons = {k: v for k, v in self._icons.items() if k in alive}
        self.chips.blockSignals(True)
        self.chips.clear()
        for i, drawing in enumerate(keys):
            label = f"{i} · ref\n{drawing.name}" if i == 0 else f"{i}\n{drawing.name}"
            item = QListWidgetItem(self._icon(drawing), label)
            item.setToolTip(f"Key {i}{' (reference)' if i == 0 else ''}: {drawing.name}, "
                            f"{drawing.n_curves} curves")
            item.setData(_KEY_ROLE, i)
            item.setSizeHint(self.chips.gridSize())
            item.setTextAlignment(Qt.AlignmentFlag.AlignHCenter | Qt.AlignmentFlag.AlignTop)
            self.chips.addItem(item)
        self.chips.blockSignals(False)
        self._sync_selection()

    def _sync_selection(self) -> None:
        n = len(self.model)
        self.chips.blockSignals(True)
        if n:
            self.chips.setCurrentRow(self.model.selected)
        self.chips.blockSignals(False)
        sel = self.model.selected
        self.remove_button.setEnabled(n > 1)
        self.left_button.setEnabled(n > 1 and sel > 0)
        self.right_button.setEnabled(n > 1 and sel < n - 1)

    def chip_rect(self, index: int) -> QRectF:
        """The chip's rectangle in the chips widget's viewport (for tests and gestures)."""
        return QRectF(self.chips.visualItemRect(self.chips.item(index)))
