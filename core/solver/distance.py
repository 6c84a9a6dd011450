"""Nearest points on a frame's curves in O(1): a nearest-point grid (for eq. 4.3).

The frame's curves are sampled densely; a grid over the frame stores, per cell, the index of the
nearest dense point (``scipy.ndimage.distance_transform_edt`` with ``return_indices``). A query
looks up its cell and measures the exact distance to that dense point, so distances are to the
*curves* (DESIGN step 5 allows this) with an error below one cell.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from dataclasses import field as dataclass_field

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage
from scipy.spatial import cKDTree

from ..config import Config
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
    context_sample : (P,) int64
        Nearest sample *on the dense point's own curve*, whose shape context scores a match
        there (where curves overlap, the nearest sample overall may be another curve's).
    distance : (h, w) float32
        Distance from each cell to the nearest occupied cell (units), for quick scoring.
    descriptors : (2 N, D) float32
        Local shape context of each of the frame's ``N`` samples (:func:`shape_contexts`): rows
        ``0..N-1`` seen along the sample's tangent, rows ``N..2N-1`` with the tangent reversed.
    tables : dict
        Memo of :func:`context_table` by query contexts (the same few query sets are scored
        against a frame in every iteration).
    overlaps : tuple of ((h, w) int32, (h, w) float32)
        Per further curve (``Config.overlap_owners - 1`` of them): each cell's nearest dense
        point on a curve other than ``index``'s and the earlier overlaps' (``index``'s own
        where there is none), and its distance (units) from the cell centre.
    """

    origin: Array
    cell: float
    index: NDArray[np.int32]
    points: Array
    tangents: Array
    sample: NDArray[np.int64]
    context_sample: NDArray[np.int64]
    distance: NDArray[np.float32]
    descriptors: NDArray[np.float32]
    tables: dict[bytes, NDArray[np.float32]] = dataclass_field(default_factory=dict, repr=False)
    overlaps: tuple[tuple[NDArray[np.int32], NDArray[np.float32]], ...] = ()

    def overlap_views(self) -> list[NearestField]:
        """The field once per other curve of each cell (``Config.overlap_owners``): the same
        points and contexts (and memo of context tables), ``index`` and ``distance`` of the
        cell's nearest point on its second, third... curve."""
        return [replace(self, index=index, distance=distance, overlaps=(), tables=self.tables)
                for index, distance in self.overlaps]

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


def dense_points(curves: Array, spacing: float) -> tuple[Array, Array, NDArray[np.int64]]:
    """Points every ``spacing`` or less along every curve, with unit tangents.

    Returns
    -------
    points, tangents : (P, 2) float64
    curve : (P,) int64
        The curve of each point.
    """
    chord = np.linalg.norm(np.diff(curves, axis=1), axis=-1).sum(1)
    per_curve = np.clip(np.ceil(chord / spacing).astype(np.int64) + 1, 2, 4096)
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
    return pts, der, curve_of


def context_points(curves: Array, spacing: float) -> tuple[Array, NDArray[np.int64]]:
    """Points about every ``spacing`` along every curve, for rigid shape contexts.

    Each curve is cut into ``ceil(chord / spacing)`` equal parameter spans (at least one) and
    gives the middle of each: no point is shared by two curves that meet end to end (a joint
    of short curves is not counted twice), and the points move rigidly with the curves.

    Parameters
    ----------
    curves : (n, 4, 2) float64
    spacing : float

    Returns
    -------
    points : (P, 2) float64
    curve : (P,) int64
        The curve of each point.
    """
    chord = np.linalg.norm(np.diff(curves, axis=1), axis=-1).sum(1)
    per_curve = np.clip(np.ceil(chord / spacing).astype(np.int64), 1, 4096)
    curve_of = np.repeat(np.arange(curves.shape[0]), per_curve)
    starts = np.cumsum(per_curve) - per_curve
    t = (np.arange(curve_of.size) - starts[curve_of] + 0.5) / per_curve[curve_of]
    return bezier_points(curves[curve_of], t[:, None])[:, 0], curve_of


