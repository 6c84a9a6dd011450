"""Small vectorised geometry: 2x3 affine transforms, Kabsch fits, cubic Bézier evaluation.

Conventions (used across toonrig)
---------------------------------
* A transform is a ``(2, 3)`` float64 matrix ``[[a, b, tx], [c, d, ty]]`` acting as
  ``x -> A @ x + t``; a stack of ``H`` transforms is ``(H, 2, 3)``.
* A cubic Bézier curve is ``(4, 2)`` control points; ``n`` curves are ``(n, 4, 2)``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]

IDENTITY: Array = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])


def apply(transform: Array, points: Array) -> Array:
    """Apply one transform ``(2, 3)`` to points ``(..., 2)``, or ``(n, 2, 3)`` to ``(n, 2)``.

    Returns
    -------
    (..., 2) float64
    """
    transform = np.asarray(transform, dtype=np.float64)
    points = np.asarray(points, dtype=np.float64)
    if transform.ndim == 2:
        return points @ transform[:, :2].T + transform[:, 2]
    return np.einsum("nij,nj->ni", transform[:, :, :2], points) + transform[:, :, 2]


def compose(outer: Array, inner: Array) -> Array:
    """The transform ``outer ∘ inner`` (apply ``inner`` first); broadcasts over stacks."""
    outer = np.asarray(outer, dtype=np.float64)
    inner = np.asarray(inner, dtype=np.float64)
    lin = outer[..., :, :2] @ inner[..., :, :2]
    trans = (outer[..., :, :2] @ inner[..., :, 2:3])[..., 0] + outer[..., :, 2]
    return np.concatenate([lin, trans[..., None]], axis=-1)


def invert(transform: Array) -> Array:
    """Inverse of an invertible affine transform ``(..., 2, 3)``."""
    transform = np.asarray(transform, dtype=np.float64)
    lin_inv = np.linalg.inv(transform[..., :, :2])
    trans = -(lin_inv @ transform[..., :, 2:3])[..., 0]
    return np.concatenate([lin_inv, trans[..., None]], axis=-1)


def rigid(angle: float | Array, translation: Array, pivot: Array | None = None) -> Array:
    """Rotation by ``angle`` (radians, counter-clockwise in y-up terms) then translation.

    With ``pivot``, the rotation is about the pivot: ``x -> R (x - c) + c + translation``.
    Broadcasts: ``angle`` of shape ``(H,)`` and ``translation`` ``(H, 2)`` give ``(H, 2, 3)``.
    """
    angle = np.asarray(angle, dtype=np.float64)
    translation = np.asarray(translation, dtype=np.float64)
    cos, sin = np.cos(angle), np.sin(angle)
    lin = np.stack([np.stack([cos, -sin], -1), np.stack([sin, cos], -1)], -2)
    trans = translation
    if pivot is not None:
        pivot = np.asarray(pivot, dtype=np.float64)
        trans = trans + pivot - (lin @ pivot[..., None])[..., 0]
    trans = np.broadcast_to(trans, lin.shape[:-2] + (2,))
    return np.concatenate([lin, trans[..., None]], axis=-1)


def reflection(angle: Array, pivot: Array) -> Array:
    """Reflections ``(..., 2, 3)`` across the lines through ``pivot`` at ``angle`` (radians)."""
    angle = np.asarray(angle, dtype=np.float64)
    pivot = np.asarray(pivot, dtype=np.float64)
    cos, sin = np.cos(2.0 * angle), np.sin(2.0 * angle)
    lin = np.stack([np.stack([cos, sin], -1), np.stack([sin, -cos], -1)], -2)
    trans = pivot - (lin @ pivot[..., None])[..., 0]
    return np.concatenate([lin, trans[..., None]], axis=-1)


def rotation_angle(transform: Array) -> Array:
    """Rotation angle (radians) of the linear part of rigid transforms ``(..., 2, 3)``."""
    transform = np.asarray(transform, dtype=np.float64)
    return np.arctan2(transform[..., 1, 0], transform[..., 0, 0])


def kabsch(source: Array, target: Array, weights: Array | None = None) -> Array:
    """Best rigid transform (rotation + translation, no reflection) mapping source to target.

    Algorithm 3 of the thesis (SVD of the cross-covariance), batched in closed form for 2D:
    the optimal angle is ``atan2(Σ w (x × y), Σ w (x · y))`` of the centred point sets.

    Parameters
    ----------
    source, target : (..., k, 2) float64
        Corresponding point sets; leading dimensions are a batch.
    weights : (..., k) float64, optional
        Non-negative point weights.

    Returns
    -------
    (..., 2, 3) float64
    """
    source = np.asarray(source, dtype=np.float64)
    target = np.asarray(target, dtype=np.float64)
    if weights is None:
        weights = np.ones(source.shape[:-1])
    weights = np.asarray(weights, dtype=np.float64)
    total = np.maximum(weights.sum(-1, keepdims=True), 1e-300)
    w = weights / total
    src_c = (w[..., None] * source).sum(-2)
    dst_c = (w[..., None] * target).sum(-2)
    x = source - src_c[..., None, :]
    y = target - dst_c[..., None, :]
    dot = (w * (x * y).sum(-1)).sum(-1)
    cross = (w * (x[..., 0] * y[..., 1] - x[..., 1] * y[..., 0])).sum(-1)
    angle = np.arctan2(cross, dot)
    cos, sin = np.cos(angle), np.sin(angle)
    lin = np.stack([np.stack([cos, -sin], -1), np.stack([sin, cos], -1)], -2)
    trans = dst_c - (lin @ src_c[..., None])[..., 0]
    return np.concatenate([lin, trans[..., None]], axis=-1)


def kabsch_mirrored(source: Array, target: Array, weights: Array | None = None) -> Array:
    """Best mirrored rigid transform ``x -> R F x + t`` (``F = diag(1, -1)``), like :func:`kabsch`.

    Returns
    -------
    (..., 2, 3) float64
        Linear parts with determinant -1.
    """
    flip = np.array([1.0, -1.0])
    out = kabsch(np.asarray(source, dtype=np.float64) * flip, target, weights)
    out[..., :, 1] *= -1.0
    return out


def bezier_points(curves: Array, t: Array) -> Array:
    """Points of cubic Béziers ``(n, 4, 2)`` at parameters ``t`` ``(n, k)`` -> ``(n, k, 2)``."""
    curves = np.asarray(curves, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)[..., None]
    s = 1.0 - t
    p0, p1, p2, p3 = (curves[:, i][:, None, :] for i in range(4))
    return s**3 * p0 + 3 * s * s * t * p1 + 3 * s * t * t * p2 + t**3 * p3


def bezier_derivative(curves: Array, t: Array) -> Array:
    """First derivative of cubic Béziers ``(n, 4, 2)`` at ``t`` ``(n, k)`` -> ``(n, k, 2)``."""
    curves = np.asarray(curves, dtype=np.float64)
    t = np.asarray(t, dtype=np.float64)[..., None]
    s = 1.0 - t
    d0 = (curves[:, 1] - curves[:, 0])[:, None, :]
    d1 = (curves[:, 2] - curves[:, 1])[:, None, :]
    d2 = (curves[:, 3] - curves[:, 2])[:, None, :]
    return 3 * (s * s * d0 + 2 * s * t * d1 + t * t * d2)


def bounding_box(points: Array) -> Array:
    """``[xmin, ymin, xmax, ymax]`` of points ``(..., 2)``."""
    flat = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    return np.concatenate([flat.min(0), flat.max(0)])


def diagonal(points: Array) -> float:
    """Length of the bounding-box diagonal of points ``(..., 2)`` (0 for a single point)."""
    box = bounding_box(points)
    return float(np.hypot(box[2] - box[0], box[3] - box[1]))
