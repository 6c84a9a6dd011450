"""The frames of one animation, and the one function that writes them in an animation format.

:func:`animation_frames` samples a rig's in-betweens (``t = i / (K + 1)``, the same frames as
``toonrig export --format svg``) with everything an animation format needs besides the
control points: the camera of every frame, each handle's transform (absolute and relative to
its parent handle), and which drawn elements move purely rigidly with one handle.
:func:`write_animation` turns those frames into one file, dispatching to one module per format
(:mod:`toonrig.core.export_lottie`, :mod:`toonrig.core.export_animsvg`). The CLI, the app's
export dialog and batch all call it. See ``docs/cli.md`` ("Animations").

Time is counted in frames: frame ``i`` is shown from ``i / fps`` seconds on, and the whole
animation lasts ``duration`` frames. ``loop`` and ``once`` play the in-betweens forward (the
last frame held one frame, as in the GIF); ``bounce`` plays them forward and back, so it loops
without a jump (its last frame is the first again, reached at ``duration``).
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from .atomic import atomic_write_bytes
from .config import Config
from .drawing import Drawing
from .geometry import Array, apply, compose, invert
from .interpolate import ease
from .pose import Pose
from .rig import Rig

#: Formats written by :func:`write_animation` (``toonrig export --format``).
ANIMATION_FORMATS = ("lottie", "animated-svg")
#: How an animation plays: repeat, play once and stop on the last frame, or forward and back.
LOOPS = ("loop", "once", "bounce")
#: File name the CLI and the app give each format inside the output folder.
ANIMATION_NAMES = {"lottie": "animation.json", "animated-svg": "animation.svg"}


@dataclass(frozen=True, eq=False)
class AnimationFrames:
    """Everything an animation file needs, frame by frame (``F`` frames, ``H`` handles).

    Attributes
    ----------
    drawing : Drawing
        The reference key (structure, elements, styles, source document).
    config : Config
    curves : (F, n, 4, 2) float64
        Control points of every frame, root user space.
    times : (F,) float64
        The rig's time ``t`` of every frame (before easing); ``bounce`` runs back to 0.
    viewboxes : (F, 4) float64
        The camera of every frame (``x, y, width, height``), widened to hold the motion.
    grow : (2,) float64
        Factors of the document's ``width``/``height`` that go with the widened camera.
    transforms : (F, H, 2, 3) float64
        Each handle's transform reference -> frame.
    local : (F, H, 2, 3) float64
        Each handle's transform relative to its parent handle (the absolute one for roots).
    pivots : (H, 2) float64
    parents : (H,) int64
        Parent handle, ``-1`` for a root.
    element_handle : (E,) int64
        The handle an element moves with rigidly in every frame, ``-1`` where skinning bends it.
    easing : str
    fps : float
    loop : str
        One of :data:`LOOPS`.
    duration : int
        Frames the animation lasts (``F`` for loop/once, ``F - 1`` for bounce).
    size : (2,) int
        Pixel size of the picture (``width, height``) for formats that need one.
    """

    drawing: Drawing
    config: Config
    curves: Array
    times: Array
    viewboxes: Array
    grow: Array
    transforms: Array
    local: Array
    pivots: Array
    parents: NDArray[np.int64]
    element_handle: NDArray[np.int64]
    easing: str
    fps: float
    loop: str
    duration: int
    size: tuple[int, int]

    @property
    def n_frames(self) -> int:
        """Number of frames ``F``."""
        return int(self.curves.shape[0])

    @property
    def sweeps(self) -> list[tuple[int, int]]:
        """``(first, last)`` frame of each monotone run of ``times`` (one, two for bounce)."""
        if self.loop == "bounce" and self.n_frames > 2:
            turn = (self.n_frames - 1) // 2
            return [(0, turn), (turn, self.n_frames - 1)]
        return [(0, self.n_frames - 1)]

    def camera(self, frame: int) -> Array:
        """The ``(2, 3)`` map root user space -> picture pixels of one frame.

        The frame's viewBox is fitted into :attr:`size` as SVG's default
        ``preserveAspectRatio="xMidYMid meet"`` does.
        """
        x, y, w, h = (float(v) for v in self.viewboxes[frame])
        width, height = self.size
        k = min(width / w, height / h)
        ox, oy = (width - k * w) / 2.0, (height - k * h) / 2.0
        return np.array([[k, 0.0, ox - k * x], [0.0, k, oy - k * y]])


def _picture_size(box: Array, size: int | None) -> tuple[int, int]:
    scale = 1.0 if size is None else size / max(float(box[2]), float(box[3]))
    return max(1, round(float(box[2]) * scale)), max(1, round(float(box[3]) * scale))


def rigid_elements(drawing: Drawing, curves: Array, transforms: Array, weights: Array,
                   tolerance: float) -> NDArray[np.int64]:
    """The handle each element follows rigidly in every frame (``-1`` where it bends).

    An element is rigid with its dominant handle ``h`` (largest mean control-point weight)
    when ``M_h(t)`` applied to its reference control points gives every frame's control
    points within ``tolerance`` (root units); a skinned blend of several moving handles
    (a bending elbow) fails that test and is exported as moving vertices instead.

    Parameters
    ----------
    drawing : Drawing
    curves : (F, n, 4, 2) float64
    transforms : (F, H, 2, 3) float64
    weights : (n, 4, H) float64
    tolerance : float

    Returns
    -------
    (E,) int64
    """
    out = np.full(len(drawing.elements), -1, dtype=np.int64)
    if transforms.shape[1] == 0:
        return out
    for e in range(len(drawing.elements)):
        sel = drawing.element_curves(e)
        if sel.size == 0:
            continue
        h = int(weights[sel].mean((0, 1)).argmax())
        moved = np.stack([apply(m[h], drawing.curves[sel]) for m in transforms])
        if float(np.abs(moved - curves[:, sel]).max()) <= tolerance:
            out[e] = h
    return out


def animation_frames(rig: Rig, inbetweens: int | None, easing: str | None = None,
                     target: Pose | None = None, *, fps: float = 12.0, loop: str = "loop",
                     size: int | None = None, cycle: bool | None = None) -> AnimationFrames:
    """Sample a rig's frames for an animation: the same frames as ``toonrig export --format
    svg`` (:func:`toonrig.core.export.export_times`): for two keys ``t = i / (K + 1)``,
    ``i = 0 … K + 1``; for more, every segment's key and in-betweens in order.

    Parameters
    ----------
    rig : Rig
    inbetweens : int or None
        ``K``: frames between two consecutive keys (which are included); ``None``: the rig's
        timing.
    easing : str, optional
        See :data:`toonrig.core.interpolate.EASINGS` (default: each segment's own).
    target : Pose, optional
        An animator's pose at ``t = 1`` (default: the keys' solved poses).
    fps : float
        Frames per second (> 0).
    loop : str
        One of :data:`LOOPS` (how the file plays).
    size : int, optional
        Longer side of the picture in pixels (default: the reference viewBox's own size).
    cycle : bool, optional
        Go from the last key back to the reference (default: the rig's timing).

    Returns
    -------
    AnimationFrames
    """
    from .export import export_times, frame_viewbox, motion_padding

    if loop not in LOOPS:
        raise ValueError(f"unknown loop {loop!r} (choose from {', '.join(LOOPS)})")
    if not fps > 0.0 or fps == float("inf"):
        raise ValueError("the frame rate must be a positive number")
    name = easing if easing is not None else rig.timing.easing(0)
    ease(0.5, name)  # validates the easing name
    times = export_times(rig, inbetweens, target, cycle)
    if loop == "bounce":
        times = np.concatenate([times, times[-2::-1]])
    pad = motion_padding(rig, easing, target, cycle)
    parents = (np.full(rig.n_handles, -1, np.int64) if rig.parents is None
               else np.asarray(rig.parents, np.int64))
    transforms = np.stack([rig.transforms_at(float(t), easing, target, cycle)
                           for t in times]) if rig.n_handles else np.zeros((times.size, 0, 2, 3))
    local = transforms.copy()
    roots = parents < 0
    if (~roots).any():
        local[:, ~roots] = compose(invert(transforms[:, parents[~roots]]),
                                   transforms[:, ~roots])
    curves = np.stack([rig.frame(float(t), easing, target, cycle) for t in times])
    boxes = np.stack([frame_viewbox(rig, float(t), easing, pad, cycle) for t in times])
    plain = frame_viewbox(rig, 0.0, easing, loop=cycle)[2:]
    grow = np.divide(boxes[0, 2:], plain, out=np.ones(2), where=plain > 0)
    diagonal = float(np.hypot(*rig.reference.viewbox[2:])) or 1.0
    handle_of = rigid_elements(rig.reference, curves, transforms, rig.control_weights,
                               rig.config.animation_rigid_tolerance * diagonal)
    duration = times.size - 1 if loop == "bounce" else times.size
    return AnimationFrames(rig.reference, rig.config, curves, times, boxes, grow, transforms,
                           local, np.asarray(rig.pivots, np.float64), parents, handle_of,
                           name, float(fps), loop, int(duration), _picture_size(boxes[0], size))


def animation_bytes(frames: AnimationFrames, fmt: str) -> bytes:
    """Encode the frames in one of :data:`ANIMATION_FORMATS`."""
    if fmt == "lottie":
        from .export_lottie import lottie_bytes

        return lottie_bytes(frames)
    if fmt == "animated-svg":
        from .export_animsvg import animated_svg_bytes

        return animated_svg_bytes(frames)
    raise ValueError(f"unknown animation format {fmt!r} "
                     f"(choose from {', '.join(ANIMATION_FORMATS)})")


def write_animation(frames: AnimationFrames, path: str | os.PathLike[str], fmt: str,
                    progress: Callable[[int, int], None] | None = None, *,
                    inputs: Iterable[str | os.PathLike[str] | None] = ()) -> Path:
    """Write the frames as one animation file, atomically (never a half-written file).

    Never onto the drawing's own file, nor onto any of ``inputs`` (the rig file, say).

    Parameters
    ----------
    frames : AnimationFrames
        From :func:`animation_frames`.
    path : path-like
    fmt : str
        One of :data:`ANIMATION_FORMATS`.
    progress : callable, optional
        ``progress(done, total)``, called once the file is written.
    inputs : iterable of path-like, optional
        Files the output must not be.

    Raises
    ------
    OutputError
        The file cannot be written, or is one of the inputs.
    """
    data = animation_bytes(frames, fmt)
    written = atomic_write_bytes(path, data, inputs=(frames.drawing.source, *inputs))
    if progress is not None:
        progress(frames.n_frames, frames.n_frames)
    return written
