"""Stage 10: clusters and re-fitting each handle by Kabsch (thesis 4.7, improved).

The thesis re-fits each cluster from ONE direction, the one whose labelling covers more of the
other frame, and reports (chapter 5, the rabbit's belly) that coverage picks the wrong one. Here
each handle is fitted to the matches of BOTH directions at once — its reference samples matched
forward and its deformed samples matched backward — in a few ICP rounds, so neither direction
has to be trusted alone.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..config import Config
from ..geometry import Array, apply, invert, kabsch, kabsch_mirrored
from .distance import NearestField


def curve_majority(labels: NDArray[np.int64], curve: NDArray[np.int64], n_curves: int
                   ) -> NDArray[np.int64]:
    """Give every sample the most common label among its curve's samples.

    Parameters
    ----------
    labels : (N,) int64
        Label per sample (any non-negative ids).
    curve : (N,) int64
        Curve of each sample.
    """
    if labels.size == 0:
        return labels
    ids, compact = np.unique(labels, return_inverse=True)
    counts = np.zeros((n_curves, ids.size), dtype=np.int64)
    np.add.at(counts, (curve, compact), 1)
    return ids[np.argmax(counts, axis=1)][curve]


def dissolve_small(
    labels: NDArray[np.int64], costs: Array, min_size: int
) -> NDArray[np.int64]:
    """Re-assign the sites of labels used fewer than ``min_size`` times to their cheapest label.

    Parameters
    ----------
    labels : (S,) int64
        Column of ``costs`` chosen per site.
    costs : (S, L) float64
        Data cost of each column at each site.
    """
    counts = np.bincount(labels, minlength=costs.shape[1])
    keep = counts >= min_size
    if keep.all() or not keep.any():
        return labels
    masked = np.where(keep[None, :], costs, np.inf)
    small = ~keep[labels]
    out = labels.copy()
    out[small] = np.argmin(masked[small], axis=1)
    return out


def drop_orphans(labels: NDArray[np.int64], n_ref: int, costs: Array) -> NDArray[np.int64]:
    """Re-assign deformed sites whose label no reference site uses to their cheapest used label.

    A handle seen only in the deformed frame moves nothing of the reference drawing, so it has
    no place in the rig.

    Parameters
    ----------
    labels : (n + m,) int64
        Bidirectional labels, reference sites first.
    n_ref : int
        Number of reference sites ``n``.
    costs : (n + m, L) float64
        Data costs.
    """
    used = np.zeros(costs.shape[1], dtype=bool)
    used[labels[:n_ref]] = True
    orphan = ~used[labels]
    if not orphan.any() or not used.any():
        return labels
    out = labels.copy()
    masked = np.where(used[None, :], costs[orphan], np.inf)
    out[orphan] = np.argmin(masked, axis=1)
    return out


def refit_handle(
    transform: Array,
    ref_points: Array,
    def_points: Array,
    ref_field: NearestField,
    def_field: NearestField,
    config: Config,
) -> Array:
    """Re-fit one handle to its clusters in both frames by symmetric ICP (Algorithm 3 inside).

    Parameters
    ----------
    transform : (2, 3) float64
        Current transform (solver units, reference -> deformed).
    ref_points : (a, 2) float64
        The handle's reference samples.
    def_points : (b, 2) float64
        The handle's deformed samples.

    Returns
    -------
    (2, 3) float64
        The re-fitted transform, mirrored if the input was; the input unchanged when fewer
        than two matches exist (a degenerate fit is a value, not an error).
    """
    current = np.asarray(transform, dtype=np.float64)
    mirrored = bool(np.linalg.det(current[:, :2]) < 0.0)
    for _ in range(config.refit_rounds):
        src, dst = [], []
        if ref_points.shape[0]:
            moved = apply(current, ref_points)
            idx, inside = def_field.nearest(moved)
            near = def_field.points[idx]
            ok = inside & (np.linalg.norm(near - moved, axis=1) < config.data_cost_cap)
            src.append(ref_points[ok])
            dst.append(near[ok])
        if def_points.shape[0]:
            back = apply(invert(current), def_points)
            idx, inside = ref_field.nearest(back)
            near = ref_field.points[idx]
            ok = inside & (np.linalg.norm(near - back, axis=1) < config.data_cost_cap)
            src.append(near[ok])
            dst.append(def_points[ok])
        s = np.concatenate(src) if src else np.zeros((0, 2))
        d = np.concatenate(dst) if dst else np.zeros((0, 2))
        if s.shape[0] < 2:
            break
        current = kabsch_mirrored(s, d) if mirrored else kabsch(s, d)
    return current
