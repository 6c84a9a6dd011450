"""Helpers for the app part 2 tests: a window with the bundled ``arm`` example solved and
rigged (few samples, in-process solve), dialogs recorded instead of shown, real mouse drags."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PySide6.QtCore import QPoint, QPointF, QSettings, Qt
from PySide6.QtTest import QTest

from toonrig.app.window import MainWindow
from toonrig.core.solver import solve
from toonrig.resources import example_pairs


def make_window(qtbot, tmp_path: Path, monkeypatch, answers: list | None = None) -> MainWindow:
    """A shown window with private settings and autosave; ``show_error`` is recorded in
    ``window.errors``, ``ask_unsaved`` answers from ``answers`` (default: discard) and
    ``ask_allow_outside`` with ``window.allow_outside`` (default: yes), both noted in
    ``window.asked``."""
    settings = QSettings(str(tmp_path / "settings.ini"), QSettings.Format.IniFormat)
    window = MainWindow(settings=settings, autosave_path=tmp_path / "appdata" / "autosave.rig.json")
    window.errors = []  # type: ignore[attr-defined]
    window.asked = []  # type: ignore[attr-defined]
    answers = answers if answers is not None else []
    monkeypatch.setattr(window, "show_error",
                        lambda title, message, details="": window.errors.append((title, message)))

    def ask() -> str:
        window.asked.append("unsaved")
        return answers.pop(0) if answers else "discard"

    monkeypatch.setattr(window, "ask_unsaved", ask)
    window.allow_outside = True  # type: ignore[attr-defined]

    def ask_outside(message: str) -> bool:
        window.asked.append("outside")
        return bool(window.allow_outside)

    monkeypatch.setattr(window, "ask_allow_outside", ask_outside)
    qtbot.addWidget(window)
    window.resize(1100, 700)
    window.show()
    qtbot.waitExposed(window)
    return window


def solve_example(qtbot, window: MainWindow, name: str = "arm", samples: int = 4,
                  iterations: int = 2):
    """Open a bundled example, solve it in-process, and wait for its rig on screen."""
    assert window.open_pair(*example_pairs()[name])
    window.config = window.panel.config().replace(samples_per_curve=samples,
                                                  iterations=iterations)
    result = solve(window.reference, window.deformed, window.config)
    with qtbot.waitSignal(window.studio.rig_ready, timeout=60000):
        window.solve_view.show_solved(result)
    return window.studio.rig


def handle_point(window: MainWindow, h: int) -> QPoint:
    """Viewport position of handle ``h``."""
    item = window.studio.editor.handles[h]
    return window.def_pane.mapFromScene(item.pos())


def scene_of(window: MainWindow, p: QPoint) -> np.ndarray:
    s = window.def_pane.mapToScene(p)
    return np.array([s.x(), s.y()])


def drag(window: MainWindow, start: QPoint, points: list[QPoint],
         modifier=Qt.KeyboardModifier.NoModifier) -> None:
    """Press at ``start``, move through ``points``, release at the last one (real events)."""
    vp = window.def_pane.viewport()
    QTest.mouseMove(vp, start)
    QTest.mousePress(vp, Qt.MouseButton.LeftButton, modifier, start)
    for p in points:
        QTest.mouseMove(vp, p)
    QTest.mouseRelease(vp, Qt.MouseButton.LeftButton, modifier, points[-1])


def path_points(window: MainWindow) -> list[np.ndarray]:
    """Element positions of each posed path on screen."""
    out = []
    for item in window.def_pane.element_items():
        path = item.path()
        out.append(np.array([[path.elementAt(k).x, path.elementAt(k).y]
                             for k in range(path.elementCount())]))
    return out


def expected_path_points(window: MainWindow, curves: np.ndarray) -> list[np.ndarray]:
    skinned = window.def_pane._skinned
    flat = np.asarray(curves).reshape(-1, 2)
    return [flat[m] for m in skinned.maps]


def offset(p: QPoint, dx: int, dy: int) -> QPoint:
    return QPoint(p.x() + dx, p.y() + dy)


__all__ = ["QPointF", "drag", "expected_path_points", "handle_point", "make_window", "offset",
           "path_points", "scene_of", "solve_example"]
