"""The main window against fake drawings and a fake solver: opening, live colours, cancel,
superseding runs, error dialogs, recent files."""

from __future__ import annotations

import threading
from pathlib import Path

import numpy as np
import pytest

from toonrig.app.files import order_pair
from toonrig.app.window import MainWindow
from toonrig.core.drawing import Drawing, DrawnElement
from toonrig.core.errors import SvgError
from toonrig.core.geometry import IDENTITY
from toonrig.core.sampling import Samples
from toonrig.core.solver.result import STAGES, Snapshot, SolveResult

K = 3  # fake samples per curve


def segment(a, b) -> list:
    a, b = np.asarray(a, float), np.asarray(b, float)
    return [a, a + (b - a) / 3, a + 2 * (b - a) / 3, b]


def fake_drawing(name: str, offset: float = 0.0, n_parts: int = 3) -> Drawing:
    """``n_parts`` open polylines of two segments each, one element per part."""
    curves, element, segment_idx, starts = [], [], [], []
    for k in range(n_parts):
        x = 30.0 * k + offset
        for s, (a, b) in enumerate((((x, 0), (x + 10, 20)), ((x + 10, 20), (x + 20, 0)))):
            curves.append(segment(a, b))
            element.append(k)
            segment_idx.append(s)
            starts.append(s == 0)
    elements = tuple(DrawnElement("path", f"p{k}", IDENTITY.copy(),
                                  {"fill": "none", "stroke": "#000000", "stroke-width": "2"})
                     for k in range(n_parts))
    n = len(curves)
    return Drawing(curves=np.array(curves), curve_element=np.array(element),
                   curve_segment=np.array(segment_idx), subpath_start=np.array(starts),
                   subpath_closed=np.zeros(n, bool), elements=elements,
                   viewbox=np.array([0.0, 0.0, 100.0, 30.0]), source=Path(name))


def fake_loader(path: Path, config) -> Drawing:
    if "bad" in path.name:
        raise SvgError(f"{path.name}: not an SVG document (line 1)")
    return fake_drawing(str(path), offset=5.0 if "def" in path.name else 0.0)


def fake_sampler(drawing: Drawing, config) -> Samples:
    n = drawing.n_curves
    t = np.tile((np.arange(K) + 0.5) / K, n)
    curve = np.repeat(np.arange(n), K)
    c = drawing.curves[curve]
    xy = c[:, 0] + (c[:, 3] - c[:, 0]) * t[:, None]
    return Samples(xy=xy, tangent=np.tile([1.0, 0.0], (len(t), 1)), curve=curve, t=t)


