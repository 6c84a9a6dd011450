"""A bounded undo/redo history of immutable snapshots, Qt-free (the key list's and the
corrections' models keep one each; posing uses Qt's ``QUndoStack``, :mod:`.undo`)."""

from __future__ import annotations

from typing import Generic, TypeVar

__all__ = ["History"]

T = TypeVar("T")


class History(Generic[T]):
    """Snapshots to go back to and forward again.

    The model owns the current snapshot; it hands it in on every move, and gets back the
    one to restore. The oldest snapshots are dropped beyond ``limit``.
    """

    def __init__(self, limit: int) -> None:
        self.limit = int(limit)
        self._undo: list[T] = []
        self._redo: list[T] = []

    @property
    def can_undo(self) -> bool:
        return bool(self._undo)

    @property
    def can_redo(self) -> bool:
        return bool(self._redo)

    def last(self) -> T | None:
        """The snapshot :meth:`undo` would restore (``None``: nothing to undo)."""
        return self._undo[-1] if self._undo else None

    def following(self) -> T | None:
        """The snapshot :meth:`redo` would restore (``None``: nothing to redo)."""
        return self._redo[-1] if self._redo else None

    def record(self, current: T) -> None:
        """``current`` is about to be replaced by an edit: keep it, forget the redo side."""
        self._undo.append(current)
        del self._undo[:-self.limit]
        self._redo.clear()

    def undo(self, current: T) -> T | None:
        """The snapshot before ``current`` (kept for redo), or ``None`` if there is none."""
        if not self._undo:
            return None
        self._redo.append(current)
        return self._undo.pop()

    def redo(self, current: T) -> T | None:
        """The snapshot undone last (``current`` kept for undo), or ``None``."""
        if not self._redo:
            return None
        self._undo.append(current)
        return self._redo.pop()

    def clear(self) -> None:
        self._undo.clear()
        self._redo.clear()
