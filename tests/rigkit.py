"""Test helpers: hand-built Drawings, Samples and SolveResults with known answers.

Imported by the weights / interpolation / pose / rig-file / export / CLI tests via
``sys.path`` (pytest runs with ``--import-mode=importlib``).
"""

from __future__ import annotations

import numpy as np

from toonrig.core.drawing import Drawing
from toonrig.core.drawing import drawing_from_curves as make_drawing
from toonrig.core.geometry import IDENTITY, apply, bezier_derivative, bezier_points, rigid
from toonrig.core.sampling import Samples
from toonrig.core.solver.result import SolveResult


def line_curves(points: np.ndarray) -> np.ndarray:
    """Straight cubic segments through consecutive ``points`` ``(k, 2)`` -> ``(k-1, 4, 2)``."""
    points = np.asarray(points, dtype=np.float64)
    a, b = points[:-1], points[1:]
    return np.stack([a, a + (b - a) / 3, a + 2 * (b - a) / 3, b], 1)


def drawing_from_curves(curves: np.ndarray, element_of: np.ndarray | None = None) -> Drawing:
    """A Drawing of ``curves`` ``(n, 4, 2)``; one path element per distinct ``element_of``,
    each one subpath, in a viewBox 5 units larger than the curves on every side."""
    curves = np.asarray(curves, dtype=np.float64)
    n = curves.shape[0]
    element_of = np.zeros(n, np.int64) if element_of is None else np.asarray(element_of)
    start = np.zeros(n, bool)
    for e in np.unique(element_of):
        start[np.flatnonzero(element_of == e)[:1]] = True
    lo, hi = curves.reshape(-1, 2).min(0), curves.reshape(-1, 2).max(0)
    return make_drawing(curves, element_of, start, viewbox=np.r_[lo - 5, hi - lo + 10],
                        style={"stroke": "#000", "fill": "none"})


def samples_of(curves: np.ndarray, k: int = 5, inset: bool = False) -> Samples:
    """``k`` samples per curve at uniform parameters (endpoints included unless ``inset``)."""
    curves = np.asarray(curves, dtype=np.float64)
    n = curves.shape[0]
    ts = (np.arange(k) + 0.5) / k if inset else np.linspace(0, 1, k)
    t = np.tile(ts, (n, 1))
    xy = bezier_points(curves, t).reshape(-1, 2)
    d = bezier_derivative(curves, t).reshape(-1, 2)
    tangent = d / np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-12)
    return Samples(xy, tangent, np.repeat(np.arange(n), k).astype(np.int64), t.ravel())


def arm(angle: float = np.pi / 3, offset=(0.0, 0.0), k: int = 5, inset: bool = False):
    """A two-part arm (upper arm 4 curves, forearm 4 curves) and its elbow bent by ``angle``.

    Returns ``(reference Drawing, deformed Drawing, SolveResult)``: handle 0 is the identity,
    handle 1 rotates the forearm about the elbow; correspondence is exact.
    """
    offset = np.asarray(offset, dtype=np.float64)
    pts = np.stack([np.linspace(0, 80, 9), np.zeros(9)], 1) + offset
    curves = line_curves(pts)
    elbow = np.array([40.0, 0.0]) + offset
    handles = np.stack([IDENTITY, rigid(angle, np.zeros(2), pivot=elbow)])
    label_of_curve = (np.arange(8) >= 4).astype(np.int64)
    deformed_curves = np.stack([apply(handles[label_of_curve[c]], curves[c]) for c in range(8)])
    ref_s = samples_of(curves, k, inset)
    def_s = samples_of(deformed_curves, k, inset)
    labels = label_of_curve[ref_s.curve]
    pivots = np.stack([ref_s.xy[labels == h].mean(0) for h in range(2)])
    result = SolveResult(ref_s, def_s, handles, pivots, labels, labels.copy(),
                         np.arange(len(ref_s)), (1.0,), {})
    return drawing_from_curves(curves), drawing_from_curves(deformed_curves), result


def svg_text(curves: np.ndarray, fill: str = "none", stroke: str = "#000000") -> str:
    """A one-path SVG document drawing ``curves`` ``(n, 4, 2)`` as one chain of ``C`` commands."""
    c = np.asarray(curves, dtype=np.float64)
    parts = [f"M{float(c[0, 0, 0])!r} {float(c[0, 0, 1])!r}"]
    for i, cur in enumerate(c):
        if i and not np.array_equal(cur[0], c[i - 1, 3]):
            parts.append(f"M{float(cur[0, 0])!r} {float(cur[0, 1])!r}")
        parts.append("C" + " ".join(repr(float(v)) for v in cur[1:].ravel()))
    return ('<svg xmlns="http://www.w3.org/2000/svg" viewBox="-10 -50 100 100">'
            f'<path id="arm" d="{" ".join(parts)}" fill="{fill}" stroke="{stroke}" '
            'stroke-width="2"/></svg>\n')


def write_arm(folder, angle: float = np.pi / 3, k: int = 5):
    """Write the :func:`arm` key frames as ``ref.svg`` / ``def.svg`` in ``folder``.

    Returns ``(ref_path, def_path, reference Drawing, deformed Drawing, SolveResult)`` with the
    drawings read back by :func:`toonrig.core.svg.read_svg`.
    """
    from pathlib import Path

    from toonrig.core.svg import read_svg

    ref, de, res = arm(angle, k=k)
    folder = Path(folder)
    ref_path, def_path = folder / "ref.svg", folder / "def.svg"
    ref_path.write_text(svg_text(ref.curves))
    def_path.write_text(svg_text(de.curves))
    ref_read, def_read = read_svg(ref_path), read_svg(def_path)
    assert np.allclose(ref_read.curves, ref.curves) and np.allclose(def_read.curves, de.curves)
    return ref_path, def_path, ref_read, def_read, res
