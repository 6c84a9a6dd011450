"""Draggable handles: a disc to move a handle, a ring around it (or Shift) to rotate it.

Handles are drawn in screen pixels (``ItemIgnoresTransformations``), so they keep their size
at every zoom. They do no posing themselves: presses, moves and releases go to a
:class:`DragTarget` (the :class:`~toonrig.app.posing.PoseEditor`) in scene coordinates.
"""

from __future__ import annotations

import math
from typing import Protocol

from PySide6.QtCore import QPointF, QRectF, Qt
from PySide6.QtGui import QBrush, QColor, QPainter, QPainterPath, QPen
from PySide6.QtWidgets import (
    QGraphicsItem,
    QGraphicsSceneHoverEvent,
    QGraphicsSceneMouseEvent,
    QStyleOptionGraphicsItem,
    QWidget,
)

#: Radius in screen pixels of the disc that moves a handle.
DISC_PX = 7.0
#: Inner and outer radius in screen pixels of the ring that rotates it.
RING_INNER_PX, RING_OUTER_PX = 11.0, 18.0
#: Z value of handles (above the drawing, onion skin and highlight).
HANDLE_Z = 10.0


class DragTarget(Protocol):
    """What a handle reports its gestures to (and where the last pick is remembered:
    ``(x, y, handle)`` in scene units, so a click on the same spot cycles handles that tie)."""

    last_pick: tuple[float, float, int] | None

    def begin_drag(self, handle: int, mode: str, scene_pos: QPointF) -> None: ...
    def drag_to(self, scene_pos: QPointF) -> None: ...
    def end_drag(self) -> None: ...
    def hover(self, handle: int, inside: bool) -> None: ...


def mode_at(x: float, y: float, shift: bool) -> str:
    """``"rotate"`` on the ring or with Shift, else ``"move"`` (item coordinates, pixels)."""
    if shift:
        return "rotate"
    return "move" if math.hypot(x, y) <= DISC_PX + 2.0 else "rotate"


