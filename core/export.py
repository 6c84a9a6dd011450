"""Stage 14: outputs — in-between SVG frames and the clusters SVG (thesis chapter 5 outputs).

In-between frames are the *reference document itself* with only geometry changed (written by
:func:`toonrig.core.svg.svg_bytes`), so they open in Inkscape as the original does. The clusters
SVG shows each handle's curves in its own colour, reference and deformed frames side by side,
samples as dots. PNG and GIF output is rendered by Qt in :mod:`toonrig.app.render`.

Every export function takes ``progress(done, total)`` and ``cancel() -> bool`` callbacks (both
optional) so the app's export dialog can drive them; each file is written atomically, a set of
frames replaces the folder's old set as a whole (:mod:`toonrig.core.exportset`), and a
cancelled export stops before the next frame and keeps the old set.
"""

from __future__ import annotations

import colorsys
import os
from collections.abc import Callable, Iterator
from dataclasses import replace
from pathlib import Path
from xml.sax.saxutils import escape

import numpy as np
from numpy.typing import NDArray

from .atomic import atomic_write_bytes
from .drawing import Drawing
from .errors import OutputError
from .geometry import Array, apply, bounding_box
from .interpolate import ease, frame_times
from .pose import Pose
from .rig import Rig
from .timeline import sequence_times

Progress = Callable[[int, int], None]
Cancel = Callable[[], bool]

#: Relative sizes in the clusters SVG, as fractions of the drawing's diagonal.
_STROKE, _DOT, _MARGIN = 0.004, 0.006, 0.05


def frame_name(index: int, ext: str, count: int = 0) -> str:
    """``frame_0000.svg`` style names, padded to at least 4 digits and to ``count - 1``'s.

    So the names of one export sort in frame order (``frame_09999`` < ``frame_10000``).
    """
    width = max(4, len(str(max(count - 1, 0))))
    return f"frame_{index:0{width}d}.{ext}"


def prepare_folder(folder: str | os.PathLike[str]) -> Path:
    """Create the output folder (and parents) if needed.

    Raises
    ------
    OutputError
        If it cannot be created or is a file.
    """
    folder = Path(folder)
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except FileExistsError:
        raise OutputError(f"{folder}: is a file, not a folder") from None
    except OSError as exc:
        raise OutputError(f"{folder}: cannot create the folder ({exc.strerror or exc})") from None
    return folder


def export_times(rig: Rig, inbetweens: int | None = None, target: Pose | None = None,
                 loop: bool | None = None) -> Array:
    """Every exported frame's time, in order.

    With ``target`` (an animator's pose): ``t = i / (K + 1)``, ``i = 0 … K + 1``, reference to
    ``target``. Otherwise the whole timeline over the keys, segment by segment
    (:func:`toonrig.core.timeline.sequence_times`): ``inbetweens`` per segment (default: the
    rig's timing), ending on the last key, or with ``loop`` on the last in-between before the
    reference returns. Two keys: ``i / (K + 1)`` as before.
    """
    if target is not None:
        return frame_times(rig.timing.count(0) if inbetweens is None else inbetweens)
    timing = rig.timing if loop is None else replace(rig.timing, loop=loop)
    return sequence_times(rig.n_keys, timing, inbetweens)


def iter_frames(rig: Rig, inbetweens: int | None, easing: str | None = None,
                target: Pose | None = None, loop: bool | None = None
                ) -> Iterator[tuple[int, float, Array]]:
    """``(index, t, curves (n, 4, 2))`` of every frame (:func:`export_times`)."""
    for index, t in enumerate(export_times(rig, inbetweens, target, loop)):
        yield index, float(t), rig.frame(float(t), easing, target, loop)


def frame_viewbox(rig: Rig, t: float, easing: str | None = None,
                  pad: Array | None = None, loop: bool | None = None) -> Array:
    """The camera of the frame at ``t``: key ``k``'s viewBox moving to key ``k + 1``'s.

    Keys are often drawn in different places of their canvases (a sprite sheet's cells,
    say); following the canvas keeps every in-between framed like its keys. ``pad``
    (:func:`motion_padding`) widens it on each side. Two keys: the reference viewBox moving to
    the deformed one over ``t`` in [0, 1].

    Returns
    -------
    (4,) float64
        ``x, y, width, height``.
    """
    k, s = rig.segment(t, loop)
    s = ease(s, rig.timing.easing(k) if easing is None else easing)
    boxes = [d.viewbox for d in rig.drawings] + [rig.reference.viewbox]
    box = (1.0 - s) * boxes[k] + s * boxes[k + 1]
    if pad is None:
        return box
    left, top, right, bottom = (float(v) for v in pad)
    return box + np.array([-left, -top, left + right, top + bottom])


