"""The app's shape (issue 13): "Show each step" throttles the display and never the solver;
handle colours survive Save → reopen and crash recovery."""

from __future__ import annotations

import sys
import threading
import time
from pathlib import Path

import numpy as np
from PySide6.QtCore import QSettings

sys.path.insert(0, str(Path(__file__).parent))
import posekit as pk  # noqa: E402
import test_app_window as tw  # noqa: E402

from toonrig.app import worker  # noqa: E402
from toonrig.app.window import MainWindow  # noqa: E402
from toonrig.core.geometry import IDENTITY  # noqa: E402
from toonrig.core.solver.result import Snapshot, SolveResult  # noqa: E402


class CountingEvent(threading.Event):
    """A cancel event that counts every wait on it (a paused solver waits on it)."""

    waits = 0

    def wait(self, timeout=None):  # noqa: D102
        CountingEvent.waits += 1
        return super().wait(timeout)


def _snap(k: int, labels: np.ndarray, dlabels: np.ndarray, first: tuple | None) -> Snapshot:
    return Snapshot("refit", k, 40, labels, dlabels, np.tile(IDENTITY, (4, 1, 1)), float(k),
                    4, 0.001 * k, *(first or (None, None)))


def test_show_each_step_never_slows_the_solver(qtbot, settings, errors, monkeypatch) -> None:
    CountingEvent.waits = 0
    monkeypatch.setattr(worker.threading, "Event", CountingEvent)
    sleeps: list = []
    real_sleep = time.sleep
    monkeypatch.setattr(time, "sleep", lambda s: (sleeps.append(s), real_sleep(s)))
    n_snaps = 40
    yielded: list = []

    def solver(reference, deformed, config, cancel):
        rs, ds = tw.fake_sampler(reference, config), tw.fake_sampler(deformed, config)
        for k in range(n_snaps):  # as fast as it can: nothing here waits
            labels = ((rs.curve + k) % 4).astype(np.int64)
            dlabels = ((ds.curve + k) % 4).astype(np.int64)
            yielded.append(k)
            yield _snap(k, labels, dlabels, (rs, ds) if k == 0 else None)
        return SolveResult(rs, ds, np.tile(IDENTITY, (4, 1, 1)), np.zeros((4, 2)),
                           (rs.curve % 4).astype(np.int64), (ds.curve % 4).astype(np.int64),
                           np.arange(len(rs)), (1.0,), {"refit": 0.01})

    window = tw.make_window(qtbot, settings, solver=solver)
    window.panel.step_delay.setValue(2000)  # at most one picture per 2 s
    window.open_pair("a_ref.svg", "a_def.svg")
    received: list = []
    window.snapshot_received.connect(received.append)
    with qtbot.waitSignal(window.solve_finished, timeout=60000):
        window.run_solve()
    assert yielded == list(range(n_snaps)) and len(received) == n_snaps
    assert CountingEvent.waits == 0 and sleeps == []  # the worker never paused the solver
    throttle = window.solve_view.throttle
    assert throttle.offered == n_snaps and 1 <= throttle.shown < n_snaps
    # the last picture is the result's labelling
    res = window.result
    assert res is not None
    curves = window.ref_pane.curve_colours
    lab = window.colouring.label_colours
    assert curves is not None and lab is not None
    np.testing.assert_array_equal(curves, lab[np.arange(window.reference.n_curves) % 4])
    tw.close(window)


def test_the_newest_waiting_snapshot_is_shown_when_its_time_comes(qtbot, settings,
                                                                  errors) -> None:
    release = threading.Event()

    def solver(reference, deformed, config, cancel):
        rs, ds = tw.fake_sampler(reference, config), tw.fake_sampler(deformed, config)
        for k in range(3):  # three snapshots at once, then a long stage
            lab = np.full(len(rs), k % 2, np.int64)
            lab[rs.curve >= 3] = 2 + k  # curves 3.. change cluster every snapshot
            yield _snap(k, lab, np.zeros(len(ds), np.int64), (rs, ds) if k == 0 else None)
        release.wait(60.0)
        return None

    window = tw.make_window(qtbot, settings, solver=solver)
    window.panel.step_delay.setValue(300)
    window.open_pair("a_ref.svg", "a_def.svg")
    window.run_solve()
    view = window.solve_view
    qtbot.waitUntil(lambda: view.throttle.offered == 3, timeout=30000)
    # the first was shown at once, the third replaces the second and is shown after 300 ms
    qtbot.waitUntil(lambda: view.throttle.shown == 2 and view.throttle.pending is None,
                    timeout=30000)
    qtbot.wait(50)
    curves = window.ref_pane.curve_colours
    lab = window.colouring.label_colours
    assert curves is not None and lab is not None and len(lab) == 5  # labels of snapshot 3
    assert set(curves[3:].tolist()) == {int(lab[4])}
    release.set()
    window.cancel_solve()
    tw.close(window)


