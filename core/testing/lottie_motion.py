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
   layers) becomes cubic segments in document coordinates at frame A, at frame B, half-way in
   the layer parameters and at the middle frame in time;
   a path whose vertex count changes between the frames, a hidden layer, a track-matte source
   and a layer not shown at both keys are left out (modifiers such as trim paths are not
   applied: the whole path is drawn in both frames, so the truth stays exact);
3. frame A is written as the reference SVG (one ``<path>`` per Lottie path, fills and strokes
   from its group) and read back with the project's reader; frame B's segments are scrambled
   as every ground-truth case (:func:`~.groundtruth_build.scramble`: paths shuffled, some
   reversed, some split, some under a ``transform=``) and read back too.

The case knows, per reference curve, its layer (the true part), its control points at B
(``true_curves``), half-way in the layer parameters (``half_curves``: the true in-between of
the two keys) and at the middle frame in time (``mid_curves``).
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
        The same half-way in the rig's parameters: every layer's anchor, position, scale and
        rotation (and every path's vertices) half-way between their values at A and B, composed
        down the layer tree — each part turned by half its turn about its anchor, as an
        animator's in-between of the two keys is (independent of the animation's easing).
    mid_curves : (n, 4, 2) float64
        The same at the frame half-way in *time* (the animation's own in-between: with easing,
        or a motion that goes out and back between A and B, no two-key in-between is it).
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
    mid_curves: Array
    layer_motion: Array
    deformed: Drawing
    deformed_svg: bytes
    origin_curve: IntArray
    origin_t: Array

    @property
    def n_parts(self) -> int:
        """Number of layers ``P`` with curves in the drawing."""
        return len(self.layers)

    def true_points(self, curve: IntArray, t: Array, s: float | str = 1.0) -> Array:
        """Exact positions ``(N, 2)`` of reference points ``(curve, t)`` at B (``s = 1``),
        half-way in the rig's parameters (``s = 0.5``), at A (``s = 0``) or at the middle frame
        in time (``s = "mid"``)."""
        curves = {0.0: self.reference.curves, 0.5: self.half_curves, 1.0: self.true_curves,
                  "mid": self.mid_curves}[s]
        curve = np.asarray(curve, dtype=np.int64).reshape(-1)
        return bezier_points(curves[curve], np.asarray(t, dtype=np.float64).reshape(-1, 1))[:, 0]

    def true_parts(self, curve: IntArray) -> IntArray:
        """The layer ``(N,)`` of points on the given reference curves."""
        return self.parts[np.asarray(curve, dtype=np.int64)]


# -- evaluating an animation -------------------------------------------------------------


#: A time: a frame number, or ``(HALF, a, b)``: every property half-way between its values at
#: frames ``a`` and ``b`` (the rig's own in-between, see :func:`lottie_case`).
HALF = "half"
Time = float | tuple


def _get(prop: Any, time: Time) -> Any:
    """A property's value at ``time`` (a frame, or half-way between two)."""
    if isinstance(time, tuple):
        a, b = _get(prop, time[1]), _get(prop, time[2])
        return (a + b) * 0.5
    return prop.get_value(time)


def _transform_matrix(tr: Any, time: Time) -> Array:
    """A Lottie transform ``(3, 3)`` (column vectors) at ``time``: translate by −anchor,
    scale, skew, rotate (clockwise on screen), translate by the position — the ``lottie``
    package's ``Transform.to_matrix`` order, with the property values from :func:`_get`."""
    anchor = _get(tr.anchor_point, time) if tr.anchor_point else None
    scale = _get(tr.scale, time) if tr.scale else None
    skew = float(_get(tr.skew, time)) if tr.skew else 0.0
    axis = float(_get(tr.skew_axis, time)) if tr.skew_axis else 0.0
    rot = float(_get(tr.rotation, time)) if tr.rotation else 0.0
    pos = _get(tr.position, time) if tr.position else None
    m = np.eye(3)
    if anchor is not None:
        m[:2, 2] = [-float(anchor[0]), -float(anchor[1])]
    if scale is not None:
        m = np.diag([float(scale[0]) / 100.0, float(scale[1]) / 100.0, 1.0]) @ m
    if skew:
        m = _skew(-np.radians(skew), np.radians(axis)) @ m
    c, s_ = np.cos(np.radians(rot)), np.sin(np.radians(rot))
    m = np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]]) @ m
    if pos is not None:
        m = np.array([[1.0, 0.0, float(pos[0])], [0.0, 1.0, float(pos[1])], [0, 0, 1.0]]) @ m
    return m


def _skew(skew: float, axis: float) -> Array:
    """``TransformMatrix.skew_from_axis`` as a column-vector matrix."""
    from lottie.utils.transform import TransformMatrix

    tm = TransformMatrix()
    tm.skew_from_axis(skew, axis)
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


