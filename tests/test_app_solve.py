"""The app with the real SVG reader and the real solver (in its child process)."""

from __future__ import annotations

import sys

import numpy as np
import pytest
from PySide6.QtCore import QEventLoop, QMimeData, QPoint, QPointF, QSettings, Qt, QTimer, QUrl
from PySide6.QtGui import QDropEvent

import toonrig.app.main as app_main
from toonrig.app.palette import PALETTE
from toonrig.app.window import MainWindow
from toonrig.core.config import DEFAULT_CONFIG
from toonrig.core.solver.result import STAGES
from toonrig.resources import example_pairs


def small_window(qtbot, settings) -> MainWindow:
    window = MainWindow(settings=settings)
    qtbot.addWidget(window)
    window.panel.step_delay.setValue(0)
    window.panel.editors["samples_per_curve"].setValue(4)
    window.panel.editors["iterations"].setValue(2)
    window.show()
    return window


def test_real_solve_on_a_bundled_example(qtbot, settings, errors) -> None:
    window = small_window(qtbot, settings)
    assert window.open_pair(*example_pairs()["simple"])
    before = window.ref_pane.grab().toImage()
    got: list = []
    window.snapshot_received.connect(got.append)
    with qtbot.waitSignal(window.solve_finished, timeout=60000) as blocker:
        assert window.run_solve()
    result = blocker.args[0]
    assert errors == []
    # Snapshots arrive in the solver's order: stages in order within each iteration.
    keys = [(s.iteration, STAGES.index(s.stage)) for s in got]
    # 2 whole-curve iterations, then the hybrid's iterations with labels below the curve
    runs = 2 + DEFAULT_CONFIG.sample_label_iterations
    assert got[-1].iterations == runs
    assert keys == sorted(keys) and keys[-1] == (runs - 1, len(STAGES) - 1)
    assert len(got) == runs * len(STAGES)
    # Both panes are coloured by handle; each handle keeps one colour across the two frames.
    assert result.n_handles >= 1
    ref_c = window.ref_pane.curve_colours
    assert ref_c is not None and ref_c.shape == (window.reference.n_curves,)
    assert np.all(ref_c >= 0)
    names = window.ref_pane.cluster_colour_names() | window.def_pane.cluster_colour_names()
    assert names <= {c.lower() for c in PALETTE}
    after = window.ref_pane.grab().toImage()
    assert after != before
    assert f"{result.n_handles} handles" in window.solve_label.text()
    window.wait_for_threads()


def test_progress_from_inside_the_stages_reaches_the_progress_bar(qtbot, settings,
                                                                  errors) -> None:
    window = small_window(qtbot, settings)
    assert window.open_pair(*example_pairs()["simple"])
    events: list = []
    formats: list[str] = []
    window.solver.progressed.connect(events.append)
    window.solver.progressed.connect(lambda _: formats.append(window.panel.progress.format()))
    with qtbot.waitSignal(window.solve_finished, timeout=60000):
        assert window.run_solve()
    assert errors == []
    assert events, "no progress event arrived from the solver process"
    assert {e.stage for e in events} <= {"sampling", "candidates", *STAGES}
    assert all(0.0 <= e.overall <= 1.0 and 0.0 <= e.fraction <= 1.0 for e in events)
    assert any(e.stage in f for e, f in zip(events, formats, strict=True))
    window.wait_for_threads()


def test_cancel_a_real_solve_mid_run(qtbot, settings, errors) -> None:
    window = small_window(qtbot, settings)
    window.panel.editors["samples_per_curve"].setValue(8)
    window.panel.editors["iterations"].setValue(50)
    window.open_pair(*example_pairs()["person"])
    got: list = []
    window.snapshot_received.connect(got.append)
    window.run_solve()
    qtbot.waitUntil(lambda: len(got) >= 2, timeout=60000)
    with qtbot.waitSignal(window.solve_cancelled, timeout=30000):  # hang bounds, not speed
        qtbot.keyClick(window, Qt.Key.Key_Escape)
    assert window.wait_for_threads(60000)
    assert len(got) < 50 * 5  # it stopped: 50 iterations of 5 stages were not all run
    seen = len(got)
    qtbot.wait(200)
    assert len(got) == seen and window.result is None and not window.running
    assert errors == []


