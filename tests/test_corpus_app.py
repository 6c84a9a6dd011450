"""The app over the hostile corpus: every bad file becomes one dialog and the window stays
usable; solver faults become dialogs; cancel returns control at once."""

from __future__ import annotations

import sys
import threading
import time
from pathlib import Path

import pytest
from PySide6.QtCore import QSettings
from PySide6.QtWidgets import QFileDialog

from toonrig.app.window import MainWindow
from toonrig.core.solver import iter_solve

sys.path.insert(0, str(Path(__file__).parent / "corpus"))
import make_corpus  # noqa: E402

GOOD_REF = make_corpus.GOOD_DIR / "square_4_curves.svg"
GOOD_DEF = make_corpus.GOOD_DIR / "square_40_curves.svg"


@pytest.fixture
def window(qtbot, tmp_path):
    settings = QSettings(str(tmp_path / "settings.ini"), QSettings.Format.IniFormat)
    win = MainWindow(settings=settings)
    qtbot.addWidget(win)
    win.panel.step_delay.setValue(0)
    win.panel.editors["iterations"].setValue(1)
    win.dialogs = []  # type: ignore[attr-defined]
    win.show_error = lambda title, message, details="": win.dialogs.append(  # type: ignore
        (title, message, details))
    win.show()
    yield win
    win.cancel_solve(quiet=True)
    win.wait_for_threads()


@pytest.fixture(scope="module")
def bad_cases(tmp_path_factory) -> list[make_corpus.Case]:
    generated = make_corpus.write_generated(tmp_path_factory.mktemp("generated"))
    return [c for c in make_corpus.committed_bad() + generated if c.stage == "read"]


def _still_usable(window: MainWindow) -> None:
    assert window.isVisible() and not window.running
    assert window.reference is not None and window.reference.source == GOOD_REF
    assert window.deformed is not None and window.deformed.source == GOOD_DEF


def test_every_bad_file_is_one_dialog_and_keeps_what_was_open(window, bad_cases,
                                                              monkeypatch) -> None:
    assert window.open_pair(GOOD_REF, GOOD_DEF)
    assert len(bad_cases) >= 40
    chosen: list[str] = []
    monkeypatch.setattr(QFileDialog, "getOpenFileName",
                        staticmethod(lambda *a, **k: (chosen[-1], "")))
    for case in bad_cases:
        for how in ("reference", "deformed", "dialog"):
            window.dialogs.clear()
            start = time.process_time()  # CPU: a bound on work, not on the machine's load
            if how == "reference":
                assert window.open_reference(case.path) is False
            elif how == "deformed":
                assert window.open_deformed(case.path) is False
            else:
                chosen.append(str(case.path))
                window.open_dialog("reference")
            assert time.process_time() - start < 5.0, case.name
            assert len(window.dialogs) == 1, (case.name, how, window.dialogs)
            title, message, _ = window.dialogs[0]
            assert title == "Cannot open file"
            assert "\n" not in message and case.path.name in message, message
            assert case.expect in message, (case.name, message)
            _still_usable(window)
    # Still works: a pair of bad files changes nothing, a good pair opens.
    window.dialogs.clear()
    assert window.open_pair(bad_cases[0].path, bad_cases[1].path) is False
    assert len(window.dialogs) == 2
    _still_usable(window)
    assert window.open_pair(GOOD_DEF, GOOD_REF)
    assert window.reference.source == GOOD_DEF


def test_odd_but_valid_files_open(window) -> None:
    for case in make_corpus.committed_good():
        assert window.open_reference(case.path), (case.name, window.dialogs)
        assert window.reference.n_curves >= 1
    assert window.dialogs == []


def test_a_solver_exception_becomes_a_dialog_and_the_app_solves_again(window, qtbot) -> None:
    calls = []

    def broken(reference, deformed, config, cancel):
        calls.append(1)
        if len(calls) == 1:
            raise ZeroDivisionError("a bug deep in the solver")
        return (yield from iter_solve(reference, deformed, config, cancel))

    window.solver.solver = broken
    window.open_pair(GOOD_REF, GOOD_DEF)
    with qtbot.waitSignal(window.solve_failed, timeout=60000) as failed:
        assert window.run_solve()
    assert "ZeroDivisionError" in failed.args[0]
    assert [d[0] for d in window.dialogs] == ["Solve failed"]
    assert "Traceback" in window.dialogs[0][2]  # the details hold the traceback
    assert not window.running and window.panel.progress.format() == "Failed"
    with qtbot.waitSignal(window.solve_finished, timeout=30000) as done:
        assert window.run_solve()
    assert done.args[0].n_handles >= 1 and len(window.dialogs) == 1


def test_too_many_samples_fails_in_the_solver_process_with_a_dialog(window, qtbot, tmp_path,
                                                                    monkeypatch) -> None:
    cases = make_corpus.write_generated(tmp_path)
    big = next(c for c in cases if c.name == "too_many_samples.svg")
    assert window.open_pair(big.path, GOOD_DEF)  # it reads; the solver refuses it
    window.panel.editors["samples_per_curve"].setValue(8)
    panel_config = window.panel.config  # the limits are not in the panel: lowered by hand
    monkeypatch.setattr(window.panel, "config",
                        lambda: panel_config().replace(**dict(big.settings)))
    with qtbot.waitSignal(window.solve_failed, timeout=60000) as failed:
        assert window.run_solve()
    assert "samples exceed the limit" in failed.args[0]
    assert window.dialogs[-1][0] == "Solve failed" and window.dialogs[-1][2] == ""
    assert not window.running
    assert window.open_pair(GOOD_REF, GOOD_DEF)


def test_cancel_returns_at_once_even_if_the_solver_does_not_look(window, qtbot) -> None:
    release, stuck, unstuck = threading.Event(), threading.Event(), threading.Event()

    def stubborn(reference, deformed, config, cancel):
        stuck.set()
        release.wait(120.0)  # busy in a C call: never checks cancel (120 s: a hang bound)
        unstuck.set()
        return (yield from iter_solve(reference, deformed, config, cancel))

    window.solver.solver = stubborn
    window.open_pair(GOOD_REF, GOOD_DEF)
    assert window.run_solve()
    qtbot.waitUntil(stuck.is_set, timeout=60000)
    with qtbot.waitSignal(window.solve_cancelled, timeout=30000):
        window.cancel_solve()
    assert not unstuck.is_set()  # cancel returned while the solver was still stuck
    assert not window.running and window.panel.progress.format() == "Cancelled"
    # The window answers while the old run is still stuck; its late result is ignored.
    assert window.open_pair(GOOD_DEF, GOOD_REF)
    got = []
    window.solve_finished.connect(got.append)
    release.set()
    assert window.wait_for_threads(10000)
    qtbot.wait(50)
    assert got == [] and window.dialogs == []
