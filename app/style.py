"""SVG presentation styles -> Qt pens, brushes and painter paths.

A :class:`~toonrig.core.drawing.DrawnElement` carries its resolved style as strings; this
module turns one element and its curves (root user space, y down, like Qt's scene) into a
``QPainterPath`` with the matching ``QPen`` and ``QBrush``.
"""

from __future__ import annotations

import re
from collections.abc import Mapping

import numpy as np
from PySide6.QtCore import QPointF, Qt
from PySide6.QtGui import QBrush, QColor, QPainterPath, QPen

from toonrig.core.drawing import Drawing

_RGB = re.compile(r"rgba?\(\s*([^)]*)\)", re.IGNORECASE)
_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")

_CAPS = {"butt": Qt.PenCapStyle.FlatCap, "round": Qt.PenCapStyle.RoundCap,
         "square": Qt.PenCapStyle.SquareCap}
_JOINS = {"miter": Qt.PenJoinStyle.SvgMiterJoin, "round": Qt.PenJoinStyle.RoundJoin,
          "bevel": Qt.PenJoinStyle.BevelJoin}


def parse_color(value: str | None, current: str = "black") -> QColor | None:
    """An SVG paint value as a colour, or ``None`` for ``none`` or anything unpaintable.

    Understands ``#rgb``, ``#rrggbb``, ``rgb(r, g, b)`` (numbers or percentages), ``rgba(...)``,
    the SVG colour keywords and ``currentColor`` (resolved to ``current``). Paint servers
    (``url(#gradient)``) fall back to their fallback colour if given, else ``None``.
    """
    if value is None:
        return None
    text = value.strip()
    if not text or text.lower() in ("none", "transparent"):
        return None
    if text.lower().startswith("url("):
        rest = text[text.find(")") + 1:].strip()
        return parse_color(rest, current) if rest else None
    if text.lower() == "currentcolor":
        return parse_color(current, "black")
    match = _RGB.fullmatch(text)
    if match:
        parts = [p.strip() for p in match.group(1).replace("/", ",").split(",") if p.strip()]
        if len(parts) < 3:
            return None
        channels = []
        for part in parts[:3]:
            number = _NUMBER.match(part)
            if number is None:
                return None
            x = float(number.group())
            channels.append(x * 255.0 / 100.0 if part.endswith("%") else x)
        color = QColor(*(int(round(min(max(c, 0.0), 255.0))) for c in channels))
        if len(parts) > 3:
            color.setAlphaF(_fraction(parts[3]))
        return color
    color = QColor(text)
    return color if color.isValid() else None


def _fraction(value: str | None, default: float = 1.0) -> float:
    """An opacity (``0.5`` or ``50%``) clamped to [0, 1]."""
    if value is None:
        return default
    number = _NUMBER.match(value.strip())
    if number is None:
        return default
    x = float(number.group())
    if value.strip().endswith("%"):
        x /= 100.0
    return min(max(x, 0.0), 1.0)


def _length(value: str | None, default: float) -> float:
    """A length in user units (units other than plain numbers and ``px`` are taken as numbers)."""
    if value is None:
        return default
    number = _NUMBER.match(value.strip())
    return float(number.group()) if number else default


def element_brush(style: Mapping[str, str]) -> QBrush:
    """The fill of an element (SVG's default fill is black)."""
    current = style.get("color", "black")
    color = parse_color(style.get("fill", "black"), current)
    if color is None:
        return QBrush(Qt.BrushStyle.NoBrush)
    color.setAlphaF(color.alphaF() * _fraction(style.get("opacity"))
                    * _fraction(style.get("fill-opacity")))
    return QBrush(color)


