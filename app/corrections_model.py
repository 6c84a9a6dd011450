"""The app's corrections state as a Qt-free model with change events (napari's model/Qt split).

:class:`CorrectionsModel` holds the frozen :class:`~toonrig.core.corrections.Corrections`
being edited, the curve selection and a half-made pin, with its own undo history. Widgets
(:mod:`toonrig.app.corrections_tool`) only render it and forward gestures to its methods; they
learn about changes by connecting to its events (``model.changed.connect(callback)``). Nothing
here imports Qt, so the editing logic is tested without a display.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import replace

import numpy as np

from toonrig.core.corrections import EMPTY, Corrections, CurveRef, Lock, Pin
from toonrig.core.rigreuse import preview_rig

from .events import Event
from .history import History

__all__ = ["HISTORY", "LASSO_SHARE", "CorrectionsModel", "Event", "curves_in_lasso", "describe",
           "preview_rig"]

#: Most undo steps kept.
HISTORY = 200
#: A lasso selects a curve when at least this share of its points lies inside the lasso.
LASSO_SHARE = 0.5

#: One undo step: the corrections and the curve selection before it, and its description.
Step = tuple[Corrections, tuple[int, ...], str]


def points_in_polygon(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Whether each point lies inside a closed polygon (even-odd rule, ray casting).

    Parameters
    ----------
    points : (..., 2) float64
    polygon : (M, 2) float64
        Its vertices in order; the last joins the first.

    Returns
    -------
    (...,) bool
    """
    pts = np.asarray(points, dtype=np.float64)
    poly = np.asarray(polygon, dtype=np.float64)
    flat = pts.reshape(-1, 2)
    inside = np.zeros(len(flat), dtype=bool)
    if len(poly) < 3:
        return inside.reshape(pts.shape[:-1])
    x, y = flat[:, 0:1], flat[:, 1:2]                     # (P, 1)
    a, b = poly, np.roll(poly, -1, axis=0)                 # edges a -> b, (M, 2)
    crosses = (a[:, 1] > y) != (b[:, 1] > y)               # (P, M): the edge spans y
    dy = np.where(b[:, 1] == a[:, 1], 1.0, b[:, 1] - a[:, 1])
    x_at = a[:, 0] + (y - a[:, 1]) * (b[:, 0] - a[:, 0]) / dy
    inside = np.count_nonzero(crosses & (x < x_at), axis=1) % 2 == 1
    return inside.reshape(pts.shape[:-1])


def curves_in_lasso(curve_points: np.ndarray, polygon: np.ndarray,
                    share: float = LASSO_SHARE) -> np.ndarray:
    """The curves a freehand lasso takes: those with at least ``share`` of their points inside.

    Parameters
    ----------
    curve_points : (n, k, 2) float64
        ``k`` points along each of ``n`` curves.
    polygon : (M, 2) float64
        The lasso's path, closed from its last point back to its first.

    Returns
    -------
    (c,) int64
        Indices of the curves selected, in curve order.
    """
    pts = np.asarray(curve_points, dtype=np.float64)
    if pts.size == 0:
        return np.zeros(0, dtype=np.int64)
    inside = points_in_polygon(pts, polygon)                # (n, k)
    return np.flatnonzero(inside.mean(axis=1) >= share).astype(np.int64)


