"""Corrections mode over many keys (issues 13 × 14): the right pane shows the key selected in
the strip with its discs at that key's pose; a pin made there names that key; merge, split,
re-parent and name work as for a pair; a re-solve re-solves only the pinned key's pair."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
from PySide6.QtCore import QPointF, Qt

sys.path.insert(0, str(Path(__file__).parent))
import keykit  # noqa: E402
import posekit as pk  # noqa: E402
from test_app_corrections import click, drag  # noqa: E402
from test_app_keys import SMALL  # noqa: E402

from toonrig.core.geometry import apply  # noqa: E402


def _chip(qtbot, window, k: int) -> None:
    strip = window.keys_ui.strip
    qtbot.mouseClick(strip.chips.viewport(), Qt.MouseButton.LeftButton,
                     pos=strip.chip_rect(k).center().toPoint())


def test_corrections_on_the_selected_key_pins_name_it_and_resolve_reuses_other_pairs(
        qtbot, tmp_path, monkeypatch):
    files = keykit.write_keys(tmp_path / "keys", keykit.WALK)
    w = pk.make_window(qtbot, tmp_path, monkeypatch)
    assert w.keys_ui.open_paths([str(p) for p in files[:3]])
    w.panel.set_values(SMALL)
    with qtbot.waitSignal(w.studio.rig_ready, timeout=240000):
        assert w.run_solve()
    rig = w.studio.rig
    assert rig.n_keys == 3
    tool = w.corrections
    qtbot.keyClick(w, Qt.Key.Key_C)
    assert tool.active and tool.key == 1 and w.def_pane.drawing is rig.drawings[1]
    _chip(qtbot, w, 2)  # the right pane shows key 2, its discs at key 2's pose
    assert tool.key == 2 and w.def_pane.drawing is rig.drawings[2]
    assert "Key 2" in w.def_title.text() and "Corrections" in w.def_title.text()
    where = apply(rig.key_pose(2).transforms, rig.pivots)
    assert len(tool._discs) == rig.n_handles
    assert np.allclose([[d.pos().x(), d.pos().y()] for d in tool._discs], where)
    assert w.def_pane.curve_colours is not None  # key 2's clusters
    # a pin: a reference point, then its place on key 2
    ref_xy = np.array([-50.0, -25.0])
    key2 = rig.drawings[2]
    click(qtbot, w.ref_pane, w.ref_pane.mapFromScene(QPointF(*ref_xy)))
    b = w.def_pane.mapFromScene(QPointF(*key2.curves[0, 0]))
    click(qtbot, w.def_pane, b)
    pins = tool.model.corrections.pins
    assert len(pins) == 1 and pins[0].key == 2
    assert tool._def_markers[0].isVisible() and "key 2" in tool.panel.items.item(0).text()
    # key 1: the key-2 pin is not drawn there (and cannot be picked)
    _chip(qtbot, w, 1)
    assert tool.key == 1 and not tool._def_markers[0].isVisible()
    assert not tool._ref_markers[0].isVisible()
    _chip(qtbot, w, 2)
    assert tool._def_markers[0].isVisible()
    # merge / split on the reference work as for a pair
    arm = [int(c) for c in np.flatnonzero(np.array(
        [el.id for el in rig.reference.elements])[rig.reference.curve_element] == "arm_l")]
    tool.model.select(arm[:2])
    qtbot.mouseClick(tool.panel.merge, Qt.MouseButton.LeftButton)
    assert len(tool.model.corrections.together) == 1
    tool.model.undo()
    # re-parent by dragging a disc on key 2 onto another, and name one
    child = 0 if rig.parents is None or rig.parents[0] != 1 else 1
    other = 1 - child
    drag(qtbot, w.def_pane, w.def_pane.mapFromScene(tool._discs[child].pos()),
         w.def_pane.mapFromScene(tool._discs[other].pos()))
    assert tool.rig.parents[child] == other and len(tool.model.corrections.parent) == 1
    monkeypatch.setattr(tool, "ask_text", lambda title, label, text: "torso part")
    qtbot.mouseDClick(w.def_pane.viewport(), Qt.MouseButton.LeftButton,
                      Qt.KeyboardModifier.NoModifier,
                      w.def_pane.mapFromScene(tool._discs[other].pos()))
    assert tool.rig.names[other] == "torso part"
    tool.model.undo()
    tool.model.undo()  # back to the pin alone
    assert tool.model.corrections.parent == () and len(tool.model.corrections.pins) == 1
    # Tab (next alternative) is key 1's: on key 2 it says so and changes nothing
    assert not tool.next_alternative() and tool.model.corrections.lock == ()
    # re-solve: key 1's pair has no new pin, so it is reused; key 2's is solved with it
    with qtbot.waitSignal(w.studio.rig_ready, timeout=240000):
        qtbot.mouseClick(tool.panel.resolve, Qt.MouseButton.LeftButton)
    assert w.keys_ui.reused == (True, False)
    new = w.studio.rig
    assert new.corrections.pins[0].key == 2
    assert tool.key == 2 and w.def_pane.drawing is new.drawings[2]
    # what the solve could not satisfy is listed by key (the pin is far from its part)
    text = tool.panel.unsatisfied.text()
    assert text.splitlines()[1:] and all(line.startswith("• key 2: pin 1")
                                         for line in text.splitlines()[1:]), text
    assert w.errors == []
    w.wait_for_threads(10000)


def test_before_a_solve_corrections_pin_the_selected_key(qtbot, tmp_path, monkeypatch):
    files = keykit.write_keys(tmp_path / "keys", keykit.WALK)
    w = pk.make_window(qtbot, tmp_path, monkeypatch)
    assert w.keys_ui.open_paths([str(p) for p in files[:3]])
    tool = w.corrections
    tool.set_active(True)
    _chip(qtbot, w, 2)
    key2 = w.keys_ui.model.keys[2]
    assert tool.key == 2 and w.def_pane.drawing is key2 and w.deformed is key2
    click(qtbot, w.ref_pane, w.ref_pane.mapFromScene(QPointF(-50.0, -25.0)))
    click(qtbot, w.def_pane, w.def_pane.mapFromScene(QPointF(*key2.curves[0, 0])))
    assert [p.key for p in tool.model.corrections.pins] == [2]
    assert w.errors == []
