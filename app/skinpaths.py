"""Live re-skinned painter paths: each drawn element's ``QPainterPath`` updated in place.

While the animator drags a handle the posed drawing changes on every mouse move. Rebuilding
every path would redo the Bézier bookkeeping; instead each element's path is built once and
its element positions are overwritten from the skinned control points, through an index map
``path element -> flat control point``. If Qt dropped or added path elements when building
(it skips a zero-length cubic), that element falls back to a rebuild.
"""

from __future__ import annotations

import numpy as np
from PySide6.QtGui import QPainterPath

from toonrig.core.drawing import Drawing

from .style import curves_path

_MOVE, _LINE, _CURVE, _DATA = (QPainterPath.ElementType.MoveToElement,
                               QPainterPath.ElementType.LineToElement,
                               QPainterPath.ElementType.CurveToElement,
                               QPainterPath.ElementType.CurveToDataElement)


def element_curve_order(drawing: Drawing) -> list[np.ndarray]:
    """Curve indices of each element in drawing order (as :func:`style.element_paths`)."""
    order = np.lexsort((drawing.curve_segment, drawing.curve_element))
    elements = drawing.curve_element[order]
    bounds = np.searchsorted(elements, np.arange(len(drawing.elements) + 1))
    return [order[bounds[i]:bounds[i + 1]] for i in range(len(drawing.elements))]


def point_index_map(path: QPainterPath, curves: np.ndarray, starts: np.ndarray,
                    closed: np.ndarray) -> np.ndarray | None:
    """Flat control-point index (``4 * curve + k``) of each element of ``path``.

    Parameters
    ----------
    path : QPainterPath
        Built by :func:`style.curves_path` from the same arguments.
    curves : (m,) int64
        Curve indices (into the drawing) in the order the path was built.
    starts, closed : (m,) bool

    Returns
    -------
    (path.elementCount(),) int64, or ``None`` if the path does not have the expected layout.
    """
    count = path.elementCount()
    out: list[int] = []
    sub_start = 0
    for i, c in enumerate(np.asarray(curves).tolist()):
        k = len(out)
        if starts[i] or i == 0:
            if k >= count or path.elementAt(k).type != _MOVE:
                return None
            sub_start = 4 * c
            out.append(sub_start)
        if len(out) + 3 > count or path.elementAt(len(out)).type != _CURVE:
            return None
        out.extend((4 * c + 1, 4 * c + 2, 4 * c + 3))
        if closed[i] and len(out) < count and path.elementAt(len(out)).type == _LINE:
            out.append(sub_start)
    return np.asarray(out, dtype=np.int64) if len(out) == count else None


class SkinnedPaths:
    """The element paths of a drawing, updatable from new control points.

    Parameters
    ----------
    drawing : Drawing
        Supplies the element structure (subpath starts, closes, fill rules); its curves are
        the initial geometry.
    paths : list of QPainterPath
        One per element, as built by :func:`style.element_paths` (same order).
    """

    def __init__(self, drawing: Drawing, paths: list[QPainterPath]) -> None:
        self.drawing = drawing
        self.paths = paths
        self.order = element_curve_order(drawing)
        self.maps = [point_index_map(p, idx, drawing.subpath_start[idx],
                                     drawing.subpath_closed[idx])
                     for p, idx in zip(paths, self.order, strict=True)]

    def update(self, curves: np.ndarray) -> list[QPainterPath]:
        """Move every path's elements to ``curves`` ``(n, 4, 2)``; returns the paths."""
        flat = np.asarray(curves, dtype=np.float64).reshape(-1, 2)
        for e, (path, index) in enumerate(zip(self.paths, self.maps, strict=True)):
            if index is None:
                idx = self.order[e]
                rebuilt = curves_path(np.asarray(curves)[idx], self.drawing.subpath_start[idx],
                                      self.drawing.subpath_closed[idx])
                rebuilt.setFillRule(path.fillRule())
                self.paths[e] = rebuilt
                continue
            for k, (x, y) in enumerate(flat[index].tolist()):
                path.setElementPositionAt(k, x, y)
        return self.paths
