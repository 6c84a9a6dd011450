"""The shared undo/redo history (app/history.py) of the key list and the corrections model."""

from toonrig.app.history import History


def test_undo_redo_walk_back_and_forth():
    h: History[int] = History(limit=10)
    state = 0
    for new in (1, 2, 3):
        h.record(state)
        state = new
    assert h.last() == 2 and h.following() is None
    state = h.undo(state)
    assert state == 2 and h.following() == 3
    state = h.undo(state)
    assert state == 1
    state = h.redo(state)
    assert state == 2 and h.can_undo and h.can_redo


def test_a_new_edit_forgets_the_redo_side_and_the_limit_drops_the_oldest():
    h: History[int] = History(limit=2)
    for s in range(5):
        h.record(s)
    assert h.undo(5) == 4 and h.undo(4) == 3 and h.undo(3) is None
    h.record(9)
    assert not h.can_redo and h.redo(9) is None
    h.clear()
    assert not h.can_undo and not h.can_redo