def test_unreadable_svg_gives_one_line_dialog(qtbot, settings, errors, tmp_path) -> None:
    window = small_window(qtbot, settings)
    bad = tmp_path / "broken.svg"
    bad.write_text("<svg><path d='M 0 0 L")
    assert not window.open_reference(bad)
    assert len(errors) == 1 and errors[0][0] == "Cannot open file"
    assert "broken.svg" in errors[0][1] and "\n" not in errors[0][1]
    assert not window.open_deformed(tmp_path / "missing.svg")
    assert "missing.svg" in errors[1][1]
    assert window.reference is None and window.deformed is None


def test_dropping_two_files_opens_the_pair_in_order(qtbot, settings, errors) -> None:
    window = small_window(qtbot, settings)
    ref, dfm = example_pairs()["simple"]
    mime = QMimeData()
    mime.setUrls([QUrl.fromLocalFile(str(dfm)), QUrl.fromLocalFile(str(ref))])
    event = QDropEvent(QPointF(QPoint(10, 10)), Qt.DropAction.CopyAction, mime,
                       Qt.MouseButton.NoButton, Qt.KeyboardModifier.NoModifier)
    window.def_pane.dropEvent(event)
    assert window.reference.source == ref and window.deformed.source == dfm
    assert errors == []


def test_solver_error_in_the_child_process_becomes_a_dialog(qtbot, settings, errors) -> None:
    from toonrig.core.svg import read_svg

    window = small_window(qtbot, settings)
    window.open_pair(*example_pairs()["simple"])
    ref = read_svg(example_pairs()["simple"][0])
    empty = ref.with_curves(ref.curves)  # same structure ...
    object.__setattr__(empty, "curves", np.zeros((0, 4, 2)))  # ... but no curves at all
    window.deformed = empty
    with qtbot.waitSignal(window.solve_failed, timeout=30000) as blocker:
        window.run_solve()
    assert "no curves" in blocker.args[0]
    assert errors and errors[-1][0] == "Solve failed" and "no curves" in errors[-1][1]
    assert not window.running
    window.wait_for_threads()


def test_without_child_processes_the_solve_runs_in_a_thread(qtbot, settings, errors,
                                                            monkeypatch) -> None:
    import toonrig.app.solve_process as sp

    monkeypatch.setattr(sp, "unavailable_reason", "test")
    monkeypatch.setattr(sp, "context", lambda: pytest.fail("no child process expected"))
    window = small_window(qtbot, settings)
    window.open_pair(*example_pairs()["simple"])
    with qtbot.waitSignal(window.solve_finished, timeout=60000) as blocker:
        window.run_solve()
    assert blocker.args[0].n_handles >= 1 and errors == []
    window.wait_for_threads()


def test_run_opens_the_first_example_and_hooks_exceptions(qtbot, qapp, monkeypatch,
                                                         tmp_path) -> None:
    windows: list = []
    shown: list = []

    class Recording(MainWindow):
        def __init__(self) -> None:
            super().__init__(settings=QSettings(str(tmp_path / "s.ini"),
                                                QSettings.Format.IniFormat))
            windows.append(self)

        def show_error(self, title, message, details="") -> None:
            shown.append((title, message))

    loop = QEventLoop()

    class App:
        """Stands in for QApplication in run(): its exec() is a local loop, so the test's
        application never quits."""

        @staticmethod
        def instance() -> App:
            return App()

        def __getattr__(self, name):
            return getattr(qapp, name)

        def exec(self) -> int:
            return loop.exec()

    monkeypatch.setattr(app_main, "MainWindow", Recording)
    monkeypatch.setattr(app_main, "QApplication", App)
    monkeypatch.setattr(app_main.solve_process, "warm_up", lambda: None)
    hooks: list = []

    def later() -> None:
        hooks.append(sys.excepthook)
        sys.excepthook(ValueError, ValueError("oops"), None)
        loop.exit(0)

    QTimer.singleShot(300, later)
    assert app_main.run() == 0
    windows[0].hide()
    first = next(iter(example_pairs().values()))
    assert windows[0].reference.source == first[0] and windows[0].deformed.source == first[1]
    assert hooks and hooks[0] is not sys.__excepthook__
    assert shown and shown[0][0] == "Unexpected error" and "ValueError: oops" in shown[0][1]
    assert sys.excepthook is not hooks[0]  # restored after run()
    windows[0].wait_for_threads()
