"""Help ▸ Keyboard Shortcuts: every shortcut of the window, listed from its actions.

The list is built from the actions themselves, so it never goes stale. The About box (with the
dependencies' licences) lives beside it in the same Help menu when present.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from PySide6.QtGui import QAction, QKeySequence
from PySide6.QtWidgets import QDialog, QMenu, QTableWidget, QTableWidgetItem, QVBoxLayout

if TYPE_CHECKING:
    from .window import MainWindow

#: Shortcuts that are gestures, not actions (the panes and the Corrections mode).
GESTURES = (
    ("Drag a handle's disc / ring (Shift-drag)", "move / rotate it"),
    ("Mouse wheel / drag empty space", "zoom / pan"),
    ("Corrections: click reference, then deformed", "add a pin"),
    ("Corrections: click / Shift-click / drag a box", "select curves"),
    ("Corrections: Ctrl-drag (or Lasso on)", "freehand lasso: select curves inside"),
    ("Corrections: drag a handle disc onto another", "hang it from that one"),
    ("Corrections: double-click a handle disc", "name it"),
)

_NAMES = {"corr_undo": "Undo correction", "corr_redo": "Redo correction",
          "corr_next": "Next alternative (Corrections)",
          "corr_delete": "Delete pin / correction (Corrections)"}


def shortcut_rows(window: MainWindow) -> list[tuple[str, str]]:
    """``(what, keys)`` for every action of the window with a shortcut, then the gestures."""
    rows: list[tuple[str, str]] = []
    seen: set[tuple[str, str]] = set()
    for act in window.findChildren(QAction):
        keys = ", ".join(k.toString(QKeySequence.SequenceFormat.NativeText)
                         for k in act.shortcuts() if not k.isEmpty())
        if not keys:
            continue
        text = _NAMES.get(act.objectName(), act.text().replace("&", "").rstrip("…"))
        if (text, keys) not in seen:
            seen.add((text, keys))
            rows.append((text, keys))
    rows.sort(key=lambda r: r[0].lower())
    return rows + [(what, keys) for what, keys in GESTURES]


def help_menu(window: MainWindow) -> QMenu:
    """The window's Help menu (made if there is none yet)."""
    for action in window.menuBar().actions():
        menu = action.menu()
        if menu is not None and action.text().replace("&", "") == "Help":
            return menu  # type: ignore[return-value]
    return window.menuBar().addMenu("&Help")


def build_help_menu(window: MainWindow) -> None:
    """Add Help ▸ Keyboard Shortcuts (F1) and Help ▸ About toonrig (app/about.py)."""
    menu = help_menu(window)
    act = QAction("&Keyboard Shortcuts…", window)
    act.setObjectName("shortcuts")
    act.setShortcut(QKeySequence("F1"))
    act.triggered.connect(lambda: shortcuts_dialog(window).exec())
    window.actions_by_name["shortcuts"] = act
    first = menu.actions()[0] if menu.actions() else None
    if first is not None:
        menu.insertAction(first, act)
    else:
        menu.addAction(act)
    if "about" not in window.actions_by_name:
        from .about import add_about_action

        add_about_action(window, menu, window.actions_by_name)


def shortcuts_dialog(window: MainWindow) -> QDialog:
    """A table of :func:`shortcut_rows`."""
    dialog = QDialog(window)
    dialog.setWindowTitle("Keyboard shortcuts — toonrig")
    rows = shortcut_rows(window)
    table = QTableWidget(len(rows), 2, dialog)
    table.setHorizontalHeaderLabels(["Action", "Keys"])
    for r, (what, keys) in enumerate(rows):
        table.setItem(r, 0, QTableWidgetItem(what))
        table.setItem(r, 1, QTableWidgetItem(keys))
    table.resizeColumnsToContents()
    table.verticalHeader().setVisible(False)
    QVBoxLayout(dialog).addWidget(table)
    dialog.resize(560, 520)
    return dialog
