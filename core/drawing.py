"""The drawing model: a vector key frame as cubic Bézier curves in root user space.

The SVG reader (:mod:`toonrig.core.svg`) makes a :class:`Drawing`; every later stage reads its
``curves`` array, and the SVG writer turns new control points back into the same document.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from .geometry import IDENTITY, Array, bounding_box


@dataclass(frozen=True, eq=False)
class DrawnElement:
    """One drawn SVG element (a ``path`` or basic shape, possibly instanced by ``<use>``).

    Attributes
    ----------
    tag : str
        Local tag name: ``path``, ``rect``, ``circle``, ``ellipse``, ``line``, ``polyline``,
        ``polygon``.
    id : str or None
        The element's ``id`` attribute (``None`` if absent).
    ctm : (2, 3) float64
        Current transformation matrix: element-local coordinates -> root user space
        (viewBox space), all ancestor and ``<use>`` transforms included.
    style : Mapping[str, str]
        Resolved presentation properties after inheritance (``fill``, ``stroke``,
        ``stroke-width``, ``opacity``, ``fill-opacity``, ``stroke-opacity``, ``fill-rule``,
        ``stroke-linecap``, ``stroke-linejoin``...), as strings.
    locator : Any
        Opaque to everyone but the SVG writer: how it finds this element in the document.
    """

    tag: str
    id: str | None
    ctm: Array
    style: Mapping[str, str]
    locator: Any = None


@dataclass(frozen=True, eq=False)
class Drawing:
    """A key frame: ``n`` cubic Bézier curves plus what is needed to write the document back.

    Attributes
    ----------
    curves : (n, 4, 2) float64
        Control points in root user space; lines and quadratics are elevated to cubics,
        arcs are approximated by cubics.
    curve_element : (n,) int64
        Index into :attr:`elements` of the element each curve came from.
    curve_segment : (n,) int64
        Index of the curve among its element's curves (0, 1, ... in drawing order).
    subpath_start : (n,) bool
        The curve begins a new subpath (an implicit or explicit moveto precedes it).
    subpath_closed : (n,) bool
        The curve is the last of a closed subpath (``Z`` follows it).
    elements : tuple of DrawnElement
        The drawn elements, in document (painting) order.
    viewbox : (4,) float64
        ``x, y, width, height`` of the root viewBox (or of the width/height if none).
    source : Path or None
        The file it was read from.
    document : bytes
        The document as read, for the writer (which re-parses it safely).
    warnings : tuple of str
        What the reader ignored (text, images, gradients...), one line each.
    """

    curves: Array
    curve_element: NDArray[np.int64]
    curve_segment: NDArray[np.int64]
    subpath_start: NDArray[np.bool_]
    subpath_closed: NDArray[np.bool_]
    elements: tuple[DrawnElement, ...]
    viewbox: Array
    source: Path | None = None
    document: bytes = b""
    warnings: tuple[str, ...] = field(default_factory=tuple)

    @property
    def n_curves(self) -> int:
        """Number of curves."""
        return int(self.curves.shape[0])

    @property
    def name(self) -> str:
        """File name for messages (``"<memory>"`` if not read from a file)."""
        return self.source.name if self.source is not None else "<memory>"

    def bbox(self) -> Array:
        """``[xmin, ymin, xmax, ymax]`` of all control points."""
        return bounding_box(self.curves)

    def element_curves(self, element: int) -> NDArray[np.int64]:
        """Indices of the curves of one element, in order."""
        return np.flatnonzero(self.curve_element == element)

    def with_curves(self, curves: Array) -> Drawing:
        """The same drawing with new control points ``(n, 4, 2)`` (same structure)."""
        curves = np.asarray(curves, dtype=np.float64)
        if curves.shape != self.curves.shape:
            raise ValueError(f"expected curves of shape {self.curves.shape}, got {curves.shape}")
        return Drawing(
            curves=curves,
            curve_element=self.curve_element,
            curve_segment=self.curve_segment,
            subpath_start=self.subpath_start,
            subpath_closed=self.subpath_closed,
            elements=self.elements,
            viewbox=self.viewbox,
            source=self.source,
            document=self.document,
            warnings=self.warnings,
        )


def drawing_from_curves(
    curves: Array,
    element: NDArray[np.int64] | None = None,
    start: NDArray[np.bool_] | None = None,
    closed: NDArray[np.bool_] | None = None,
    document: bytes = b"",
    viewbox: Array | None = None,
    source: Path | None = None,
    style: Mapping[str, str] | None = None,
) -> Drawing:
    """A :class:`Drawing` straight from curves (for tests and generated data; no SVG involved).

    Without a ``document`` it cannot be written back as SVG.

    Parameters
    ----------
    curves : (n, 4, 2) float64
        Control points.
    element : (n,) int64, optional
        Groups curves into ``path`` elements (default: one element).
    start : (n,) bool, optional
        New subpaths; default: wherever a curve does not begin at the previous one's end.
    closed : (n,) bool, optional
        Last curves of closed subpaths (default: none).
    document, viewbox, source
        As in :class:`Drawing`; ``viewbox`` defaults to the curves' bounding box.
    style : mapping, optional
        Presentation of every element (default: a thin black stroke).
    """
    curves = np.asarray(curves, dtype=np.float64).reshape(-1, 4, 2)
    n = curves.shape[0]
    element = np.zeros(n, np.int64) if element is None else np.asarray(element, np.int64)
    if start is None:
        start = np.ones(n, dtype=bool)
        start[1:] = (element[1:] != element[:-1]) | ~np.all(
            np.isclose(curves[1:, 0], curves[:-1, 3], atol=1e-9), axis=1)
    closed = np.zeros(n, dtype=bool) if closed is None else np.asarray(closed, dtype=bool)
    segment = np.zeros(n, np.int64)
    for e in np.unique(element):
        idx = np.flatnonzero(element == e)
        segment[idx] = np.arange(idx.size)
    n_elements = int(element.max()) + 1 if n else 0
    look = dict(style or {"fill": "none", "stroke": "#000000", "stroke-width": "1"})
    elements = tuple(DrawnElement("path", f"e{i}", IDENTITY.copy(), look, i)
                     for i in range(n_elements))
    if viewbox is None:
        box = bounding_box(curves) if n else np.array([0.0, 0.0, 1.0, 1.0])
        viewbox = np.array([box[0], box[1], box[2] - box[0], box[3] - box[1]])
    return Drawing(curves=curves, curve_element=element, curve_segment=segment,
                   subpath_start=np.asarray(start, dtype=bool), subpath_closed=closed,
                   elements=elements, viewbox=np.asarray(viewbox, dtype=np.float64),
                   source=source, document=document)