class HandleItem(QGraphicsItem):
    """One handle at its posed pivot, in its cluster's colour.

    Parameters
    ----------
    index : int
        The handle number ``h``.
    colour : str
        ``#rrggbb``.
    target : DragTarget
    """

    def __init__(self, index: int, colour: str, target: DragTarget) -> None:
        super().__init__()
        self.index = index
        self.colour = QColor(colour)
        self.target = target
        self.hovered = False
        self.selected = False
        self.setFlag(QGraphicsItem.GraphicsItemFlag.ItemIgnoresTransformations)
        self.setAcceptHoverEvents(True)
        self.setAcceptedMouseButtons(Qt.MouseButton.LeftButton)
        self.setZValue(HANDLE_Z)
        self.setCursor(Qt.CursorShape.SizeAllCursor)
        self.setToolTip(f"Handle {index + 1}: drag to move, drag the ring (or Shift-drag) "
                        "to rotate")

    def boundingRect(self) -> QRectF:  # noqa: N802 (Qt API)
        r = RING_OUTER_PX + 2.0
        return QRectF(-r, -r, 2 * r, 2 * r)

    def shape(self) -> QPainterPath:
        path = QPainterPath()
        path.addEllipse(QPointF(0.0, 0.0), RING_OUTER_PX, RING_OUTER_PX)
        return path

    def paint(self, painter: QPainter, option: QStyleOptionGraphicsItem,
              widget: QWidget | None = None) -> None:
        painter.setRenderHint(QPainter.RenderHint.Antialiasing)
        active = self.hovered or self.selected
        ring = QColor(self.colour)
        ring.setAlpha(230 if active else 140)
        mid = 0.5 * (RING_INNER_PX + RING_OUTER_PX)
        painter.setBrush(Qt.BrushStyle.NoBrush)
        painter.setPen(QPen(QColor(255, 255, 255, 200), RING_OUTER_PX - RING_INNER_PX + 2.0))
        painter.drawEllipse(QPointF(0.0, 0.0), mid, mid)
        painter.setPen(QPen(ring, RING_OUTER_PX - RING_INNER_PX))
        painter.drawEllipse(QPointF(0.0, 0.0), mid, mid)
        # Two small notches on the ring: it turns.
        painter.setPen(QPen(QColor(255, 255, 255, 220), 1.5))
        for angle in (0.0, math.pi):
            c, s = math.cos(angle), math.sin(angle)
            painter.drawLine(QPointF(c * RING_INNER_PX, s * RING_INNER_PX),
                             QPointF(c * RING_OUTER_PX, s * RING_OUTER_PX))
        painter.setPen(QPen(QColor("#202020") if active else QColor("#ffffff"),
                            2.0 if active else 1.5))
        painter.setBrush(QBrush(self.colour))
        painter.drawEllipse(QPointF(0.0, 0.0), DISC_PX, DISC_PX)

    def set_highlight(self, hovered: bool | None = None, selected: bool | None = None) -> None:
        """Change the hover / selection look."""
        if hovered is not None:
            self.hovered = hovered
        if selected is not None:
            self.selected = selected
        self.update()

    # --- gestures ------------------------------------------------------------------------------

    def mousePressEvent(self, event: QGraphicsSceneMouseEvent) -> None:  # noqa: N802
        if event.button() != Qt.MouseButton.LeftButton:
            event.ignore()
            return
        shift = bool(event.modifiers() & Qt.KeyboardModifier.ShiftModifier)
        # Handles that overlap (two on one hand): the one whose centre is nearest the cursor
        # is picked, whichever Qt stacked on top — predictable, and every disc stays reachable;
        # handles on one spot (centres within TIE_PX) take turns on clicks on the same spot.
        nearest, distance = self._nearest(event)
        x, y = event.pos().x(), event.pos().y()
        if nearest is not self:
            offset = self.mapToItem(nearest, event.pos())
            x, y = offset.x(), offset.y()
        mode = "move" if distance <= DISC_PX + 2.0 and not shift else mode_at(x, y, shift)
        self.target.begin_drag(nearest.index, mode, event.scenePos())
        event.accept()

    def _nearest(self, event: QGraphicsSceneMouseEvent) -> tuple[HandleItem, float]:
        """The visible handle under the cursor with the nearest centre, and that distance in
        screen pixels."""
        from .markers import pick

        widget = event.widget()
        view = widget.parentWidget() if widget is not None else None
        scale = view.transform().m11() if view is not None else 1.0  # type: ignore[attr-defined]
        p = event.scenePos()
        items = [self] + [item for item in self.scene().items(p) if isinstance(item, HandleItem)
                          and item is not self and item.isVisible()]
        d = [math.hypot(p.x() - item.pos().x(), p.y() - item.pos().y()) * scale for item in items]
        last = getattr(self.target, "last_pick", None)
        again = last is not None and math.hypot(last[0] - p.x(), last[1] - p.y()) * scale <= 3.0
        index = [item.index for item in items]
        previous = index.index(last[2]) if again and last is not None and last[2] in index \
            else None
        k = pick(d, math.inf, previous, again)
        k = 0 if k is None else k
        self.target.last_pick = (p.x(), p.y(), items[k].index)
        return items[k], d[k]

    def mouseMoveEvent(self, event: QGraphicsSceneMouseEvent) -> None:  # noqa: N802
        self.target.drag_to(event.scenePos())
        event.accept()

    def mouseReleaseEvent(self, event: QGraphicsSceneMouseEvent) -> None:  # noqa: N802
        self.target.drag_to(event.scenePos())
        self.target.end_drag()
        event.accept()

    def hoverEnterEvent(self, event: QGraphicsSceneHoverEvent) -> None:  # noqa: N802
        self.target.hover(self.index, True)

    def hoverMoveEvent(self, event: QGraphicsSceneHoverEvent) -> None:  # noqa: N802
        shift = bool(event.modifiers() & Qt.KeyboardModifier.ShiftModifier)
        rotate = mode_at(event.pos().x(), event.pos().y(), shift) == "rotate"
        self.setCursor(Qt.CursorShape.CrossCursor if rotate else Qt.CursorShape.SizeAllCursor)

    def hoverLeaveEvent(self, event: QGraphicsSceneHoverEvent) -> None:  # noqa: N802
        self.target.hover(self.index, False)
