"""Regenerate the README's and the guide's screenshots from the real app (offscreen).

Run ``python tools/screenshots.py [--example fish] [--out docs/images]``. It opens a bundled
example, solves it in-process, drags two handles with real mouse events, scrubs the timeline and
grabs the window at each step: ``app_before.png``, ``app_after.png``, ``app_posed.png``,
``app_timeline.png``. Settings and autosave go to a temporary folder.
"""

from __future__ import annotations

import argparse
import math
import os
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")

from PySide6.QtCore import QPoint, QSettings, Qt  # noqa: E402
from PySide6.QtTest import QTest  # noqa: E402
from PySide6.QtWidgets import QApplication  # noqa: E402

from toonrig.core.solver import solve  # noqa: E402
from toonrig.resources import example_pairs  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def settle(app: QApplication, rounds: int = 30) -> None:
    for _ in range(rounds):
        app.processEvents()
        QTest.qWait(10)


def turn(window, handle: int, angle: float, radius: int = 12) -> None:
    """Shift-drag a handle along an arc about its pivot: rotate it by ``angle`` radians."""
    view = window.def_pane
    centre = view.mapFromScene(window.studio.editor.handles[handle].pos())
    mods = Qt.KeyboardModifier.ShiftModifier
    port = view.viewport()

    def at(a: float) -> QPoint:
        return centre + QPoint(round(radius * math.cos(a)), round(radius * math.sin(a)))

    QTest.mousePress(port, Qt.MouseButton.LeftButton, mods, at(0.0))
    steps = 12
    for k in range(1, steps + 1):
        QTest.mouseMove(port, at(angle * k / steps))
        QTest.qWait(5)
    QTest.mouseRelease(port, Qt.MouseButton.LeftButton, mods, at(angle))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--example", default="person")
    parser.add_argument("--out", type=Path, default=ROOT / "docs" / "images")
    args = parser.parse_args(argv)
    app = QApplication.instance() or QApplication(sys.argv[:1])
    from toonrig.app.window import MainWindow

    tmp = Path(tempfile.mkdtemp(prefix="toonrig-shots-"))
    settings = QSettings(str(tmp / "settings.ini"), QSettings.Format.IniFormat)
    window = MainWindow(settings=settings, autosave_path=tmp / "autosave.rig.json")
    window.resize(1280, 760)
    window.show()
    settle(app)
    window.open_pair(*example_pairs()[args.example])
    settle(app)
    args.out.mkdir(parents=True, exist_ok=True)
    window.grab().save(str(args.out / "app_before.png"))
    window.config = window.panel.config()
    result = solve(window.reference, window.deformed, window.config)
    window._on_solved(result)  # what the solve worker delivers at the end of a run
    for _ in range(600):
        if window.studio.rig is not None and window.studio.editor.handles:
            break
        settle(app, 5)
    settle(app)
    window.grab().save(str(args.out / "app_after.png"))
    # Pose: turn the two smallest handles (fins) with Shift-drags.
    sizes = sorted(range(result.n_handles), key=lambda h: int((result.ref_labels == h).sum()))
    for h, angle in zip(sizes[:2], (0.5, -0.6), strict=False):
        turn(window, h, angle)
        settle(app)
    window.grab().save(str(args.out / "app_posed.png"))
    window.studio.timeline.onion.setChecked(True)
    window.studio.timeline.set_time(0.5)
    settle(app)
    window.grab().save(str(args.out / "app_timeline.png"))
    window.hide()
    print(f"wrote 4 screenshots to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
