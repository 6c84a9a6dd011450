"""Basic shapes (rect, circle, ellipse, line, polyline, polygon) as cubics in local coordinates.

Each shape follows its SVG 2 path equivalent: a rect starts at ``(x + rx, y)`` and runs
clockwise (in y-down terms) with quarter arcs at rounded corners; circles and ellipses are four
quarter arcs starting at ``(cx + rx, cy)``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping

import numpy as np

from .paths import NUMBER, PathDataError, Subpaths, _line, arc_to_cubics
from .transforms import parse_length

SHAPES = ("rect", "circle", "ellipse", "line", "polyline", "polygon")
#: Attributes that hold a shape's geometry (dropped when it is written as a ``<path>``).
GEOMETRY_ATTRIBUTES: dict[str, tuple[str, ...]] = {
    "path": ("d",),
    "rect": ("x", "y", "width", "height", "rx", "ry"),
    "circle": ("cx", "cy", "r"),
    "ellipse": ("cx", "cy", "rx", "ry"),
    "line": ("x1", "y1", "x2", "y2"),
    "polyline": ("points",),
    "polygon": ("points",),
}


def _assemble(segs: list[list[float]], closed: bool) -> Subpaths:
    curves = np.array(segs, dtype=np.float64).reshape(-1, 4, 2)
    start = np.zeros(len(segs), dtype=bool)
    close = np.zeros(len(segs), dtype=bool)
    if segs:
        start[0] = True
        close[-1] = closed
    return Subpaths(curves, start, close)


def _ellipse(cx: float, cy: float, rx: float, ry: float, max_angle: float) -> Subpaths:
    pts = [(cx + rx, cy), (cx, cy + ry), (cx - rx, cy), (cx, cy - ry), (cx + rx, cy)]
    segs: list[list[float]] = []
    for a, b in zip(pts[:-1], pts[1:], strict=True):
        segs += arc_to_cubics(a, rx, ry, 0.0, False, True, b, max_angle)
    return _assemble(segs, True)


def shape_subpaths(tag: str, attrib: Mapping[str, str], viewport: tuple[float, float],
                   max_angle: float) -> Subpaths:
    """Cubics of a basic shape; an empty result if the shape is disabled (zero size).

    Parameters
    ----------
    viewport : (width, height)
        For percentage lengths.

    Raises
    ------
    PathDataError
        Malformed ``points`` or lengths.
    """
    w, h = viewport
    diag = math.hypot(w, h) / math.sqrt(2.0)
    length: Callable[[str, float], float] = lambda name, ref: parse_length(  # noqa: E731
        attrib.get(name), ref, 0.0)
    try:
        if tag == "rect":
            x, y = length("x", w), length("y", h)
            width, height = length("width", w), length("height", h)
            if width <= 0 or height <= 0:
                return _assemble([], False)
            rx_t, ry_t = attrib.get("rx"), attrib.get("ry")
            rx = length("rx", w) if rx_t not in (None, "auto") else None
            ry = length("ry", h) if ry_t not in (None, "auto") else None
            rx = ry if rx is None else rx
            ry = rx if ry is None else ry
            rx = min(max(rx or 0.0, 0.0), width / 2)
            ry = min(max(ry or 0.0, 0.0), height / 2)
            x2, y2 = x + width, y + height
            if rx == 0 or ry == 0:
                corners = [(x, y), (x2, y), (x2, y2), (x, y2), (x, y)]
                segs = [_line(*a, *b) for a, b in zip(corners[:-1], corners[1:], strict=True)]
                return _assemble(segs, True)
            segs = [_line(x + rx, y, x2 - rx, y)]
            segs += arc_to_cubics((x2 - rx, y), rx, ry, 0, False, True, (x2, y + ry), max_angle)
            segs.append(_line(x2, y + ry, x2, y2 - ry))
            segs += arc_to_cubics((x2, y2 - ry), rx, ry, 0, False, True, (x2 - rx, y2), max_angle)
            segs.append(_line(x2 - rx, y2, x + rx, y2))
            segs += arc_to_cubics((x + rx, y2), rx, ry, 0, False, True, (x, y2 - ry), max_angle)
            segs.append(_line(x, y2 - ry, x, y + ry))
            segs += arc_to_cubics((x, y + ry), rx, ry, 0, False, True, (x + rx, y), max_angle)
            return _assemble(segs, True)
        if tag == "circle":
            r = length("r", diag)
            if r <= 0:
                return _assemble([], False)
            return _ellipse(length("cx", w), length("cy", h), r, r, max_angle)
        if tag == "ellipse":
            rx, ry = length("rx", w), length("ry", h)
            if attrib.get("rx") in (None, "auto"):
                rx = ry
            if attrib.get("ry") in (None, "auto"):
                ry = rx
            if rx <= 0 or ry <= 0:
                return _assemble([], False)
            return _ellipse(length("cx", w), length("cy", h), rx, ry, max_angle)
        if tag == "line":
            seg = _line(length("x1", w), length("y1", h), length("x2", w), length("y2", h))
            return _assemble([seg], False)
    except ValueError as exc:
        raise PathDataError(str(exc)) from None
    # polyline / polygon
    import re

    text = attrib.get("points", "")
    tokens = re.findall(NUMBER + r"|[^\s,]", text)
    if any(not re.fullmatch(NUMBER, t) for t in tokens):
        raise PathDataError(f"bad points {text.strip()[:40]!r}")
    nums = [float(t) for t in tokens]
    if len(nums) % 2:
        nums = nums[:-1]  # SVG: an odd coordinate is dropped (error recovery)
    pts = list(zip(nums[0::2], nums[1::2], strict=True))
    if tag == "polygon" and len(pts) >= 2 and pts[-1] != pts[0]:
        pts.append(pts[0])
    segs = [_line(*a, *b) for a, b in zip(pts[:-1], pts[1:], strict=True)]
    return _assemble(segs, tag == "polygon")
