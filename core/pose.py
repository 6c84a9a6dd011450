"""Posing: one rigid transform per handle, and fast re-skinning of the drawing.

A :class:`Pose` maps the reference frame to a posed frame, one transform per handle (the same
convention as the solved handles, which are themselves a pose). :class:`Skinner` precomputes
everything that does not depend on the pose, so re-skinning on every mouse move is one matrix
product ``(4n, 3H) @ (3H, 2)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .geometry import IDENTITY, Array, apply, compose, rigid
from .interpolate import ease, interpolate_handles
from .solver.joints import descendants


@dataclass(frozen=True, eq=False)
class Pose:
    """One rigid transform per handle, reference -> posed, root user space.

    Attributes
    ----------
    transforms : (H, 2, 3) float64
    """

    transforms: Array

    def __post_init__(self) -> None:
        transforms = np.array(self.transforms, dtype=np.float64)
        if transforms.ndim != 3 or transforms.shape[1:] != (2, 3):
            raise ValueError(f"a pose needs (H, 2, 3) transforms, got {transforms.shape}")
        transforms.setflags(write=False)
        object.__setattr__(self, "transforms", transforms)

    @classmethod
    def identity(cls, n_handles: int) -> Pose:
        """The reference pose: every handle at the identity."""
        return cls(np.broadcast_to(IDENTITY, (n_handles, 2, 3)))

    @property
    def n_handles(self) -> int:
        """Number of handles ``H``."""
        return int(self.transforms.shape[0])

    def is_identity(self, tolerance: float = 0.0) -> bool:
        """Whether every transform equals the identity (within ``tolerance``)."""
        return bool(np.all(np.abs(self.transforms - IDENTITY) <= tolerance))

    def with_transform(self, handle: int, transform: Array) -> Pose:
        """A copy with one handle's transform replaced."""
        transforms = self.transforms.copy()
        transforms[handle] = np.asarray(transform, dtype=np.float64)
        return Pose(transforms)

    def applied(self, handle: int, delta: Array,
                parents: NDArray[np.int64] | None = None) -> Pose:
        """A copy with ``delta`` (2, 3) applied after one handle's transform.

        With ``parents`` (the rig's handle tree) the handle's descendants follow it, as the
        forearm and hand follow a turned upper arm.
        """
        moving = [handle] if parents is None else descendants(parents, handle)
        transforms = self.transforms.copy()
        transforms[moving] = compose(np.asarray(delta, dtype=np.float64), transforms[moving])
        return Pose(transforms)

    def moved(self, handle: int, dx: float, dy: float,
              parents: NDArray[np.int64] | None = None) -> Pose:
        """A copy with one handle (and, with ``parents``, its descendants) moved by (dx, dy)."""
        return self.applied(handle, rigid(0.0, np.array([dx, dy], dtype=np.float64)), parents)

    def rotated(self, handle: int, angle: float, pivot: Array,
                parents: NDArray[np.int64] | None = None) -> Pose:
        """A copy with one handle rotated by ``angle`` (radians) about its posed pivot.

        Parameters
        ----------
        pivot : (2,) float64
            The handle's pivot in the *reference* frame; the rotation is about where the
            current pose puts it, so the pivot stays in place.
        parents : (H,) int64, optional
            The handle tree: descendants turn with the handle about the same point.
        """
        centre = apply(self.transforms[handle], np.asarray(pivot, dtype=np.float64))
        return self.applied(handle, rigid(float(angle), np.zeros(2), pivot=centre), parents)

    def posed_pivots(self, pivots: Array) -> Array:
        """Where this pose puts each handle's pivot ``(H, 2)``."""
        return apply(self.transforms, np.asarray(pivots, dtype=np.float64))

    def at(self, t: float, pivots: Array, easing: str = "linear",
           parents: NDArray[np.int64] | None = None, axes: Array | None = None) -> Pose:
        """The pose at time ``t`` on the way from the reference pose to this one (Alg. 5).

        ``parents`` (the rig's handle tree) interpolates children relative to their parents;
        ``axes`` are the handles' flip axes (for mirrored handles, see ``interpolate_handles``).
        """
        return Pose(interpolate_handles(self.transforms, pivots, ease(t, easing), parents,
                                        axes))


class Skinner:
    """Linear blend skinning of a drawing's control points, precomputed for speed.

    Parameters
    ----------
    curves : (n, 4, 2) float64
        Reference control points.
    weights : (n, 4, H) float64
        Control-point weights (rows sum to 1).

    Notes
    -----
    Posed point ``x' = Σ_h w_h (A_h x + t_h) = K_p · vec(T)`` with ``K_p = w ⊗ [x, y, 1]``, so
    :meth:`skin` is a single ``(4n, 3H) @ (3H, 2)`` product.
    """

    def __init__(self, curves: Array, weights: Array) -> None:
        self.curves = np.asarray(curves, dtype=np.float64)
        weights = np.asarray(weights, dtype=np.float64)
        self.n_handles = int(weights.shape[-1])
        points = self.curves.reshape(-1, 2)
        homogeneous = np.concatenate([points, np.ones((points.shape[0], 1))], 1)  # (P, 3)
        flat = weights.reshape(-1, self.n_handles)  # (P, H)
        self._kernel = np.ascontiguousarray(
            (flat[:, :, None] * homogeneous[:, None, :]).reshape(points.shape[0], -1)
        )

    def skin(self, transforms: Array) -> Array:
        """Control points ``(n, 4, 2)`` posed by per-handle ``transforms`` ``(H, 2, 3)``."""
        transforms = np.asarray(transforms, dtype=np.float64)
        stacked = transforms.transpose(0, 2, 1).reshape(-1, 2)  # (3H, 2)
        return (self._kernel @ stacked).reshape(self.curves.shape)

    def pose(self, pose: Pose) -> Array:
        """Control points ``(n, 4, 2)`` of the drawing in ``pose`` (identity -> unchanged)."""
        if pose.is_identity():
            return self.curves.copy()
        return self.skin(pose.transforms)

    def frame(self, target: Pose | Array, pivots: Array, t: float,
              easing: str = "linear", parents: NDArray[np.int64] | None = None,
              axes: Array | None = None) -> Array:
        """Control points at time ``t`` from the reference pose to ``target`` (timeline)."""
        transforms = target.transforms if isinstance(target, Pose) else np.asarray(target)
        s = ease(t, easing)
        if s == 0.0:
            return self.curves.copy()
        return self.skin(interpolate_handles(transforms, pivots, s, parents, axes))