class CorrectionsModel:
    """Corrections being edited, with undo/redo, the curve selection and a pending pin.

    Events
    ------
    changed(str)
        The corrections or the undo history changed (the edit's description: "Add pin 3",
        "Undo Merge", "Select 4 curves"...).
    selection_changed()
        The selected reference curves changed.
    pending_changed()
        A pin was started on the reference pane (or the half-made pin dropped).
    """

    def __init__(self, corrections: Corrections = EMPTY) -> None:
        self.changed = Event()
        self.selection_changed = Event()
        self.pending_changed = Event()
        self._state = corrections
        self._history: History[Step] = History(HISTORY)
        self.selected: tuple[int, ...] = ()
        self.pending: tuple[float, float] | None = None

    @property
    def corrections(self) -> Corrections:
        """The current corrections."""
        return self._state

    def reset(self, corrections: Corrections = EMPTY) -> None:
        """Start over from ``corrections`` (a rig opened or a new pair): no history."""
        self._state = corrections
        self._history.clear()
        self.selected, self.pending = (), None
        self.changed.emit("Reset corrections")
        self.selection_changed.emit()
        self.pending_changed.emit()

    def apply(self, corrections: Corrections, text: str) -> None:
        """Replace the corrections by ``corrections`` as one undo step called ``text``."""
        if corrections == self._state:
            return
        self._push(text)
        self._state = corrections
        self.changed.emit(text)

    def _push(self, text: str) -> None:
        self._history.record((self._state, self.selected, text))

    def _restore(self, step: Step) -> None:
        state, selected, _ = step
        self._state = state
        if selected != self.selected:
            self.selected = selected
            self.selection_changed.emit()

    # --- undo ----------------------------------------------------------------------------------
    @property
    def can_undo(self) -> bool:
        return self._history.can_undo

    @property
    def can_redo(self) -> bool:
        return self._history.can_redo

    def undo_text(self) -> str:
        last = self._history.last()
        return last[2] if last is not None else ""

    def undo(self) -> bool:
        """Undo the last edit, or region selection (``False`` if there is none)."""
        return self._move(self._history.last(), self._history.undo, "Undo")

    def redo(self) -> bool:
        """Redo the last undone edit."""
        return self._move(self._history.following(), self._history.redo, "Redo")

    def _move(self, step: Step | None, move: Callable[[Step], Step | None], verb: str) -> bool:
        """Restore ``step`` (the history's next one that way), keeping the present with its text."""
        if step is None:
            return False
        move((self._state, self.selected, step[2]))
        self._restore(step)
        self.changed.emit(f"{verb} {step[2]}")
        return True

    # --- selection and the half-made pin -------------------------------------------------------
    def select(self, curves: Iterable[int], add: bool = False) -> None:
        """Select reference curves (``add``: toggle them into the current selection)."""
        chosen = self._chosen(curves, add)
        if chosen != self.selected:
            self.selected = chosen
            self.selection_changed.emit()

    def select_region(self, curves: Iterable[int], add: bool = False,
                      text: str = "") -> bool:
        """Select the curves a box or lasso took, as an undo step (``add``: toggle them into
        the selection); ``False`` if the selection stays as it was."""
        chosen = self._chosen(curves, add)
        if set(chosen) == set(self.selected):
            return False
        text = text or f"Select {len(chosen)} curve{'s' if len(chosen) != 1 else ''}"
        self._push(text)
        self.selected = chosen
        self.selection_changed.emit()
        self.changed.emit(text)
        return True

    def _chosen(self, curves: Iterable[int], add: bool) -> tuple[int, ...]:
        curves = [int(c) for c in curves]
        if add:
            now = list(self.selected)
            for c in curves:
                if c in now:
                    now.remove(c)
                else:
                    now.append(c)
            chosen = tuple(now)
        else:
            chosen = tuple(dict.fromkeys(curves))
        return chosen

    def start_pin(self, ref_xy: Sequence[float] | None) -> None:
        """Remember a reference point; the next deformed point completes the pin."""
        self.pending = None if ref_xy is None else (float(ref_xy[0]), float(ref_xy[1]))
        self.pending_changed.emit()

    def finish_pin(self, def_xy: Sequence[float], key: int = 1) -> int | None:
        """Complete the half-made pin at ``def_xy`` on key ``key``; its index, or ``None`` if
        none was begun."""
        if self.pending is None:
            return None
        pin = Pin(self.pending, (float(def_xy[0]), float(def_xy[1])), int(key))
        self.pending = None
        self.pending_changed.emit()
        on = "" if key == 1 else f" on key {key}"
        self.apply(self._state.with_pin(pin), f"Add pin {len(self._state.pins) + 1}{on}")
        return len(self._state.pins) - 1

    # --- edits ---------------------------------------------------------------------------------
    def move_pin(self, index: int, side: str, xy: Sequence[float]) -> None:
        """Drag one end (``"ref"`` or ``"deformed"``) of pin ``index`` to ``xy``."""
        pin = self._state.pins[index]
        point = (float(xy[0]), float(xy[1]))
        moved = replace(pin, ref=point) if side == "ref" else replace(pin, deformed=point)
        self.apply(self._state.with_pin(moved, index), f"Move pin {index + 1}")

    def delete_pin(self, index: int) -> None:
        self.apply(self._state.without_pin(index), f"Delete pin {index + 1}")

    def merge(self, curves: Sequence[CurveRef]) -> bool:
        """The curves move as one handle (a *together* group); ``False`` if fewer than 2."""
        if len(curves) < 2:
            return False
        self.apply(replace(self._state, together=self._state.together + (tuple(curves),)),
                   f"Merge {len(curves)} curves")
        return True

    def split(self, curves: Sequence[CurveRef], rest: Sequence[CurveRef]) -> bool:
        """Split the selection off its handle.

        ``curves`` (the selection) move as one (*together*, if more than one) and apart from
        ``rest`` (the other curves of their handle, represented by the nearest one). With no
        ``rest`` (the selection is the whole handle) each selected curve goes its own way.
        """
        c = self._state
        if rest:
            together = c.together + ((tuple(curves),) if len(curves) > 1 else ())
            apart = c.apart + ((curves[0], rest[0]),)
        elif len(curves) >= 2:
            together, apart = c.together, c.apart + (tuple(curves),)
        else:
            return False
        self.apply(replace(c, together=together, apart=apart), f"Split {len(curves)} curves")
        return True

    def set_parent(self, child: CurveRef, parent: CurveRef, text: str) -> None:
        self.apply(self._state.with_parent(child, parent), text)

    def set_name(self, curve: CurveRef, name: str, text: str) -> None:
        self.apply(self._state.with_name(curve, name), text)

    def lock(self, curves: Sequence[CurveRef], matrix: np.ndarray, text: str) -> None:
        """Keep the handle of ``curves`` at ``matrix`` (2, 3) (replaces a lock of the same
        curves)."""
        m = np.asarray(matrix, dtype=np.float64)
        entry = Lock(tuple(curves), (tuple(m[0].tolist()), tuple(m[1].tolist())))  # type: ignore[arg-type]
        rest = tuple(k for k in self._state.lock if k.curves != entry.curves)
        self.apply(replace(self._state, lock=rest + (entry,)), text)

    def remove(self, kind: str, index: int) -> None:
        """Delete the ``index``-th correction of ``kind`` (a field of Corrections)."""
        items = getattr(self._state, kind)
        self.apply(replace(self._state, **{kind: items[:index] + items[index + 1:]}),
                   f"Delete {kind} {index + 1}")


