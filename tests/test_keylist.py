"""The Qt-free key list (add, remove, move, select, undo / redo) and its key strip widget."""

from __future__ import annotations

import numpy as np
import pytest

from toonrig.app.keylist import KeyList
from toonrig.core.testing.groundtruth import drawing_from_curves


def key(name: str, x: float = 0.0):
    curves = np.array([[[x, 0], [x + 1, 1], [x + 2, 1], [x + 3, 0]]], float)
    from dataclasses import replace
    from pathlib import Path

    return replace(drawing_from_curves(curves, np.array([0])), source=Path(f"/keys/{name}"))


def names(model: KeyList) -> list[str]:
    return model.names()


def test_open_add_move_remove_with_undo_and_redo():
    seen: list[str] = []
    model = KeyList()
    model.changed.connect(seen.append)
    a, b, c, d = key("a"), key("b", 1), key("c", 2), key("d", 3)
    model.replace_all([a, b, c])
    assert names(model) == ["a", "b", "c"] and model.selected == 1
    assert model.reference is a and model.selected_key is b
    model.move(2, 0)  # c becomes the reference
    assert names(model) == ["c", "a", "b"] and model.selected == 0
    model.add([d], at=1)
    assert names(model) == ["c", "d", "a", "b"] and model.selected == 1
    model.select(3)
    model.remove(3)
    assert names(model) == ["c", "d", "a"] and model.selected == 2
    assert seen.count("keys") == 4 and seen.count("selected") == 1
    assert model.undo_text() == "Remove b"
    assert model.undo() and names(model) == ["c", "d", "a", "b"] and model.selected == 3
    assert model.undo() and names(model) == ["c", "a", "b"]
    assert model.undo() and names(model) == ["a", "b", "c"]
    assert model.redo() and names(model) == ["c", "a", "b"]
    model.remove(0)  # a new edit drops the redo history
    assert not model.can_redo and names(model) == ["a", "b"]


def test_bad_edits_are_refused_and_change_nothing():
    model = KeyList([key("a"), key("b")])
    with pytest.raises(IndexError):
        model.remove(2)
    with pytest.raises(IndexError):
        model.move(0, 5)
    model.remove(1)
    with pytest.raises(ValueError):
        model.remove(0)  # the last key stays
    assert names(model) == ["a"] and model.selected == 0
    model.add([])
    assert names(model) == ["a"]


def test_the_strip_shows_and_edits_the_model(qtbot):
    from PySide6.QtCore import Qt

    from toonrig.app.keystrip import KeyStrip

    opened: list = []
    model = KeyList([key("a"), key("b", 1), key("c", 2)])
    strip = KeyStrip(model, lambda: ["/x/new.svg"], lambda paths, at: opened.append((paths, at)))
    qtbot.addWidget(strip)
    strip.resize(600, 140)
    strip.show()
    assert strip.chips.count() == 3
    assert strip.chips.item(0).text().startswith("0 · ref")
    # click the third chip: it is selected in the model
    rect = strip.chip_rect(2)
    qtbot.mouseClick(strip.chips.viewport(), Qt.MouseButton.LeftButton,
                     pos=rect.center().toPoint())
    assert model.selected == 2
    qtbot.mouseClick(strip.left_button, Qt.MouseButton.LeftButton)
    assert names(model) == ["a", "c", "b"] and model.selected == 1
    assert [strip.chips.item(i).text().split("\n")[1] for i in range(3)] == ["a", "c", "b"]
    qtbot.mouseClick(strip.remove_button, Qt.MouseButton.LeftButton)
    assert names(model) == ["a", "b"] and strip.chips.count() == 2
    qtbot.mouseClick(strip.add_button, Qt.MouseButton.LeftButton)
    assert opened == [(["/x/new.svg"], None)]
    model.undo()
    assert strip.chips.count() == 3
    assert not strip.chips.item(0).icon().isNull()
