"""Posing over many keys in the app (issue 14 leftovers): drag handles at a key time (re-poses
that key) and between keys (a breakdown), "Target posed" for the key selected in the strip,
undo, export, save and reopen — each checked against the rig's own interpolation."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest
from PySide6.QtCore import Qt

sys.path.insert(0, str(Path(__file__).parent))
import keykit  # noqa: E402
import posekit as pk  # noqa: E402
from test_app_keys import solve_in_process  # noqa: E402

from toonrig.core.pose import Pose  # noqa: E402
from toonrig.core.timeline import interpolate_between  # noqa: E402


@pytest.fixture
def posed_window(qtbot, tmp_path, monkeypatch):
    files = keykit.write_keys(tmp_path / "keys", keykit.WALK)
    window = pk.make_window(qtbot, tmp_path, monkeypatch)
    assert window.keys_ui.open_paths([str(p) for p in files[:3]])
    rig = solve_in_process(qtbot, window)
    assert rig.n_keys == 3 and rig.n_handles >= 2
    return window, rig, files


def _biggest(rig) -> int:
    """The handle holding the most curves (its drag moves plenty of the drawing)."""
    return int(np.bincount(rig.curve_handles(), minlength=rig.n_handles).argmax())


def _skin(rig, transforms):
    return rig.skinner.skin(transforms)


def test_drag_at_a_key_reposes_that_key_and_the_segments_follow(qtbot, posed_window):
    window, rig, _ = posed_window
    studio, editor, tl = window.studio, window.studio.editor, window.studio.timeline
    tl.set_time(2.0)
    assert all(h.isVisible() for h in editor.handles)  # draggable at a key of many
    h = _biggest(rig)
    start = pk.handle_point(window, h)
    end = pk.offset(start, 40, -25)
    pk.drag(window, start, [pk.offset(start, 15, -10), end])
    delta = pk.scene_of(window, end) - pk.scene_of(window, start)
    key2 = rig.key_pose(2).moved(h, *delta, rig.parents)
    assert np.allclose(editor.curves, _skin(rig, key2.transforms), atol=1e-9)
    assert studio.undo.count() == 1 and "key 2" in studio.undo.text(0)
    assert editor.key_poses.is_posed(2) and editor.key_poses.times == (2.0,)
    # the segment into key 2 now ends at the animator's pose; key 1 and the reference stay
    tl.set_time(1.5)
    want = interpolate_between(rig.key_pose(1).transforms, key2.transforms, rig.pivots, 0.5,
                               rig.parents, rig.axes)
    assert np.allclose(editor.curves, _skin(rig, want), atol=1e-9)
    tl.set_time(1.0)
    assert np.allclose(editor.curves, rig.frame(1.0), atol=1e-9)
    tl.set_time(0.0)
    assert not any(h.isVisible() for h in editor.handles)  # the reference is the drawing
    assert np.array_equal(editor.curves, rig.reference.curves)
    # undo: the solved key again, shown where the edit was made
    studio.undo.undo()
    assert editor.t == 2.0 and editor.key_poses.is_empty
    assert np.allclose(editor.curves, rig.frame(2.0), atol=1e-9)
    studio.undo.redo()
    assert np.allclose(editor.curves, _skin(rig, key2.transforms), atol=1e-9)


def test_drag_between_keys_makes_a_breakdown_the_timeline_passes_through(qtbot, posed_window):
    window, rig, _ = posed_window
    studio, editor, tl = window.studio, window.studio.editor, window.studio.timeline
    tl.set_time(1.5)
    assert all(h.isVisible() for h in editor.handles)
    h = _biggest(rig)
    base = rig.transforms_at(1.5, "linear")
    start = pk.handle_point(window, h)
    end = pk.offset(start, -30, 20)
    pk.drag(window, start, [pk.offset(start, -10, 5), end])
    delta = pk.scene_of(window, end) - pk.scene_of(window, start)
    breakdown = Pose(base).moved(h, *delta, rig.parents)
    assert np.allclose(editor.curves, _skin(rig, breakdown.transforms), atol=1e-9)
    assert editor.key_poses.times == (1.5,) and "breakdown at t = 1.50" in studio.undo.text(0)
    # between key 1 and the breakdown: half-way at t = 1.25; the keys are untouched
    tl.set_time(1.25)
    want = interpolate_between(rig.key_pose(1).transforms, breakdown.transforms, rig.pivots,
                               0.5, rig.parents, rig.axes)
    assert np.allclose(editor.curves, _skin(rig, want), atol=1e-9)
    for t in (1.0, 2.0):
        tl.set_time(t)
        assert np.allclose(editor.curves, rig.frame(t), atol=1e-9)
    # a click without a move records nothing
    tl.set_time(1.75)
    p = pk.handle_point(window, h)
    pk.drag(window, p, [p])
    assert studio.undo.count() == 1
    # Reset Pose drops every posed key and breakdown (one undo step)
    studio.reset_pose()
    assert editor.key_poses.is_empty and studio.undo.count() == 2
    studio.undo.undo()
    assert editor.key_poses.times == (1.5,)


def test_target_posed_is_for_the_key_selected_in_the_strip_and_export_follows(
        qtbot, posed_window, tmp_path, monkeypatch):
    from toonrig.app.export_dialog import ExportSettings, run_export
    from toonrig.core.rigfile import load_rig

    window, rig, files = posed_window
    studio, editor, tl = window.studio, window.studio.editor, window.studio.timeline
    strip = window.keys_ui.strip
    qtbot.mouseClick(strip.chips.viewport(), Qt.MouseButton.LeftButton,
                     pos=strip.chip_rect(2).center().toPoint())
    assert editor.t == 2.0 and not tl.target.isEnabled()  # key 2 not posed yet
    h = _biggest(rig)
    start = pk.handle_point(window, h)
    pk.drag(window, start, [pk.offset(start, 30, 30)])
    posed2 = editor.key_poses.at(2.0)
    assert posed2 is not None and tl.target.isEnabled() and tl.target_posed
    # "solved" for key 2: the solved key is shown (the pose is kept); an undo step
    tl.target.setCurrentIndex(0)
    assert not editor.key_poses.is_posed(2) and editor.key_poses.at(2.0) is posed2
    assert np.allclose(editor.curves, rig.frame(2.0), atol=1e-9)
    assert studio.undo.count() == 2
    studio.undo.undo()
    assert editor.key_poses.is_posed(2) and tl.target_posed
    # key 1 selected: its target is not posed and cannot be (no pose made of it)
    qtbot.mouseClick(strip.chips.viewport(), Qt.MouseButton.LeftButton,
                     pos=strip.chip_rect(1).center().toPoint())
    assert editor.t == 1.0 and not tl.target.isEnabled() and not tl.target_posed
    # export: the frames run through the posed key
    dialog = studio.export_dialog(run=False)
    assert dialog is not None
    assert np.allclose(dialog.rig.frame(2.0), _skin(rig, posed2.transforms), atol=1e-9)
    out = tmp_path / "frames"
    written = run_export(dialog.rig, ExportSettings(inbetweens=1, folder=str(out)), None)
    assert len([f for f in written if f.suffix == ".svg"]) == 2 * 2 + 1
    # save and reopen: the posed key comes back, in the file and in a fresh window
    path = files[0].parent / "posed.rig.json"
    assert studio.session.save(path)
    again = load_rig(path)
    assert again.posed_keys.times == (2.0,)
    assert np.allclose(again.frame(2.0), _skin(rig, posed2.transforms), atol=1e-6)
    other = pk.make_window(qtbot, tmp_path / "other", monkeypatch)
    assert other.studio.session.open(path, ask=False)
    ed = other.studio.editor
    assert ed.key_poses.is_posed(2)
    other.studio.timeline.set_time(2.0)
    assert np.allclose(ed.curves, _skin(rig, posed2.transforms), atol=1e-6)
