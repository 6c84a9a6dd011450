"""Change events without Qt: the app's models emit them, the Qt layer listens (napari-style).

:class:`Event` is a list of callbacks (``connect`` / ``disconnect`` / ``emit``).
:class:`EventedModel` is a plain object whose declared fields emit an event when assigned a
new value: ``model.events.pose.connect(fn)`` calls ``fn(new_value)`` after each change of
``model.pose``, and ``model.events.changed`` calls ``fn(name, new_value)`` after any field
changes. Nothing here imports Qt, so models are tested (and used by scripts) without a
display.
"""

from __future__ import annotations

import contextlib
from collections.abc import Callable, Iterator
from pathlib import PurePath
from typing import Any, ClassVar

import numpy as np


class Event:
    """A list of callbacks: ``connect(fn)``, ``disconnect(fn)``, ``emit(*args)``.

    Callbacks run in the order they were connected, synchronously, on the emitting thread.
    """

    def __init__(self, name: str = "") -> None:
        self.name = name
        self._callbacks: list[Callable[..., Any]] = []
        self._blocked = 0

    def connect(self, callback: Callable[..., Any]) -> None:
        if callback not in self._callbacks:
            self._callbacks.append(callback)

    def disconnect(self, callback: Callable[..., Any]) -> None:
        if callback in self._callbacks:
            self._callbacks.remove(callback)

    @property
    def n_callbacks(self) -> int:
        return len(self._callbacks)

    @contextlib.contextmanager
    def blocked(self) -> Iterator[None]:
        """No callbacks run inside the ``with`` block."""
        self._blocked += 1
        try:
            yield
        finally:
            self._blocked -= 1

    def emit(self, *args: Any) -> None:
        if self._blocked:
            return
        for callback in list(self._callbacks):
            callback(*args)


class EventGroup:
    """One :class:`Event` per field name (``group.pose``) plus ``group.changed``."""

    def __init__(self, names: tuple[str, ...]) -> None:
        self._events = {name: Event(name) for name in (*names, "changed")}

    def __getattr__(self, name: str) -> Event:
        try:
            return self.__dict__["_events"][name]  # type: ignore[no-any-return]
        except KeyError:
            raise AttributeError(f"no event named {name!r}") from None

    def __getitem__(self, name: str) -> Event:
        return self._events[name]

    def names(self) -> tuple[str, ...]:
        return tuple(self._events)


def same_value(a: Any, b: Any) -> bool:
    """Whether assigning ``b`` over ``a`` is no change (identity; equality for plain values)."""
    if a is b:
        return True
    plain = (bool, int, float, str, bytes, PurePath, tuple, type(None))
    if isinstance(a, plain) and isinstance(b, plain) and type(a) is type(b):
        try:
            return bool(a == b)
        except (TypeError, ValueError):
            return False
    if isinstance(a, np.ndarray) and isinstance(b, np.ndarray):
        return a.shape == b.shape and a.dtype == b.dtype and bool(np.array_equal(a, b))
    return False


class EventedModel:
    """Fields (listed in :attr:`FIELDS`) that emit ``events.<field>(value)`` and
    ``events.changed(field, value)`` when assigned a different value.

    Subclasses declare ``FIELDS`` and set every field in ``__init__`` (after calling
    ``super().__init__()``). Assigning an equal value emits nothing (see :func:`same_value`).
    """

    FIELDS: ClassVar[tuple[str, ...]] = ()

    def __init__(self) -> None:
        object.__setattr__(self, "events", EventGroup(self.FIELDS))

    events: EventGroup

    def __setattr__(self, name: str, value: Any) -> None:
        if name not in self.FIELDS:
            object.__setattr__(self, name, value)
            return
        missing = object()
        old = self.__dict__.get(name, missing)
        object.__setattr__(self, name, value)
        if old is not missing and not same_value(old, value):
            self.events[name].emit(value)
            self.events.changed.emit(name, value)

    def update(self, **values: Any) -> None:
        """Set several fields; each emits its own event, in the order given."""
        for name, value in values.items():
            if name not in self.FIELDS:
                raise AttributeError(f"{type(self).__name__} has no field {name!r}")
            setattr(self, name, value)
