"""Elastic correspondence along the strokes: where a bent stroke's samples belong (issue 12).

Under bending the shape contexts of eq. 4.3 change all along a stroke, so the data term
charges the true motion more than a wrong one (docs/solver.md, "The data term under
articulation"). What bending keeps, away from the joints, is the stroke itself: the turn of
its tangent over a short stretch of arc length. This module matches each reference stroke to
the deformed stroke the current handles put it on by dynamic time warping over that turning
signature, and returns, for each reference sample, the deformed point it lands on — a
*target* the data term then prefers (:func:`target_hook`, ``Config.elastic_weight``). The
same match run the other way (deformed strokes onto the reference ones, by the handles'
inverses) gives the deformed samples targets for the reverse labelling
(``Config.elastic_reverse``).

A stroke is a connected component of the neighbour graph (eq. 4.5: consecutive samples of a
curve and curves that share an endpoint) that is a simple path or loop; a stroke that
branches (three curves at a point: a stick figure's hips) is cut at its junctions, and each
run between them is a *branch*, matched as a stroke of its own (``Config.elastic_branches``;
the junctions get no targets). Both strokes are resampled every
``elastic_spacing`` units of arc length; the warp may advance the deformed stroke by 0-3
resampled points per reference point (a stroke may stretch or shrink up to 3 times
locally), each step but the diagonal one costing ``elastic_step_penalty``. The warp refines
where the current handles put the stroke and does not re-decide it: the deformed stroke is
run the way the handles run along it, the warp starts within ``elastic_start_window`` of
where they put the stroke's start, and every match costs ``elastic_prior`` (at most) for its
distance from where they put that point, so flat stretches (a circle, a straight line) keep
the handles' answer. The work is bounded by ``elastic_cells`` warp cells per frame and
iteration (strokes beyond it get no targets).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray
from scipy.sparse import coo_matrix
from scipy.spatial import cKDTree

from ..config import Config
from ..geometry import Array, kabsch
from . import candidates as cand
from .neighbors import strokes
from .progress import checkpoint

if TYPE_CHECKING:  # oneway imports the set-up, which imports this module
    from .oneway import CostHook

IntArray = NDArray[np.int64]
#: Deformed-stroke advance of each warp step (resampled points per reference point).
STEPS = np.array([1, 2, 0, 3])


def ordered_strokes(n: int, edges: IntArray, component: IntArray | None = None,
                    min_samples: int = 4, split: bool = False) -> list[tuple[IntArray, bool]]:
    """The simple strokes of a neighbour graph, each as its samples in order.

    Parameters
    ----------
    n : int
        Samples.
    edges : (E, 2) int64
        Undirected neighbour edges.
    component : (n,) int64, optional
        Each sample's connected component (:func:`.neighbors.strokes`, computed if not given;
        ignored with ``split``).
    split : bool
        Instead, the *branches* of the components that are not simple: each run between
        junctions (samples with three or more neighbours, which are left out), an open path
        of its own.

    Returns
    -------
    list of (order (k,) int64, closed bool)
        One per connected component that is a path or a loop of at least ``min_samples``
        (with ``split``: one per branch of at least ``min_samples``).
    """
    if n == 0 or edges.size == 0:
        return []
    e = np.unique(np.sort(edges, axis=1), axis=0)
    e = e[e[:, 0] != e[:, 1]]
    degree = np.bincount(e.ravel(), minlength=n)
    branching = None
    if split:
        whole = strokes(e, n)
        branching = np.bincount(whole[degree > 2], minlength=int(whole.max()) + 1)[whole] > 0
        branching &= degree <= 2  # a junction is no branch's
        e = e[(degree[e[:, 0]] <= 2) & (degree[e[:, 1]] <= 2)]
        if e.size == 0 or not branching.any():
            return []
        degree = np.bincount(e.ravel(), minlength=n)
        component = strokes(e, n)
    graph = coo_matrix((np.ones(len(e)), (e[:, 0], e[:, 1])), shape=(n, n)).tocsr()
    graph = graph + graph.T
    if component is None:
        component = strokes(e, n)
    count = int(component.max()) + 1
    out: list[tuple[IntArray, bool]] = []
    by_component = np.argsort(component, kind="stable")
    bounds = np.searchsorted(component[by_component], np.arange(count + 1))
    indptr, indices = graph.indptr, graph.indices
    for c in range(count):
        nodes = by_component[bounds[c]:bounds[c + 1]]
        if nodes.size < min_samples or degree[nodes].max() > 2:
            continue
        if branching is not None and not branching[nodes[0]]:
            continue
        ends = nodes[degree[nodes] == 1]
        closed = ends.size == 0 and nodes.size >= 3  # a lone sample is no loop
        start = int(ends[0] if ends.size else nodes[0])
        order = [start]
        previous, current = -1, start
        while len(order) < nodes.size:
            ahead = [int(j) for j in indices[indptr[current]:indptr[current + 1]]
                     if j != previous]
            if not ahead or ahead[0] == start:
                break
            previous, current = current, ahead[0]
            order.append(current)
        if len(order) == nodes.size:
            out.append((np.asarray(order, np.int64), closed))
    return out


def arc_positions(xy: Array, order: IntArray, closed: bool) -> tuple[Array, float]:
    """Arc length ``(k,)`` at each sample of a stroke (chords between samples), and its
    total length (back to the start for a loop)."""
    pts = xy[order]
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    total = float(s[-1] + (np.linalg.norm(pts[-1] - pts[0]) if closed else 0.0))
    return s, total


def point_at(xy: Array, order: IntArray, s: Array, total: float, closed: bool,
             where: Array) -> Array:
    """Points ``(k, 2)`` at arc lengths ``where`` along a stroke (linear between samples)."""
    pts = xy[order]
    if closed:
        where = np.mod(where, max(total, 1e-12))
        s = np.concatenate([s, [total]])
        pts = np.vstack([pts, pts[:1]])
    else:
        where = np.clip(where, 0.0, s[-1])
    return np.column_stack([np.interp(where, s, pts[:, 0]), np.interp(where, s, pts[:, 1])])


def resample(xy: Array, order: IntArray, closed: bool, spacing: float
             ) -> tuple[Array, Array, float]:
    """A stroke every ``spacing`` of arc length: positions ``(k,)``, points ``(k, 2)``,
    total length."""
    s, total = arc_positions(xy, order, closed)
    k = max(8, int(np.ceil(total / max(spacing, 1e-9))))
    where = np.asarray(np.arange(k) * (total / k) if closed else np.linspace(0.0, s[-1], k),
                       dtype=np.float64)
    return where, point_at(xy, order, s, total, closed, where), total


def turning(points: Array, closed: bool, window: int) -> Array:
    """The turn of the tangent ``(k,)`` (radians) from ``window`` points behind each
    resampled point to ``window`` ahead: the bend of the stroke there, the same whichever
    way the stroke lies in the plane."""
    k = points.shape[0]
    window = min(window, k - 1)
    ahead = np.vstack([points, points[:1]]) if closed else points
    chord = np.diff(ahead, axis=0)
    angle = np.unwrap(np.arctan2(chord[:, 1], chord[:, 0]))
    idx = np.arange(k)
    if closed:  # the loop's angle unrolled over three laps, so windows wrap around it
        lap = angle[-1] - angle[0] + np.angle(np.exp(1j * (angle[0] - angle[-1])))
        unrolled = np.concatenate([angle - lap, angle, angle + lap])
        return unrolled[idx + k + window] - unrolled[idx + k - window]
    angle = np.concatenate([angle, angle[-1:]])
    return angle[np.clip(idx + window, 0, k - 1)] - angle[np.clip(idx - window, 0, k - 1)]


def warp(reference: Array, deformed: Array, closed: bool, penalty: float,
         starts: IntArray | None = None, prior: Array | None = None
         ) -> tuple[IntArray, float]:
    """Dynamic time warping of two turning signatures.

    Every reference point advances the deformed index by one of :data:`STEPS`; a loop may
    start anywhere in its first lap (its signature is doubled), or only at ``starts``, and
    end anywhere; an open stroke runs end to end, or from one of ``starts`` to anywhere
    (a reference stroke that is part of a longer deformed one). ``prior`` ``(n, k)``
    (``k`` the deformed points, ``2 k`` for a loop) is added to each match's cost.

    Returns
    -------
    path : (k,) int64
        The deformed index matched to each reference point (modulo the loop's length).
    cost : float
        Total cost: signature differences plus ``penalty`` per non-diagonal step.
    """
    n, m = reference.shape[0], deformed.shape[0]
    track = np.concatenate([deformed, deformed]) if closed else deformed
    width = track.shape[0]
    big = np.inf
    dp = np.full(width, big)
    local = np.zeros(width) if prior is None else prior[0]
    if closed or starts is not None:
        first = (np.arange(m) if starts is None
                 else np.unique(np.mod(starts, m) if closed else np.clip(starts, 0, m - 1)))
        dp[first] = np.abs(reference[0] - track[first]) + local[first]
    else:
        dp[0] = abs(reference[0] - track[0]) + local[0]
    back = np.zeros((n, width), np.int8)
    extra = penalty * np.array([0.0, 1.0, 1.0, 2.0])
    options = np.full((STEPS.size, width), big)
    for i in range(1, n):
        options.fill(big)
        for k, step in enumerate(STEPS.tolist()):
            if step == 0:
                options[k] = dp + extra[k]
            else:
                options[k, step:] = dp[:-step] + extra[k]
        pick = np.argmin(options, axis=0)
        back[i] = pick
        dp = np.abs(reference[i] - track) + options[pick, np.arange(width)]
        if prior is not None:
            dp += prior[i]
    end = int(np.argmin(dp)) if closed or starts is not None else width - 1
    cost = float(dp[end])
    path = np.zeros(n, np.int64)
    j = end
    path[-1] = j
    for i in range(n - 1, 0, -1):
        j -= int(STEPS[back[i, j]])
        path[i - 1] = j
    return (path % m if closed else np.clip(path, 0, m - 1)), cost


def targets(p: Array, q: Array, ref_strokes: list[tuple[IntArray, bool]],
            def_strokes: list[tuple[IntArray, bool]], moved: Array, config: Config,
            min_length: Array | None = None) -> Array:
    """Where each reference sample lands by the elastic correspondence (module docstring).

    Parameters
    ----------
    p, q : (n, 2), (m, 2) float64
        Reference and deformed samples, solver units.
    ref_strokes, def_strokes : list of (order, closed)
        Their simple strokes (:func:`ordered_strokes`; ``Setup.paths``).
    moved : (n, 2) float64
        The reference samples moved by their current handles: each reference stroke is
        matched to the deformed stroke most of them land nearest to.
    min_length : (len(ref_strokes),) float64, optional
        The shortest arc length of each reference stroke that gets targets
        (``elastic_min_length`` for all if not given).

    Returns
    -------
    (n, 2) float64
        A deformed point per reference sample; NaN where its stroke has none.
    """
    out = np.full(p.shape, np.nan)
    if not ref_strokes or not def_strokes:
        return out
    stroke_of = np.full(q.shape[0], -1, np.int64)
    for k, (order, _) in enumerate(def_strokes):
        stroke_of[order] = k
    hit = stroke_of[cKDTree(q).query(moved)[1]]
    spacing = config.elastic_spacing
    window = max(1, int(round(config.elastic_window / max(spacing, 1e-9))))
    budget = config.elastic_cells
    if min_length is None:
        min_length = np.full(len(ref_strokes), config.elastic_min_length)
    for (order, closed), shortest in zip(ref_strokes, min_length, strict=True):
        mine = hit[order]
        if (mine >= 0).sum() < 3:
            continue
        partner = int(np.bincount(mine[mine >= 0]).argmax())
        if (mine == partner).mean() < config.elastic_min_share:
            continue
        d_order, d_closed = def_strokes[partner]
        if d_closed != closed:
            continue
        where_r, pts_r, length = resample(p, order, closed, spacing)
        if length < shortest:  # a small part: the data term knows it best
            continue
        sig_r = turning(pts_r, closed, window)
        if float(np.std(sig_r)) < config.elastic_min_bend:
            continue  # bends the same everywhere (a circle, a straight line): nothing to match
        _, pts_d, _ = resample(q, d_order, d_closed, spacing)
        cells = where_r.size * pts_d.shape[0] * (2 if closed else 1)
        if cells > budget:
            continue
        budget -= cells
        # The warp refines where the handles put the stroke, it does not re-decide it: the
        # deformed stroke runs the way the handles run along it and a loop starts near where
        # they put the stroke's start (a hand's fingers, a rectangle's corners look alike).
        s_r, total_r = arc_positions(p, order, closed)
        landed = point_at(moved, order, s_r, total_r, closed, where_r)
        near = cKDTree(pts_d).query(landed)[1].astype(np.int64)
        m = pts_d.shape[0]
        turn = np.diff(near)
        if closed:
            turn = (turn + m // 2) % m - m // 2
        if turn.sum() < 0:
            pts_d, near = pts_d[::-1], m - 1 - near
        reach = max(1, int(round(config.elastic_start_window * m)))
        starts = near[0] + np.arange(-reach, reach + 1)
        # Ties (a circle, a straight line bend nowhere) go to where the handles put the
        # stroke: each match costs a little for its distance from that landing.
        track = np.vstack([pts_d, pts_d]) if closed else pts_d
        gap = np.linalg.norm(landed[:, None, :] - track[None, :, :], axis=2)
        prior = config.elastic_prior * np.minimum(gap, config.elastic_cap) / max(
            config.elastic_cap, 1e-9)
        path, _ = warp(sig_r, turning(pts_d, closed, window), closed,
                       config.elastic_step_penalty, starts, prior)
        at = np.clip(np.rint(np.interp(s_r, where_r, np.arange(where_r.size))).astype(np.int64),
                     0, where_r.size - 1)
        out[order] = pts_d[path[at]]
    return out


def _charge(costs: Array, labels: cand.Candidates, points: Array, goal: Array,
            config: Config, cancel=None) -> Array | None:
    """The data costs with the distance to the targets added.

    Parameters
    ----------
    costs : (k, L) float64
        One direction's data costs, a row per point.
    labels : Candidates
        The ``L`` labels as they move these points (the inverses in the reverse direction).
    points, goal : (k, 2) float64
        The points and their targets (NaN: none).

    Returns
    -------
    (k, L) float64
        ``costs`` plus ``elastic_weight`` per unit of distance (at most ``elastic_cap``)
        between where each label moves each point and the point's target; ``None`` if
        ``cancel`` (a checkpoint, asked before each block of labels) stopped it.
    """
    rows = np.flatnonzero(~np.isnan(goal[:, 0]))
    if rows.size == 0:
        return costs
    step = max(1, config.chunk_elements // max(1, rows.size))
    out = costs.copy()
    mats = labels.matrices()
    for start in range(0, mats.shape[0], step):
        if checkpoint(cancel, start / max(1, mats.shape[0])):
            return None
        block = mats[start:start + step]
        moved = np.einsum("lij,nj->nli", block[:, :, :2], points[rows]) + block[None, :, :, 2]
        gap = np.linalg.norm(moved - goal[rows][:, None, :], axis=2)
        out[rows, start:start + block.shape[0]] += (config.elastic_weight
                                                    * np.minimum(gap, config.elastic_cap))
    return out


def target_hook(goal: Array, p: Array, config: Config, then: CostHook | None = None,
                reverse: tuple[Array, Array] | None = None) -> CostHook | None:
    """A data-cost hook (``oneway.CostHook``) that charges the distance to the targets.

    Parameters
    ----------
    goal : (n, 2) float64
        The reference samples' targets (NaN: none).
    p : (n, 2) float64
        The reference samples.
    then : CostHook, optional
        Applied first (the pins' hook).
    reverse : ((m, 2), (m, 2)) float64, optional
        The deformed samples and their own targets in the reference: charged in the reverse
        direction the same way (:func:`_charge`); without it the reverse costs are left as
        they are.

    Returns
    -------
    CostHook or None
        ``then`` when there is nothing to charge or ``elastic_weight`` is 0.
    """
    have_fwd = bool((~np.isnan(goal[:, 0])).any())
    have_rev = reverse is not None and bool((~np.isnan(reverse[1][:, 0])).any())
    if config.elastic_weight <= 0.0 or not (have_fwd or have_rev):
        return then

    def adjust(costs: Array, labels: cand.Candidates, backward: bool, cancel=None
               ) -> Array | None:
        if then is not None:
            got = then(costs, labels, backward, cancel)
            if got is None:
                return None
            costs = got
        if not backward:
            return _charge(costs, labels, p, goal, config, cancel)
        return costs if reverse is None else _charge(costs, labels, *reverse, config, cancel)

    return adjust


def target_candidates(p: Array, goal: Array, config: Config, moved: Array | None = None
                      ) -> cand.Candidates:
    """Rigid motions that carry windows of reference samples onto their targets: the
    ``local_support`` covered samples nearest to every ``elastic_candidate_stride``-th covered
    sample, fitted by :func:`~toonrig.core.geometry.kabsch` (batched). With ``moved`` (the
    samples where the current handles put them), only windows round samples whose target is
    ``elastic_candidate_gap`` or more units away: where the handles already agree with the
    targets, a new motion could only split a rigid part."""
    rows = np.flatnonzero(~np.isnan(goal[:, 0]))
    k = min(config.local_support, rows.size)
    if k < 3 or config.elastic_candidate_stride <= 0:
        return cand.from_matrices(np.zeros((0, 2, 3)))
    centres = rows[::config.elastic_candidate_stride]
    if moved is not None:
        centres = centres[np.linalg.norm(goal[centres] - moved[centres], axis=1)
                          >= config.elastic_candidate_gap]
        if centres.size == 0:
            return cand.from_matrices(np.zeros((0, 2, 3)))
    near = cKDTree(p[rows]).query(p[centres], k=k)[1]
    window = rows[np.asarray(near).reshape(centres.size, k)]
    return cand.from_matrices(kabsch(p[window], goal[window]))
