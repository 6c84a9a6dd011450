"""Real motion with exact truth: two frames of a Lottie animation (issue 12, item 5).

Designers rig cut-out characters in After Effects / Lottie as *layers* — each layer a few
vector shapes — parented into a tree and turned about their anchor points. Every frame of such
an animation is the same shapes under new layer transforms, so two frames give the true
position of every point of the first frame in the second: the point's shape, segment and curve
parameter are the same, only the transforms changed. The frame half-way in *time* is the
designer's own in-between (under rotations about anchors it is not the linear blend of the two
keys).

:func:`lottie_case` turns an animation and two frame numbers into a case the solver can be
scored on:

1. the animation is read with the ``lottie`` package (a benchmark extra, ``pip install -e
   '.[bench]'``; imported only here), which evaluates every property at any frame;
2. every path of every visible shape layer (``sh`` paths, ``el`` ellipses, ``rc`` rectangles,
   ``sr`` stars, through nested groups and their transforms, parent layers and precomposition
   layers) becomes cubic segments in document coordinates at frame A, B and the middle frame;
   a path whose vertex count changes between the frames, a hidden layer, a track-matte source
   and a layer not shown at both keys are left out (modifiers such as trim paths are not
   applied: the whole path is drawn in both frames, so the truth stays exact);
3. frame A is written as the reference SVG (one ``<path>`` per Lottie path, fills and strokes
   from its group) and read back with the project's reader; frame B's segments are scrambled
   as every ground-truth case (:func:`~.groundtruth_build.scramble`: paths shuffled, some
   reversed, some split, some under a ``transform=``) and read back too.

The case knows, per reference curve, its layer (the true part), its control points at B
(``true_curves``) and at the middle frame (``half_curves``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..config import DEFAULT_CONFIG, Config
from ..drawing import Drawing
from ..geometry import Array, bezier_points
from .groundtruth import _read_back
from .groundtruth_build import scramble, svg_document

IntArray = NDArray[np.int64]


@dataclass(frozen=True, eq=False)
class LottieCase:
    """Two frames of a Lottie animation and the true motion between them.

    Attributes
    ----------
    name : str
        ``file@A-B``.
    frames : (3,) float64
        Frames A (reference), B (deformed) and the middle one.
    reference : Drawing
        Frame A as read back from :attr:`reference_svg`.
    reference_svg : bytes
    layers : tuple of str
        Name of each part (a Lottie layer, ``comp/layer`` inside precompositions).
    parts : (n,) int64
        The layer of each reference curve.
    true_curves : (n, 4, 2) float64
        Every reference curve's control points at frame B.
    half_curves : (n, 4, 2) float64
        The same at the middle frame (the designer's in-between).
    layer_motion : (P, 2, 3) float64
        Each layer's world transform at B composed with the inverse of its transform at A
        (its true motion; affine, rigid when the layer is not scaled).
    deformed : Drawing
        Frame B, scrambled, read back.
    deformed_svg : bytes
    origin_curve : (m,) int64
        For each deformed curve, the reference curve it is (a piece of).
    origin_t : (m, 2) float64
        Reference parameters at the deformed curve's two ends.
    """

    name: str
    frames: Array
    reference: Drawing
    reference_svg: bytes
    layers: tuple[str, ...]
    parts: IntArray
    true_curves: Array
    half_curves: Array
    layer_motion: Array
    deformed: Drawing
    deformed_svg: bytes
    origin_curve: IntArray
    origin_t: Array

    @property
    def n_parts(self) -> int:
        """Number of layers ``P`` with curves in the drawing."""
        return len(self.layers)

    def true_points(self, curve: IntArray, t: Array, s: float = 1.0) -> Array:
        """Exact positions ``(N, 2)`` of reference points ``(curve, t)`` at B (``s = 1``), the
        middle frame (``s = 0.5``) or A (``s = 0``)."""
        curves = {0.0: self.reference.curves, 0.5: self.half_curves, 1.0: self.true_curves}[s]
        curve = np.asarray(curve, dtype=np.int64).reshape(-1)
        return bezier_points(curves[curve], np.asarray(t, dtype=np.float64).reshape(-1, 1))[:, 0]

    def true_parts(self, curve: IntArray) -> IntArray:
        """The layer ``(N,)`` of points on the given reference curves."""
        return self.parts[np.asarray(curve, dtype=np.int64)]


# -- evaluating an animation -------------------------------------------------------------


def _matrix(tm: Any) -> Array:
    """A ``lottie`` TransformMatrix (row vectors) as a ``(3, 3)`` column-vector matrix."""
    return np.array([[tm.a, tm.c, tm.tx], [tm.b, tm.d, tm.ty], [0.0, 0.0, 1.0]])


def _bezier_cubics(bez: Any) -> Array:
    """Cubic segments ``(k, 4, 2)`` of a ``lottie`` Bezier (relative tangents)."""
    v = np.array([[p.x, p.y] for p in bez.vertices], dtype=np.float64).reshape(-1, 2)
    i = np.array([[p.x, p.y] for p in bez.in_tangents], dtype=np.float64).reshape(-1, 2)
    o = np.array([[p.x, p.y] for p in bez.out_tangents], dtype=np.float64).reshape(-1, 2)
    k = v.shape[0]
    if k < 2:
        return np.zeros((0, 4, 2))
    a = np.arange(k if bez.closed else k - 1)
    b = (a + 1) % k
    return np.stack([v[a], v[a] + o[a], v[b] + i[b], v[b]], 1)


def _shape_cubics(shape: Any, frame: float) -> Array | None:
    """The cubics of one drawable shape item at ``frame`` (its own coordinates)."""
    from lottie.objects import shapes as ls

    if isinstance(shape, ls.Path):
        return _bezier_cubics(shape.shape.get_value(frame))
    if isinstance(shape, (ls.Ellipse, ls.Rect, ls.Star)):
        path = shape.to_bezier()
        return _bezier_cubics(path.shape.get_value(frame))
    return None


def _colour(item: Any, frame: float) -> str:
    c = item.color.get_value(frame)
    rgb = [int(round(255 * min(max(float(x), 0.0), 1.0))) for x in list(c)[:3]]
    return "#{:02x}{:02x}{:02x}".format(*rgb)


def _walk_shapes(items: list, world: dict[float, Array], frames: tuple[float, ...],
                 out: list[tuple[dict[float, Array], str]]) -> None:
    """Collect ``(cubics per frame, style)`` of every drawable item under ``items``."""
    from lottie.objects import shapes as ls

    fill = next((s for s in items if isinstance(s, ls.Fill) and not s.hidden), None)
    stroke = next((s for s in items if isinstance(s, ls.Stroke) and not s.hidden), None)
    style = 'fill="none"'
    if fill is not None:
        style = f'fill="{_colour(fill, frames[0])}"'
    if stroke is not None:
        width = float(stroke.width.get_value(frames[0]))
        style += f' stroke="{_colour(stroke, frames[0])}" stroke-width="{width:.3g}"'
    elif fill is None:
        style += ' stroke="#000000"'
    for item in reversed(items):  # Lottie paints the first item on top
        if getattr(item, "hidden", False):
            continue
        if isinstance(item, ls.Group):
            inner = {f: world[f] @ _matrix(item.transform.to_matrix(f)) for f in frames}
            _walk_shapes(list(item.shapes), inner, frames, out)
            continue
        per_frame: dict[float, Array] = {}
        for f in frames:
            c = _shape_cubics(item, f)
            if c is None:
                break
            per_frame[f] = c @ world[f][:2, :2].T + world[f][:2, 2]
        else:
            counts = {v.shape[0] for v in per_frame.values()}
            if len(counts) == 1 and per_frame[frames[0]].shape[0] > 0:
                out.append((per_frame, style))


def _layer_world(layer: Any, by_index: dict, frame: float, outer: Array) -> Array:
    """A layer's world matrix ``(3, 3)`` at ``frame``: parents first, then ``outer``."""
    m = _matrix(layer.transform.to_matrix(frame))
    seen = {id(layer)}
    parent = by_index.get(layer.parent_index)
    while parent is not None and id(parent) not in seen:
        seen.add(id(parent))
        m = _matrix(parent.transform.to_matrix(frame)) @ m
        parent = by_index.get(parent.parent_index)
    return outer @ m


def _visible(layer: Any, frame: float) -> bool:
    lo = layer.in_point if layer.in_point is not None else -math.inf
    hi = layer.out_point if layer.out_point is not None else math.inf
    return lo <= frame < hi


def _walk_layers(layers: list, assets: dict, frames: tuple[float, ...],
                 outer: dict[float, Array], prefix: str,
                 out: list[tuple[str, dict[float, Array], str, dict[float, Array]]]) -> None:
    """Collect ``(layer name, cubics per frame, style, world per frame)`` in painting order."""
    from lottie.objects import layers as ll

    by_index = {L.index: L for L in layers if L.index is not None}
    for k, layer in enumerate(reversed(layers)):  # the first layer is on top
        if layer.hidden or layer.matte_target or not all(_visible(layer, f) for f in frames):
            continue
        world = {f: _layer_world(layer, by_index, f, outer[f]) for f in frames}
        name = f"{prefix}{layer.name or 'layer'}#{len(layers) - 1 - k}"
        if isinstance(layer, ll.ShapeLayer):
            found: list[tuple[dict[float, Array], str]] = []
            _walk_shapes(list(layer.shapes), world, frames, found)
            out += [(name, c, s, world) for c, s in found]
        elif isinstance(layer, ll.PreCompLayer) and layer.reference_id in assets:
            inner_frames = tuple(_inner_time(layer, f) for f in frames)
            inner_outer = dict(zip(inner_frames, (world[f] for f in frames), strict=True))
            if len(set(inner_frames)) < len(frames):
                continue  # time frozen inside: a still, nothing to learn
            inner: list = []
            _walk_layers(list(assets[layer.reference_id].layers), assets, inner_frames,
                         inner_outer, name + "/", inner)
            remap = dict(zip(inner_frames, frames, strict=True))
            out += [(n, {remap[f]: v for f, v in c.items()}, s,
                     {remap[f]: v for f, v in w.items()}) for n, c, s, w in inner]


def _inner_time(layer: Any, frame: float) -> float:
    """Time inside a precomposition layer at the outer ``frame``."""
    if layer.time_remapping is not None:
        return float(layer.time_remapping.get_value(frame))  # already in frames of the comp
    stretch = getattr(layer, "time_stretch", None) or 1.0
    return (frame - (layer.start_time or 0.0)) / stretch


def evaluate_frames(path: Path, frames: tuple[float, float, float]
                    ) -> tuple[list[tuple[str, dict[float, Array], str, dict[float, Array]]],
                               tuple[float, float]]:
    """Every drawable path of the animation at ``frames`` and the canvas size.

    Returns
    -------
    paths : list of (layer name, {frame: (k, 4, 2) cubics}, SVG style, {frame: (3, 3) world})
        In painting order (bottom first).
    size : (width, height)
    """
    from lottie.parsers.tgs import parse_tgs

    anim = parse_tgs(str(path))
    assets = {a.id: a for a in (anim.assets or []) if hasattr(a, "layers")}
    identity = {f: np.eye(3) for f in frames}
    out: list = []
    _walk_layers(list(anim.layers), assets, frames, identity, "", out)
    return out, (float(anim.width), float(anim.height))


# -- the case --------------------------------------------------------------------------------


def _path_d(cubics: Array, closed: bool) -> str:
    parts = [f"M{cubics[0, 0, 0]:.6f},{cubics[0, 0, 1]:.6f}"]
    for c in cubics:
        parts.append("C" + " ".join(f"{x:.6f},{y:.6f}" for x, y in c[1:]))
    if closed:
        parts.append("Z")
    return " ".join(parts)


def _closed(cubics: Array) -> bool:
    return bool(np.allclose(cubics[0, 0], cubics[-1, 3], rtol=0.0, atol=1e-6))


def reference_document(paths: list[tuple[Array, str]], size: tuple[float, float]) -> bytes:
    """An SVG of ``(cubics, style)`` paths on a ``size`` canvas (bottom first)."""
    body = "\n".join(f'  <path id="p{k}" {style} d="{_path_d(c, _closed(c))}"/>'
                     for k, (c, style) in enumerate(paths))
    return ('<svg xmlns="http://www.w3.org/2000/svg" '
            f'viewBox="0 0 {size[0]:.3f} {size[1]:.3f}">\n{body}\n</svg>\n').encode()


def _nondegenerate(cubics: dict[float, Array], frame: float, scale: float) -> NDArray[np.bool_]:
    """Segments of non-zero extent at ``frame`` (the reader drops zero-length ones)."""
    c = cubics[frame]
    return np.ptp(c, axis=1).max(1) > 1e-7 * scale


def lottie_case(path: Path, frame_a: float, frame_b: float, *, seed: int = 0,
                reverse_fraction: float = 0.35, split_fraction: float = 0.25,
                transform_fraction: float = 0.3, config: Config = DEFAULT_CONFIG,
                name: str | None = None) -> LottieCase:
    """Frames ``frame_a`` → ``frame_b`` of the Lottie file ``path`` as a case (module
    docstring); ``seed`` drives the scrambling."""
    from ..svg import parse_svg

    mid = 0.5 * (frame_a + frame_b)
    frames = (float(frame_a), float(frame_b), float(mid))
    found, size = evaluate_frames(path, frames)
    scale = max(size)
    names: list[str] = []
    kept: list[tuple[int, dict[float, Array], str]] = []
    for layer, cubics, style, _ in found:
        keep = _nondegenerate(cubics, frames[0], scale) & _nondegenerate(cubics, frames[1], scale)
        if not keep.any():
            continue
        if layer not in names:
            names.append(layer)
        kept.append((names.index(layer), {f: c[keep] for f, c in cubics.items()}, style))
    if not kept:
        raise ValueError(f"{path.name}: no shape is drawn at both frames {frame_a}, {frame_b}")
    ref_svg = reference_document([(c[frames[0]], s) for _, c, s in kept], size)
    reference = parse_svg(ref_svg, source=Path(f"{path.stem}.svg"), config=config)
    ref_curves = np.concatenate([c[frames[0]] for _, c, _ in kept])
    if reference.n_curves != ref_curves.shape[0] or not np.allclose(
            reference.curves, ref_curves, rtol=0.0, atol=1e-5 * scale):
        raise AssertionError(f"{path.name}: reader returned {reference.n_curves} curves for "
                             f"{ref_curves.shape[0]} written")
    parts = np.concatenate([np.full(c[frames[0]].shape[0], p, np.int64) for p, c, _ in kept])
    true_curves = np.concatenate([c[frames[1]] for _, c, _ in kept])
    half_curves = np.concatenate([c[frames[2]] for _, c, _ in kept])
    worlds = {layer: w for layer, _, _, w in found}
    motion = np.stack([(worlds[n][frames[1]] @ np.linalg.inv(worlds[n][frames[0]]))[:2]
                       for n in names])
    rng = np.random.default_rng(seed)
    pieces = scramble(reference, true_curves, rng, reverse_fraction, split_fraction)
    data = svg_document(reference, pieces, rng, transform_fraction)
    deformed, origin_curve, origin_t = _read_back(data, pieces, config)
    return LottieCase(name=name or f"{path.stem}@{frame_a:g}-{frame_b:g}",
                      frames=np.asarray(frames), reference=reference, reference_svg=ref_svg,
                      layers=tuple(names), parts=parts, true_curves=true_curves,
                      half_curves=half_curves, layer_motion=motion, deformed=deformed,
                      deformed_svg=data, origin_curve=origin_curve, origin_t=origin_t)