def make_fake_solver(delay: float = 0.0, fail_at: int | None = None, log: list | None = None):
    """A solver generator: iteration i labels curve c with handle (c // 2) % (i + 1)."""

    def solver(reference, deformed, config, cancel):
        rs, ds = fake_sampler(reference, config), fake_sampler(deformed, config)
        count = 0
        for it in range(config.iterations):
            for stage in STAGES:
                if cancel is not None and cancel.is_set():
                    return None
                if fail_at is not None and count == fail_at:
                    raise RuntimeError("boom in the solver")
                if delay:
                    cancel.wait(delay)
                labels = (rs.curve // 2) % (it + 2) if stage != "candidates" else -rs.curve ** 0
                dlabels = (ds.curve // 2) % (it + 2) if stage != "candidates" else -ds.curve ** 0
                first = count == 0  # the first snapshot carries the samples
                snap = Snapshot(stage, it, config.iterations, labels.astype(np.int64),
                                dlabels.astype(np.int64), np.tile(IDENTITY, (it + 2, 1, 1)),
                                float(100 - count), it + 2, 0.01 * count,
                                rs if first else None, ds if first else None)
                count += 1
                if log is not None:
                    log.append(snap)
                yield snap
        h = 2
        return SolveResult(rs, ds, np.tile(IDENTITY, (h, 1, 1)), np.zeros((h, 2)),
                           ((rs.curve // 2) % h).astype(np.int64),
                           ((ds.curve // 2) % h).astype(np.int64), np.arange(len(rs)),
                           (1.0, 0.5), {"refit": 0.01})

    return solver


def make_window(qtbot, settings, solver=None, **kw) -> MainWindow:
    window = MainWindow(settings=settings, loader=fake_loader, solver=solver or make_fake_solver(),
                        **kw)
    window.panel.step_delay.setValue(0)
    window.panel.editors["iterations"].setValue(2)
    qtbot.addWidget(window)
    window.show()
    return window


def close(window: MainWindow) -> None:
    window.cancel_solve(quiet=True)
    assert window.wait_for_threads(5000)


def test_open_two_files_titles_and_recent(qtbot, settings, errors) -> None:
    window = make_window(qtbot, settings)
    assert window.open_pair("walk_ref.svg", "walk_def.svg")
    assert window.reference.n_curves == 6 and window.deformed.n_curves == 6
    assert "walk_ref.svg" in window.windowTitle() and "walk_def.svg" in window.windowTitle()
    assert "6 curves" in window.ref_title.text()
    assert window.recent()[0] == ("walk_ref.svg", "walk_def.svg")
    assert "walk_ref.svg + walk_def.svg" in [a.text() for a in window.recent_menu.actions()]
    # One painter path item per element in each pane, drawn in the file's own colours.
    assert window.ref_pane.curve_colours is None
    assert len(window.ref_pane._layer.childItems()) == 3
    assert errors == []
    close(window)


def test_bad_file_shows_one_line_dialog_and_keeps_what_was_open(qtbot, settings, errors) -> None:
    window = make_window(qtbot, settings)
    window.open_reference("a_ref.svg")
    assert not window.open_deformed("bad.svg")
    assert errors == [("Cannot open file", "bad.svg: not an SVG document (line 1)")]
    assert window.reference is not None and window.deformed is None
    close(window)


def test_solve_snapshots_arrive_in_order_and_colour_both_panes(qtbot, settings, errors) -> None:
    window = make_window(qtbot, settings)
    window.open_pair("a_ref.svg", "a_def.svg")
    got: list = []
    colours_seen: list = []
    window.snapshot_received.connect(got.append)
    window.snapshot_received.connect(
        lambda s: colours_seen.append(window.ref_pane.cluster_colour_names()))
    with qtbot.waitSignal(window.solve_finished, timeout=60000) as blocker:
        assert window.run_solve()
    result = blocker.args[0]
    assert window.result is result
    assert [(s.iteration, s.stage) for s in got] == [(i, st) for i in range(2) for st in STAGES]
    # Both panes show clusters, with the same colour per handle in both frames.
    ref_c, def_c = window.ref_pane.curve_colours, window.def_pane.curve_colours
    assert ref_c is not None and def_c is not None
    assert ref_c.tolist() == def_c.tolist()  # same labelling per curve in the fake
    assert len(set(ref_c.tolist())) == 2
    assert window.ref_pane.cluster_colour_names() == window.def_pane.cluster_colour_names()
    assert "2 handles" in window.solve_label.text()
    assert window.panel.progress.value() == 1000
    assert not window.running and errors == []
    close(window)


def test_panes_recolour_during_the_solve(qtbot, settings, errors) -> None:
    # The app paints the newest snapshot once per event-loop pass, so on a busy machine several
    # snapshots may share one paint. The fake solver therefore waits (a 10 s hang bound) until
    # the window painted its last snapshot: what is tested is that paints follow the solve, not
    # how fast this machine is today.
    painted = threading.Event()
    base = make_fake_solver()

    def paced(reference, deformed, config, cancel):
        generator = base(reference, deformed, config, cancel)
        while True:
            try:
                snap = next(generator)
            except StopIteration as stop:
                return stop.value
            painted.clear()
            yield snap
            painted.wait(10.0)

    window = make_window(qtbot, settings, solver=paced)
    window.open_pair("a_ref.svg", "a_def.svg")
    states: list = []

    def record() -> None:  # after the colouring model's each picture (the panes are painted)
        states.append(tuple(window.ref_pane.curve_colours.tolist())
                      if window.ref_pane.curve_colours is not None else None)
        painted.set()

    window.colouring.redraw.connect(record)
    with qtbot.waitSignal(window.solve_finished, timeout=60000):
        window.run_solve()
    distinct = {s for s in states if s is not None}
    # Iteration 0 has 2 handles, iteration 1 has 3 (curve // 2 % 3): the colours changed.
    assert len(distinct) >= 2
    assert any(len(set(s)) == 3 for s in distinct)
    close(window)


def test_cancel_stops_promptly_and_ignores_the_rest(qtbot, settings, errors) -> None:
    log: list = []
    window = make_window(qtbot, settings, solver=make_fake_solver(delay=0.2, log=log))
    window.open_pair("a_ref.svg", "a_def.svg")
    got: list = []
    window.snapshot_received.connect(got.append)
    window.run_solve()
    qtbot.waitUntil(lambda: len(got) >= 1, timeout=30000)
    with qtbot.waitSignal(window.solve_cancelled, timeout=30000):  # hang bounds, not speed
        window.actions_by_name["cancel"].trigger()
    thread_ended = window.wait_for_threads(30000)
    assert thread_ended
    assert not window.running and window.result is None
    assert len(got) < len(STAGES) * 2
    qtbot.wait(50)
    assert len(got) <= len(log)
    assert window.panel.progress.format() == "Cancelled"
    close(window)


def test_second_run_supersedes_the_first(qtbot, settings, errors) -> None:
    started = threading.Event()
    release = threading.Event()

    def slow_first(reference, deformed, config, cancel):
        started.set()
        release.wait(5)  # ignores cancel on purpose: keeps sending after being superseded
        inner = make_fake_solver()(reference, deformed, config, None)
        result = yield from inner
        return result

    calls = {"n": 0}

    def solver(reference, deformed, config, cancel):
        calls["n"] += 1
        if calls["n"] == 1:
            return slow_first(reference, deformed, config, cancel)
        return make_fake_solver()(reference, deformed, config, cancel)

    window = make_window(qtbot, settings, solver=solver)
    window.open_pair("a_ref.svg", "a_def.svg")
    got: list = []
    finished: list = []
    window.snapshot_received.connect(got.append)
    window.solve_finished.connect(finished.append)
    window.run_solve()
    assert started.wait(5)
    with qtbot.waitSignal(window.solve_finished, timeout=60000):
        window.run_solve()
    release.set()  # the stale run now sends everything it has
    assert window.wait_for_threads(5000)
    qtbot.wait(100)
    assert len(finished) == 1 and window.result is finished[0]
    assert len(got) == 2 * len(STAGES)
    close(window)


def test_solver_exception_becomes_a_dialog(qtbot, settings, errors) -> None:
    window = make_window(qtbot, settings, solver=make_fake_solver(fail_at=3))
    window.open_pair("a_ref.svg", "a_def.svg")
    with qtbot.waitSignal(window.solve_failed, timeout=30000) as blocker:
        window.run_solve()
    assert blocker.args == ["RuntimeError: boom in the solver"]
    assert errors == [("Solve failed", "RuntimeError: boom in the solver")]
    assert not window.running and window.panel.progress.format() == "Failed"
    # Still usable: a second solve with a good solver works.
    window.solver.solver = make_fake_solver()
    with qtbot.waitSignal(window.solve_finished, timeout=30000):
        window.run_solve()
    close(window)


def test_run_without_drawings_or_with_bad_settings(qtbot, settings, errors) -> None:
    window = make_window(qtbot, settings)
    assert not window.run_solve()
    assert errors[-1][0] == "Nothing to solve"
    window.open_pair("a_ref.svg", "a_def.svg")
    window.panel.editors["min_samples_per_curve"].setValue(0)
    assert not window.run_solve()
    assert errors[-1] == ("Invalid settings", "min_samples_per_curve must be at least 1")
    window.panel.reset()
    from toonrig.app.config_panel import FloatEdit

    name, edit = next((n, e) for n, e in window.panel.editors.items() if isinstance(e, FloatEdit))
    edit.setText("abc")
    assert not window.run_solve()
    assert errors[-1] == ("Invalid settings", f"{name} must be a number")
    window.save_settings()  # an invalid editor is not remembered, and saving does not fail
    close(window)


def test_settings_are_remembered(qtbot, settings, errors) -> None:
    window = make_window(qtbot, settings)
    window.panel.editors["samples_per_curve"].setValue(5)
    window.panel.editors["label_cost"].setValue(123.0)
    window.save_settings()
    close(window)
    again = make_window(qtbot, settings)
    assert again.panel.config().samples_per_curve == 5
    assert again.panel.config().label_cost == 123.0
    close(again)


def test_zoom_and_fit(qtbot, settings, errors) -> None:
    window = make_window(qtbot, settings)
    window.open_pair("a_ref.svg", "a_def.svg")
    pane = window.ref_pane
    assert pane.zoom_level() == pytest.approx(1.0)
    pane.zoom_by(2.0)
    assert pane.zoom_level() == pytest.approx(2.0)
    window.actions_by_name["fit"].trigger()
    assert pane.zoom_level() == pytest.approx(1.0)
    pane.zoom_by(1e6)  # clamped
    assert pane.zoom_level() == pytest.approx(200.0)
    close(window)


def test_order_pair() -> None:
    assert order_pair(["x_def.svg", "x_ref.svg"]) == ("x_ref.svg", "x_def.svg")
    assert order_pair(["b.svg", "a.svg"]) == ("a.svg", "b.svg")
    assert order_pair(["walk_pose.svg", "walk.svg"]) == ("walk.svg", "walk_pose.svg")


def test_panel_reproduces_the_default_config_exactly(qtbot) -> None:
    from toonrig.app.config_panel import ConfigPanel
    from toonrig.core.config import Config

    panel = ConfigPanel()
    qtbot.addWidget(panel)
    # Every editor holds its field's default without clamping or rounding.
    assert panel.config() == Config()
    panel.editors["seed"].setValue(7)
    assert panel.config().seed == 7
    panel.reset()
    assert panel.config() == Config()


def test_advanced_settings_scroll_instead_of_growing_the_window(qtbot, settings,
                                                                errors) -> None:
    """Opening *Advanced settings* (some 200 editors) keeps the window on the screen: they
    scroll inside the panel (shown whole, they made the window 4,500 pixels tall and the
    drawings went off screen)."""
    window = MainWindow()
    qtbot.addWidget(window)
    window.resize(1280, 800)
    window.show()
    qtbot.waitExposed(window)
    before = window.minimumSizeHint().height()
    window.panel.advanced_button.setChecked(True)
    qtbot.wait(10)
    assert window.panel.advanced_area.isVisible()
    assert window.minimumSizeHint().height() < before + 400
    assert window.panel.advanced_area.widget().sizeHint().height() > 2000  # all of them, scrolled
