"""Menus and shortcuts of app part 2: rig files, export, Edit (undo / redo / reset pose),
timeline playback and onion skin."""

from __future__ import annotations

from typing import TYPE_CHECKING

from PySide6.QtCore import Qt
from PySide6.QtGui import QAction, QKeySequence
from PySide6.QtWidgets import QMenu

from .menus import add_action

if TYPE_CHECKING:
    from .studio import Studio


def _add(studio: Studio, menu: QMenu, text: str, slot, shortcuts=(), name: str = "",
         before: QAction | None = None) -> QAction:
    return add_action(studio.window, menu, text, slot, shortcuts, name, before,
                      studio.window.actions_by_name)


def _menu(studio: Studio, title: str) -> QMenu | None:
    for action in studio.window.menuBar().actions():
        if action.text().replace("&", "") == title and action.menu() is not None:
            return action.menu()  # type: ignore[return-value]
    return None


def _new_menu_before(studio: Studio, title: str, before: str) -> QMenu:
    """A new menu in the menu bar, just before the existing menu ``before`` (else at the end)."""
    window = studio.window
    menu = QMenu(title, window)
    anchor = _menu(studio, before)
    if anchor is not None:
        window.menuBar().insertMenu(anchor.menuAction(), menu)
    else:
        window.menuBar().addMenu(menu)
    return menu


def build_studio_menus(studio: Studio) -> None:
    """Add the rig, export, edit and timeline actions to the window's menus."""
    window = studio.window
    session = studio.session
    file_menu = _menu(studio, "File")
    quit_action = window.actions_by_name.get("quit")
    if file_menu is not None:
        acts = file_menu.actions()
        index = acts.index(quit_action) if quit_action in acts else len(acts)
        before = acts[index - 1] if index > 0 and acts[index - 1].isSeparator() else quit_action
        _add(studio, file_menu, "Open R&ig…", session.open_dialog, ["Ctrl+L"], "open_rig",
             before)
        _add(studio, file_menu, "&Save Rig", lambda: session.save(),
             [QKeySequence.StandardKey.Save], "save_rig", before)
        _add(studio, file_menu, "Save Rig &As…", session.save_as, ["Ctrl+Shift+S"],
             "save_rig_as", before)
        if before is not None:
            file_menu.insertSeparator(before)
        _add(studio, file_menu, "&Export In-betweens…", lambda: studio.export_dialog(),
             ["Ctrl+E"], "export", before)

    edit = _new_menu_before(studio, "&Edit", "View")
    undo = studio.undo.createUndoAction(window, "&Undo")
    undo.setShortcuts([QKeySequence(QKeySequence.StandardKey.Undo)])
    redo = studio.undo.createRedoAction(window, "&Redo")
    redo.setShortcuts([QKeySequence("Ctrl+Shift+Z"), QKeySequence("Ctrl+Y")])
    for name, act in (("undo", undo), ("redo", redo)):
        act.setObjectName(name)
        act.setShortcutContext(Qt.ShortcutContext.WindowShortcut)
        window.actions_by_name[name] = act
        edit.addAction(act)
    edit.addSeparator()
    _add(studio, edit, "Reset &Pose", studio.reset_pose, ["Ctrl+Backspace"], "reset_pose")
    edit.addSeparator()  # Corrections Mode is added by the corrections tool (below)

    timeline = _new_menu_before(studio, "&Timeline", "Solve")
    tl = studio.timeline
    _add(studio, timeline, "&Play / Pause", lambda: tl.set_playing(not tl.playing), ["Space"],
         "play")
    _add(studio, timeline, "&Next Frame", tl.step, ["."], "next_frame")
    _add(studio, timeline, "P&revious Frame", lambda: _previous(studio), [","], "prev_frame")
    _add(studio, timeline, "Go to &Reference (t = 0)", lambda: tl.set_time(0.0), ["Home"],
         "go_start")
    _add(studio, timeline, "Go to &Target (t = 1)", lambda: tl.set_time(1.0), ["End"],
         "go_end")
    timeline.addSeparator()
    onion = _add(studio, timeline, "&Onion Skin", tl.onion.toggle, ["O"], "onion")
    onion.setCheckable(True)
    onion.setChecked(tl.onion.isChecked())
    tl.onion.toggled.connect(onion.setChecked)
    loop = _add(studio, timeline, "&Loop", tl.loop.toggle, ["L"], "loop")
    loop.setCheckable(True)
    loop.setChecked(tl.loop.isChecked())
    tl.loop.toggled.connect(loop.setChecked)
    target = _add(studio, timeline, "Target: &Posed",
                  lambda: tl.set_target_posed_emit(not tl.target_posed), ["P"],
                  "target_posed")
    target.setCheckable(True)

    def sync() -> None:
        target.setChecked(tl.target_posed)
        onion.setChecked(tl.onion.isChecked())
        loop.setChecked(tl.loop.isChecked())

    timeline.aboutToShow.connect(sync)


def _previous(studio: Studio) -> None:
    tl = studio.timeline
    earlier = [f for f in tl.frames() if f < tl.t - 1e-9]
    tl.set_time(earlier[-1] if earlier else 0.0)