def _shape_cubics(shape: Any, time: Time) -> Array | None:
    """The cubics of one drawable shape item at ``time`` (its own coordinates); ``None`` for
    an item that draws nothing itself (a fill, a modifier)."""
    from lottie.objects import shapes as ls

    if isinstance(time, tuple):
        a, b = _shape_cubics(shape, time[1]), _shape_cubics(shape, time[2])
        if a is None or b is None or a.shape != b.shape:
            return None
        return 0.5 * (a + b)
    if isinstance(shape, ls.Path):
        return _bezier_cubics(shape.shape.get_value(time))
    if isinstance(shape, (ls.Ellipse, ls.Rect, ls.Star)):
        return _bezier_cubics(shape.to_bezier().shape.get_value(time))
    return None


def _colour(item: Any, frame: float) -> str:
    c = item.color.get_value(frame)
    rgb = [int(round(255 * min(max(float(x), 0.0), 1.0))) for x in list(c)[:3]]
    return "#{:02x}{:02x}{:02x}".format(*rgb)


def _walk_shapes(items: list, world: dict, frames: tuple, out: list) -> None:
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
            inner = {f: world[f] @ _transform_matrix(item.transform, f) for f in frames}
            _walk_shapes(list(item.shapes), inner, frames, out)
            continue
        per_frame: dict = {}
        for f in frames:
            c = _shape_cubics(item, f)
            if c is None:
                break
            per_frame[f] = c @ world[f][:2, :2].T + world[f][:2, 2]
        else:
            counts = {v.shape[0] for v in per_frame.values()}
            if len(counts) == 1 and per_frame[frames[0]].shape[0] > 0:
                out.append((per_frame, style))


def _layer_world(layer: Any, by_index: dict, frame: Time, outer: Array) -> Array:
    """A layer's world matrix ``(3, 3)`` at ``frame``: parents first, then ``outer``."""
    m = _transform_matrix(layer.transform, frame)
    seen = {id(layer)}
    parent = by_index.get(layer.parent_index)
    while parent is not None and id(parent) not in seen:
        seen.add(id(parent))
        m = _transform_matrix(parent.transform, frame) @ m
        parent = by_index.get(parent.parent_index)
    return outer @ m


def _visible(layer: Any, frame: Time) -> bool:
    if isinstance(frame, tuple):
        return _visible(layer, frame[1]) and _visible(layer, frame[2])
    lo = layer.in_point if layer.in_point is not None else -math.inf
    hi = layer.out_point if layer.out_point is not None else math.inf
    return lo <= frame < hi


def _walk_layers(layers: list, assets: dict, frames: tuple, outer: dict, prefix: str,
                 out: list) -> None:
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


def _inner_time(layer: Any, frame: Time) -> Time:
    """Time inside a precomposition layer at the outer ``frame``."""
    if isinstance(frame, tuple):
        return (HALF, _inner_time(layer, frame[1]), _inner_time(layer, frame[2]))
    if layer.time_remapping is not None:
        return float(layer.time_remapping.get_value(frame))  # already in frames of the comp
    stretch = getattr(layer, "time_stretch", None) or 1.0
    return (frame - (layer.start_time or 0.0)) / stretch


def evaluate_frames(path: Path, frames: tuple) -> tuple[list, tuple[float, float]]:
    """Every drawable path of the animation at ``frames`` (frame numbers or ``(HALF, a, b)``)
    and the canvas size.

    Returns
    -------
    paths : list of (layer name, {time: (k, 4, 2) cubics}, SVG style, {time: (3, 3) world})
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
    frames = (float(frame_a), float(frame_b), (HALF, float(frame_a), float(frame_b)),
              float(mid))
    found, size = evaluate_frames(path, frames)
    scale = max(size)
    names: list[str] = []
    kept: list[tuple[int, dict[Any, Array], str]] = []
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
    mid_curves = np.concatenate([c[frames[3]] for _, c, _ in kept])
    worlds: dict[str, dict[Any, Array]] = {layer: w for layer, _, _, w in found}
    motion = np.stack([(worlds[n][frames[1]] @ np.linalg.inv(worlds[n][frames[0]]))[:2]
                       for n in names])
    rng = np.random.default_rng(seed)
    pieces = scramble(reference, true_curves, rng, reverse_fraction, split_fraction)
    data = svg_document(reference, pieces, rng, transform_fraction)
    deformed, origin_curve, origin_t = _read_back(data, pieces, config)
    return LottieCase(name=name or f"{path.stem}@{frame_a:g}-{frame_b:g}",
                      frames=np.array([frame_a, frame_b, mid], dtype=np.float64),
                      reference=reference, reference_svg=ref_svg, layers=tuple(names),
                      parts=parts, true_curves=true_curves, half_curves=half_curves,
                      mid_curves=mid_curves, layer_motion=motion, deformed=deformed,
                      deformed_svg=data, origin_curve=origin_curve, origin_t=origin_t)