def motion_padding(rig: Rig, easing: str | None = None, target: Pose | None = None,
                   loop: bool | None = None, cuts: dict[int, Array] | None = None) -> Array:
    """How much to widen every frame's camera so that the whole motion stays in the picture.

    A limb swinging between two tightly framed keys (a sprite's arms rising from its sides to
    above its head) reaches out of the canvas mid-way. The padding ``(left, top, right,
    bottom)`` is how far any in-between's control points (at ``config.motion_frames`` times
    per segment) stick out of their camera beyond what the keys themselves do; every frame
    gets the same, so the frames keep one size. Keys that fit their canvases and in-betweens
    that stay inside them give zeros: the frames are framed exactly as the keys. The pieces of
    curves cut to follow a bend (``cuts``, :func:`toonrig.core.subdivide.bend_cuts`) count too.

    Returns
    -------
    (4,) float64
    """
    from .subdivide import frame_pieces

    def overflow(t: float, cut: bool = True) -> Array:
        posed = rig.frame(t, easing, target, loop)
        pieces = (list(frame_pieces(rig, cuts, t, easing, target, posed, loop).values())
                  if cuts and cut else [])
        points = np.concatenate([posed.reshape(-1, 2)] + [p.reshape(-1, 2) for p in pieces])
        x, y, w, h = frame_viewbox(rig, t, easing, loop=loop)
        if points.size == 0:
            return np.zeros(4)
        lo, hi = points.min(0), points.max(0)
        return np.array([x - lo[0], y - lo[1], hi[0] - (x + w), hi[1] - (y + h)])

    segments = 1 if target is not None else int(rig.t_max(loop))
    # the keys as drawn (uncut); the frames as exported (cut)
    keys = np.maximum(np.max([overflow(float(k), False) for k in range(segments + 1)], axis=0),
                      0.0)
    times = np.linspace(0.0, float(segments), (max(rig.config.motion_frames, 2) - 1) * segments
                        + 1)
    worst = np.max([overflow(float(t)) for t in times], axis=0)
    return np.maximum(worst - keys, 0.0)


def frame_document(rig: Rig, curves: Array, t: float, easing: str | None = None,
                   pad: Array | None = None, loop: bool | None = None,
                   cuts: dict[int, Array] | None = None, target: Pose | None = None) -> bytes:
    """The reference document with the frame's curves ``(n, 4, 2)`` and the camera at ``t``.

    With ``pad`` the camera is widened (and the document's ``width``/``height`` with it).
    With ``cuts`` (:func:`toonrig.core.subdivide.bend_cuts` of the same ``easing`` and
    ``target``) the posed curves that cross a bend are written as several cubics.
    """
    from .subdivide import frame_pieces
    from .svg import svg_bytes

    box = frame_viewbox(rig, t, easing, pad, loop)
    plain = frame_viewbox(rig, t, easing, loop=loop)[2:]
    grow = None if pad is None else np.divide(box[2:], plain, out=np.ones(2), where=plain > 0)
    pieces = frame_pieces(rig, cuts, t, easing, target, curves, loop) if cuts else None
    return svg_bytes(rig.reference, curves, rig.config, viewbox=box, grow=grow, pieces=pieces)


def frame_svg(rig: Rig, t: float, easing: str | None = None, target: Pose | None = None,
              loop: bool | None = None) -> bytes:
    """The reference document with the geometry (and camera) of the frame at time ``t``.

    Framed as every exported frame is: widened to hold the whole motion (:func:`motion_padding`).
    """
    from .subdivide import bend_cuts

    cuts = bend_cuts(rig, easing, target, loop)
    pad = motion_padding(rig, easing, target, loop, cuts)
    return frame_document(rig, rig.frame(t, easing, target, loop), t, easing, pad, loop, cuts,
                          target)


