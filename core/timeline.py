"""Time across many keys (issue 14): segments, per-segment timing, and key-to-key in-betweens.

A rig over ``N`` keys (the reference is key 0) has a time ``t`` from 0 to ``N - 1``: ``t = k``
is key ``k`` exactly and ``k < t < k + 1`` lies on *segment* ``k``, from key ``k``'s pose to key
``k + 1``'s. With ``loop`` the rig is a cycle: segment ``N - 1`` runs from the last key back
to the reference, and ``t`` runs up to ``N`` (``t = N`` is the reference again). Two keys are
the ``N = 2`` case: one segment, ``t`` in [0, 1], exactly as before.

Each segment has its own easing and in-between count (:class:`Timing`). Between keys ``a`` and
``b`` (poses ``A``, ``B``: transforms reference -> key) the in-between at eased ``s`` is the
existing interpolation (:func:`toonrig.core.interpolate.interpolate_handles`: pivots, handle
parents, mirrored axes) of the *relative* motion ``D = B A⁻¹`` from key ``a``'s drawing, about
the pivots where ``A`` puts them, applied after ``A``::

    M_h(s) = I_h(D, A c, s) ∘ A_h          M(0) = A,   M(1) = D A = B

Segment 0 starts at the reference (``A`` the identity), so it is exactly the two-key
interpolation. A child handle still swings about its joint (``D_p⁻¹ D_h`` fixes where ``A``
put the joint when the keys keep it), and a handle drawn flipped in one key but not the other
turns over half-way about its long axis as it lies in key ``a``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .geometry import Array, compose, invert, rotation_angle
from .interpolate import EASINGS, ease, interpolate_handles

#: Default in-betweens per segment of a rig's timing (the app's and export's default).
DEFAULT_INBETWEENS = 8


@dataclass(frozen=True)
class Timing:
    """How the keys are played: an easing and an in-between count per segment, and a loop.

    Attributes
    ----------
    easings : tuple of str
        Easing of each segment (:data:`toonrig.core.interpolate.EASINGS`); shorter than the
        number of segments: the missing ones are ``"linear"``.
    inbetweens : tuple of int
        In-betweens of each segment (missing ones: :data:`DEFAULT_INBETWEENS`).
    loop : bool
        The keys form a cycle: the last key goes back to the reference.
    """

    easings: tuple[str, ...] = ()
    inbetweens: tuple[int, ...] = ()
    loop: bool = False

    def __post_init__(self) -> None:
        for name in self.easings:
            if name not in EASINGS:
                raise ValueError(f"unknown easing {name!r} (choose from {', '.join(EASINGS)})")
        if any(int(k) < 0 for k in self.inbetweens):
            raise ValueError("the number of in-betweens must be >= 0")

    @property
    def is_default(self) -> bool:
        """Nothing set: linear segments, no loop (what a version-1 rig file means)."""
        return not self.loop and all(e == "linear" for e in self.easings) and \
            all(k == DEFAULT_INBETWEENS for k in self.inbetweens)

    def easing(self, segment: int) -> str:
        """The easing of ``segment``."""
        return self.easings[segment] if 0 <= segment < len(self.easings) else "linear"

    def count(self, segment: int) -> int:
        """The in-betweens of ``segment``."""
        return int(self.inbetweens[segment]) if 0 <= segment < len(self.inbetweens) \
            else DEFAULT_INBETWEENS

    def to_dict(self) -> dict[str, object]:
        """As stored in the rig file (``"timing"``)."""
        return {"easings": list(self.easings), "inbetweens": [int(k) for k in self.inbetweens],
                "loop": bool(self.loop)}


DEFAULT_TIMING = Timing()


def n_segments(n_keys: int, loop: bool) -> int:
    """Segments of a timeline over ``n_keys`` keys (reference included)."""
    return n_keys if loop else n_keys - 1


def t_max(n_keys: int, loop: bool) -> float:
    """The last time: ``N - 1``, or ``N`` for a cycle (the reference again)."""
    return float(n_segments(n_keys, loop))


def locate(t: float, n_keys: int, loop: bool) -> tuple[int, float]:
    """The segment ``k`` holding time ``t`` and the time ``s`` in [0, 1] within it (uneased).

    ``t`` is clamped to ``[0, t_max]``; a key time ``t = k`` (``k >= 1``) is the end of
    segment ``k - 1`` (``s = 1``), so the key's pose is that segment's end exactly.

    Raises
    ------
    ValueError
        If ``t`` is not a finite number.
    """
    if not math.isfinite(t):
        raise ValueError(f"time must be a finite number, got {t!r}")
    top = t_max(n_keys, loop)
    t = min(max(float(t), 0.0), top)
    if t <= 0.0 or top <= 0.0:
        return 0, 0.0
    k = min(int(math.ceil(t)) - 1, int(top) - 1)
    return k, t - k


def sequence_times(n_keys: int, timing: Timing, inbetweens: int | Sequence[int] | None = None
                   ) -> Array:
    """Every frame's time of a whole export, in order: each segment's key and in-betweens.

    Segment ``k`` with ``K_k`` in-betweens gives ``k + i / (K_k + 1)`` for ``i = 0 … K_k``;
    without a loop the last key ``N - 1`` ends the sequence. A cycle ends on the last
    in-between before the reference comes back, so the frames loop without a repeated frame.
    Two keys, no loop: ``i / (K + 1)``, ``i = 0 … K + 1``, exactly as before.

    Parameters
    ----------
    n_keys : int
    timing : Timing
    inbetweens : int or sequence of int, optional
        Override the timing's counts (one for all segments, or one per segment).

    Returns
    -------
    (F,) float64
    """
    segments = n_segments(n_keys, timing.loop)
    out: list[float] = []
    for k in range(segments):
        if inbetweens is None:
            count = timing.count(k)
        elif isinstance(inbetweens, int):
            count = inbetweens
        else:
            count = int(inbetweens[k]) if k < len(inbetweens) else int(inbetweens[-1])
        if count < 0:
            raise ValueError("the number of in-betweens must be >= 0")
        out.extend(k + np.arange(count + 1, dtype=np.float64) / (count + 1))
    if not timing.loop:
        out.append(float(segments))
    return np.asarray(out, dtype=np.float64)


def _moved_axes(axes: Array, start: Array) -> Array:
    """Angles of the lines at ``axes`` (reference frame) after the transforms ``start``."""
    phi = rotation_angle(start)
    mirrored = np.linalg.det(start[:, :, :2]) < 0.0
    return np.where(mirrored, phi - axes, phi + axes)


def interpolate_between(start: Array, end: Array, pivots: Array, s: float,
                        parents: NDArray[np.int64] | None = None,
                        axes: Array | None = None) -> Array:
    """Handle transforms at eased time ``s`` from the pose ``start`` to the pose ``end``.

    See the module docstring; with ``start`` the identities this is exactly
    :func:`~toonrig.core.interpolate.interpolate_handles` of ``end``.

    Parameters
    ----------
    start, end : (H, 2, 3) float64
        Transforms reference -> key ``a`` and reference -> key ``b``.
    pivots : (H, 2) float64
        Pivots in the reference frame.
    s : float
        Eased time in [0, 1]; 0 gives ``start`` exactly, 1 gives ``end`` exactly.
    parents : (H,) int64, optional
    axes : (H,) float64, optional
        Flip axes in the reference frame.

    Returns
    -------
    (H, 2, 3) float64
    """
    start = np.asarray(start, dtype=np.float64)
    end = np.asarray(end, dtype=np.float64)
    if s <= 0.0:
        return start.copy()
    if s >= 1.0:
        return end.copy()
    if start.shape[0] == 0 or np.array_equal(start, np.broadcast_to(np.eye(2, 3), start.shape)):
        return interpolate_handles(end, pivots, s, parents, axes)
    motion = compose(end, invert(start))  # key a -> key b
    moved_pivots = np.einsum("hij,hj->hi", start[:, :, :2], pivots) + start[:, :, 2]
    axes = np.zeros(start.shape[0]) if axes is None else np.asarray(axes, dtype=np.float64)
    step = interpolate_handles(motion, moved_pivots, s, parents, _moved_axes(axes, start))
    return compose(step, start)


def ease_in_segment(s: float, timing: Timing, segment: int, easing: str | None) -> float:
    """``s`` eased by ``easing`` (one for every segment), else by the segment's own easing."""
    return ease(s, timing.easing(segment) if easing is None else easing)