def shape_contexts(xy: Array, tangent: Array, dense: Array, config: Config,
                   sample_stroke: NDArray[np.int64] | None = None,
                   dense_stroke: NDArray[np.int64] | None = None) -> NDArray[np.float32]:
    """Rotation-invariant local shape contexts, straight and with the tangent reversed.

    For each sample, the share of the nearby curve length (dense points within
    ``descriptor_radius``) in each of ``descriptor_rings`` x ``descriptor_sectors`` log-polar
    bins of the sample's tangent frame. Dense points are uniform in arc length, so the
    histogram does not depend on how the curves were cut or sampled. Reversing the tangent turns
    every sector by half a circle. With strokes given (connected components of the neighbour
    graph), only the sample's own stroke counts: the context then moves rigidly with a limb,
    and a forearm raised away from the torso still looks like the forearm that hung beside it.

    Returns
    -------
    (2 N, rings * sectors) float32
    """
    rings, sectors = config.descriptor_rings, config.descriptor_sectors
    radius = config.descriptor_radius
    n = xy.shape[0]
    stride = context_stride(xy, dense, radius, config.context_pair_budget,
                            *((sample_stroke, dense_stroke) if config.rigid_contexts else ()))
    if stride > 1:  # piled-up curves: count every stride-th curve point (shares barely move)
        dense = dense[::stride]
        dense_stroke = None if dense_stroke is None else dense_stroke[::stride]
    query, points = xy, dense
    if sample_stroke is not None and dense_stroke is not None and dense.size and n:
        # The stroke as a third coordinate spaced farther apart than the radius: the ball
        # holds the sample's own stroke only, so a sample no longer visits the dense points
        # of every stroke around it (what made this grow faster than the drawing).
        span = float(np.ptp(np.concatenate([xy, dense]), axis=0).max())
        spacing = 4.0 * (span + radius) + 1.0
        query = np.column_stack([xy, sample_stroke * spacing])
        points = np.column_stack([dense, dense_stroke * spacing])
    pairs = cKDTree(query).sparse_distance_matrix(cKDTree(points), radius,
                                                  output_type="ndarray")
    a = pairs["i"].astype(np.int64)
    b = pairs["j"].astype(np.int64)
    d = dense[b] - xy[a]
    dist = np.linalg.norm(d, axis=1)
    ang = np.arctan2(d[:, 1], d[:, 0]) - np.arctan2(tangent[a, 1], tangent[a, 0])
    ring = np.minimum((np.sqrt(dist / radius) * rings).astype(np.int64), rings - 1)
    sector = ((ang % (2 * np.pi)) / (2 * np.pi) * sectors).astype(np.int64) % sectors
    hist = np.zeros((n, rings, sectors))
    np.add.at(hist, (a, ring, sector), 1.0)
    hist /= np.maximum(hist.sum((1, 2), keepdims=True), 1.0)
    flipped = np.roll(hist, sectors // 2, axis=2)
    return np.concatenate([hist, flipped]).reshape(2 * n, rings * sectors).astype(np.float32)


def context_stride(xy: Array, dense: Array, radius: float, budget: int,
                   sample_stroke: NDArray[np.int64] | None = None,
                   dense_stroke: NDArray[np.int64] | None = None) -> int:
    """Thinning of the curve points that keeps the shape contexts' pair count under ``budget``.

    The pairs (sample, curve point within ``radius``) are bounded from above, in ``O(N + P)``,
    by counting the points in a grid of ``radius`` cells and adding, for each sample, the
    counts of the 3 x 3 cells around its own. With strokes given, a sample counts only its own
    stroke's points (as :func:`shape_contexts` does): counted over all strokes, the bound
    crosses the budget on drawings of ordinary pair counts, and where it does depends on how
    the frame is turned against the grid (``boy.svg`` turned 8 degrees was thinned, the
    original not). Ordinary drawings stay far below the budget (stride 1); coincident or
    piled-up curves would otherwise cost ``N * P`` work and memory.

    Parameters
    ----------
    xy : (N, 2) float64
    dense : (P, 2) float64
    radius : float
    budget : int
    sample_stroke : (N,) int64, optional
    dense_stroke : (P,) int64, optional

    Returns
    -------
    int
        ``k >= 1``: use every ``k``-th curve point.
    """
    if xy.shape[0] == 0 or dense.shape[0] == 0:
        return 1
    lo = np.minimum(xy.min(0), dense.min(0))
    cd = np.floor((dense - lo) / radius).astype(np.int64) + 1
    cs = np.floor((xy - lo) / radius).astype(np.int64) + 1
    width = int(max(cd[:, 1].max(), cs[:, 1].max())) + 2
    height = int(max(cd[:, 0].max(), cs[:, 0].max())) + 2
    if sample_stroke is None or dense_stroke is None:
        sample_stroke = np.zeros(len(xy), np.int64)
        dense_stroke = np.zeros(len(dense), np.int64)
    keys, counts = np.unique((dense_stroke * height + cd[:, 0]) * width + cd[:, 1],
                             return_counts=True)
    total = 0
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            probe = (sample_stroke * height + cs[:, 0] + dx) * width + (cs[:, 1] + dy)
            at = np.clip(np.searchsorted(keys, probe), 0, keys.size - 1)
            total += int(np.where(keys[at] == probe, counts[at], 0).sum())
    return max(1, -(-total // max(budget, 1)))


def mirror_contexts(descriptors: NDArray[np.float32], config: Config) -> NDArray[np.float32]:
    """The shape contexts of the mirror images of the points (``y -> -y``).

    Reflection negates every angle measured from the tangent, so sector ``k`` becomes sector
    ``S - 1 - k`` in every ring; reversing the tangent still turns sectors by half a circle,
    so the straight/reversed halves of :func:`shape_contexts` stay in place.

    Parameters
    ----------
    descriptors : (N, rings * sectors) float32
    """
    rings, sectors = config.descriptor_rings, config.descriptor_sectors
    shaped = descriptors.reshape(-1, rings, sectors)[:, :, ::-1]
    return np.ascontiguousarray(shaped.reshape(descriptors.shape))


def nearest_samples(points: Array, point_curve: NDArray[np.int64], samples_xy: Array,
                    sample_curve: NDArray[np.int64] | None) -> tuple[Array, NDArray[np.int64]]:
    """Distance to and index of the nearest sample *on the same curve* as each point.

    Where curves overlap (a hand drawn over its arm), the nearest sample overall may lie on the
    other curve, and a match would then be scored with that curve's shape context. The curve id
    is a third coordinate, spaced farther apart than the drawing is wide, so the nearest sample
    is on the point's own curve whenever that curve has samples. Without ``sample_curve``,
    the nearest sample overall.

    Returns
    -------
    distance : (P,) float64
    index : (P,) int64
    """
    if sample_curve is None:
        dist, index = cKDTree(samples_xy).query(points)
        return dist, np.asarray(index, dtype=np.int64)
    span = np.ptp(np.concatenate([points, samples_xy]), axis=0).max() if len(points) else 1.0
    spacing = 4.0 * float(span) + 1.0
    lift = np.column_stack([samples_xy, sample_curve * spacing])
    query = np.column_stack([points, point_curve * spacing])
    dist, index = cKDTree(lift).query(query)
    return dist, np.asarray(index, dtype=np.int64)


def build_field(curves: Array, samples_xy: Array, samples_tangent: Array, config: Config,
                curve_stroke: NDArray[np.int64] | None = None,
                sample_curve: NDArray[np.int64] | None = None) -> NearestField:
    """Build the nearest-point grid and shape contexts of one frame.

    Parameters
    ----------
    curves : (n, 4, 2) float64
        The frame's curves in solver units.
    samples_xy, samples_tangent : (N, 2) float64
        The frame's samples (each dense point remembers its nearest sample).
    curve_stroke : (n,) int64, optional
        Connected stroke of each curve; with ``sample_curve`` (the curve of each sample) the
        shape contexts count only the sample's own stroke.
    config : Config
        ``data_cost_cap`` (margin around the frame: beyond it every query costs the cap
        anyway), ``distance_grid`` (cells along the longer side), ``max_grid_cells``, and the
        descriptor settings.
    """
    margin = config.data_cost_cap
    lo = np.minimum(curves.reshape(-1, 2).min(0), samples_xy.min(0)) - margin
    hi = np.maximum(curves.reshape(-1, 2).max(0), samples_xy.max(0)) + margin
    extent = np.maximum(hi - lo, 1e-9)
    cell = float(extent.max() / config.distance_grid)
    shape = np.ceil(extent / cell).astype(np.int64) + 1
    while shape[0] * shape[1] > config.max_grid_cells:
        cell *= 1.5
        shape = np.ceil(extent / cell).astype(np.int64) + 1
    pts, der, dense_curve = dense_points(curves, 0.5 * cell)  # spacing under half a cell
    cij = np.floor((pts - lo) / cell).astype(np.int64)
    occupied = np.zeros((shape[1], shape[0]), dtype=bool)
    owner = np.full((shape[1], shape[0]), -1, dtype=np.int64)
    occupied[cij[:, 1], cij[:, 0]] = True
    owner[cij[:, 1], cij[:, 0]] = np.arange(pts.shape[0])
    dist, (iy, ix) = ndimage.distance_transform_edt(~occupied, return_indices=True)
    index = owner[iy, ix].astype(np.int32)
    distance = (dist * cell).astype(np.float32)
    _, sample = nearest_samples(pts, dense_curve, samples_xy, None)
    _, context_sample = nearest_samples(pts, dense_curve, samples_xy, sample_curve)
    if config.rigid_contexts:
        context_pts, context_curve = context_points(curves, config.descriptor_spacing)
    else:  # every step-th grid point (not rigid: the grid follows the frame's box)
        step = max(1, int(np.ceil(config.descriptor_spacing / (0.5 * cell))))
        context_pts, context_curve = pts[::step], dense_curve[::step]
    return NearestField(
        origin=lo, cell=cell, index=index, points=pts, tangents=der,
        sample=sample, context_sample=context_sample,
        distance=distance,
        overlaps=overlap_owners(index, distance, lo, cell, pts, dense_curve, config),
        descriptors=shape_contexts(samples_xy, samples_tangent, context_pts, config,
                                   None if curve_stroke is None or sample_curve is None
                                   else curve_stroke[sample_curve],
                                   None if curve_stroke is None else curve_stroke[
                                       context_curve]),
    )


def overlap_owners(index: NDArray[np.int32], distance: NDArray[np.float32], origin: Array,
                   cell: float, points: Array, point_curve: NDArray[np.int64], config: Config
                   ) -> tuple[tuple[NDArray[np.int32], NDArray[np.float32]], ...]:
    """Each cell's nearest points on further curves (see ``NearestField.overlaps``).

    Only cells nearer the curves than ``data_cost_cap`` are searched (a match farther away
    costs the cap whatever it meets), among the ``overlap_neighbours`` nearest dense points
    of the cell's centre, in blocks of ``chunk_elements``.

    Parameters
    ----------
    index : (h, w) int32
        The cell's nearest dense point (the first curve).
    distance : (h, w) float32
        Its distance (units).
    points : (P, 2) float64
    point_curve : (P,) int64

    Returns
    -------
    tuple of ((h, w) int32, (h, w) float32)
        ``Config.overlap_owners - 1`` layers.
    """
    layers = max(0, config.overlap_owners - 1)
    if layers == 0 or points.shape[0] < 2:
        return ()
    k = int(min(max(2, config.overlap_neighbours), points.shape[0]))
    near = np.flatnonzero(distance.ravel() < config.data_cost_cap)
    h, w = index.shape
    out_index = [index.ravel().copy() for _ in range(layers)]
    out_dist = [distance.ravel().copy() for _ in range(layers)]
    tree = cKDTree(points)
    chunk = max(1, config.chunk_elements // k)
    for start in range(0, near.size, chunk):
        cells = near[start : start + chunk]
        centre = origin + (np.column_stack([cells % w, cells // w]) + 0.5) * cell
        dist, nn = tree.query(centre, k=k)
        curve = point_curve[nn]
        taken = point_curve[index.ravel()[cells]][:, None]
        for layer in range(layers):
            free = np.all(curve[:, :, None] != taken[:, None, :], axis=2)
            first = np.argmax(free, axis=1)
            found = free[np.arange(cells.size), first]
            pick = nn[np.arange(cells.size), first]
            out_index[layer][cells[found]] = pick[found]
            out_dist[layer][cells[found]] = dist[np.arange(cells.size), first][found]
            taken = np.column_stack([taken, np.where(found, point_curve[pick], taken[:, 0])])
    return tuple((i.reshape(h, w).astype(np.int32), d.reshape(h, w).astype(np.float32))
                 for i, d in zip(out_index, out_dist, strict=True))


def point_costs(
    field: NearestField,
    query: Array,
    query_tangent: Array,
    cap: float,
    tangent_weight: float,
    query_descriptor: NDArray[np.float32] | None = None,
    descriptor_weight: float = 0.0,
    descriptor_cap: float = np.inf,
) -> Array:
    """Robust data cost of query points against a frame (eq. 4.3, extended).

    ``min(cap, |x - q*| + tangent_weight * (1 - |cos(angle(u, u*))|))`` where ``q*`` is the
    nearest point on the frame's curves and ``u*`` its tangent (curve direction is arbitrary,
    hence the absolute value). Points outside the grid cost ``cap``.

    Parameters
    ----------
    query, query_tangent : (..., 2) float64
        Transformed points and their transformed unit tangents.
    query_descriptor : (..., D) float32, optional
        Shape contexts of the query points (in their own frame); with ``descriptor_weight``
        their L1 distance to the matched point's context (straight or reversed, as the
        tangents agree) is added: shapes that fit locally but differ around (an arc that
        slides along itself, the thesis's C-shape ambiguity) then cost more, by at most
        ``descriptor_cap`` (``Config.context_cap``).
    """
    idx, inside = field.nearest(query)
    contexts = None
    if query_descriptor is not None:
        flat = query_descriptor.reshape(-1, query_descriptor.shape[-1])
        rows = np.arange(flat.shape[0]).reshape(query_descriptor.shape[:-1])
        contexts = ContextTerm(flat, np.broadcast_to(rows, idx.shape))
    cost = costs_at(field, query, query_tangent, idx, cap, tangent_weight, contexts,
                    descriptor_weight, descriptor_cap)
    cost[~inside] = cap
    return cost


@dataclass(frozen=True, eq=False)
class ContextTerm:
    """The query side of the shape-context term of :func:`costs_at`.

    Attributes
    ----------
    descriptors : (R, D) float32
        Distinct query contexts.
    rows : (...) int64
        The row of ``descriptors`` of each query point.
    table : (R, 2 N) float32, optional
        ``L1(descriptors[r], field.descriptors[s])`` for every pair (:func:`context_table`):
        a look-up instead of a ``D``-wide difference per query point, when the queries
        outnumber the table's entries (the first iteration's data costs).
    """

    descriptors: NDArray[np.float32]
    rows: NDArray[np.int64]
    table: NDArray[np.float32] | None = None


def _table_key(query: NDArray[np.float32]) -> bytes:
    return np.ascontiguousarray(query, np.float32).tobytes() + repr(query.shape).encode()


def has_context_table(query: NDArray[np.float32], nearest: NearestField) -> bool:
    """Whether :func:`context_table` of ``query`` is memoised in ``nearest``."""
    return _table_key(query) in nearest.tables


def context_table(query: NDArray[np.float32], nearest: NearestField) -> NDArray[np.float32]:
    """``(R, 2 N)`` L1 distances of query contexts ``(R, D)`` to the field's contexts.

    Each entry is ``np.abs(a - b).sum()`` of two float32 rows, the same float operations as
    :func:`costs_at` makes per query point (so its costs are the same, bit for bit).
    Memoised in ``nearest.tables``.
    """
    key = _table_key(query)
    known = nearest.tables.get(key)
    if known is not None:
        return known
    ref = nearest.descriptors
    out = np.empty((query.shape[0], ref.shape[0]), np.float32)
    rows = max(1, 262_144 // max(1, ref.size))  # a block's (rows, 2N, D) difference cached
    for start in range(0, query.shape[0], rows):
        block = query[start : start + rows]
        out[start : start + rows] = np.abs(block[:, None, :] - ref[None, :, :]).sum(-1)
    nearest.tables[key] = out
    return out


def costs_at(field: NearestField, query: Array, query_tangent: Array, idx: NDArray[np.int64],
             cap: float, tangent_weight: float, contexts: ContextTerm | None = None,
             descriptor_weight: float = 0.0, descriptor_cap: float = np.inf) -> Array:
    """:func:`point_costs` of query points whose nearest dense points ``idx`` are known.

    The grid test is the caller's (a point outside the grid costs ``cap``; ``idx`` there is
    the clipped cell's). ``contexts`` carries the query points' shape contexts by row.
    """
    diff = query - field.points[idx]
    dist = np.sqrt((diff * diff).sum(-1))
    signed = (query_tangent * field.tangents[idx]).sum(-1)
    cost = dist + tangent_weight * (1.0 - np.abs(signed))
    if contexts is not None and descriptor_weight > 0.0:
        # Only where the cap is not reached already (the histogram term is the costly one).
        open_ = np.nonzero(cost < cap)
        n = field.descriptors.shape[0] // 2
        row = field.context_sample[idx[open_]] + n * (signed[open_] < 0.0)
        qrow = contexts.rows[open_]
        if contexts.table is not None:
            diff = contexts.table[qrow, row]
        else:
            diff = np.abs(field.descriptors[row] - contexts.descriptors[qrow]).sum(-1)
        if descriptor_cap < np.inf:
            diff = np.minimum(diff, np.float32(descriptor_cap))
        cost[open_] += descriptor_weight * diff
    return np.minimum(cost, cap)
