"""Markers of the Corrections mode, drawn in screen pixels: numbered pin ends and handle discs
with their names, and where to put the names so two discs on one spot stay readable."""

from __future__ import annotations

import numpy as np
from PySide6.QtCore import QPointF, QRectF, Qt
from PySide6.QtGui import QColor, QFont, QPainter, QPen
from PySide6.QtWidgets import QGraphicsItem, QStyleOptionGraphicsItem, QWidget

#: Outline of a selected marker.
SELECT_COLOUR = "#111111"


def label_offsets(points: np.ndarray, widths: np.ndarray, height: float) -> np.ndarray:
    """How far down to move each disc's label so no two overlap on screen (pixels).

    ``points`` ``(H, 2)`` are the discs' screen positions, ``widths`` ``(H,)`` their labels'
    widths; labels are placed top to bottom, each moved down by whole ``height`` steps until
    it clears every label placed before it (two handles of one hand stay readable).
    """
    order = np.lexsort((points[:, 0], points[:, 1]))
    placed: list[tuple[float, float, float]] = []  # (x, y, width) of the labels placed
    out = np.zeros(len(points))
    for k in order.tolist():
        x, y = float(points[k, 0]), float(points[k, 1])
        dy = 0.0
        while any(abs(y + dy - py) < height and x < px + pw and px < x + widths[k]
                  for px, py, pw in placed):
            dy += height
        placed.append((x, y + dy, float(widths[k])))
        out[k] = dy
    return out


class Marker(QGraphicsItem):
    """A numbered disc in screen pixels (a pin end, or a handle disc with its name)."""

    def __init__(self, colour: str, text: str, radius: float, label: str = "") -> None:
        super().__init__()
        self.colour, self.text, self.radius, self.label = QColor(colour), text, radius, label
        self.selected = False
        self.label_dy = 0.0  # the label moved down, off another disc's label (pixels)
        self.setFlag(QGraphicsItem.GraphicsItemFlag.ItemIgnoresTransformations)
        self.setZValue(20.0)

    def boundingRect(self) -> QRectF:  # noqa: N802 (Qt API)
        r = self.radius + 3.0
        return QRectF(-r, -r, 2 * r + (8.0 * len(self.label) + 6 if self.label else 0),
                      2 * r + self.label_dy)

    def paint(self, painter: QPainter, option: QStyleOptionGraphicsItem,
              widget: QWidget | None = None) -> None:
        painter.setRenderHint(QPainter.RenderHint.Antialiasing)
        painter.setPen(QPen(QColor(SELECT_COLOUR) if self.selected else QColor("#ffffff"),
                            2.5 if self.selected else 1.5))
        painter.setBrush(self.colour)
        painter.drawEllipse(QPointF(0, 0), self.radius, self.radius)
        font = QFont()
        font.setPixelSize(int(self.radius * 1.2))
        font.setBold(True)
        painter.setFont(font)
        painter.setPen(QColor("#ffffff"))
        r = self.radius
        painter.drawText(QRectF(-r, -r, 2 * r, 2 * r), Qt.AlignmentFlag.AlignCenter, self.text)
        if self.label:
            painter.setPen(QColor("#202020"))
            painter.drawText(QPointF(r + 4.0, r * 0.4 + self.label_dy), self.label)

    def set_selected(self, on: bool) -> None:
        self.selected = on
        self.update()
