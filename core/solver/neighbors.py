"""Stage 6: the neighbour graph over samples (thesis 4.5.2).

Samples are neighbours when they are consecutive on the same curve, or are the end samples of
two curves that share an endpoint (within a tolerance). The graph is symmetric; each undirected
edge is listed once.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from ..config import DEFAULT_CONFIG
from ..geometry import Array
from ..sampling import Samples


def touching_pairs(points: Array, tolerance: float, most: int) -> NDArray[np.int64]:
    """Pairs ``(i, j)``, ``i < j``, of points within ``tolerance``, each point paired with at
    most its ``most`` nearest, and no point in more than ``3 * most`` pairs: bounded work
    even when thousands of points coincide (:func:`bounded_degree`).

    Returns
    -------
    (k, 2) int64
    """
    k = min(most + 1, points.shape[0])
    if k < 2:
        return np.zeros((0, 2), np.int64)
    tree = cKDTree(points)
    dist, idx = tree.query(points, k=k, distance_upper_bound=np.nextafter(tolerance, np.inf))
    rows = np.repeat(np.arange(points.shape[0]), k).reshape(-1, k)
    ok = np.isfinite(dist) & (idx != rows) & (idx < points.shape[0])
    pairs = np.stack([rows[ok], idx[ok]], 1)
    pairs.sort(axis=1)
    if not pairs.size:
        return pairs.astype(np.int64)
    return bounded_degree(points, np.unique(pairs, axis=0).astype(np.int64), most)


def bounded_degree(points: Array, pairs: NDArray[np.int64], most: int) -> NDArray[np.int64]:
    """``pairs`` ``(k, 2)`` with the pairs around crowded points rewired to a bounded degree.

    Each point choosing its ``most`` nearest bounds what it chooses, not how often it is
    chosen: at the centre of a star of 1,000 strokes every end chose the same few ends, which
    then had a thousand neighbours each, and each max-flow of the graph cut on that hub cost
    25 times one of an ordinary drawing of its size. Where no point is in more than
    ``2 * most`` pairs, ``pairs`` is returned unchanged (the most in the real drawings of
    ``../shared/data`` is 22, in the 720-curve boy.svg; 10 in Kenney's, 2 in the bundled
    examples). Otherwise the pairs that touch a crowded point are replaced by a chain: the
    points they join, grouped by the connected pieces those pairs form and sorted by
    position, each joined to the next ``most // 2`` of its piece. The pieces stay connected
    (the strokes do not change) and no point is in more than ``3 * most`` pairs.
    """
    n = points.shape[0]
    degree = np.bincount(pairs.ravel(), minlength=n)
    if degree.max(initial=0) <= 2 * most:
        return pairs
    crowded = degree > 2 * most
    hit = crowded[pairs[:, 0]] | crowded[pairs[:, 1]]
    members, local = np.unique(pairs[hit], return_inverse=True)
    local = local.reshape(-1, 2)
    size = members.size
    piece = connected_components(coo_matrix((np.ones(len(local)), (local[:, 0], local[:, 1])),
                                            shape=(size, size)), directed=False)[1]
    order = np.lexsort((members, points[members, 1], points[members, 0], piece))
    chain, chain_piece = members[order], piece[order]
    links = [pairs[~hit]]
    for step in range(1, max(1, most // 2) + 1):
        same = chain_piece[:-step] == chain_piece[step:]
        links.append(np.stack([chain[:-step][same], chain[step:][same]], 1))
    out = np.concatenate(links).astype(np.int64)
    out.sort(axis=1)
    return np.unique(out, axis=0)


def shared_endpoints(curves: Array, tolerance: float,
                     max_touching: int = DEFAULT_CONFIG.max_touching_ends) -> NDArray[np.int64]:
    """Pairs of curve ends that touch (each end with at most ``max_touching`` nearest others).

    Parameters
    ----------
    curves : (n, 4, 2) float64
        Control points, in the units of ``tolerance``.
    tolerance : float
        Two ends closer than this touch.

    Returns
    -------
    (k, 4) int64
        Rows ``(curve_a, end_a, curve_b, end_b)`` with ``end`` 0 for the start, 1 for the end,
        ``curve_a < curve_b`` (a curve touching itself, a closed single-curve loop, is left out).
    """
    ends = np.concatenate([curves[:, 0], curves[:, 3]])  # (2n, 2): starts, then ends
    n = curves.shape[0]
    if n == 0:
        return np.zeros((0, 4), np.int64)
    pairs = touching_pairs(ends, tolerance, max_touching)
    if pairs.size == 0:
        return np.zeros((0, 4), np.int64)
    ca, ea = pairs[:, 0] % n, pairs[:, 0] // n
    cb, eb = pairs[:, 1] % n, pairs[:, 1] // n
    keep = ca != cb
    rows = np.stack([ca, ea, cb, eb], 1)[keep]
    swap = rows[:, 0] > rows[:, 2]
    rows[swap] = rows[swap][:, [2, 3, 0, 1]]
    return np.unique(rows, axis=0).astype(np.int64)


def neighbor_edges(samples: Samples, curves: Array, tolerance: float) -> NDArray[np.int64]:
    """Undirected edges ``(E, 2)`` of the sample neighbour graph.

    Parameters
    ----------
    samples : Samples
        Samples of one frame; a curve's samples are consecutive and in order.
    curves : (n, 4, 2) float64
        The frame's curves, in the same units as ``tolerance``.
    tolerance : float
        Endpoint tolerance for curves that share an endpoint.
    """
    curve = samples.curve
    same = np.flatnonzero(curve[1:] == curve[:-1])
    edges = [np.stack([same, same + 1], 1)]
    if curve.size:
        n = curves.shape[0]
        first = np.full(n, -1, np.int64)
        last = np.full(n, -1, np.int64)
        order = np.arange(curve.size)
        first[curve[::-1]] = order[::-1]
        last[curve] = order
        touch = shared_endpoints(curves, tolerance)
        if touch.size:
            end_sample = np.stack([first, last], 1)
            a = end_sample[touch[:, 0], touch[:, 1]]
            b = end_sample[touch[:, 2], touch[:, 3]]
            ok = (a >= 0) & (b >= 0) & (a != b)
            edges.append(np.stack([a[ok], b[ok]], 1))
    all_edges = np.concatenate(edges).astype(np.int64)
    if all_edges.size == 0:
        return np.zeros((0, 2), np.int64)
    all_edges.sort(axis=1)
    return np.unique(all_edges, axis=0)


def strokes(edges: NDArray[np.int64], n: int) -> NDArray[np.int64]:
    """Connected component of each of ``n`` samples in the neighbour graph (its stroke)."""
    graph = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    return connected_components(graph, directed=False)[1].astype(np.int64)


def context_strokes(curves: Array, subpath_start: NDArray[np.bool_],
                    subpath_closed: NDArray[np.bool_], tolerance: float) -> NDArray[np.int64]:
    """Stroke of each curve for the shape contexts: closed outlines stand alone.

    Like the strokes of the neighbour graph (curves chained by shared endpoints), except that a
    closed subpath (a filled shape's outline) never joins another curve: two outlines that
    merely touch at a corner in one key and not in the other (a hand against its arm) would
    otherwise see each other in one key only, and their contexts would differ.

    Parameters
    ----------
    curves : (n, 4, 2) float64
        In the units of ``tolerance``.
    subpath_start, subpath_closed : (n,) bool
        From the :class:`~toonrig.core.drawing.Drawing`.

    Returns
    -------
    (n,) int64
    """
    n = curves.shape[0]
    if n == 0:
        return np.zeros(0, np.int64)
    subpath = np.cumsum(subpath_start | (np.arange(n) == 0)) - 1
    closed_path = np.zeros(int(subpath.max()) + 1, dtype=bool)
    closed_path[subpath[subpath_closed]] = True
    in_loop = closed_path[subpath]
    follow = np.flatnonzero(subpath[1:] == subpath[:-1])
    edges = [np.stack([follow, follow + 1], 1)]
    touch = shared_endpoints(curves, tolerance)
    if touch.size:
        open_ = ~in_loop[touch[:, 0]] & ~in_loop[touch[:, 2]]
        same_loop = in_loop[touch[:, 0]] & (subpath[touch[:, 0]] == subpath[touch[:, 2]])
        keep = open_ | same_loop
        edges.append(touch[keep][:, [0, 2]])
    pairs = np.concatenate(edges).astype(np.int64)
    graph = coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    return connected_components(graph, directed=False)[1].astype(np.int64)