def describe(corrections: Corrections) -> list[tuple[str, int, str]]:
    """One ``(kind, index, text)`` row per correction, for the list in the panel."""
    rows: list[tuple[str, int, str]] = []
    for k, pin in enumerate(corrections.pins):
        on = "" if pin.key == 1 else f" (key {pin.key})"
        rows.append(("pins", k, f"Pin {k + 1}{on}: ({pin.ref[0]:.1f}, {pin.ref[1]:.1f}) → "
                                f"({pin.deformed[0]:.1f}, {pin.deformed[1]:.1f})"))
    for k, group in enumerate(corrections.together):
        rows.append(("together", k, f"Together: {', '.join(map(str, group[:4]))}"
                                    f"{'…' if len(group) > 4 else ''}"))
    for k, group in enumerate(corrections.apart):
        rows.append(("apart", k, f"Apart: {', '.join(map(str, group[:4]))}"))
    for k, lock in enumerate(corrections.lock):
        rows.append(("lock", k, f"Lock: {', '.join(map(str, lock.curves[:3]))}"))
    for k, (child, parent) in enumerate(corrections.parent):
        rows.append(("parent", k, f"Parent: {child} hangs from {parent}"))
    for k, (curve, name) in enumerate(corrections.names):
        rows.append(("names", k, f"Name: {curve} = “{name}”"))
    return rows
