"""Handle discs close together (issue 13): their names never cover another name or disc
(moved names get a leader line), and clicks on one spot cycle the discs that sit there."""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
from PySide6.QtCore import QPoint

sys.path.insert(0, str(Path(__file__).parent))
from test_app_corrections import arm_window, click  # noqa: E402, F401

from toonrig.app.markers import TIE_PX, label_offsets, pick  # noqa: E402
from toonrig.core.geometry import apply, invert  # noqa: E402


def _boxes_clear(points, widths, dy, height, radius, gap=4.0):
    """No label box covers another label box or any disc but its own."""
    tops = points[:, 1] + dy
    for a in range(len(points)):
        for b in range(len(points)):
            if a == b:
                continue
            xa, xb = points[a, 0], points[b, 0]
            if xa < xb + widths[b] and xb < xa + widths[a]:
                assert abs(tops[a] - tops[b]) >= height, ("labels", a, b)
            cx, cy = points[b]
            if cx + radius > xa + radius + gap and cx - radius < xa + widths[a]:
                assert abs(cy - tops[a]) >= 0.5 * height + radius, ("disc", b, "label", a)


def test_labels_clear_other_labels_and_discs():
    rng = np.random.default_rng(3)
    for _ in range(20):
        points = rng.uniform(0, 120, (6, 2))
        widths = rng.uniform(30, 90, 6)
        dy = label_offsets(points, widths, 14.0, None, 9.0)
        assert np.all(dy >= 0) and np.allclose(dy % 14.0, 0.0)
        _boxes_clear(points, widths, dy, 14.0, 9.0)
    # a disc right of another's label: that label moves below it, the lone one stays
    points = np.array([[100.0, 100.0], [130.0, 100.0], [400.0, 100.0]])
    dy = label_offsets(points, np.array([80.0, 80.0, 80.0]), 14.0, None, 9.0)
    assert dy[0] > 0 and dy[2] == 0.0
    # pin markers are obstacles too
    dy = label_offsets(points[2:], np.array([80.0]), 14.0, np.array([[440.0, 100.0]]), 9.0)
    assert dy[0] > 0


def test_pick_nearest_and_cycle_ties_on_the_same_spot():
    assert pick([5.0, 2.0, 9.0], 12.0) == 1
    assert pick([15.0, 20.0], 12.0) is None and pick([], 12.0) is None
    ties = [1.0, 1.0 + TIE_PX / 2, 8.0]
    assert pick(ties, 12.0) == 0
    assert pick(ties, 12.0, last=0, again=True) == 1
    assert pick(ties, 12.0, last=1, again=True) == 0
    assert pick(ties, 12.0, last=0, again=False) == 0  # another spot: the nearest


def test_discs_on_one_spot_take_turns_on_repeated_clicks(qtbot, arm_window):  # noqa: F811
    w = arm_window
    tool = w.corrections
    rig = w.model.rig
    spot = apply(rig.result.handles[0], rig.pivots[0])
    pivots = rig.pivots.copy()
    pivots[1] = apply(invert(rig.result.handles[1:2])[0], spot)  # both discs on one spot
    w.model.rig = replace(rig, result=replace(rig.result, pivots=pivots))
    tool._refresh()
    where = [tool._discs[h].pos() for h in (0, 1)]
    assert abs(where[0].x() - where[1].x()) < 1e-6 and abs(where[0].y() - where[1].y()) < 1e-6
    labels = [d.label_dy for d in tool._discs]
    assert sorted(labels)[0] == 0.0 and sorted(labels)[1] > 0.0  # the names stacked
    p = w.def_pane.mapFromScene(where[0])
    seen = []
    for _ in range(3):
        click(qtbot, w.def_pane, p)
        qtbot.wait(500)  # not a double-click
        seen.append(tool.selected_handle)
    assert seen[0] in (0, 1) and seen[1] == 1 - seen[0] and seen[2] == seen[0]
    # a click elsewhere and back starts from the nearest again
    click(qtbot, w.def_pane, QPoint(p.x() + 200, p.y() + 200))
    qtbot.wait(500)
    click(qtbot, w.def_pane, p)
    assert tool.selected_handle == seen[0]
    assert w.errors == []