def _colours(window: MainWindow) -> tuple[list, list, list]:
    ref = window.ref_pane.curve_colours
    assert ref is not None
    return ref.tolist(), list(window.studio.editor.colours), list(window.studio.rig.colours)


def test_colours_stay_after_save_reopen_and_recovery(qtbot, tmp_path, monkeypatch) -> None:
    from toonrig.core.solver import iter_solve

    settings = QSettings(str(tmp_path / "settings.ini"), QSettings.Format.IniFormat)
    window = MainWindow(settings=settings, solver=iter_solve,
                        autosave_path=tmp_path / "appdata" / "autosave.rig.json")
    window.errors = []  # type: ignore[attr-defined]
    monkeypatch.setattr(window, "show_error",
                        lambda title, message, details="": window.errors.append(message))
    qtbot.addWidget(window)
    window.show()
    from toonrig.resources import example_pairs

    assert window.open_pair(*example_pairs()["person"])
    window.panel.set_values({"samples_per_curve": 4, "iterations": 3})
    window.panel.step_delay.setValue(0)  # every snapshot shown: a long colour history
    with qtbot.waitSignal(window.studio.rig_ready, timeout=120000):
        window.run_solve()
    live = _colours(window)
    assert len(set(live[1])) == window.studio.rig.n_handles  # one colour per handle
    # a drag, then Save
    start = pk.handle_point(window, 0)
    pk.drag(window, start, [pk.offset(start, 15, 10)])
    assert window.studio.session.autosave()
    target = tmp_path / "person.rig.json"
    assert window.studio.session.save(target)
    assert _colours(window) == live
    (tmp_path / "b").mkdir()
    for other_dir, how in ((tmp_path / "b", "open"), (tmp_path, "recover")):
        # "recover": a window started after a crash finds the first one's autosave
        other = pk.make_window(qtbot, other_dir, monkeypatch)
        if how == "open":
            assert other.studio.session.open(target, ask=False)
        else:
            monkeypatch.setattr(other, "ask_recover", lambda when: True)
            assert other.studio.session.offer_recovery()
        assert _colours(other) == live, how
        assert other.def_pane.cluster_colour_names() == set()  # posed: handles carry colour
        assert other.errors == []
        other.close()
    window.studio.session.clear_autosave()
    assert window.errors == []
    window.close()


def test_a_resolve_keeps_the_colours_of_the_handles_it_keeps(qtbot, settings, errors) -> None:
    runs: list[int] = []

    def solver(reference, deformed, config, cancel):
        rs, ds = tw.fake_sampler(reference, config), tw.fake_sampler(deformed, config)
        shift = len(runs)  # each run numbers the same three parts differently
        runs.append(shift)
        n = 3 if shift == 0 else 4  # ... and the re-solve splits the last part in two

        def labels(s):
            part = s.curve // 2
            lab = (part + shift) % 3
            if n == 4:
                lab = np.where((part == 2) & (s.curve % 2 == 1), 3, lab)
            return lab.astype(np.int64)

        yield _snap(0, labels(rs), labels(ds), (rs, ds))
        return SolveResult(rs, ds, np.tile(IDENTITY, (n, 1, 1)), np.zeros((n, 2)),
                           labels(rs), labels(ds), np.arange(len(rs)), (1.0,), {"refit": 0.01})

    window = tw.make_window(qtbot, settings, solver=solver)
    window.open_pair("a_ref.svg", "a_def.svg")
    for _ in range(2):
        with qtbot.waitSignal(window.solve_finished, timeout=60000):
            window.run_solve()
        if not runs[1:]:
            first = window.ref_pane.curve_colours.tolist()
    second = window.ref_pane.curve_colours.tolist()
    assert second[:5] == first[:5]  # parts 0, 1 and the kept half of part 2: same colours
    assert second[5] not in first  # the split-off half: a new colour
    # new drawings: no colours carried over
    window.open_pair("b_ref.svg", "b_def.svg")
    assert window.ref_pane.curve_colours is None and window.colouring.sample_colours is None
    tw.close(window)
