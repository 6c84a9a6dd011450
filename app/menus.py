"""The main window's menus and shortcuts (File, View, Solve).

The menus do not take the window: :class:`Menus` is built from a :class:`MenuCommands` — the
few public operations the menus trigger (open, solve, zoom, …) and the settings that hold the
recent files — and a registry of named actions (for shortcuts and tests). It owns its
sub-menus (Recent Files, Examples) and rebuilds Recent Files on :meth:`Menus.refresh_recent`;
nothing here reads or writes another object's fields.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from PySide6.QtCore import QObject, QSettings, Qt
from PySide6.QtGui import QAction, QKeySequence
from PySide6.QtWidgets import QMenu, QMenuBar

from .files import recent_entries


def add_action(owner: QObject, menu: QMenu, text: str, slot: Callable[..., Any],
               shortcuts: Any = (), name: str = "", before: QAction | None = None,
               registry: dict[str, QAction] | None = None) -> QAction:
    """A window-wide action in ``menu`` (before ``before`` if given); a ``name``d one is put
    in ``registry`` (``actions_by_name``: shortcuts and tests find it there)."""
    act = QAction(text, owner)
    if shortcuts:
        act.setShortcuts([QKeySequence(s) for s in shortcuts])
    act.setShortcutContext(Qt.ShortcutContext.WindowShortcut)
    act.triggered.connect(slot)
    if name:
        act.setObjectName(name)
        if registry is not None:
            registry[name] = act
    if before is not None:
        menu.insertAction(before, act)
    else:
        menu.addAction(act)
    return act


@dataclass(frozen=True)
class MenuCommands:
    """What the File, View and Solve menus do (the window's public operations).

    Attributes
    ----------
    open_dialog : callable(str)
        Ask for a file: ``"reference"``, ``"deformed"`` or ``"pair"``.
    open_pair : callable(str or None, str or None)
        Open these SVGs (a recent pair, an example).
    open_rig : callable(str)
        Open a rig file (a recent rig).
    quit, fit_all, run_solve, cancel_solve : callable()
    zoom : callable(float)
        Zoom both panes by a factor.
    set_show_samples : callable(bool)
    settings : QSettings
        Where the recent files and "show samples" are kept.
    """

    open_dialog: Callable[[str], Any]
    open_pair: Callable[[str | None, str | None], Any]
    open_rig: Callable[[str], Any]
    quit: Callable[[], Any]
    fit_all: Callable[[], Any]
    zoom: Callable[[float], Any]
    set_show_samples: Callable[[bool], Any]
    run_solve: Callable[[], Any]
    cancel_solve: Callable[[], Any]
    settings: QSettings


class Menus:
    """File, View and Solve in ``bar``; actions owned by ``owner``, named ones in ``registry``."""

    def __init__(self, bar: QMenuBar, owner: QObject, commands: MenuCommands,
                 registry: dict[str, QAction]) -> None:
        self.commands = commands
        self.registry = registry
        c = commands

        def add(menu: QMenu, text: str, slot: Callable[..., Any], shortcuts: Any = (),
                name: str = "") -> QAction:
            return add_action(owner, menu, text, slot, shortcuts, name, registry=registry)

        file_menu = bar.addMenu("&File")
        add(file_menu, "Open &Reference…", lambda: c.open_dialog("reference"),
            [QKeySequence.StandardKey.Open], "open_reference")
        add(file_menu, "Open &Deformed…", lambda: c.open_dialog("deformed"),
            ["Ctrl+Shift+O"], "open_deformed")
        add(file_menu, "Open &Pair…", lambda: c.open_dialog("pair"), ["Ctrl+Alt+O"],
            "open_pair")
        self.recent_menu = file_menu.addMenu("Recent &Files")
        self.examples_menu = file_menu.addMenu("&Examples")
        self._fill_examples()
        self.refresh_recent()
        file_menu.addSeparator()
        add(file_menu, "&Quit", c.quit, [QKeySequence.StandardKey.Quit], "quit")

        view = bar.addMenu("&View")
        add(view, "&Fit to Window", c.fit_all, ["Ctrl+0", "F"], "fit")
        add(view, "Zoom &In", lambda: c.zoom(1.25), [QKeySequence.StandardKey.ZoomIn, "Ctrl+="],
            "zoom_in")
        add(view, "Zoom &Out", lambda: c.zoom(0.8), [QKeySequence.StandardKey.ZoomOut],
            "zoom_out")
        view.addSeparator()
        samples = add(view, "Show &Samples", c.set_show_samples, ["S"], "show_samples")
        samples.setCheckable(True)
        show = c.settings.value("show_samples", True)
        samples.setChecked(show not in (False, "false", "0"))
        c.set_show_samples(samples.isChecked())

        solve = bar.addMenu("&Solve")
        add(solve, "&Run", c.run_solve, ["Ctrl+R"], "run")
        add(solve, "&Cancel", c.cancel_solve, ["Esc"], "cancel")

    def _fill_examples(self) -> None:
        from toonrig.resources import example_pairs

        menu = self.examples_menu
        menu.clear()
        pairs = example_pairs()
        if not pairs:
            menu.addAction("(none bundled)").setEnabled(False)
        for name, (ref, dfm) in pairs.items():
            act = menu.addAction(name.replace("_", " "))
            act.triggered.connect(lambda _=False, r=ref, d=dfm: self.commands.open_pair(r, d))

    def refresh_recent(self) -> None:
        """Rebuild File ▸ Recent Files from the settings."""
        menu, c = self.recent_menu, self.commands
        menu.clear()
        entries = recent_entries(c.settings)
        if not entries:
            menu.addAction("(empty)").setEnabled(False)
            return
        for ref, dfm in entries:
            if ref.lower().endswith(".json") and not dfm:  # a rig file (saved or opened)
                act = menu.addAction(f"{Path(ref).name} (rig)")
                act.setToolTip(ref)
                act.triggered.connect(lambda _=False, r=ref: c.open_rig(r))
                continue
            names = " + ".join(Path(p).name for p in (ref, dfm) if p)
            act = menu.addAction(names)
            act.setToolTip("\n".join(p for p in (ref, dfm) if p))
            act.triggered.connect(lambda _=False, r=ref, d=dfm: c.open_pair(r or None, d or None))
        menu.addSeparator()
        clear = menu.addAction("Clear Menu")

        def clear_recent() -> None:
            c.settings.setValue("recent", "[]")
            self.refresh_recent()

        clear.triggered.connect(clear_recent)
