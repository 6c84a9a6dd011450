"""Corrections mode in the app (issue 13): the Qt-free model, and real mouse gestures on the
panes — pin, drag a pin, merge, split, lasso, re-parent, name, next alternative, undo, re-solve."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from PySide6.QtCore import QPoint, QPointF, QSettings, Qt
from PySide6.QtTest import QTest

from toonrig.app.corrections_model import CorrectionsModel, describe
from toonrig.core.corrections import Corrections, Pin, resolve_curve
from toonrig.core.geometry import apply, compose, rigid

sys.path.insert(0, str(Path(__file__).parent))
import posekit as pk  # noqa: E402

UPPER, LOWER = "upper-arm-outline", "lower-arm-outline"


# --- the model, without Qt ----------------------------------------------------------------------
def test_model_edits_undo_and_events() -> None:
    model = CorrectionsModel()
    seen: list[str] = []
    model.changed.connect(seen.append)
    assert model.finish_pin((1.0, 1.0)) is None  # no pin begun
    model.start_pin((1.0, 2.0))
    assert model.pending == (1.0, 2.0)
    assert model.finish_pin((3.0, 4.0)) == 0 and model.pending is None
    assert model.corrections.pins == (Pin((1.0, 2.0), (3.0, 4.0)),)
    model.move_pin(0, "deformed", (5.0, 6.0))
    assert model.corrections.pins[0].deformed == (5.0, 6.0)
    assert model.merge(["a", "b"]) and not model.merge(["a"])
    assert model.split(["c", "d"], ["e"])
    assert model.corrections.together[-1] == ("c", "d") and model.corrections.apart == (("c", "e"),)
    assert model.split(["f", "g"], []) and model.corrections.apart[-1] == ("f", "g")
    assert seen == ["Add pin 1", "Move pin 1", "Merge 2 curves", "Split 2 curves",
                    "Split 2 curves"]
    for _ in range(4):
        assert model.undo()
    assert model.corrections == Corrections(pins=(Pin((1.0, 2.0), (3.0, 4.0)),))
    assert model.redo() and model.corrections.pins[0].deformed == (5.0, 6.0)
    model.apply(model.corrections, "nothing")  # no change: no undo step
    assert model.undo_text() == "Move pin 1"
    model.delete_pin(0)
    assert model.corrections.pins == () and model.can_undo and not model.can_redo
    assert [r[0] for r in describe(Corrections(pins=(Pin((0, 0), (1, 1)),),
                                               names=(("a", "x"),)))] == ["pins", "names"]


def test_model_selection_toggles() -> None:
    model = CorrectionsModel()
    count = []
    model.selection_changed.connect(lambda: count.append(1))
    model.select([3])
    model.select([4], add=True)
    model.select([3], add=True)
    assert model.selected == (4,) and len(count) == 3
    model.select([4])
    assert len(count) == 3  # unchanged: no event


# --- gestures on the real panes ---------------------------------------------------------------
def ref_point(window, xy) -> QPoint:
    return window.ref_pane.mapFromScene(QPointF(*xy))


def def_point(window, xy) -> QPoint:
    return window.def_pane.mapFromScene(QPointF(*xy))


def scene(pane, p: QPoint) -> np.ndarray:
    s = pane.mapToScene(p)
    return np.array([s.x(), s.y()])


def click(qtbot, pane, p: QPoint, shift: bool = False) -> None:
    mods = Qt.KeyboardModifier.ShiftModifier if shift else Qt.KeyboardModifier.NoModifier
    qtbot.mouseClick(pane.viewport(), Qt.MouseButton.LeftButton, mods, p)


def drag(qtbot, pane, a: QPoint, b: QPoint) -> None:
    vp = pane.viewport()
    QTest.mousePress(vp, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, a)
    for k in range(1, 6):
        QTest.mouseMove(vp, QPoint(a.x() + (b.x() - a.x()) * k // 5,
                                   a.y() + (b.y() - a.y()) * k // 5))
    QTest.mouseRelease(vp, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier, b)


@pytest.fixture
def arm_window(qtbot, tmp_path, monkeypatch):
    window = pk.make_window(qtbot, tmp_path, monkeypatch)
    pk.solve_example(qtbot, window)
    assert not window.corrections.dock.isVisible()
    qtbot.keyClick(window, Qt.Key.Key_C)  # Edit ▸ Corrections Mode
    assert window.corrections.active and window.corrections.dock.isVisible()
    assert "Corrections" in window.def_title.text()
    return window


def curve_mid(window, ref: str) -> np.ndarray:
    c = int(resolve_curve(ref, window.reference)[0])
    return window.reference.curves[c].mean(0) * 0.0 + 0.125 * (
        window.reference.curves[c] * np.array([[1], [3], [3], [1]])).sum(0)


def test_pin_by_two_clicks_then_drag_and_undo(qtbot, arm_window) -> None:
    w = arm_window
    tool = w.corrections
    assert w.def_pane.drawing is w.deformed  # the right pane shows the deformed key
    a = ref_point(w, curve_mid(w, f"{UPPER}:0"))
    click(qtbot, w.ref_pane, a)
    upper0 = int(resolve_curve(f"{UPPER}:0", w.reference)[0])
    assert tool.model.selected == (upper0,) and tool.model.pending is not None
    b = def_point(w, w.deformed.curves[0, 0])
    click(qtbot, w.def_pane, b)
    pins = tool.model.corrections.pins
    assert len(pins) == 1
    np.testing.assert_allclose(pins[0].ref, scene(w.ref_pane, a))
    np.testing.assert_allclose(pins[0].deformed, scene(w.def_pane, b))
    assert len(tool._ref_markers) == 1 and len(tool._def_markers) == 1
    # drag the deformed end
    c = QPoint(b.x() + 40, b.y() + 25)
    drag(qtbot, w.def_pane, b, c)
    np.testing.assert_allclose(tool.model.corrections.pins[0].deformed, scene(w.def_pane, c))
    qtbot.keyClick(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    np.testing.assert_allclose(tool.model.corrections.pins[0].deformed, scene(w.def_pane, b))
    qtbot.keyClick(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert tool.model.corrections.pins == () and tool._def_markers == []
    qtbot.keyClick(w, Qt.Key.Key_Y, Qt.KeyboardModifier.ControlModifier)
    assert len(tool.model.corrections.pins) == 1
    click(qtbot, w.def_pane, b)  # select the pin's marker, then Delete
    qtbot.keyClick(w, Qt.Key.Key_Delete)
    assert tool.model.corrections.pins == ()
    assert w.errors == []


def test_merge_split_and_lasso(qtbot, arm_window) -> None:
    w = arm_window
    tool = w.corrections
    up = ref_point(w, curve_mid(w, f"{UPPER}:0"))
    low = ref_point(w, curve_mid(w, f"{LOWER}:0"))
    click(qtbot, w.ref_pane, up)
    click(qtbot, w.ref_pane, low, shift=True)
    assert len(tool.model.selected) == 2
    qtbot.mouseClick(tool.panel.merge, Qt.MouseButton.LeftButton)
    assert tool.model.corrections.together == ((f"{UPPER}:0", f"{LOWER}:0"),)
    click(qtbot, w.ref_pane, up)
    qtbot.mouseClick(tool.panel.split, Qt.MouseButton.LeftButton)
    apart = tool.model.corrections.apart
    assert len(apart) == 1 and apart[0][0] == f"{UPPER}:0" and apart[0][1].startswith(UPPER)
    # a box around the whole drawing from empty space (an undo step of its own)
    box = w.reference.bbox()
    drag(qtbot, w.ref_pane, ref_point(w, box[:2] - 20), ref_point(w, box[2:] + 20))
    assert sorted(tool.model.selected) == list(range(w.reference.n_curves))
    qtbot.keyClick(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert len(tool.model.selected) == 1  # the selection before the box
    qtbot.keyClick(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert len(tool.model.corrections.apart) == 0 and len(tool.model.corrections.together) == 1


#: A Z-shaped freehand lasso over the arm (scene units): the upper arm's top curve and the
#: forearm's bottom curve lie inside, the other two mostly outside. No box selects just those.
Z_LASSO = [(70, 195), (230, 195), (230, 229), (340, 229), (340, 258), (190, 258), (190, 231),
           (70, 231)]


def lasso(qtbot, pane, points: list[QPoint], mods=Qt.KeyboardModifier.ControlModifier) -> None:
    vp = pane.viewport()
    QTest.mousePress(vp, Qt.MouseButton.LeftButton, mods, points[0])
    for a, b in zip(points, points[1:] + points[:1], strict=True):  # around, back to the start
        for k in range(1, 5):
            QTest.mouseMove(vp, QPoint(a.x() + (b.x() - a.x()) * k // 4,
                                       a.y() + (b.y() - a.y()) * k // 4))
    QTest.mouseRelease(vp, Qt.MouseButton.LeftButton, mods, points[0])


def test_model_lasso_takes_curves_mostly_inside() -> None:
    from toonrig.app.corrections_model import curves_in_lasso, points_in_polygon

    square = np.array([[0, 0], [10, 0], [10, 10], [0, 10]], float)
    pts = np.array([[5, 5], [15, 5], [-1, 5], [5, 9.9], [9.9, 0.1]])
    assert points_in_polygon(pts, square).tolist() == [True, False, False, True, True]
    curves = np.stack([np.linspace([1, 1], [9, 9], 9),      # inside
                       np.linspace([5, 5], [25, 5], 9),     # a third inside
                       np.linspace([2, 5], [14, 5], 9)])    # two thirds inside
    assert curves_in_lasso(curves, square).tolist() == [0, 2]
    assert curves_in_lasso(curves, square[:2]).tolist() == []  # no area, nothing
    model = CorrectionsModel()
    assert model.select_region([2, 0], text="Lasso 2 curves") and model.selected == (2, 0)
    assert not model.select_region([0, 2])  # the same set: no step
    assert model.select_region([1], add=True) and model.selected == (2, 0, 1)
    assert model.undo() and model.selected == (2, 0)
    assert model.undo() and model.selected == () and not model.can_undo
    assert model.redo() and model.selected == (2, 0)


def test_freehand_lasso_selects_and_undoes(qtbot, arm_window) -> None:
    w = arm_window
    tool = w.corrections
    pts = [ref_point(w, xy) for xy in Z_LASSO]
    lasso(qtbot, w.ref_pane, pts)
    assert sorted(tool.model.selected) == [0, 3]
    assert tool.model.corrections.pins == () and tool.model.pending is None  # no pin begun
    # the deformed pane outlines where the rig puts them: over the deformed key (the arm is
    # raised there), not where they sit in the reference
    placed = tool._selection_placed
    assert placed.scene() is w.def_pane.scene()
    r = placed.path().boundingRect()
    box = np.array([r.left(), r.top(), r.right(), r.bottom()])
    d, span = w.deformed.bbox(), float(np.ptp(w.deformed.curves.reshape(-1, 2), axis=0).max())
    assert np.all(box[:2] >= d[:2] - 0.05 * span) and np.all(box[2:] <= d[2:] + 0.05 * span)
    ref = w.reference.curves[[0, 3]].reshape(-1, 2)
    assert np.abs(box - np.r_[ref.min(0), ref.max(0)]).max() > 0.1 * span
    assert not tool._freehand.isVisible()
    assert tool.model.undo_text() == "Lasso 2 curves"
    # Shift adds (toggles) what a second lasso takes: the upper arm's top curve goes
    top = [ref_point(w, xy) for xy in [(70, 195), (230, 195), (230, 229), (70, 229)]]
    lasso(qtbot, w.ref_pane, top, Qt.KeyboardModifier.ControlModifier
          | Qt.KeyboardModifier.ShiftModifier)
    assert sorted(tool.model.selected) == [3]
    qtbot.keyClick(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert sorted(tool.model.selected) == [0, 3]
    qtbot.keyClick(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert tool.model.selected == ()
    # the panel's Lasso tool: a plain drag lassos; Merge then makes the two one handle
    tool.panel.lasso.setChecked(True)
    lasso(qtbot, w.ref_pane, pts, Qt.KeyboardModifier.NoModifier)
    assert sorted(tool.model.selected) == [0, 3]
    qtbot.mouseClick(tool.panel.merge, Qt.MouseButton.LeftButton)
    assert tool.model.corrections.together == ((f"{UPPER}:0", f"{LOWER}:1"),)


def test_reparent_by_dragging_a_disc_and_naming(qtbot, arm_window, monkeypatch) -> None:
    w = arm_window
    tool = w.corrections
    rig = tool.rig
    assert rig.n_handles == 2 and rig.parents is not None
    child = int(np.flatnonzero(rig.parents >= 0)[0])
    parent = int(rig.parents[child])
    # hang the parent from its child: the tree turns round
    a = w.def_pane.mapFromScene(tool._discs[parent].pos())
    b = w.def_pane.mapFromScene(tool._discs[child].pos())
    drag(qtbot, w.def_pane, a, b)
    assert len(tool.model.corrections.parent) == 1
    assert tool.rig.parents[parent] == child and tool.rig.parents[child] == -1
    qtbot.keyClick(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    assert tool.rig.parents[child] == parent
    monkeypatch.setattr(tool, "ask_text", lambda title, label, text: "forearm")
    p = w.def_pane.mapFromScene(tool._discs[child].pos())
    qtbot.mouseDClick(w.def_pane.viewport(), Qt.MouseButton.LeftButton,
                      Qt.KeyboardModifier.NoModifier, p)
    assert tool.rig.names[child] == "forearm" and tool._discs[child].label == "forearm"
    assert w.studio.rig.names[child] == "forearm"  # what Save writes
    # leaving the mode shows the posed rig again, with the name in the handle's label
    qtbot.mouseClick(tool.panel.mode, Qt.MouseButton.LeftButton)
    assert not tool.active and w.def_pane.posing


def test_next_alternative_cycles_half_turn_and_mirror(qtbot, arm_window) -> None:
    w = arm_window
    tool = w.corrections
    rig = tool.rig
    h = 1
    click(qtbot, w.def_pane, w.def_pane.mapFromScene(tool._discs[h].pos()))
    assert tool.selected_handle == h
    solved = rig.result.handles[h].copy()
    qtbot.keyClick(w, Qt.Key.Key_Tab)
    turned = tool.rig.result.handles[h]
    pts = rig.result.ref_samples.xy[rig.result.ref_labels == h]
    centre = pts.mean(0)
    np.testing.assert_allclose(turned, compose(solved, rigid(np.pi, np.zeros(2), pivot=centre)),
                               atol=1e-9)
    np.testing.assert_allclose(apply(turned, centre), apply(solved, centre), atol=1e-9)
    assert len(tool.model.corrections.lock) == 1
    qtbot.keyClick(w, Qt.Key.Key_Tab)
    assert np.linalg.det(tool.rig.result.handles[h][:, :2]) < 0  # the mirrored twin
    assert len(tool.model.corrections.lock) == 1  # replaced, not stacked
    qtbot.keyClick(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    qtbot.keyClick(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    np.testing.assert_allclose(tool.rig.result.handles[h], solved)


def test_resolve_uses_the_corrections(qtbot, tmp_path, monkeypatch) -> None:
    from toonrig.app.window import MainWindow
    from toonrig.core.solver import iter_solve
    from toonrig.resources import example_pairs

    settings = QSettings(str(tmp_path / "s.ini"), QSettings.Format.IniFormat)
    w = MainWindow(settings=settings, solver=iter_solve,
                   autosave_path=tmp_path / "auto.rig.json")
    qtbot.addWidget(w)
    monkeypatch.setattr(w, "show_error", lambda *a, **k: pytest.fail(str(a)))
    w.show()
    assert w.open_pair(*example_pairs()["arm"])
    w.panel.set_values({"samples_per_curve": 5, "iterations": 2})
    tool = w.corrections
    tool.set_active(True)
    tool.model.apply(Corrections(apart=((f"{UPPER}:0", f"{UPPER}:1"),)), "Split")
    with qtbot.waitSignal(w.studio.rig_ready, timeout=120000):
        qtbot.mouseClick(tool.panel.resolve, Qt.MouseButton.LeftButton)
    rig = w.studio.rig
    assert rig.corrections == tool.model.corrections and rig.result.unsatisfied == ()
    a, b = (int(resolve_curve(f"{UPPER}:{k}", w.reference)[0]) for k in (0, 1))
    # the split is in the labels (the handles); its two halves may move alike (one rigid
    # upper arm), so their blended weights can tie
    labels, curve = rig.result.ref_labels, rig.result.ref_samples.curve
    assert set(labels[curve == a].tolist()).isdisjoint(labels[curve == b].tolist())
    assert tool.model.can_undo  # the history survives the re-solve
    assert w.def_pane.drawing is w.deformed and len(tool._discs) == rig.n_handles
    w.wait_for_threads(10000)


def test_next_alternative_offers_the_other_arms_place(qtbot, tmp_path, monkeypatch) -> None:
    """Tab past the half-turn and the mirror: the cluster goes where its twin part is."""
    w = pk.make_window(qtbot, tmp_path, monkeypatch)
    rig = pk.solve_example(qtbot, w, "person", samples=5)
    qtbot.keyClick(w, Qt.Key.Key_C)
    tool = w.corrections
    res = rig.result
    left, right = (int(resolve_curve(f"lower-arm-{s}-outline:0", w.reference)[0])
                   for s in ("left", "right"))
    ch = rig.curve_handles()
    h, twin = int(ch[left]), int(ch[right])
    assert h != twin
    click(qtbot, w.def_pane, w.def_pane.mapFromScene(tool._discs[h].pos()))
    assert tool.selected_handle == h
    names = [name for name, _ in tool.alternatives(h)]
    assert names[:3] == ["solved", "half-turn", "mirrored"] and "other place 1" in names
    pts = res.ref_samples.xy[res.ref_labels == h]
    centre = pts.mean(0)
    radius = float(np.sqrt(((pts - centre) ** 2).sum(1).mean()))
    twin_pts = res.ref_samples.xy[res.ref_samples.curve == right]
    # where the twin's own handle puts it: the place the left forearm is offered
    goal = apply(res.handles[twin], twin_pts).mean(0)
    for _ in range(3):
        qtbot.keyClick(w, Qt.Key.Key_Tab)
    assert "other place 1" in w.statusBar().currentMessage()
    moved = tool.rig.result.handles[h]  # re-skinned at once, as a lock
    assert np.linalg.norm(apply(moved, centre) - goal) < radius
    assert np.linalg.norm(apply(res.handles[h], centre) - goal) > 3 * radius
    assert len(tool.model.corrections.lock) == 1
    np.testing.assert_allclose(tool.model.corrections.lock[0].matrix, moved)
    # the candidates ranked for it are kept: the next re-solve reuses them
    assert w.solver.reuse.matches(w.reference, w.deformed, rig.config)
    for _ in range(3):  # each alternative was one undo step
        qtbot.keyClick(w, Qt.Key.Key_Z, Qt.KeyboardModifier.ControlModifier)
    np.testing.assert_allclose(tool.rig.result.handles[h], res.handles[h])


def test_disc_labels_of_handles_on_one_spot_do_not_overlap() -> None:
    from toonrig.app.markers import label_offsets

    points = np.array([[100.0, 100.0], [102.0, 101.0], [300.0, 100.0], [101.0, 140.0]])
    widths = np.full(4, 60.0)
    dy = label_offsets(points, widths, 16.0)
    assert dy[0] == 0.0 and dy[2] == 0.0  # alone in its row / the first one
    assert dy[1] == 16.0  # under the first
    tops = points[:, 1] + dy
    for a in range(4):
        for b in range(a + 1, 4):
            side = abs(points[a, 0] - points[b, 0]) < 60.0
            assert not (side and abs(tops[a] - tops[b]) < 16.0), (a, b)
