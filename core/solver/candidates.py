"""Stage 4: candidate rigid transforms (labels) from point pairs (thesis 4.4, Algorithms 2-3).

A pair (p_i, q_j) with unit tangents (v_i, u_j) gives the Kabsch fit of {p, p+v} -> {q, q±u}:
the rotation turning v onto ±u and the translation taking the midpoint p + v/2 to q ± u/2. Both
tangent signs are used because curve direction is arbitrary between independent drawings.

The thesis enumerates all n^2 pairs and optimises over all of them, which cost it 23.7 min per
iteration. Here the pool is (a) all pairs when that is small, else pairs whose local shape
descriptors agree; (b) de-duplicated on a (angle, translation) grid; (c) pruned to the
candidates that explain the most samples, globally and per reference sample.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from ..config import Config
from ..geometry import Array
from . import kernels
from .distance import (
    NearestField,
    context_table,
    has_context_table,
    mirror_contexts,
    point_costs,
)
from .progress import checkpoint, sub


@dataclass(frozen=True, eq=False)
class Candidates:
    """A pool of rigid (or mirrored rigid) transforms in solver units.

    A candidate maps ``x -> R(angle) F x + shift`` with ``F = diag(1, -1)`` where ``mirror``
    and ``F = I`` elsewhere. Mirrored candidates let a part that the artist drew flipped between
    the keys (Kenney's arms) match its own place; its handle then flips half-way through the
    in-betweens (:func:`toonrig.core.interpolate.interpolate_handles`).

    Attributes
    ----------
    angle : (L,) float64
        Rotation angles (radians).
    shift : (L, 2) float64
        Translations (applied after the rotation).
    source : (L,) int64
        Reference sample the candidate was made from (``-1`` for re-fitted handles).
    mirror : (L,) bool
        Reflect ``y`` before the rotation.
    """

    angle: Array
    shift: Array
    source: NDArray[np.int64]
    mirror: NDArray[np.bool_]

    def __len__(self) -> int:
        return int(self.angle.shape[0])

    def take(self, index: NDArray[np.int64]) -> Candidates:
        """The sub-pool at ``index``."""
        return Candidates(self.angle[index], self.shift[index], self.source[index],
                          self.mirror[index])

    def signs(self) -> Array:
        """``(L,)`` factor of the ``y`` coordinate before the rotation: -1 where mirrored."""
        return np.where(self.mirror, -1.0, 1.0)

    def matrices(self) -> Array:
        """The transforms as ``(L, 2, 3)`` matrices."""
        cos, sin = np.cos(self.angle), np.sin(self.angle)
        sign = self.signs()
        out = np.empty((len(self), 2, 3))
        out[:, 0, 0], out[:, 0, 1], out[:, 0, 2] = cos, -sin * sign, self.shift[:, 0]
        out[:, 1, 0], out[:, 1, 1], out[:, 1, 2] = sin, cos * sign, self.shift[:, 1]
        return out

    def inverse(self) -> Candidates:
        """The inverse transforms (for the reverse direction, same label ids).

        ``(R F)^-1 = F R^T = R F``: a mirrored candidate keeps its angle.
        """
        back = np.where(self.mirror, self.angle, -self.angle)
        lin = self.matrices()[:, :, :2]
        inv_lin = np.where(self.mirror[:, None, None], lin, np.transpose(lin, (0, 2, 1)))
        shift = -np.einsum("lij,lj->li", inv_lin, self.shift)
        return Candidates(back, shift, self.source, self.mirror)


def concat(pools: list[Candidates]) -> Candidates:
    """Concatenate pools."""
    return Candidates(
        np.concatenate([p.angle for p in pools]),
        np.concatenate([p.shift for p in pools]),
        np.concatenate([p.source for p in pools]),
        np.concatenate([p.mirror for p in pools]),
    )


def from_matrices(matrices: Array, source: int = -1) -> Candidates:
    """Rigid or mirrored rigid matrices ``(L, 2, 3)`` as a pool (mirrored where det < 0)."""
    angle = np.arctan2(matrices[:, 1, 0], matrices[:, 0, 0])
    det = matrices[:, 0, 0] * matrices[:, 1, 1] - matrices[:, 0, 1] * matrices[:, 1, 0]
    return Candidates(angle, matrices[:, :, 2].copy(), np.full(len(angle), source, np.int64),
                      det < 0.0)


def transform(pool: Candidates, points: Array, tangents: Array) -> tuple[Array, Array]:
    """Apply every candidate to every point: ``(L, N, 2)`` points and tangents."""
    cos, sin = np.cos(pool.angle)[:, None], np.sin(pool.angle)[:, None]
    sign = pool.signs()[:, None]
    x, y = points[None, :, 0], sign * points[None, :, 1]
    px = cos * x - sin * y + pool.shift[:, None, 0]
    py = sin * x + cos * y + pool.shift[:, None, 1]
    tx, ty = tangents[None, :, 0], sign * tangents[None, :, 1]
    return np.stack([px, py], -1), np.stack([cos * tx - sin * ty, sin * tx + cos * ty], -1)


def pair_transforms(
    p: Array, v: Array, q: Array, u: Array, i: NDArray[np.int64], j: NDArray[np.int64],
    flip: NDArray[np.bool_], mirror: bool = False,
) -> Candidates:
    """Closed-form Kabsch of {p_i, p_i + v_i} -> {q_j, q_j + s u_j}, s = -1 where ``flip``.

    With ``mirror`` the reference pair is reflected (``y -> -y``) first: the candidates are
    mirrored rigid transforms.
    """
    if mirror:
        p, v = p * [1.0, -1.0], v * [1.0, -1.0]
    sign = np.where(flip, -1.0, 1.0)[:, None]
    uu = u[j] * sign
    angle = np.arctan2(uu[:, 1], uu[:, 0]) - np.arctan2(v[i, 1], v[i, 0])
    angle = (angle + np.pi) % (2 * np.pi) - np.pi
    cos, sin = np.cos(angle), np.sin(angle)
    mid_p = p[i] + 0.5 * v[i]
    mid_q = q[j] + 0.5 * uu
    rot = np.stack(
        [cos * mid_p[:, 0] - sin * mid_p[:, 1], sin * mid_p[:, 0] + cos * mid_p[:, 1]], 1
    )
    return Candidates(angle, mid_q - rot, i.astype(np.int64), np.full(i.size, mirror))


def candidate_pairs(
    p: Array, v: Array, q: Array, u: Array, config: Config,
    p_desc: NDArray[np.float32], q_desc: NDArray[np.float32], cancel=None,
) -> tuple[NDArray[np.int64], NDArray[np.int64], NDArray[np.bool_]] | None:
    """Which (i, j, flip) pairs make candidates (``None`` if ``cancel`` was set meanwhile).

    All pairs if ``2 n m <= pair_budget``; otherwise each reference sample keeps the
    ``partners_per_sample`` (j, flip) whose shape contexts are closest (L1 distance).

    Parameters
    ----------
    p_desc : (n, D) float32
        Reference shape contexts along the tangents.
    q_desc : (2 m, D) float32
        Deformed shape contexts, straight then reversed (``NearestField.descriptors``).
    """
    n, m = p.shape[0], q.shape[0]
    if 2 * n * m <= config.pair_budget:
        grid_i, grid_j = np.meshgrid(np.arange(n), np.arange(m), indexing="ij")
        i, j = grid_i.ravel(), grid_j.ravel()
        return np.concatenate([i, i]), np.concatenate([j, j]), np.repeat([False, True], i.size)
    k = min(config.partners_per_sample, 2 * m)
    if n * q_desc.shape[0] <= config.partner_table_budget:
        # The exact L1 table (float32, as always): its partners, ties included, are what the
        # quality benchmarks were tuned on (the k-d tree's tie order moved Kenney 0.95 -> 0.91).
        dp, dq2 = p_desc, q_desc
        out_i, out_j = [], []
        chunk = max(1, config.chunk_elements // max(1, dq2.shape[0] * dq2.shape[1]))
        fast = (dp.dtype == np.float32 and dq2.dtype == np.float32 and dp.shape[1] <= 128
                and kernels.wanted(n * dq2.shape[0], kernels.MIN_TABLE_ENTRIES))
        dq2_t = np.ascontiguousarray(dq2.T) if fast else dq2  # the kernel's layout, once
        for start in range(0, n, chunk):
            if checkpoint(cancel, start / n):
                return None
            block = dp[start : start + chunk]
            if fast:
                dist = kernels.l1_table_t(block, dq2_t)
            else:
                dist = np.abs(block[:, None, :] - dq2[None, :, :]).sum(-1)
            best = np.argpartition(dist, k - 1, axis=1)[:, :k]
            out_i.append(np.repeat(np.arange(start, start + block.shape[0]), k))
            out_j.append(best.ravel())
        return np.concatenate(out_i), np.concatenate(out_j) % m, np.concatenate(out_j) >= m
    # Bigger drawings: the k nearest contexts in L1 by a k-d tree, O(n k log m) instead of the
    # O(n m) table (the same partners up to the order of exact ties).
    tree = cKDTree(q_desc.astype(np.float64))
    out_i, out_j = [], []
    rows = max(1, config.chunk_elements // max(1, 16 * k))
    for start in range(0, n, rows):
        if checkpoint(cancel, start / n):
            return None
        block = p_desc[start : start + rows].astype(np.float64)
        _, best = tree.query(block, k=k, p=1)
        best = np.asarray(best, dtype=np.int64).reshape(block.shape[0], k)
        out_i.append(np.repeat(np.arange(start, start + block.shape[0]), k))
        out_j.append(best.ravel())
    i = np.concatenate(out_i)
    jj = np.concatenate(out_j)
    return i, jj % m, jj >= m


def first_rows(key: NDArray[np.int64]) -> NDArray[np.int64]:
    """Index of the first occurrence of each distinct row of ``key`` ``(N, k)`` int64.

    Like ``np.unique(key, axis=0, return_index=True)[1]``, but rows are packed into one integer
    first (a 1-D sort is many times faster than the lexicographic one); falls back to the
    lexicographic sort when the packed range would overflow.
    """
    if key.shape[0] == 0:
        return np.zeros(0, np.int64)
    lo = key.min(0)
    span = key.max(0) - lo + 1
    if float(np.prod(span.astype(np.float64))) < 2.0**62:
        packed = np.ravel_multi_index(tuple((key - lo).T), tuple(int(x) for x in span))
        return np.unique(packed, return_index=True)[1].astype(np.int64)
    return np.unique(key, axis=0, return_index=True)[1].astype(np.int64)


def deduplicate(pool: Candidates, config: Config) -> Candidates:
    """Merge candidates closer than the (angle, translation) tolerances (keep the first)."""
    key = np.stack(
        [
            np.rint(pool.angle / config.dedup_angle),
            np.rint(pool.shift[:, 0] / config.dedup_translation),
            np.rint(pool.shift[:, 1] / config.dedup_translation),
            pool.mirror,
        ],
        1,
    ).astype(np.int64)
    return pool.take(np.sort(first_rows(key)))


def cost_matrix(
    pool: Candidates, points: Array, tangents: Array, field: NearestField, config: Config,
    cancel=None, descriptors: NDArray[np.float32] | None = None,
) -> Array | None:
    """Data costs ``(N, L)`` of every point under every candidate (eq. 4.3), chunked over labels.

    ``descriptors`` ``(N, D)`` are the points' own shape contexts (see ``distance.point_costs``); a
    mirrored candidate compares their mirror images, and costs ``mirror_penalty`` more (an
    exact tie goes to the rigid motion). With ``Config.overlap_owners`` above 1, each entry is
    the cheapest over the cell's nearest points on that many curves (``field.overlaps``).
    Returns ``None`` if ``cancel`` was set meanwhile.
    """
    views = [field, *field.overlap_views()]
    if len(views) == 1:
        return _cost_matrix(pool, points, tangents, field, config, cancel, descriptors)
    out = None
    for k, view in enumerate(views):
        part = _cost_matrix(pool, points, tangents, view, config,
                            sub(cancel, k / len(views), (k + 1) / len(views)), descriptors)
        if part is None:
            return None
        out = part if out is None else np.minimum(out, part, out=out)
    return out


def _cost_matrix(
    pool: Candidates, points: Array, tangents: Array, field: NearestField, config: Config,
    cancel=None, descriptors: NDArray[np.float32] | None = None,
) -> Array | None:
    """:func:`cost_matrix` against one curve per cell (``field.index``)."""
    n = points.shape[0]
    out = np.empty((n, len(pool)))
    width = 1 if descriptors is None else descriptors.shape[1]
    step = max(1, config.chunk_elements // max(1, n * width))
    cap = config.data_cost_cap
    mirrored = None
    if descriptors is not None and pool.mirror.any():
        mirrored = mirror_contexts(descriptors, config)
    if kernels.wanted(n * len(pool), kernels.MIN_ENTRIES):
        # The same costs, bit for bit, one entry at a time (no N x L temporaries): issue 16.
        cos, sin, sign = np.cos(pool.angle), np.sin(pool.angle), pool.signs()
        step = max(1, config.kernel_chunk_entries // max(1, n))
        # a big table's blocks two at a time, one in the other thread (each entry is computed
        # alone, so the table is the same whichever thread fills it)
        threads = (2 if config.cost_threads > 1 and n * len(pool) >= kernels.THREAD_ENTRIES
                   and kernels.cores() > 1 else 1)
        if threads > 1:
            step = max(1, min(step, -(-len(pool) // 2)))

        def fill(start: int) -> None:
            sl = slice(start, min(start + step, len(pool)))
            kernels.cost_block(cos[sl], sin[sl], pool.shift[sl], sign[sl], pool.mirror[sl],
                               points, tangents, descriptors, mirrored, field, cap,
                               config.tangent_weight, config.descriptor_weight,
                               config.mirror_penalty, out, start, config.context_cap)

        starts = range(0, len(pool), step)
        for k in range(0, len(starts), threads):
            if checkpoint(cancel, starts[k] / max(1, len(pool))):
                return None
            ahead = (kernels.other_thread().submit(fill, starts[k + 1])
                     if threads > 1 and k + 1 < len(starts) else None)
            fill(starts[k])
            if ahead is not None:
                ahead.result()
        return out
    # The query side of the context term: the points' contexts, then (for mirrored
    # candidates) their mirror images, by row. While the table of their L1 distances to the
    # frame's contexts is smaller than the cost table (a drawing of a few hundred samples),
    # every entry is computed densely with one look-up for its context term: no per-entry
    # gathers of D-wide histograms, the same float operations (bit-identical costs).
    query = None
    if descriptors is not None:
        query = descriptors if mirrored is None else np.concatenate([descriptors, mirrored])
    if query is not None and config.descriptor_weight > 0.0 and _dense_wanted(
            query, field, n * len(pool)):
        table = context_table(query, field)
        step = max(1, CACHE_ELEMENTS // max(1, n))
        for start in range(0, len(pool), step):
            if checkpoint(cancel, start / max(1, len(pool))):
                return None
            sl = slice(start, min(start + step, len(pool)))
            out[:, sl] = _dense_costs(pool, sl, points, tangents, field, table, config).T
        return out
    for start in range(0, len(pool), step):
        if checkpoint(cancel, start / max(1, len(pool))):
            return None
        chunk = pool.take(np.arange(start, min(start + step, len(pool))))
        tp, tt = transform(chunk, points, tangents)
        # Exact costs only where the one-lookup grid distance is under the cap: most pairs of
        # (point, candidate) land far from every curve and cost the cap anyway.
        near = field.quick_distance(tp, cap) < cap
        block = np.full(near.shape, cap)
        li, si = np.nonzero(near)
        if li.size:
            desc = None
            if descriptors is not None:
                desc = descriptors[si]
                if mirrored is not None:
                    desc = np.where(chunk.mirror[li, None], mirrored[si], desc)
            block[li, si] = point_costs(field, tp[li, si], tt[li, si], cap,
                                        config.tangent_weight, desc, config.descriptor_weight,
                                        config.context_cap)
        if chunk.mirror.any():
            block[chunk.mirror] = np.minimum(block[chunk.mirror] + config.mirror_penalty, cap)
        out[:, start : start + len(chunk)] = block.T
    return out


def _dense_wanted(query: NDArray[np.float32], field: NearestField, entries: int) -> bool:
    """Whether :func:`_dense_costs` serves a cost table of ``entries``: its context table
    (``query`` rows x the frame's contexts) is known already or no bigger than the costs."""
    return (query.shape[0] * field.descriptors.shape[0] <= entries
            or has_context_table(query, field))


def _dense_costs(pool: Candidates, sl: slice, points: Array, tangents: Array,
                 field: NearestField, table: NDArray[np.float32], config: Config) -> Array:
    """``(c, N)`` data costs of ``pool[sl]``, every entry computed (``cost_matrix``'s numpy
    path for small problems).

    The float operations of :func:`transform`, ``NearestField.cells`` and
    :func:`~.distance.point_costs`, in their order, on whole ``(c, N)`` blocks; the context
    term is ``table[query row, frame row]`` (:func:`~.distance.context_table`), query rows
    ``0..N-1`` the points' contexts and ``N..2N-1`` their mirror images.
    """
    cap = config.data_cost_cap
    angle = pool.angle[sl]
    cos, sin = np.cos(angle)[:, None], np.sin(angle)[:, None]
    mirror = pool.mirror[sl]
    sign = np.where(mirror, -1.0, 1.0)[:, None]
    x, y = points[None, :, 0], sign * points[None, :, 1]
    px = cos * x - sin * y + pool.shift[sl, None, 0]
    py = sin * x + cos * y + pool.shift[sl, None, 1]
    tx, ty = tangents[None, :, 0], sign * tangents[None, :, 1]
    qx, qy = cos * tx - sin * ty, sin * tx + cos * ty
    h, w = field.index.shape
    cx = np.floor((px - field.origin[0]) / field.cell).astype(np.int64)
    cy = np.floor((py - field.origin[1]) / field.cell).astype(np.int64)
    inside = (cx >= 0) & (cx < w) & (cy >= 0) & (cy < h)
    np.clip(cx, 0, w - 1, out=cx)
    np.clip(cy, 0, h - 1, out=cy)
    near = inside & (field.distance[cy, cx] < cap)
    idx = field.index[cy, cx]
    dx, dy = px - field.points[idx, 0], py - field.points[idx, 1]
    dist = np.sqrt(dx * dx + dy * dy)
    signed = qx * field.tangents[idx, 0] + qy * field.tangents[idx, 1]
    cost = dist + config.tangent_weight * (1.0 - np.abs(signed))
    n = points.shape[0]
    qrow = np.arange(n)[None, :] + n * mirror[:, None]
    frow = field.context_sample[idx] + (field.descriptors.shape[0] // 2) * (signed < 0.0)
    l1 = table[qrow, frow]
    if config.context_cap < np.inf:
        l1 = np.minimum(l1, np.float32(config.context_cap))
    term = config.descriptor_weight * l1
    cost = np.where(cost < cap, cost + term, cost)
    cost = np.where(near, np.minimum(cost, cap), cap)
    if mirror.any():
        cost[mirror] = np.minimum(cost[mirror] + config.mirror_penalty, cap)
    return cost


def gain_grid(field: NearestField, cap: float) -> NDArray[np.float32]:
    """``cap - min(quick distance, cap)`` per grid cell, padded by one cell of 0 all round.

    A point moved off the grid is clipped onto the padding and gains nothing, exactly as the
    inside-grid test did, with one gather per point and no masks.
    """
    h, w = field.distance.shape
    out = np.zeros((h + 2, w + 2), dtype=field.distance.dtype)
    out[1:-1, 1:-1] = cap - np.minimum(field.distance, cap)
    return out


#: Candidates x points per block of the numpy support scores: a block's temporaries (a few
#: float64 arrays of this many elements) stay in the CPU cache, about 2x faster than blocks
#: of ``chunk_elements`` at the same float operations (issue 16).
CACHE_ELEMENTS = 32_768


def _support_rows(cos: Array, sin: Array, sign: Array, shift: Array, field: NearestField,
                  x: Array, y: Array, gain: NDArray[np.float32]) -> Array:
    """``Σ (cap - quick distance)`` of points moved by candidates; sums over the last axis.

    The candidates' ``(c,)`` cos, sin, y-sign and ``(c, 2)`` shift broadcast against ``x``
    and ``y`` ``(c | 1, k)`` (one lookup per point in ``gain``, :func:`gain_grid`). The grid
    cell is ``floor(((cos x - sin y) + (shift - origin)) / cell)``, done in place (a third of
    the temporaries of the expression; the same float operations in the same order).
    """
    # ``sin * (sign y)`` is ``(sign sin) * y`` bit for bit (a sign flip is exact).
    ssin, scos = (sin * sign)[:, None], (cos * sign)[:, None]
    inv = 1.0 / field.cell
    h, w = field.distance.shape
    col = cos[:, None] * x
    tmp = ssin * y
    np.subtract(col, tmp, out=col)
    col += shift[:, 0:1] - field.origin[0]
    col *= inv
    np.floor(col, out=col)
    row = sin[:, None] * x
    np.multiply(scos, y, out=tmp)
    row += tmp
    row += shift[:, 1:2] - field.origin[1]
    row *= inv
    np.floor(row, out=row)
    np.clip(col, -1, w, out=col)
    np.clip(row, -1, h, out=row)
    # The padded cell's flat index, (row + 1) (w + 2) + (col + 1): small integers, exact in
    # float64, converted once.
    row *= w + 2
    row += col
    row += w + 3
    return np.take(gain.ravel(), row.astype(np.intp)).sum(-1)


def _support_blocks(pool: Candidates, field: NearestField, points: Array,
                    idx: NDArray[np.int64], rowsel: NDArray[np.int64] | None,
                    gain: NDArray[np.float32], out: Array, start: int, stop: int) -> None:
    """``out[start:stop]``: :func:`_support_rows` of ``pool[start:stop]``, candidate ``l`` over
    ``points[idx[rowsel[l]]]`` (``rowsel`` ``None``: every candidate over ``points[idx[0]]``),
    in cache-sized blocks."""
    k = idx.shape[1]
    block = max(1, CACHE_ELEMENTS // max(1, k))
    cos, sin = np.cos(pool.angle[start:stop]), np.sin(pool.angle[start:stop])
    sign, shift = pool.signs()[start:stop], pool.shift[start:stop]
    # Each row's points as contiguous (R, k) coordinate tables: a block takes whole rows.
    px, py = points[idx, 0], points[idx, 1]
    x, y = px[:1], py[:1]
    for b0 in range(0, stop - start, block):
        sl = slice(b0, min(b0 + block, stop - start))
        if rowsel is not None:
            rows = rowsel[start + sl.start : start + sl.stop]
            x, y = np.take(px, rows, axis=0), np.take(py, rows, axis=0)
        out[start + sl.start : start + sl.stop] = _support_rows(
            cos[sl], sin[sl], sign[sl], shift[sl], field, x, y, gain)


def _fast_support(n_candidates: int, k: int) -> bool:
    """Whether :func:`_support_kernel` serves ``n_candidates`` sums over ``k`` points."""
    return 0 < k <= 128 and kernels.wanted(n_candidates * k, kernels.MIN_SUPPORT_ENTRIES)


def _support_kernel(field: NearestField, pool: Candidates, sl: slice, p: Array,
                    idx: NDArray[np.int64], rowsel: NDArray[np.int64],
                    gain: NDArray[np.float32]) -> Array:
    """:func:`_support_rows` of ``pool[sl]`` over the points ``p[idx[rowsel]]``, compiled (the same
    sums bit for bit, without the ``(c, k)`` temporaries)."""
    chunk = pool.take(np.arange(sl.start, sl.stop))
    return kernels.support_block(np.cos(chunk.angle), np.sin(chunk.angle), chunk.shift,
                                 chunk.signs(), p, idx, rowsel, field.origin, field.cell, gain)


def support_sets(p: Array, component: NDArray[np.int64], k: int) -> NDArray[np.int64]:
    """The ``k`` nearest samples to each sample *on the same connected stroke* ``(n, k)``.

    ``component`` is the connected component of each sample in the neighbour graph (curves
    chained by shared endpoints). Staying on the stroke keeps a limb's support off the torso it
    overlaps; a stroke with fewer than ``k`` samples repeats its nearest ones.
    """
    n = p.shape[0]
    k = min(k, n)
    wide = min(n, 4 * k)
    _, near = cKDTree(p).query(p, k=wide)
    near = np.asarray(near).reshape(n, wide)
    same = component[near] == component[:, None]
    order = np.argsort(~same, axis=1, kind="stable")  # same-stroke neighbours first, by distance
    ranked = np.take_along_axis(near, order, axis=1)[:, :k]
    count = np.minimum(same.sum(1), k)
    slot = np.minimum(np.arange(k)[None, :], np.maximum(count, 1)[:, None] - 1)
    return np.take_along_axis(ranked, slot, axis=1)


def local_scores(
    pool: Candidates, p: Array, field: NearestField, config: Config,
    component: NDArray[np.int64], cancel=None,
) -> Array | None:
    """How well each candidate explains the stroke around the sample it was made from.

    ``Σ (cap - distance)`` over the ``local_support`` samples nearest to the candidate's source
    sample on the same connected stroke (:func:`support_sets`): a correct candidate for a
    small part explains its own part well even when it explains little of the whole drawing.
    """
    knn = support_sets(p, component, config.local_support)
    k = knn.shape[1]
    out = np.empty(len(pool))
    gain = gain_grid(field, config.data_cost_cap)
    step = max(1, config.chunk_elements // max(1, k))
    fast = _fast_support(len(pool), k)
    for start in range(0, len(pool), step):
        if checkpoint(cancel, start / len(pool)):
            return None
        sl = slice(start, min(start + step, len(pool)))
        if fast:
            out[sl] = _support_kernel(field, pool, sl, p, knn, pool.source[sl], gain)
            continue
        _support_blocks(pool, field, p, knn, pool.source, gain, out, sl.start, sl.stop)
    return out


def _coarse_unique(pool: Candidates, index: NDArray[np.int64], score: Array, config: Config
                   ) -> NDArray[np.int64]:
    """The best-scoring candidate of ``index`` in each coarse (angle, translation) cell."""
    if index.size == 0:
        return index
    key = np.stack([
        np.rint(pool.angle[index] / config.coarse_angle),
        np.rint(pool.shift[index, 0] / config.coarse_translation),
        np.rint(pool.shift[index, 1] / config.coarse_translation),
        pool.mirror[index],
    ], 1).astype(np.int64)
    ranked = np.argsort(-score[index], kind="stable")
    first = first_rows(key[ranked])
    return index[ranked[first]]


def spread(index: NDArray[np.int64], where: Array, score: Array, most: int
           ) -> NDArray[np.int64]:
    """At most ``most`` of ``index``, spread over the drawing: round-robin over a grid.

    ``where`` ``(k, 2)`` places each candidate (its source sample). The drawing's box is cut
    into about ``most`` cells; each cell's candidates are ranked by ``score`` (best first),
    and the first ranks of every cell are taken before the second of any, best first within a
    rank. So every region keeps its best local motions while the pool stays bounded (each
    sample's best motion, kept for a drawing of a few thousand samples, would make the
    first iteration's labels — and its data costs and graph cuts — grow with the drawing).
    """
    if index.size <= most:
        return index
    side = max(1, int(np.ceil(np.sqrt(most))))
    lo = where.min(0)
    size = max(float(np.ptp(where, axis=0).max()), 1e-12) / side
    cell_xy = np.minimum(((where - lo) / size).astype(np.int64), side - 1)
    cell = cell_xy[:, 1] * side + cell_xy[:, 0]
    order = np.lexsort((-score, cell))
    sorted_cell = cell[order]
    rank = np.empty(index.size, np.int64)
    rank[order] = np.arange(index.size) - np.searchsorted(sorted_cell, sorted_cell, side="left")
    pick = np.lexsort((-score, rank))[:most]
    return index[np.sort(pick)]


def spread_choice(n: int, k: int, offset: float = 0.5) -> NDArray[np.int64]:
    """``k <= n`` distinct indices of ``range(n)``, sorted and evenly spread.

    Index ``floor((i + offset) n / k)`` for ``i < k`` (``0 <= offset < 1``): samples, which run
    along the curves, are chosen all over the drawing, and a pool's labels all over its order.
    No seed enters: the deterministic choice of ``Config.random_choices = False``.
    """
    return np.floor((np.arange(k) + offset) * (n / max(k, 1))).astype(np.int64).clip(0, n - 1)


def prune(
    pool: Candidates, p: Array, v: Array, field: NearestField, config: Config,
    rng: np.random.Generator, component: NDArray[np.int64], cancel=None,
) -> Candidates | None:
    """Keep the candidates that explain the most reference samples (at most ``max_candidates``).

    Scores use the quick (grid-cell) distance. Half the budget goes to the candidates that best
    explain the neighbourhood of their own
    source sample (:func:`local_scores`, the best few per sample, so every part keeps its own
    good motions, then one per coarse cell of ``coarse_angle`` x ``coarse_translation``); the
    rest to the best overall, scored by ``Σ (cap - cost)`` on a fixed
    subset of ``score_points`` reference samples.
    """
    if len(pool) <= config.max_candidates:
        return pool
    n = p.shape[0]
    local = local_scores(pool, p, field, config, component, sub(cancel, 0.0, 0.25))
    if local is None:
        return None
    k = min(n, config.score_points)
    subset = (np.sort(rng.choice(n, size=k, replace=False)) if config.random_choices
              else spread_choice(n, k))
    score = np.empty(len(pool))
    gain = gain_grid(field, config.data_cost_cap)
    step = max(1, config.chunk_elements // subset.size)
    overall = sub(cancel, 0.25, 1.0)
    fast = _fast_support(len(pool), subset.size)
    for start in range(0, len(pool), step):
        if checkpoint(overall, start / len(pool)):
            return None
        sl = slice(start, min(start + step, len(pool)))
        if fast:
            score[sl] = _support_kernel(field, pool, sl, p, subset[None],
                                        np.zeros(sl.stop - sl.start, np.int64), gain)
            continue
        _support_blocks(pool, field, p, subset[None], None, gain, score, sl.start, sl.stop)
    per_sample = max(1, (config.max_candidates // 2) // max(1, n))
    order = np.lexsort((-local, pool.source))
    src = pool.source[order]
    group_start = np.searchsorted(src, src, side="left")
    rank = np.arange(order.size) - group_start
    # Many samples of one part propose nearly the same motion: keep one per coarse cell.
    chosen = np.zeros(len(pool), dtype=bool)
    winners = _coarse_unique(pool, order[rank < per_sample], local, config)
    chosen[spread(winners, p[pool.source[winners]], local[winners],
                  config.max_local_candidates)] = True
    remaining = config.max_candidates - int(chosen.sum())
    if remaining > 0:
        rest = np.flatnonzero(~chosen)
        best = _coarse_unique(pool, rest, score, config)
        best = best[np.argsort(-score[best], kind="stable")[:remaining]]
        chosen[best] = True
    return pool.take(np.flatnonzero(chosen))
