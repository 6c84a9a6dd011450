"""The menus over a narrow interface (issue 13, the app's shape): :class:`Menus` is built from
a :class:`MenuCommands` and a registry of actions — no main window — and every action calls
the command it names; Recent Files comes from the settings."""

from __future__ import annotations

import json
from pathlib import Path

from PySide6.QtCore import QSettings
from PySide6.QtWidgets import QMainWindow

from toonrig.app import menus as menus_mod
from toonrig.app.menus import MenuCommands, Menus


def test_menus_call_their_commands_and_list_recent_files(qtbot, tmp_path) -> None:
    calls: list[tuple] = []
    settings = QSettings(str(tmp_path / "m.ini"), QSettings.Format.IniFormat)
    settings.setValue("show_samples", "false")
    settings.setValue("recent", json.dumps([["/a/walk_ref.svg", "/a/walk_def.svg"],
                                            ["/a/walk.rig.json", ""]]))

    def rec(name):
        return lambda *args: calls.append((name, *args))

    commands = MenuCommands(open_dialog=rec("open_dialog"), open_pair=rec("open_pair"),
                            open_rig=rec("open_rig"), quit=rec("quit"), fit_all=rec("fit"),
                            zoom=rec("zoom"), set_show_samples=rec("samples"),
                            run_solve=rec("run"), cancel_solve=rec("cancel"), settings=settings)
    host = QMainWindow()
    qtbot.addWidget(host)
    registry: dict = {}
    menus = Menus(host.menuBar(), host, commands, registry)
    assert calls == [("samples", False)]  # the remembered setting, applied once
    for name in ("open_reference", "open_pair", "zoom_in", "zoom_out", "fit", "run", "cancel",
                 "quit"):
        registry[name].trigger()
    assert calls[1:] == [("open_dialog", "reference"), ("open_dialog", "pair"), ("zoom", 1.25),
                         ("zoom", 0.8), ("fit",), ("run",), ("cancel",), ("quit",)]
    texts = [a.text() for a in menus.recent_menu.actions()]
    assert texts[:2] == ["walk_ref.svg + walk_def.svg", "walk.rig.json (rig)"]
    menus.recent_menu.actions()[0].trigger()
    menus.recent_menu.actions()[1].trigger()
    assert calls[-2:] == [("open_pair", "/a/walk_ref.svg", "/a/walk_def.svg"),
                          ("open_rig", "/a/walk.rig.json")]
    next(a for a in menus.recent_menu.actions() if a.text() == "Clear Menu").trigger()
    assert [a.text() for a in menus.recent_menu.actions()] == ["(empty)"]
    assert settings.value("recent") == "[]"


def test_the_menus_module_takes_no_window() -> None:
    source = Path(menus_mod.__file__).read_text()
    assert "MainWindow" not in source and "window." not in source
