"""Posing with real mouse events: move and rotate handles, live re-skin, undo / redo."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).parent))
import posekit as pk  # noqa: E402


def test_rig_after_solve_shows_one_handle_per_cluster(qtbot, tmp_path, monkeypatch) -> None:
    window = pk.make_window(qtbot, tmp_path, monkeypatch)
    rig = pk.solve_example(qtbot, window)
    editor = window.studio.editor
    assert rig.n_handles >= 2 and len(editor.handles) == rig.n_handles
    where = np.array([[i.pos().x(), i.pos().y()] for i in editor.handles])
    assert np.allclose(where, rig.solved_pose.posed_pivots(rig.pivots))
    # The posed pane shows the reference skinned to the solved pose.
    assert np.allclose(editor.curves, rig.posed_curves(rig.solved_pose))
    for got, want in zip(pk.path_points(window), pk.expected_path_points(window, editor.curves),
                         strict=True):
        assert np.allclose(got, want)
    assert window.errors == []


def test_drag_moves_the_drawing_by_the_mouse_delta(qtbot, tmp_path, monkeypatch) -> None:
    window = pk.make_window(qtbot, tmp_path, monkeypatch)
    rig = pk.solve_example(qtbot, window)
    editor = window.studio.editor
    h = 1
    start = pk.handle_point(window, h)
    end = pk.offset(start, 60, -35)
    pk.drag(window, start, [pk.offset(start, 20, -10), pk.offset(start, 40, -20), end])
    delta = pk.scene_of(window, end) - pk.scene_of(window, start)
    want = rig.posed_curves(rig.solved_pose.moved(h, *delta))
    assert np.allclose(editor.curves, want, atol=1e-9)
    # The handle's own curves moved rigidly by delta; paths on screen are the new curves.
    mine = rig.curve_handles() == h
    moved = editor.curves[mine] - rig.posed_curves(rig.solved_pose)[mine]
    assert np.allclose(moved.reshape(-1, 2).mean(0), delta, atol=0.05 * np.linalg.norm(delta))
    for got, exp in zip(pk.path_points(window), pk.expected_path_points(window, want),
                        strict=True):
        assert np.allclose(got, exp)
    # Handle sits at its new posed pivot; one undo step.
    item = editor.handles[h]
    assert np.allclose([item.pos().x(), item.pos().y()],
                       rig.solved_pose.posed_pivots(rig.pivots)[h] + delta)
    assert window.studio.undo.count() == 1 and window.studio.timeline.target_posed
    assert editor.highlighted() == h  # selected by the drag


def _rotate(window, rig, h: int, degrees: float, shift: bool):
    from PySide6.QtCore import Qt

    centre_px = pk.handle_point(window, h)
    radius = 8 if shift else 14  # inside the disc with Shift, on the ring without
    start = pk.offset(centre_px, radius, 0)
    pts = []
    for k in range(1, 7):
        a = math.radians(degrees) * k / 6
        pts.append(pk.offset(centre_px, round(50 * math.cos(a)), round(50 * math.sin(a))))
    mod = Qt.KeyboardModifier.ShiftModifier if shift else Qt.KeyboardModifier.NoModifier
    pk.drag(window, start, pts, mod)
    centre = rig.solved_pose.posed_pivots(rig.pivots)[h]
    a0 = pk.scene_of(window, start) - centre
    a1 = pk.scene_of(window, pts[-1]) - centre
    return math.atan2(a1[1], a1[0]) - math.atan2(a0[1], a0[0])


def test_rotate_by_ring_and_by_shift_drag(qtbot, tmp_path, monkeypatch) -> None:
    from toonrig.core.geometry import rotation_angle

    window = pk.make_window(qtbot, tmp_path, monkeypatch)
    rig = pk.solve_example(qtbot, window)
    editor = window.studio.editor
    h = 1
    before = rotation_angle(rig.solved_pose.transforms[h])
    angle = _rotate(window, rig, h, 80.0, shift=False)
    assert abs(math.degrees(angle) - 80.0) < 3.0
    want = rig.solved_pose.rotated(h, angle, rig.pivots[h])
    assert np.allclose(editor.pose.transforms, want.transforms, atol=1e-9)
    assert np.allclose(editor.curves, rig.posed_curves(want), atol=1e-9)
    got = rotation_angle(editor.pose.transforms[h]) - before
    assert abs((got - angle + math.pi) % (2 * math.pi) - math.pi) < 1e-9
    # The posed pivot did not move.
    assert np.allclose(editor.pose.posed_pivots(rig.pivots)[h],
                       rig.solved_pose.posed_pivots(rig.pivots)[h])
    # Shift-drag on the disc rotates too (a second undo step, from the first pose).
    first = editor.pose
    angle2 = _rotate(window, rig, h, -45.0, shift=True)
    assert abs(math.degrees(angle2) + 45.0) < 3.0
    want2 = first.rotated(h, angle2, rig.pivots[h])
    assert np.allclose(editor.pose.transforms, want2.transforms, atol=1e-9)
    assert window.studio.undo.count() == 2


def test_undo_redo_restore_exact_geometry(qtbot, tmp_path, monkeypatch) -> None:
    window = pk.make_window(qtbot, tmp_path, monkeypatch)
    rig = pk.solve_example(qtbot, window)
    editor, undo = window.studio.editor, window.studio.undo
    solved_curves = editor.curves.copy()
    start = pk.handle_point(window, 1)
    pk.drag(window, start, [pk.offset(start, 30, 30)])
    after_first = editor.curves.copy()
    start = pk.handle_point(window, 0)
    pk.drag(window, start, [pk.offset(start, -25, 10)])
    after_second = editor.curves.copy()
    assert undo.count() == 2 and not np.allclose(after_first, after_second)
    window.actions_by_name["undo"].trigger()
    assert np.array_equal(editor.curves, after_first)
    undo.undo()
    assert np.array_equal(editor.curves, solved_curves) and editor.pose is None
    for got, exp in zip(pk.path_points(window), pk.expected_path_points(window, solved_curves),
                        strict=True):
        assert np.array_equal(got, exp)
    window.actions_by_name["redo"].trigger()
    undo.redo()
    assert np.array_equal(editor.curves, after_second)
    # Reset Pose is one more undo step back to the solved pose.
    window.actions_by_name["reset_pose"].trigger()
    assert editor.pose is None and np.array_equal(editor.curves, solved_curves)
    undo.undo()
    assert np.array_equal(editor.curves, after_second)
    assert rig.n_handles == len(editor.handles)


def test_hover_highlights_the_handles_curves(qtbot, tmp_path, monkeypatch) -> None:
    window = pk.make_window(qtbot, tmp_path, monkeypatch)
    pk.solve_example(qtbot, window)
    editor = window.studio.editor
    from PySide6.QtCore import QEvent, QPointF, Qt
    from PySide6.QtGui import QMouseEvent
    from PySide6.QtWidgets import QApplication

    def hover_at(p) -> None:
        vp = window.def_pane.viewport()
        event = QMouseEvent(QEvent.Type.MouseMove, QPointF(p), QPointF(vp.mapToGlobal(p)),
                            Qt.MouseButton.NoButton, Qt.MouseButton.NoButton,
                            Qt.KeyboardModifier.NoModifier)
        QApplication.sendEvent(vp, event)

    # Handles are drawn in order at one depth, so the last is on top where discs overlap.
    h = len(editor.handles) - 1
    hover_at(pk.handle_point(window, h))
    assert editor.highlighted() == h and editor.handles[h].hovered
    hover_at(pk.offset(pk.handle_point(window, h), 300, 300))
    assert editor.highlighted() is None


def test_the_posed_view_follows_the_camera_between_keys_drawn_in_different_places(
        qtbot, tmp_path, monkeypatch) -> None:
    """Keys cut from a sprite sheet sit in different cells: the view pans with the viewBox."""
    import dataclasses

    window = pk.make_window(qtbot, tmp_path, monkeypatch)
    rig = pk.solve_example(qtbot, window)
    shift = np.array([500.0, 40.0, 0.0, 0.0])
    moved = dataclasses.replace(rig, deformed=dataclasses.replace(
        rig.deformed, viewbox=rig.deformed.viewbox + shift))
    editor = window.studio.editor
    editor.set_rig(moved)
    pane = window.def_pane

    def centre() -> np.ndarray:
        c = pane.mapToScene(pane.viewport().rect().center())
        return np.array([c.x(), c.y()])

    at_end = centre()
    pixel = 1.0 / pane.transform().m11()  # scroll positions are whole pixels
    editor.set_time(0.0)
    np.testing.assert_allclose(centre(), at_end - shift[:2], atol=3 * pixel)
    editor.set_time(0.5)
    np.testing.assert_allclose(centre(), at_end - 0.5 * shift[:2], atol=3 * pixel)
    pane.fit()  # View > Fit keeps following
    np.testing.assert_allclose(centre(), at_end - 0.5 * shift[:2], atol=3 * pixel)
    start = centre()
    for t in np.linspace(0.5, 0.0, 101).tolist() + np.linspace(0.0, 0.5, 101).tolist():
        editor.set_time(t)  # many sub-pixel steps, as when playing
    np.testing.assert_allclose(centre(), start, atol=1.5 * pixel)  # no drift