def export_svg_frames(rig: Rig, folder: str | os.PathLike[str], inbetweens: int | None,
                      easing: str | None = None, target: Pose | None = None,
                      progress: Progress | None = None,
                      cancel: Cancel | None = None, loop: bool | None = None) -> list[Path]:
    """Write ``frame_0000.svg`` … into ``folder``, every frame of :func:`export_times`.

    Parameters
    ----------
    rig : Rig
    folder : path-like
        Created if missing.
    inbetweens : int or None
        ``K``: frames between two consecutive keys (which are included); ``None``: the rig's
        timing, segment by segment.
    easing : str, optional
        See :data:`toonrig.core.interpolate.EASINGS` (default: each segment's own).
    target : Pose, optional
        An animator's pose at ``t = 1`` (default: the keys' solved poses, all of them).
    progress, cancel : callables, optional
    loop : bool, optional
        Go from the last key back to the reference (default: the rig's timing).

    Returns
    -------
    list of Path
        The frames written (fewer if cancelled).
    """
    return write_frames(rig, folder, inbetweens, lambda data: data, "svg", easing, target,
                        progress, cancel, loop)


def write_frames(rig: Rig, folder: str | os.PathLike[str], inbetweens: int | None,
                 encode: Callable[[bytes], bytes], ext: str, easing: str | None = None,
                 target: Pose | None = None, progress: Progress | None = None,
                 cancel: Cancel | None = None, loop: bool | None = None) -> list[Path]:
    """Write ``frame_NNNN.<ext>``: each frame's SVG document passed through ``encode``.

    Shared by the SVG and PNG exports. The folder ends with one whole set
    (:func:`toonrig.core.exportset.frame_set`): the new frames are staged beside the old ones
    and replace *all* of the old set only once every frame is written; a failure or a cancel
    leaves the old set as it was (a cancel returns ``[]``). The rig's drawings are never
    replaced or removed.
    """
    from .exportset import frame_set
    from .subdivide import bend_cuts

    total = len(export_times(rig, inbetweens, target, loop))
    written: list[Path] = []
    cuts = bend_cuts(rig, easing, target, loop)
    pad = motion_padding(rig, easing, target, loop, cuts)
    with frame_set(folder, ext, tuple(d.source for d in rig.drawings)) as out:
        for index, t, curves in iter_frames(rig, inbetweens, easing, target, loop):
            if cancel is not None and cancel():
                out.abandon()
                return []
            data = encode(frame_document(rig, curves, t, easing, pad, loop, cuts, target))
            written.append(out.write(frame_name(index, ext, total), data))
            if progress is not None:
                progress(index + 1, total)
    return written


def handle_colours(n_handles: int) -> list[str]:
    """Distinct ``#rrggbb`` colours, one per handle (golden-ratio hues)."""
    colours = []
    for h in range(n_handles):
        r, g, b = colorsys.hls_to_rgb((h * 0.618033988749895) % 1.0, 0.45, 0.75)
        colours.append(f"#{int(r * 255):02x}{int(g * 255):02x}{int(b * 255):02x}")
    return colours


def majority_labels(curve_of_sample: NDArray[np.int64], labels: NDArray[np.int64],
                    n_curves: int) -> NDArray[np.int64]:
    """Most frequent label among each curve's samples ``(n,)``; ``-1`` for a curve with none."""
    out = np.full(n_curves, -1, dtype=np.int64)
    ok = labels >= 0
    if not ok.any():
        return out
    n_labels = int(labels[ok].max()) + 1
    counts = np.zeros((n_curves, n_labels), dtype=np.int64)
    np.add.at(counts, (curve_of_sample[ok], labels[ok]), 1)
    has = counts.sum(1) > 0
    out[has] = counts[has].argmax(1)
    return out


def _num(v: float) -> str:
    return f"{v:.6g}"


def _paths(curves: Array, curve_labels: np.ndarray, colours: list[str], width: float) -> list[str]:
    out = []
    for c, label in zip(curves, curve_labels, strict=True):
        colour = colours[label] if label >= 0 else "#999999"
        d = "M{} {} C{} {} {} {} {} {}".format(*(_num(v) for v in c.ravel()))
        out.append(f'<path d="{d}" fill="none" stroke="{colour}" stroke-width="{_num(width)}" '
                   'stroke-linecap="round"/>')
    return out


