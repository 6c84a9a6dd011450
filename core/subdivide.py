"""Posed curves that follow a bend: subdividing a skinned cubic in exports (issue 12).

Skinning moves a cubic's four control points, each by its own blend of the handles
(:func:`~toonrig.core.weights.control_weights`). Where one cubic spans a joint inside a
stroke, the *skinned stroke* — every point of the reference curve blended by the weights of
the samples around it, ``S(u) = Σ_h w_h(u) (A_h x(u) + t_h)`` with ``w(u)`` piecewise linear
in the Bézier parameter through the curve's samples (and the control points' own weights at
its two ends) — bends at the joint, while the cubic through the four skinned control points
can only follow it approximately (a crease at a knee).

For export, each curve whose posed cubic strays from ``S`` by more than
``Config.export_bend_tolerance`` of the drawing's diagonal (at any of a few times of the
motion) is cut into pieces in its parameter, worst piece first, at most
``Config.export_max_pieces`` of them. Each piece is the cubic Hermite interpolant of ``S`` on
its parameter interval: its ends are ``S(a)``, ``S(b)`` and its end tangents ``(b - a) S'/3``,
except at the curve's own two ends, which keep the posed cubic's end points and tangents. So

* the pieces join with one point and one tangent (C1 in the curve's parameter): no kink;
* the curve's ends are where the posed cubic's are, so joints with the neighbouring curves
  stay closed and keep their tangents;
* a curve moved by one handle (or a blend constant along it) is a cubic ``S`` and is never
  cut; a single piece ``[0, 1]`` is exactly the posed cubic.

The cut parameters are chosen once per rig and target (:func:`breakpoints`) and used for
every frame, so the exported frames of a motion have the same path commands at every ``t``
(animated SVG needs that), and each ``t`` stays smooth.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from .geometry import Array, bezier_points, diagonal

if TYPE_CHECKING:
    from .pose import Pose
    from .rig import Rig

#: Parameters where a piece is compared with the skinned stroke (interior of the piece).
_PROBE = np.linspace(0.0, 1.0, 9)[1:-1]
#: Step of the numerical derivative of the skinned stroke (Bézier parameter).
_STEP = 1e-4


def weight_profiles(sample_curve: NDArray[np.int64], sample_t: Array, sample_weights: Array,
                    control_weights: Array) -> list[tuple[Array, Array]]:
    """Knots ``(u (K,), w (K, H))`` of each curve's weight profile ``w(u)``.

    The curve's samples at their parameters, between its first and last control point's
    weights at ``u = 0`` and ``u = 1`` (shared at joints, so ``S`` ends where the posed cubic
    does).

    Parameters
    ----------
    sample_curve : (N,) int64
    sample_t : (N,) float64
    sample_weights : (N, H) float64
    control_weights : (n, 4, H) float64
    """
    order = np.lexsort((sample_t, sample_curve))
    curve, t, w = sample_curve[order], sample_t[order], sample_weights[order]
    n = control_weights.shape[0]
    start = np.searchsorted(curve, np.arange(n), side="left")
    stop = np.searchsorted(curve, np.arange(n), side="right")
    out = []
    for c in range(n):
        inner = slice(start[c], stop[c])
        keep = (t[inner] > 0.0) & (t[inner] < 1.0)
        u = np.concatenate([[0.0], t[inner][keep], [1.0]])
        k = np.concatenate([control_weights[c, :1], w[inner][keep], control_weights[c, 3:]])
        out.append((u, k))
    return out


def skinned_stroke(curve: Array, profile: tuple[Array, Array], transforms: Array, u: Array
                   ) -> Array:
    """``S(u)`` of one reference curve ``(4, 2)`` under handle ``transforms`` ``(H, 2, 3)``.

    Returns
    -------
    (M, 2) float64
    """
    knots, kw = profile
    x = bezier_points(curve[None], np.asarray(u, dtype=np.float64)[None, :])[0]  # (M, 2)
    w = np.stack([np.interp(u, knots, kw[:, h]) for h in range(kw.shape[1])], 1)  # (M, H)
    moved = np.einsum("hij,mj->mhi", transforms[:, :, :2], x) + transforms[None, :, :, 2]
    return np.einsum("mh,mhi->mi", w, moved)


def hermite_pieces(curve: Array, profile: tuple[Array, Array], transforms: Array,
                   posed: Array, cuts: Array) -> Array:
    """The pieces ``(k, 4, 2)`` of one posed curve cut at parameters ``cuts`` ``(k + 1,)``.

    ``cuts`` runs from 0 to 1. Piece ``[a, b]`` ends at ``S(a)``, ``S(b)`` with tangents
    ``(b - a) S'(a) / 3`` (Hermite to Bézier); at ``u = 0`` and ``u = 1`` the posed cubic's
    ``posed`` ``(4, 2)`` own ends and tangents are used.
    """
    cuts = np.asarray(cuts, dtype=np.float64)
    ends = skinned_stroke(curve, profile, transforms, cuts)
    lo = np.clip(cuts - _STEP, 0.0, 1.0)
    hi = np.clip(cuts + _STEP, 0.0, 1.0)
    slope = ((skinned_stroke(curve, profile, transforms, hi)
              - skinned_stroke(curve, profile, transforms, lo)) / (hi - lo)[:, None])
    ends[0], ends[-1] = posed[0], posed[3]
    slope[0], slope[-1] = 3.0 * (posed[1] - posed[0]), 3.0 * (posed[3] - posed[2])
    span = np.diff(cuts)[:, None]
    return np.stack([ends[:-1], ends[:-1] + span * slope[:-1] / 3.0,
                     ends[1:] - span * slope[1:] / 3.0, ends[1:]], 1)


def _piece_errors(curve: Array, profile: tuple[Array, Array], transforms: Array,
                  posed: Array, cuts: Array) -> Array:
    """Largest distance ``(k,)`` of each piece from ``S`` at its probe parameters."""
    pieces = hermite_pieces(curve, profile, transforms, posed, cuts)
    a, b = cuts[:-1, None], cuts[1:, None]
    u = a + (b - a) * _PROBE[None, :]  # (k, P)
    drawn = bezier_points(pieces, np.broadcast_to(_PROBE, u.shape))  # (k, P, 2)
    truth = skinned_stroke(curve, profile, transforms, u.ravel()).reshape(drawn.shape)
    return np.linalg.norm(drawn - truth, axis=2).max(1)


def breakpoints(curves: Array, profiles: list[tuple[Array, Array]],
                frames: list[tuple[Array, Array]], tolerance: float, max_pieces: int
                ) -> dict[int, Array]:
    """Cut parameters of every curve that needs more than one piece.

    Parameters
    ----------
    curves : (n, 4, 2) float64
        Reference control points.
    profiles : list of (u, w)
        :func:`weight_profiles`.
    frames : list of ((H, 2, 3), (n, 4, 2))
        Handle transforms and posed control points at the times to check.
    tolerance : float
        Largest distance allowed between a piece and ``S`` (the curves' units).
    max_pieces : int
        Bound on the pieces of one curve.

    Returns
    -------
    dict
        Curve index -> cut parameters ``(k + 1,)`` from 0 to 1, ``k >= 2``; curves that the
        posed cubic follows within ``tolerance`` are absent.
    """
    out: dict[int, Array] = {}
    if max_pieces < 2 or not frames:
        return out
    for c in range(curves.shape[0]):
        knots, kw = profiles[c]
        varying = np.ptp(kw, axis=0).max(initial=0.0) > 1e-9
        if not varying:
            continue  # one blend along the whole curve: S is the posed cubic itself
        cuts = np.array([0.0, 1.0])
        while True:
            err = np.max([_piece_errors(curves[c], profiles[c], m, posed[c], cuts)
                          for m, posed in frames], axis=0)
            worst = int(np.argmax(err))
            if err[worst] <= tolerance or cuts.size - 1 >= max_pieces:
                break
            cuts = np.insert(cuts, worst + 1, 0.5 * (cuts[worst] + cuts[worst + 1]))
        if cuts.size > 2:
            out[c] = cuts
    return out


def subdivided(curves: Array, profiles: list[tuple[Array, Array]], transforms: Array,
               posed: Array, cuts: dict[int, Array]) -> dict[int, Array]:
    """The pieces ``(k, 4, 2)`` of each cut curve in one frame (:func:`hermite_pieces`)."""
    return {c: hermite_pieces(curves[c], profiles[c], transforms, posed[c], u)
            for c, u in cuts.items()}


def tolerance_of(curves: Array, fraction: float) -> float:
    """``fraction`` of the drawing's diagonal (root user units)."""
    return fraction * diagonal(curves)


#: Times within each segment of the motion at which :func:`bend_cuts` checks the posed curves.
CHECK_TIMES = (0.25, 0.5, 0.75, 1.0)


def _profiles(rig: Rig) -> list[tuple[Array, Array]]:
    s = rig.result.ref_samples
    return weight_profiles(s.curve, s.t, rig.weights, rig.control_weights)


def bend_cuts(rig: Rig, easing: str | None = None, target: Pose | None = None,
              loop: bool | None = None) -> dict[int, Array]:
    """Where to cut each posed curve of a motion so it follows its bend (:func:`breakpoints`).

    Checked at :data:`CHECK_TIMES` of every segment of the timeline (of the one segment to
    ``target``) with ``Config.export_bend_tolerance`` of the diagonal and at most
    ``Config.export_max_pieces`` pieces per curve; ``{}`` when ``export_max_pieces`` is 1 or
    the rig has fewer than two handles.
    """
    config = rig.config
    if config.export_max_pieces < 2 or rig.n_handles < 2:
        return {}
    curves = rig.reference.curves
    segments = 1 if target is not None else max(int(rig.t_max(loop)), 1)
    times = [k + t for k in range(segments) for t in CHECK_TIMES]
    frames = [(rig.transforms_at(t, easing, target, loop), rig.frame(t, easing, target, loop))
              for t in times]
    return breakpoints(curves, _profiles(rig), frames,
                       tolerance_of(curves, config.export_bend_tolerance),
                       config.export_max_pieces)


def frame_pieces(rig: Rig, cuts: dict[int, Array], t: float, easing: str | None = None,
                 target: Pose | None = None, posed: Array | None = None,
                 loop: bool | None = None) -> dict[int, Array]:
    """The pieces of the cut curves in the frame at ``t`` (root user space).

    ``posed`` is ``rig.frame(t, easing, target, loop)`` if already computed.
    """
    if not cuts:
        return {}
    posed = rig.frame(t, easing, target, loop) if posed is None else posed
    return subdivided(rig.reference.curves, _profiles(rig),
                      rig.transforms_at(t, easing, target, loop), posed, cuts)
