"""The key frames of a session as a Qt-free model with undo (issue 14, the app's key strip).

:class:`KeyList` holds the open keys in order — key 0 is the reference, keys 1 … N-1 are the
further poses — and which key is *selected* (shown beside the reference, and coloured live by
the solve). Every edit (add, remove, move, replace all) is one undo step; ``undo`` / ``redo``
restore the exact list and selection. Listeners connect to :attr:`KeyList.changed` (called as
``fn(kind)`` with ``"keys"`` when the list changed, ``"selected"`` when only the selection
did). Nothing here imports Qt: the strip widget (:mod:`toonrig.app.keystrip`) renders the
model and forwards gestures to it.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from toonrig.core.drawing import Drawing

from .events import Event
from .history import History

#: The number of edits kept for undo.
UNDO_LIMIT = 100


@dataclass(frozen=True)
class _State:
    keys: tuple[Drawing, ...]
    selected: int
    text: str


class KeyList:
    """Ordered key frames (key 0 the reference), a selection, and an undo history.

    Attributes
    ----------
    changed : Event
        ``fn(kind)``: ``"keys"`` (the list changed) or ``"selected"``.
    """

    def __init__(self, keys: Iterable[Drawing] = ()) -> None:
        self.changed = Event("changed")
        keys = tuple(keys)
        self._state = _State(keys, 1 if len(keys) > 1 else 0, "")
        self._history: History[_State] = History(UNDO_LIMIT)

    # --- reading -------------------------------------------------------------------------------

    @property
    def keys(self) -> tuple[Drawing, ...]:
        """The keys in order ``(N,)``."""
        return self._state.keys

    def __len__(self) -> int:
        return len(self._state.keys)

    def __getitem__(self, index: int) -> Drawing:
        return self._state.keys[index]

    @property
    def reference(self) -> Drawing | None:
        return self._state.keys[0] if self._state.keys else None

    @property
    def selected(self) -> int:
        """The selected key (``0 … N-1``; 0 when there is one key or none)."""
        return self._state.selected

    @property
    def selected_key(self) -> Drawing | None:
        return self._state.keys[self._state.selected] if self._state.keys else None

    def names(self) -> list[str]:
        return [d.name for d in self._state.keys]

    # --- editing (each one undo step) ----------------------------------------------------------

    def replace_all(self, keys: Sequence[Drawing], text: str = "Open keys") -> None:
        """Open a new set of keys (the first is the reference); selects key 1."""
        keys = tuple(keys)
        self._push(_State(keys, 1 if len(keys) > 1 else 0, text))

    def add(self, keys: Sequence[Drawing], at: int | None = None) -> None:
        """Insert ``keys`` before position ``at`` (default: at the end); selects the first."""
        keys = tuple(keys)
        if not keys:
            return
        old = self._state.keys
        at = len(old) if at is None else min(max(int(at), 0), len(old))
        names = ", ".join(d.name for d in keys)
        self._push(_State(old[:at] + keys + old[at:], at, f"Add {names}"))

    def remove(self, index: int) -> None:
        """Remove key ``index`` (the last key left cannot be removed)."""
        old = self._state.keys
        self._check(index)
        if len(old) <= 1:
            raise ValueError("the last key cannot be removed")
        keys = old[:index] + old[index + 1:]
        selected = self._state.selected
        if selected > index or selected >= len(keys):
            selected -= 1
        self._push(_State(keys, max(selected, 0), f"Remove {old[index].name}"))

    def move(self, index: int, to: int) -> None:
        """Move key ``index`` to position ``to`` (the selection follows the moved key)."""
        self._check(index)
        self._check(to)
        if index == to:
            return
        keys = list(self._state.keys)
        key = keys.pop(index)
        keys.insert(to, key)
        self._push(_State(tuple(keys), to, f"Move {key.name}"))

    def select(self, index: int) -> None:
        """Select key ``index`` (not an undo step)."""
        self._check(index)
        if index != self._state.selected:
            self._state = _State(self._state.keys, index, self._state.text)
            self.changed.emit("selected")

    # --- undo ----------------------------------------------------------------------------------

    @property
    def can_undo(self) -> bool:
        return self._history.can_undo

    @property
    def can_redo(self) -> bool:
        return self._history.can_redo

    def undo_text(self) -> str:
        """What Undo would take back (``""``: nothing)."""
        return self._state.text if self._history.can_undo else ""

    def undo(self) -> bool:
        return self._move(self._history.undo(self._state))

    def redo(self) -> bool:
        return self._move(self._history.redo(self._state))

    def _move(self, state: _State | None) -> bool:
        if state is None:
            return False
        self._state = state
        self.changed.emit("keys")
        return True

    def _push(self, state: _State) -> None:
        self._history.record(self._state)
        self._state = state
        self.changed.emit("keys")

    def _check(self, index: int) -> None:
        if not 0 <= index < len(self._state.keys):
            raise IndexError(f"key {index} out of 0..{len(self._state.keys) - 1}")