def _dots(xy: Array, labels: np.ndarray, colours: list[str], radius: float) -> list[str]:
    return [f'<circle cx="{_num(x)}" cy="{_num(y)}" r="{_num(radius)}" '
            f'fill="{colours[lab] if lab >= 0 else "#999999"}"/>'
            for (x, y), lab in zip(xy, labels, strict=True)]


def _pivots(points: Array, colours: list[str], size: float) -> list[str]:
    out = []
    for h, (x, y) in enumerate(points):
        out.append(f'<path d="M{_num(x - size)} {_num(y)}H{_num(x + size)}M{_num(x)} '
                   f'{_num(y - size)}V{_num(y + size)}" stroke="{colours[h]}" '
                   f'stroke-width="{_num(size / 3)}" fill="none"/>')
    return out


def _frame_box(drawing: Drawing, xy: Array) -> Array:
    pts = np.concatenate([drawing.curves.reshape(-1, 2), xy.reshape(-1, 2)])
    box = bounding_box(pts) if pts.size else np.zeros(4)
    pad = _MARGIN * max(float(np.hypot(box[2] - box[0], box[3] - box[1])), 1.0)
    return box + np.array([-pad, -pad, pad, pad])


def clusters_svg(rig: Rig) -> bytes:
    """The clusters picture: each handle's curves and samples in its colour, both frames.

    The reference frame is on the left, the deformed frame to its right; pivots are crosses
    (on the right, where the handles put them).

    Returns
    -------
    bytes
        A standalone SVG document.
    """
    res = rig.result
    colours = (list(rig.colours) if len(rig.colours) == res.n_handles
               else handle_colours(res.n_handles))  # the app's colours when it chose them
    ref_box = _frame_box(rig.reference, res.ref_samples.xy)
    def_box = _frame_box(rig.deformed, res.def_samples.xy)
    diag = max(float(np.hypot(*(ref_box[2:] - ref_box[:2]))), 1e-9)
    width, dot = _STROKE * diag, _DOT * diag
    shift_x = ref_box[2] - def_box[0]
    shift_y = ref_box[1] - def_box[1]
    total_w = (ref_box[2] - ref_box[0]) + (def_box[2] - def_box[0])
    total_h = max(ref_box[3] - ref_box[1], def_box[3] - def_box[1])
    ref_labels = majority_labels(res.ref_samples.curve, res.ref_labels, rig.reference.n_curves)
    def_labels = majority_labels(res.def_samples.curve, res.def_labels, rig.deformed.n_curves)
    parts = [
        '<?xml version="1.0" encoding="UTF-8"?>',
        f'<svg xmlns="http://www.w3.org/2000/svg" viewBox="{_num(ref_box[0])} {_num(ref_box[1])} '
        f'{_num(total_w)} {_num(total_h)}" width="{_num(total_w)}" height="{_num(total_h)}">',
        f"<title>{escape(rig.reference.name)} / {escape(rig.deformed.name)}: "
        f"{res.n_handles} handles</title>",
        f'<rect x="{_num(ref_box[0])}" y="{_num(ref_box[1])}" width="{_num(total_w)}" '
        f'height="{_num(total_h)}" fill="#ffffff"/>',
        f'<line x1="{_num(ref_box[2])}" y1="{_num(ref_box[1])}" x2="{_num(ref_box[2])}" '
        f'y2="{_num(ref_box[1] + total_h)}" stroke="#cccccc" stroke-width="{_num(width / 2)}"/>',
        '<g id="reference">',
        *_paths(rig.reference.curves, ref_labels, colours, width),
        *_dots(res.ref_samples.xy, res.ref_labels, colours, dot),
        *_pivots(res.pivots, colours, 2.5 * dot),
        "</g>",
        f'<g id="deformed" transform="translate({_num(shift_x)} {_num(shift_y)})">',
        *_paths(rig.deformed.curves, def_labels, colours, width),
        *_dots(res.def_samples.xy, res.def_labels, colours, dot),
        *_pivots(apply(res.handles, res.pivots) if res.n_handles else res.pivots, colours,
                 2.5 * dot),
        "</g>",
        "</svg>",
    ]
    return ("\n".join(parts) + "\n").encode("utf-8")


def write_clusters_svg(rig: Rig, path: str | os.PathLike[str]) -> Path:
    """Write :func:`clusters_svg` atomically to ``path`` (never onto the rig's drawings)."""
    return atomic_write_bytes(path, clusters_svg(rig),
                              inputs=tuple(d.source for d in rig.drawings))
