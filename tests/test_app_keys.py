"""Many keys in the app (issue 14): open several keys, the key strip, the solve over all keys,
the timeline over 0 … N-1 with key ticks, neighbouring-key onion skin, re-solve reusing pairs."""

from __future__ import annotations

import sys
import types
from pathlib import Path

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt
from PySide6.QtTest import QTest
from PySide6.QtWidgets import QFileDialog

sys.path.insert(0, str(Path(__file__).parent))
import keykit  # noqa: E402
import posekit as pk  # noqa: E402

from toonrig.app.timeline import SLIDER_STEPS  # noqa: E402
from toonrig.core.geometry import bezier_points  # noqa: E402

SMALL = {"samples_per_curve": 4, "iterations": 2}


@pytest.fixture
def key_files(tmp_path):
    return keykit.write_keys(tmp_path / "keys", keykit.WALK)  # key0 (reference) … key3


def names(window) -> list[str]:
    return window.keys_ui.model.names()


def solve_in_process(qtbot, window):
    """Solve the open keys in this process and wait for the rig (as posekit does for a pair)."""
    from toonrig.core.solver.keys import solve_keys

    ui = window.keys_ui
    window.config = window.panel.config().replace(**SMALL)
    result = solve_keys(ui.model.reference, ui.solve_keys(), window.config)
    with qtbot.waitSignal(window.studio.rig_ready, timeout=120000):
        window.solve_view.show_solved(result)
    return window.studio.rig


def test_open_keys_dialog_strip_reorder_remove_undo_and_drops(qtbot, tmp_path, monkeypatch,
                                                              key_files):
    window = pk.make_window(qtbot, tmp_path, monkeypatch)
    k0, k1, k2, k3 = (str(p) for p in key_files)
    # File ▸ Open Keys… with a multi-selection in any order: the reference first, by name
    monkeypatch.setattr(QFileDialog, "getOpenFileNames", lambda *a, **k: ([k2, k0, k1], ""))
    window.actions_by_name["open_keys"].trigger()
    ui, strip = window.keys_ui, window.keys_ui.strip
    assert names(window) == ["key0.svg", "key1.svg", "key2.svg"]
    assert strip.chips.count() == 3 and window.keys_ui.dock.isVisible()
    assert window.ref_pane.drawing is ui.model[0] and window.def_pane.drawing is ui.model[1]
    # click the last chip: the right pane shows that key
    qtbot.mouseClick(strip.chips.viewport(), Qt.MouseButton.LeftButton,
                     pos=strip.chip_rect(2).center().toPoint())
    assert ui.model.selected == 2 and window.def_pane.drawing is ui.model[2]
    assert window.deformed is ui.model[2]
    # reorder with ◀, then remove it
    qtbot.mouseClick(strip.left_button, Qt.MouseButton.LeftButton)
    assert names(window) == ["key0.svg", "key2.svg", "key1.svg"]
    assert window.def_pane.drawing is ui.model[1]
    qtbot.mouseClick(strip.remove_button, Qt.MouseButton.LeftButton)
    assert names(window) == ["key0.svg", "key1.svg"] and strip.chips.count() == 2
    # Edit ▸ Undo Key Change twice: back to the order opened
    window.actions_by_name["undo_keys"].trigger()
    window.actions_by_name["undo_keys"].trigger()
    assert names(window) == ["key0.svg", "key1.svg", "key2.svg"]
    # dropping an SVG on the strip adds it after the last key
    strip.chips.files_dropped.emit([k3])
    assert names(window)[-1] == "key3.svg" and len(ui.model) == 4
    # dropping three SVGs on a pane opens them as the keys
    window.ref_pane.files_dropped.emit([k3, k1, k0])
    assert names(window) == ["key0.svg", "key1.svg", "key3.svg"]
    # a pair opened the two-key way shows as two chips
    window.open_pair(k0, k2)
    assert names(window) == ["key0.svg", "key2.svg"] and strip.chips.count() == 2
    # a bad file among the keys: a one-line error, the keys stay as they were
    bad = tmp_path / "broken.svg"
    bad.write_text("<svg")
    assert not ui.open_paths([k0, k1, str(bad)])
    assert window.errors and "broken.svg" in window.errors[-1][1]
    assert names(window) == ["key0.svg", "key2.svg"]


