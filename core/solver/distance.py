"""Nearest points on a frame's curves in O(1): a nearest-point grid (for eq. 4.3).

The frame's curves are sampled densely; a grid over the frame stores, per cell, the index of the
nearest dense point (``scipy.ndimage.distance_transform_edt`` with ``return_indices``). A query
looks up its cell and measures the exact distance to that dense point, so distances are to the
*curves* (DESIGN step 5 allows this) with an error below one cell.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from ..geometry import Array, bezier_derivative, bezier_points


@dataclass(frozen=True, eq=False)
class NearestField:
    """Nearest-point lookup for one frame, in solver units.

    Attributes
    ----------
    origin : (2,) float64
        Lower corner of the grid.
    cell : float
        Cell size (units).
    index : (h, w) int32
        Dense-point index nearest to each cell centre.
    points : (P, 2) float64
        Dense points on the curves.
    tangents : (P, 2) float64
        Unit tangents of the dense points.
    sample : (P,) int64
        Nearest *sample* of the frame to each dense point (for correspondences).
    distance : (h, w) float32
        Distance from each cell to the nearest occupied cell (units), for quick scoring.
    """

    origin: Array
    cell: float
    index: NDArray[np.int32]
    points: Array
    tangents: Array
    sample: NDArray[np.int64]
    distance: NDArray[np.float32]

    def cells(self, query: Array) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.bool_]]:
        """Grid row, column and inside-grid mask of query points ``(..., 2)``."""
        h, w = self.index.shape
        cij = np.floor((query - self.origin) / self.cell).astype(np.int64)
        inside = (cij[..., 0] >= 0) & (cij[..., 0] < w) & (cij[..., 1] >= 0) & (cij[..., 1] < h)
        return np.clip(cij[..., 1], 0, h - 1), np.clip(cij[..., 0], 0, w - 1), inside

    def quick_distance(self, query: Array, cap: float) -> Array:
        """Approximate distance (within a cell) to the curves, capped: one lookup per point."""
        row, col, inside = self.cells(query)
        return np.where(inside, np.minimum(self.distance[row, col], cap), cap)

    def nearest(self, query: Array) -> tuple[NDArray[np.int64], NDArray[np.bool_]]:
        """Dense-point index nearest to each query point ``(..., 2)``, and an inside-grid mask."""
        row, col, inside = self.cells(query)
        return self.index[row, col].astype(np.int64), inside


def build_field(
    curves: Array,
    samples_xy: Array,
    margin: float,
    resolution: int,
    max_cells: int,
) -> NearestField:
    """Build the nearest-point grid of one frame.

    Parameters
    ----------
    curves : (n, 4, 2) float64
        The frame's curves in solver units.
    samples_xy : (N, 2) float64
        The frame's samples (each dense point remembers its nearest sample).
    margin : float
        Extra space around the frame's box (beyond it every query costs the cap anyway).
    resolution : int
        Cells along the longer side of the frame's box.
    max_cells : int
        Hard bound on the grid size (memory).
    """
    lo = np.minimum(curves.reshape(-1, 2).min(0), samples_xy.min(0)) - margin
    hi = np.maximum(curves.reshape(-1, 2).max(0), samples_xy.max(0)) + margin
    extent = np.maximum(hi - lo, 1e-9)
    cell = float(extent.max() / resolution)
    shape = np.ceil(extent / cell).astype(np.int64) + 1
    while shape[0] * shape[1] > max_cells:
        cell *= 1.5
        shape = np.ceil(extent / cell).astype(np.int64) + 1
    # Dense points: spacing under half a cell along every curve.
    chord = np.linalg.norm(np.diff(curves, axis=1), axis=-1).sum(1)
    per_curve = np.clip(np.ceil(chord / (0.5 * cell)).astype(np.int64) + 1, 2, 4096)
    curve_of = np.repeat(np.arange(curves.shape[0]), per_curve)
    starts = np.cumsum(per_curve) - per_curve
    t = (np.arange(curve_of.size) - starts[curve_of]) / (per_curve[curve_of] - 1)
    pts = bezier_points(curves[curve_of], t[:, None])[:, 0]
    der = bezier_derivative(curves[curve_of], t[:, None])[:, 0]
    norm = np.linalg.norm(der, axis=1)
    fallback = curves[curve_of, 3] - curves[curve_of, 0]
    der = np.where(norm[:, None] > 1e-12, der, fallback)
    norm = np.linalg.norm(der, axis=1)
    der = np.where(norm[:, None] > 1e-12, der / np.maximum(norm, 1e-300)[:, None], [1.0, 0.0])
    cij = np.floor((pts - lo) / cell).astype(np.int64)
    occupied = np.zeros((shape[1], shape[0]), dtype=bool)
    owner = np.full((shape[1], shape[0]), -1, dtype=np.int64)
    occupied[cij[:, 1], cij[:, 0]] = True
    owner[cij[:, 1], cij[:, 0]] = np.arange(pts.shape[0])
    dist, (iy, ix) = ndimage.distance_transform_edt(~occupied, return_indices=True)
    index = owner[iy, ix].astype(np.int32)
    # Each dense point's nearest sample.
    from scipy.spatial import cKDTree

    _, sample = cKDTree(samples_xy).query(pts)
    return NearestField(
        origin=lo, cell=cell, index=index, points=pts, tangents=der,
        sample=np.asarray(sample, dtype=np.int64),
        distance=(dist * cell).astype(np.float32),
    )


def point_costs(
    field: NearestField,
    query: Array,
    query_tangent: Array,
    cap: float,
    tangent_weight: float,
) -> Array:
    """Robust data cost of query points against a frame (eq. 4.3, extended).

    ``min(cap, |x - q*| + tangent_weight * (1 - |cos(angle(u, u*))|))`` where ``q*`` is the
    nearest point on the frame's curves and ``u*`` its tangent (curve direction is arbitrary,
    hence the absolute value). Points outside the grid cost ``cap``.

    Parameters
    ----------
    query, query_tangent : (..., 2) float64
        Transformed points and their transformed unit tangents.
    """
    idx, inside = field.nearest(query)
    diff = query - field.points[idx]
    dist = np.sqrt((diff * diff).sum(-1))
    cos = np.abs((query_tangent * field.tangents[idx]).sum(-1))
    cost = dist + tangent_weight * (1.0 - cos)
    cost = np.minimum(cost, cap)
    cost[~inside] = cap
    return cost