def element_pen(style: Mapping[str, str], scale: float = 1.0) -> QPen:
    """The stroke of an element (SVG's default is no stroke).

    Parameters
    ----------
    scale : float
        Scale of the element's transform to root user space (``sqrt |det ctm|``); the stroke
        width is given in element-local units.
    """
    current = style.get("color", "black")
    color = parse_color(style.get("stroke"), current)
    width = _length(style.get("stroke-width"), 1.0) * scale
    if color is None or width <= 0.0:
        return QPen(Qt.PenStyle.NoPen)
    color.setAlphaF(color.alphaF() * _fraction(style.get("opacity"))
                    * _fraction(style.get("stroke-opacity")))
    pen = QPen(color, width)
    pen.setCapStyle(_CAPS.get(style.get("stroke-linecap", "butt"), Qt.PenCapStyle.FlatCap))
    pen.setJoinStyle(_JOINS.get(style.get("stroke-linejoin", "miter"),
                                Qt.PenJoinStyle.SvgMiterJoin))
    pen.setMiterLimit(_length(style.get("stroke-miterlimit"), 4.0))
    dashes = [float(x) * scale for x in _NUMBER.findall(style.get("stroke-dasharray", "none"))]
    if len(dashes) % 2:
        dashes *= 2  # SVG repeats an odd list
    if dashes and sum(dashes) > 0.0 and all(d >= 0.0 for d in dashes):
        pen.setDashPattern([max(d / width, 1e-3) for d in dashes])  # Qt: in pen widths
        pen.setDashOffset(_length(style.get("stroke-dashoffset"), 0.0) * scale / width)
    return pen


def is_hidden(style: Mapping[str, str]) -> bool:
    """``display: none`` or ``visibility: hidden | collapse``: the element is not painted."""
    return (style.get("display", "inline").strip() == "none"
            or style.get("visibility", "visible").strip() in ("hidden", "collapse"))


def curves_path(curves: np.ndarray, starts: np.ndarray | None = None,
                closed: np.ndarray | None = None) -> QPainterPath:
    """One painter path through cubic Béziers.

    Parameters
    ----------
    curves : (n, 4, 2) float64
        Control points, in drawing order.
    starts : (n,) bool, optional
        The curve begins a subpath (a move-to precedes it). Default: every curve does.
    closed : (n,) bool, optional
        The curve ends a closed subpath. Default: none does.
    """
    path = QPainterPath()
    n = int(curves.shape[0])
    if n == 0:
        return path
    if starts is None:
        starts = np.ones(n, dtype=bool)
    if closed is None:
        closed = np.zeros(n, dtype=bool)
    c = np.asarray(curves, dtype=np.float64).tolist()
    starts_l = np.asarray(starts, dtype=bool).tolist()
    closed_l = np.asarray(closed, dtype=bool).tolist()
    for i in range(n):
        (x0, y0), (x1, y1), (x2, y2), (x3, y3) = c[i]
        if starts_l[i] or i == 0:
            path.moveTo(x0, y0)
        path.cubicTo(QPointF(x1, y1), QPointF(x2, y2), QPointF(x3, y3))
        if closed_l[i]:
            path.closeSubpath()
    return path


def element_paths(drawing: Drawing) -> list[tuple[QPainterPath, QPen, QBrush]]:
    """One ``(path, pen, brush)`` per drawn element, in painting order.

    Curves of an element follow its ``curve_segment`` order; subpath starts and closes are
    honoured, and the fill rule (``nonzero`` / ``evenodd``) is applied.
    """
    out: list[tuple[QPainterPath, QPen, QBrush]] = []
    order = np.lexsort((drawing.curve_segment, drawing.curve_element))
    elements = drawing.curve_element[order]
    bounds = np.searchsorted(elements, np.arange(len(drawing.elements) + 1))
    for index, element in enumerate(drawing.elements):
        idx = order[bounds[index]:bounds[index + 1]]
        path = curves_path(drawing.curves[idx], drawing.subpath_start[idx],
                           drawing.subpath_closed[idx])
        if element.style.get("fill-rule", "nonzero").strip() == "evenodd":
            path.setFillRule(Qt.FillRule.OddEvenFill)
        else:
            path.setFillRule(Qt.FillRule.WindingFill)
        ctm = np.asarray(element.ctm, dtype=np.float64)
        scale = float(np.sqrt(abs(np.linalg.det(ctm[:, :2])))) if ctm.shape == (2, 3) else 1.0
        if is_hidden(element.style):
            out.append((path, QPen(Qt.PenStyle.NoPen), QBrush(Qt.BrushStyle.NoBrush)))
            continue
        brush = element_brush(element.style)
        if element.tag == "line":  # a line has no inside
            brush = QBrush(Qt.BrushStyle.NoBrush)
        out.append((path, element_pen(element.style, scale), brush))
    return out
