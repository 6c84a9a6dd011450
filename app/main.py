"""Application entry point: ``run(ref_path, def_path)`` starts the GUI (called by the CLI)."""

from __future__ import annotations

import os
import sys
import traceback
from collections.abc import Callable
from types import TracebackType

from PySide6.QtCore import QTimer
from PySide6.QtGui import QIcon
from PySide6.QtWidgets import QApplication

from . import solve_process
from .studio import warm_up_weights
from .window import MainWindow

ExceptHook = Callable[[type[BaseException], BaseException, TracebackType | None], None]


def make_excepthook(window: MainWindow, previous: ExceptHook | None = None) -> ExceptHook:
    """A ``sys.excepthook`` that prints the traceback and shows it in a dialog, not a crash."""
    busy = False

    def hook(kind: type[BaseException], error: BaseException,
             tb: TracebackType | None) -> None:
        nonlocal busy
        details = "".join(traceback.format_exception(kind, error, tb))
        sys.stderr.write(details)
        if issubclass(kind, KeyboardInterrupt):
            QApplication.quit()
            return
        if busy:  # an error while showing the dialog: the console has it already
            return
        busy = True
        try:
            message = f"{kind.__name__}: {error}".splitlines()[0]
            window.show_error("Unexpected error",
                              f"{message}\n\ntoonrig keeps running; the details say where.",
                              details)
        except Exception:  # noqa: BLE001 (never let the hook itself raise)
            if previous is not None:
                previous(kind, error, tb)
        finally:
            busy = False

    return hook


def _icon() -> QIcon | None:
    try:
        from toonrig.resources import icons_dir

        for name in ("toonrig.svg", "toonrig.png"):
            path = icons_dir() / name
            if path.exists():
                return QIcon(str(path))
    except Exception:  # noqa: BLE001 (an icon is never worth failing over)
        return None
    return None


def has_display() -> bool:
    """Whether Qt can open windows: a display server, or a platform chosen explicitly."""
    if os.environ.get("QT_QPA_PLATFORM"):
        return True
    if not sys.platform.startswith("linux"):
        return True  # Windows and macOS always have their native platform
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def is_rig_path(path: str) -> bool:
    """A rig file (``*.rig.json``, or any ``*.json``), not an SVG key frame."""
    return str(path).lower().endswith(".json")


def open_at_start(window: MainWindow, paths: list[str]) -> None:
    """What ``toonrig [FILES]`` opens: a rig file, a pair, three or more keys (the first is
    the reference, in the order given), or the first bundled example."""
    if len(paths) == 1 and is_rig_path(paths[0]):
        window.studio.session.open(paths[0], ask=False)  # `toonrig walk.rig.json`
    elif len(paths) > 2:
        window.keys_ui.open_paths(list(paths))  # `toonrig REF K1 K2 ...`
    elif paths:
        window.open_pair(paths[0], paths[1] if len(paths) > 1 else None)
    else:
        from toonrig.resources import example_pairs

        pairs = example_pairs()
        if pairs:
            window.open_pair(*next(iter(pairs.values())))


def run(ref_path: str | None = None, def_path: str | None = None, *more_paths: str) -> int:
    """Start the app; open the given key frames, or the first bundled example if none.

    ``more_paths`` are keys 2 … N-1 (``toonrig REF K1 K2 …``: one rig over all of them).

    Returns
    -------
    int
        The Qt event loop's exit code.
    """
    if QApplication.instance() is None and not has_display():
        print("toonrig: error: no display to open the app on (set DISPLAY, or "
              "QT_QPA_PLATFORM=offscreen to run it headless); the command line works without one: "
              "see 'toonrig --help'", file=sys.stderr)
        return 2
    app: QApplication = QApplication.instance() or QApplication(sys.argv[:1])  # type: ignore
    app.setApplicationName("toonrig")
    app.setOrganizationName("toonrig")
    icon = _icon()
    if icon is not None:
        app.setWindowIcon(icon)
    window = MainWindow()
    previous = sys.excepthook
    sys.excepthook = make_excepthook(window, previous)

    def open_start() -> None:
        open_at_start(window, [p for p in (ref_path, def_path, *more_paths) if p])
        # An autosave left by a crash: offer to recover it (it replaces what opened above).
        window.studio.session.offer_recovery()

    window.show()
    QTimer.singleShot(0, open_start)
    # Start the solver's fork server while the animator looks at the drawing.
    QTimer.singleShot(200, solve_process.warm_up)
    # ... and import the weights QP's solver in the background before the first rig.
    QTimer.singleShot(1500, warm_up_weights)
    try:
        return int(app.exec())
    finally:
        sys.excepthook = previous


if __name__ == "__main__":  # python -m toonrig.app.main [REF DEF [KEY ...]]
    sys.exit(run(*sys.argv[1:]))
