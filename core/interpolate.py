"""Stage 13: interpolating handle transforms and linear blend skinning (Algorithm 5, corrected).

The thesis's Algorithm 5 scales each handle's rotation angle and translation by ``t``, so the
rotation is about the document origin and a part's path depends on where the origin happens to
be. DESIGN step 13 corrects it: each handle rotates by ``t·θ`` about its *pivot* ``c`` (its
cluster's centroid in the reference) and the pivot moves by ``t`` of its displacement::

    M_j(t) : x -> R(t θ_j) (x - c_j) + c_j + t (M_j c_j - c_j)

``M_j(0)`` is the identity and ``M_j(1) = M_j``. A handle may also be *mirrored* (determinant
-1): the artist drew the part flipped between the keys. No turn reaches a mirror image, so such
a handle turns over half-way, as a cut-out part is flipped: ``M = R(β) F_α`` with ``F_α`` the
reflection across the part's long axis ``α`` through its pivot, and the in-between is
``R(t β)`` before ``t = 1/2`` and ``R(t β) F_α`` from then on. toonrig goes one step further
for articulated characters: a handle with a parent (``SolveResult.parents``) pivots at its joint
and is interpolated relative to its parent, then composed with it (forward kinematics, see
:mod:`toonrig.core.solver.joints`). Points are then skinned by the per-point linear blend of
the interpolated transforms (Algorithm 5, lines 12-15).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import NDArray

from .geometry import IDENTITY, Array, apply, compose, reflection, rigid, rotation_angle
from .solver.joints import depth_order, relative_motions

#: Easing curves ``t -> s`` with ``s(0) = 0`` and ``s(1) = 1``.
EASINGS: dict[str, Callable[[float], float]] = {
    "linear": lambda t: t,
    "ease-in": lambda t: t * t,
    "ease-out": lambda t: 1.0 - (1.0 - t) * (1.0 - t),
    "ease-in-out": lambda t: t * t * (3.0 - 2.0 * t),
}


def ease(t: float, easing: str = "linear") -> float:
    """Apply an easing curve (one of :data:`EASINGS`) to ``t`` in [0, 1] (clamped).

    Raises
    ------
    ValueError
        For an unknown easing name.
    """
    if easing not in EASINGS:
        raise ValueError(f"unknown easing {easing!r} (choose from {', '.join(EASINGS)})")
    t = min(max(float(t), 0.0), 1.0)
    if t in (0.0, 1.0):
        return t
    return float(EASINGS[easing](t))


def frame_times(inbetweens: int) -> Array:
    """Times ``i / (K + 1)`` for ``i = 0 … K + 1`` (both key frames included).

    Returns
    -------
    (K + 2,) float64
    """
    if inbetweens < 0:
        raise ValueError("the number of in-betweens must be >= 0")
    return np.arange(inbetweens + 2, dtype=np.float64) / (inbetweens + 1)


def interpolate_handles(targets: Array, pivots: Array, t: float,
                        parents: NDArray[np.int64] | None = None,
                        axes: Array | None = None) -> Array:
    """Handle transforms at time ``t`` from the reference pose (identities) to ``targets``.

    Algorithm 5 lines 3-8, corrected as DESIGN step 13: a root handle turns by ``t·θ`` about its
    pivot while the pivot moves by ``t`` of its displacement (independent of the document
    origin). With ``parents`` a child handle is interpolated *relative to its parent* (forward
    kinematics): its motion relative to the parent, ``T_p⁻¹ T_h``, is interpolated the same way
    about the child's pivot (its joint), then composed with the parent's interpolated
    transform, so a limb swings about its joint and stays attached at every in-between.
    A mirrored motion turns by ``t·β`` and flips across ``axes`` (through the pivot) from
    ``t = 1/2`` on (see the module docstring).

    Parameters
    ----------
    targets : (H, 2, 3) float64
        Rigid (or mirrored rigid) transforms reference -> target pose (the solved handles or a
        pose).
    pivots : (H, 2) float64
        Pivot of each handle in the reference frame (a child's joint with its parent).
    t : float
        Time (already eased); 0 gives identities, 1 gives ``targets`` exactly.
    parents : (H,) int64, optional
        Parent of each handle, ``-1`` for a root; ``None``: every handle is a root.
    axes : (H,) float64, optional
        Angle of each handle's flip axis in the reference frame
        (:attr:`toonrig.core.solver.result.SolveResult.axes`); default 0 (horizontal).

    Returns
    -------
    (H, 2, 3) float64
    """
    targets = np.asarray(targets, dtype=np.float64)
    pivots = np.asarray(pivots, dtype=np.float64)
    if t == 0.0:
        return np.broadcast_to(IDENTITY, targets.shape).copy()
    if t == 1.0 or targets.shape[0] == 0:
        return targets.copy()
    if parents is None:
        parents = np.full(targets.shape[0], -1, dtype=np.int64)
    parents = np.asarray(parents, dtype=np.int64)
    relative = relative_motions(targets, parents)
    theta = rotation_angle(relative)
    displacement = apply(relative, pivots) - pivots
    mirrored = np.linalg.det(relative[:, :, :2]) < 0.0
    alpha = np.zeros(targets.shape[0]) if axes is None else np.asarray(axes, dtype=np.float64)
    # R(θ) F = R(θ - 2α) F_α: the turn that is left once the part is flipped across its axis.
    theta = np.where(mirrored, np.angle(np.exp(1j * (theta - 2.0 * alpha))), theta)
    local = rigid(t * theta, t * displacement, pivot=pivots)
    flip = mirrored & (t >= 0.5)
    if flip.any():
        local[flip] = compose(local[flip], reflection(alpha[flip], pivots[flip]))
    out = local.copy()
    for h in depth_order(parents):
        if parents[h] >= 0:
            out[h] = compose(out[parents[h]], local[h])
    return out


def blend(weights: Array, transforms: Array) -> Array:
    """Per-point linear blend of transforms (Algorithm 5 lines 13-14).

    Parameters
    ----------
    weights : (P, H) float64
    transforms : (H, 2, 3) float64

    Returns
    -------
    (P, 2, 3) float64
    """
    return np.einsum("ph,hij->pij", weights, transforms)


def skin(points: Array, weights: Array, transforms: Array) -> Array:
    """Linear blend skinning of points: ``x_p -> Σ_h w_ph (A_h x_p + t_h)``.

    Parameters
    ----------
    points : (P, 2) float64
    weights : (P, H) float64
    transforms : (H, 2, 3) float64

    Returns
    -------
    (P, 2) float64
    """
    points = np.asarray(points, dtype=np.float64)
    return apply(blend(weights, transforms), points)


def inbetween(curves: Array, weights: Array, targets: Array, pivots: Array, t: float,
              easing: str = "linear", axes: Array | None = None) -> Array:
    """The in-between drawing at time ``t`` (Algorithm 5, corrected), skinning control points.

    Parameters
    ----------
    curves : (n, 4, 2) float64
        Reference control points.
    weights : (n, 4, H) float64
        Control-point weights.
    targets : (H, 2, 3) float64
        Transforms of the target pose (reference -> target).
    pivots : (H, 2) float64
    t : float
        Time in [0, 1] before easing.
    easing : str
        One of :data:`EASINGS`.

    Returns
    -------
    (n, 4, 2) float64
        ``curves`` exactly at ``t = 0``; the target pose's skinning at ``t = 1``.
    """
    curves = np.asarray(curves, dtype=np.float64)
    s = ease(t, easing)
    if s == 0.0:
        return curves.copy()
    transforms = interpolate_handles(targets, pivots, s, axes=axes)
    flat_w = np.asarray(weights, dtype=np.float64).reshape(-1, transforms.shape[0])
    return skin(curves.reshape(-1, 2), flat_w, transforms).reshape(curves.shape)
