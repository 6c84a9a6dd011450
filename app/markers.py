"""Markers of the Corrections mode, drawn in screen pixels: numbered pin ends and handle discs
with their names, where to put the names so discs close together stay readable, and which of
several discs on one spot a click picks.

* **Labels** (:func:`label_offsets`): each name sits right of its disc; one that would cover
  an earlier name, or another disc or pin marker, moves down in whole line steps until it
  is clear, and is then joined to its disc by a thin leader line (so a moved name still says
  whose it is). Widths are the label font's real advances (:func:`label_width`).
* **Picking** (:func:`pick`): the marker whose centre is nearest the click; markers whose
  centres tie (within :data:`TIE_PX`, e.g. two handles of one hand on one spot) are cycled
  by clicking again on the same spot, nearest first.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from PySide6.QtCore import QPointF, QRectF, Qt
from PySide6.QtGui import QColor, QFont, QFontMetricsF, QPainter, QPen
from PySide6.QtWidgets import QGraphicsItem, QStyleOptionGraphicsItem, QWidget

#: Outline of a selected marker.
SELECT_COLOUR = "#111111"


#: Centres of markers closer than this to the nearest one tie: repeated clicks cycle them.
TIE_PX = 3.0
#: Gap in pixels between a disc and its name.
LABEL_GAP_PX = 4.0
#: Most line steps a label moves down looking for a clear place.
MAX_LABEL_STEPS = 12


def label_font(radius: float) -> QFont:
    """The font of a marker's number and name."""
    font = QFont()
    font.setPixelSize(max(int(radius * 1.2), 1))
    font.setBold(True)
    return font


def label_width(label: str, radius: float) -> float:
    """Width in pixels of ``label`` as a marker of ``radius`` draws it."""
    return float(QFontMetricsF(label_font(radius)).horizontalAdvance(label)) if label else 0.0


def label_offsets(points: np.ndarray, widths: np.ndarray, height: float,
                  obstacles: np.ndarray | None = None, radius: float = 0.0) -> np.ndarray:
    """How far down to move each disc's label so none overlaps another label or a disc
    (screen pixels).

    Parameters
    ----------
    points : (H, 2) float64
        The discs' screen positions; a label's box starts at its disc's ``x`` and is
        ``height`` tall about ``y + dy``.
    widths : (H,) float64
        Each label's box width (from the disc's centre to the end of its text).
    height : float
        A line step.
    obstacles : (M, 2) float64, optional
        Centres of discs and markers labels must not cover (the discs themselves are always
        obstacles to the *other* labels).
    radius : float
        Radius of those discs and markers.

    Returns
    -------
    (H,) float64
        Each label's downward move, a whole number of ``height`` steps.

    Labels are placed top to bottom, each moved down by whole steps until it clears every
    label placed before it and every disc but its own (two handles of one hand stay readable).
    """
    points = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    extra = np.zeros((0, 2)) if obstacles is None else np.asarray(obstacles).reshape(-1, 2)
    discs = np.concatenate([points, extra])
    order = np.lexsort((points[:, 0], points[:, 1]))
    placed: list[tuple[float, float, float]] = []  # (x, y, width) of the labels placed
    out = np.zeros(len(points))
    for k in order.tolist():
        x, y, w = float(points[k, 0]), float(points[k, 1]), float(widths[k])
        text_x = x + radius + LABEL_GAP_PX  # the text itself starts past its own disc

        def clear(dy: float, k: int = k, x: float = x, y: float = y, w: float = w,
                  text_x: float = text_x) -> bool:
            top = y + dy
            if any(abs(top - py) < height and x < px + pw and px < x + w
                   for px, py, pw in placed):
                return False
            for j, (cx, cy) in enumerate(discs):
                if j == k:
                    continue
                if (cx + radius > text_x and cx - radius < x + w
                        and abs(cy - top) < 0.5 * height + radius):
                    return False
            return True

        dy = 0.0
        for _ in range(MAX_LABEL_STEPS):
            if clear(dy):
                break
            dy += height
        placed.append((x, y + dy, w))
        out[k] = dy
    return out


def pick(distances: Sequence[float], within: float, last: int | None = None,
         again: bool = False) -> int | None:
    """Which marker a click picks: the nearest centre within ``within`` pixels; with
    ``again`` (a click on the same spot as the last one, which picked ``last``) the next of
    the markers that tie with the nearest (within :data:`TIE_PX`), cycling.

    Parameters
    ----------
    distances : sequence of float
        Distance in pixels from the click to each marker's centre (``inf``: not pickable).
    within : float
    last : int, optional
    again : bool

    Returns
    -------
    int or None
    """
    d = np.asarray(distances, dtype=np.float64)
    if d.size == 0 or not np.isfinite(d).any() or float(np.nanmin(d)) > within:
        return None
    best = float(np.nanmin(d))
    ties = [int(i) for i in np.argsort(d, kind="stable")
            if d[i] <= within and d[i] <= best + TIE_PX]
    if again and last in ties and len(ties) > 1:
        return ties[(ties.index(last) + 1) % len(ties)]
    return ties[0]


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
        width = label_width(self.label, self.radius) + LABEL_GAP_PX + 4.0 if self.label else 0.0
        return QRectF(-r, -r, 2 * r + width, 2 * r + self.label_dy)

    def paint(self, painter: QPainter, option: QStyleOptionGraphicsItem,
              widget: QWidget | None = None) -> None:
        painter.setRenderHint(QPainter.RenderHint.Antialiasing)
        painter.setPen(QPen(QColor(SELECT_COLOUR) if self.selected else QColor("#ffffff"),
                            2.5 if self.selected else 1.5))
        painter.setBrush(self.colour)
        painter.drawEllipse(QPointF(0, 0), self.radius, self.radius)
        painter.setFont(label_font(self.radius))
        painter.setPen(QColor("#ffffff"))
        r = self.radius
        painter.drawText(QRectF(-r, -r, 2 * r, 2 * r), Qt.AlignmentFlag.AlignCenter, self.text)
        if self.label:
            if self.label_dy > 0.0:  # moved off another name or disc: a leader to its disc
                lead = QPen(QColor(self.colour), 1.2)
                painter.setPen(lead)
                a = math.atan2(self.label_dy, r + LABEL_GAP_PX)
                painter.drawLine(QPointF(r * math.cos(a), r * math.sin(a)),
                                 QPointF(r + LABEL_GAP_PX - 1.0, self.label_dy))
            painter.setPen(QColor("#202020"))
            painter.drawText(QPointF(r + LABEL_GAP_PX, r * 0.4 + self.label_dy), self.label)

    def set_selected(self, on: bool) -> None:
        self.selected = on
        self.update()