def test_three_keys_solved_scrub_ticks_onion_loop_and_strip(qtbot, tmp_path, monkeypatch,
                                                          key_files):
    window = pk.make_window(qtbot, tmp_path, monkeypatch)
    assert window.keys_ui.open_paths([str(p) for p in key_files[:3]])
    rig = solve_in_process(qtbot, window)
    assert rig.n_keys == 3
    tl, editor = window.studio.timeline, window.studio.editor
    assert tl.isEnabled() and tl.span == 2.0 and not tl.target.isEnabled()  # no posed key
    tl.inbetweens.setValue(3)
    assert tl.key_tick_times() == [0.0, 1.0, 2.0]
    assert tl.frames() == [0.0, 0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 1.75, 2.0]
    # scrub to t = 1.5 by a real click on the groove: the frame between keys 1 and 2
    groove = tl.groove_rect()
    QTest.mouseClick(tl.slider, Qt.MouseButton.LeftButton, Qt.KeyboardModifier.NoModifier,
                     QPoint(groove.x() + groove.width() * 3 // 4, groove.center().y()))
    assert 1.0 < editor.t < 2.0 and editor.t == tl.slider.value() / SLIDER_STEPS
    tl.set_time(1.5)
    assert editor.t == 1.5 and np.array_equal(editor.curves, rig.frame(1.5, "linear"))
    assert "key 1 → 2" in tl.time_label.text()
    assert all(h.isVisible() for h in editor.handles)  # a drag here makes a breakdown
    # t = 2 is key 2 exactly, t = 0 the reference
    tl.set_time(2.0)
    assert np.array_equal(editor.curves, rig.frame(2.0))
    tl.set_time(0.0)
    assert np.array_equal(editor.curves, rig.reference.curves)
    # onion skin: the two keys around the frame, as the rig draws them
    tl.set_time(1.5)
    tl.onion.setChecked(True)
    assert editor.neighbour_keys() == (1, 2)
    onion = [item.path() for item in editor._onion]
    for path, k in zip(onion, (1, 2), strict=True):
        first = rig.frame(float(k))[0, 0]
        assert np.allclose([path.elementAt(0).x, path.elementAt(0).y], first, atol=1e-6)
    # loop: one more segment, from key 2 back to the reference
    tl.loop.setChecked(True)
    assert tl.span == 3.0 and tl.frames()[-1] == 2.75
    tl.set_time(2.5)
    assert np.array_equal(editor.curves, rig.frame(2.5, "linear", loop=True))
    assert editor.neighbour_keys() == (2, 0)
    # a key chip scrubs the posed pane to that key
    strip = window.keys_ui.strip
    qtbot.mouseClick(strip.chips.viewport(), Qt.MouseButton.LeftButton,
                     pos=strip.chip_rect(1).center().toPoint())
    assert tl.t == 1.0 and np.array_equal(editor.curves, rig.frame(1.0))
    # the drawn frame at key 1 is key 1's solved pose
    s = rig.result.ref_samples
    key_pose = rig.key_pose(1).transforms[rig.result.ref_labels]
    moved = np.einsum("nij,nj->ni", key_pose[:, :, :2], s.xy) + key_pose[:, :, 2]
    drawn = bezier_points(editor.curves[s.curve], s.t[:, None])[:, 0]
    assert np.median(np.linalg.norm(drawn - moved, axis=1)) < 1.0


def test_live_solve_over_keys_then_add_a_key_and_resolve_reusing_pairs(
        qtbot, tmp_path, monkeypatch, key_files):
    window = pk.make_window(qtbot, tmp_path, monkeypatch)
    assert window.keys_ui.open_paths([str(p) for p in key_files[:3]])
    window.panel.set_values(SMALL)
    window.keys_ui.model.select(2)  # the right pane shows key 2 while it is solved
    seen: list = []
    coloured: list = []

    def on_snapshot(snap) -> None:
        seen.append(int(getattr(snap, "key", 1)))
        coloured.append((seen[-1], window.ref_pane.curve_colours is not None,
                         window.def_pane.drawing is window.keys_ui.model[2]))

    window.snapshot_received.connect(on_snapshot)
    with qtbot.waitSignal(window.studio.rig_ready, timeout=240000):
        assert window.run_solve()
    assert set(seen) == {1, 2}  # snapshots of both pairs, in order
    assert seen == sorted(seen)
    # the reference pane is coloured live while key 1 (not shown) is solved; the right pane
    # keeps showing key 2 all along
    assert any(ref for key, ref, _ in coloured if key == 1)
    assert all(shown for _, _, shown in coloured)
    rig = window.studio.rig
    assert rig.n_keys == 3 and window.keys_ui.reused == (False, False)
    # add key 3 on the strip: the rig is dropped until the next solve ...
    assert window.keys_ui.add_files([str(key_files[3])])
    assert window.studio.rig is None and len(window.keys_ui.model) == 4
    # ... which reuses the two pairs already solved and solves only the new one, if the
    # settings every pair is solved with did not change
    with qtbot.waitSignal(window.studio.rig_ready, timeout=240000):
        assert window.run_solve()
    assert window.studio.rig.n_keys == 4
    assert window.keys_ui.reused == (True, True, False)
    # the reused pairs are the very results of the first solve
    assert len(window.keys_ui.pairwise) == 3
    assert window.studio.timeline.span == 3.0


def test_command_line_opens_several_keys(qtbot, tmp_path, monkeypatch, key_files):
    from toonrig.app.main import open_at_start
    from toonrig.core import cli

    calls = []
    fake = types.ModuleType("toonrig.app.main")
    fake.run = lambda *paths: calls.append(paths) or 0  # type: ignore[attr-defined]
    monkeypatch.setitem(sys.modules, "toonrig.app.main", fake)
    files = [str(p) for p in key_files]
    assert cli.main(files) == 0
    assert calls == [tuple(files)]
    monkeypatch.undo()
    window = pk.make_window(qtbot, tmp_path, monkeypatch)
    open_at_start(window, files)
    assert names(window) == ["key0.svg", "key1.svg", "key2.svg", "key3.svg"]
    assert window.keys_ui.multi and window.reference is window.keys_ui.model[0]


def test_a_rig_over_keys_saves_reopens_and_exports_every_key(qtbot, tmp_path, monkeypatch,
                                                              key_files):
    from toonrig.app.export_dialog import ExportSettings, run_export

    window = pk.make_window(qtbot, tmp_path, monkeypatch)
    folder = key_files[0].parent
    assert window.keys_ui.open_paths([str(p) for p in key_files[:3]])
    rig = solve_in_process(qtbot, window)
    # export from the app: every key, one numbered sequence (2 segments x (K + 1) + 1)
    dialog = window.studio.export_dialog(run=False)
    assert dialog is not None and dialog.target is None
    out = tmp_path / "frames"
    files = run_export(dialog.rig, ExportSettings(inbetweens=2, folder=str(out)), None)
    assert len([f for f in files if f.suffix == ".svg"]) == 2 * 3 + 1
    window.studio.timeline.loop.setChecked(True)  # the cycle back to the reference
    dialog = window.studio.export_dialog(run=False)
    assert dialog is not None and dialog.rig.timing.loop
    # save, then open the rig in a fresh window: the strip shows its three keys
    path = folder / "walk.rig.json"
    assert window.studio.session.save(path)
    other = pk.make_window(qtbot, tmp_path / "other", monkeypatch)
    assert other.studio.session.open(path, ask=False)
    assert names(other) == ["key0.svg", "key1.svg", "key2.svg"]
    assert other.studio.rig.n_keys == 3 and other.studio.timeline.span == 2.0
    other.studio.timeline.set_time(1.5)
    assert np.allclose(other.studio.editor.curves, rig.frame(1.5, "linear"), atol=1e-9)


def test_keys_chosen_together_are_ordered_reference_first_then_by_number():
    from toonrig.app.keys_ui import order_keys

    assert order_keys(["/a/walk10.svg", "/a/walk2.svg", "/a/walk1.svg"]) == [
        "/a/walk1.svg", "/a/walk2.svg", "/a/walk10.svg"]
    assert order_keys(["/a/k2.svg", "/a/k1.svg", "/a/pose_ref.svg"]) == [
        "/a/pose_ref.svg", "/a/k1.svg", "/a/k2.svg"]
