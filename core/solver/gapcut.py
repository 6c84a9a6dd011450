"""Labellings that keep joints closed: alpha-expansion with a joint-gap pairwise term (issue 12).

The one-way labellings (eqs. 4.1-4.5) count only *whether* two neighbouring samples take
different labels (Potts). Under articulation the shape contexts prefer motions that slide
samples along their strokes (docs/solver.md, "Session 17"), and Potts cannot tell a slid
labelling, whose neighbouring handles disagree where they meet, from a true one, whose
handles meet at a joint. Here each neighbour pair ``(p, q)`` with labels ``a != b`` also pays

    gap_weight * min(|T_a(x) - T_b(x)|, gap_cap),    x = (x_p + x_q) / 2,

the distance between where the two handles take the pair's midpoint. For a fixed ``x`` that
distance is a (truncated) metric over labels, so each expansion move is submodular and one
s-t minimum cut (Kolmogorov & Zabih 2004) finds it; the label costs use the construction of
Delong et al. (2012) as in :mod:`.graphcut_maxflow`. The moves start from a Potts labelling
and try a short list of labels, so the energy only goes down from there.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..geometry import Array
from .graphcut_maxflow import RELATIVE_TOLERANCE, _cut_batch, label_cost_graph
from .progress import checkpoint


def pair_costs(matrices: Array, mid: Array, weights: Array, gap_weight: float, gap_cap: float,
               a: NDArray[np.int64], b: NDArray[np.int64]) -> Array:
    """``V_e(a_e, b_e)`` of each edge: Potts weight plus the truncated joint gap.

    Parameters
    ----------
    matrices : (L, 2, 3) float64
        Every label's transform.
    mid : (E, 2) float64
        Each edge's midpoint.
    weights : (E,) float64
        Potts weights.
    a, b : (E,) int64
        The two labels of each edge.

    Returns
    -------
    (E,) float64
        0 where ``a == b``.
    """
    diff = matrices[a] - matrices[b]
    moved = np.einsum("eij,ej->ei", diff[:, :, :2], mid) + diff[:, :, 2]
    gap = np.minimum(np.linalg.norm(moved, axis=1), gap_cap)
    return np.where(a == b, 0.0, weights + gap_weight * gap)


def gap_energy(data: Array, edges: NDArray[np.int64], pair: Array, label_cost: float,
               labels: NDArray[np.int64]) -> float:
    """E = Σ D(s, l_s) + Σ_e V_e + label_cost · #labels used, ``pair`` the edges' ``V_e``."""
    return (float(data[np.arange(data.shape[0]), labels].sum()) + float(pair.sum())
            + label_cost * np.unique(labels).size)


def _move_graph(data: Array, edges: NDArray[np.int64], cost, labels: NDArray[np.int64],
                label_cost: float, alpha: int, now: Array | None = None):
    """The s-t graph of expanding ``alpha`` (x_p = 1: site p takes α; sink side), in the
    tuple layout of :func:`.graphcut_maxflow._cut_batch`; ``now`` the edges' pair costs at
    ``labels`` when the caller has them."""
    f = labels
    sites_all = data.shape[0]
    active = f != alpha
    sites = np.flatnonzero(active)
    node = np.cumsum(active) - 1
    fa, fb = f[edges[:, 0]], f[edges[:, 1]]
    alpha_e = np.full(len(edges), alpha)
    e_ab = cost(fa, fb) if now is None else now  # A = V(f_p, f_q)
    e_pa = cost(fa, alpha_e)  # B = V(f_p, α)
    e_aq = cost(alpha_e, fb)  # C = V(α, f_q)
    keep = data[np.arange(sites_all), f].copy()  # cost of x_p = 0
    take = data[:, alpha].copy()  # cost of x_p = 1
    aa, ab = fa == alpha, fb == alpha
    only_p, only_q = aa & ~ab, ab & ~aa
    keep += np.bincount(edges[only_p, 1], e_aq[only_p], sites_all)  # q keeps: V(α, f_q)
    keep += np.bincount(edges[only_q, 0], e_pa[only_q], sites_all)  # p keeps: V(f_p, α)
    both = ~(aa | ab)
    # E = A + (C - A) x_p + (0 - C) x_q + (B + C - A) (1 - x_p) x_q
    ca = (e_aq - e_ab)[both]
    p_b, q_b = edges[both, 0], edges[both, 1]
    keep += np.bincount(p_b, np.maximum(-ca, 0.0), sites_all)
    take += np.bincount(p_b, np.maximum(ca, 0.0), sites_all)
    keep += np.bincount(q_b, e_aq[both], sites_all)  # -C for x_q = 1 is +C for x_q = 0
    pair = np.maximum(e_pa[both] + e_aq[both] - e_ab[both], 0.0)
    u0, u1 = keep[sites], take[sites]
    d = u1 - u0
    n = sites.size
    ids = np.arange(n)
    tails = [node[p_b], np.full(n, -1), ids]
    heads = [node[q_b], ids, np.full(n, -2)]
    caps = [pair, np.maximum(d, 0.0), np.maximum(-d, 0.0)]
    return label_cost_graph(sites, f[sites], np.bincount(f, minlength=data.shape[1]),
                            label_cost, alpha, tails, heads, caps)


def shortlist(data: Array, labels: NDArray[np.int64], most: int) -> NDArray[np.int64]:
    """The labels in use, then the ``most`` labels cheapest at the most sites."""
    best = np.bincount(np.argmin(data, axis=1), minlength=data.shape[1])
    ranked = np.argsort(-best, kind="stable")[:most]
    ranked = ranked[best[ranked] > 0]
    return np.unique(np.concatenate([np.unique(labels), ranked]))


def refine(data: Array, edges: NDArray[np.int64], weights: Array, points: Array,
           matrices: Array, label_cost: float, labels: NDArray[np.int64], gap_weight: float,
           gap_cap: float, candidates: int, max_cycles: int, cancel=None
           ) -> tuple[NDArray[np.int64], bool]:
    """Lower the joint-gap energy from ``labels`` by expansion moves over a short list.

    Parameters
    ----------
    data : (S, L) float64
    edges : (E, 2) int64
    weights : (E,) float64
        Potts weights.
    points : (S, 2) float64
        Each site's position (solver units).
    matrices : (L, 2, 3) float64
        Each label's transform.
    labels : (S,) int64
        The start (a Potts labelling).

    cancel : threading.Event or progress callback, optional
        Checked before every move.

    Returns
    -------
    labels : (S,) int64
        Labels whose energy (:func:`gap_energy`) is at most the start's.
    cancelled : bool
        Whether ``cancel`` stopped the moves (``labels`` are the best so far).
    """
    if edges.size == 0 or gap_weight <= 0.0:
        return labels, False
    mid = 0.5 * (points[edges[:, 0]] + points[edges[:, 1]])

    def cost(a, b):
        return pair_costs(matrices, mid, weights, gap_weight, gap_cap, a, b)

    f = labels.copy()
    now = cost(f[edges[:, 0]], f[edges[:, 1]])  # the pair costs at ``f``
    current = gap_energy(data, edges, now, label_cost, f)
    for _ in range(max_cycles):
        improved = False
        for alpha in shortlist(data, f, candidates):
            if checkpoint(cancel, 1.0):
                return f, True
            graph = _move_graph(data, edges, cost, f, label_cost, int(alpha), now)
            if graph[0].size == 0:
                continue
            moves = _cut_batch([graph])[0]
            if not moves.any():
                continue
            trial = f.copy()
            trial[graph[0][moves]] = alpha
            pair = cost(trial[edges[:, 0]], trial[edges[:, 1]])
            e = gap_energy(data, edges, pair, label_cost, trial)
            if e < current - RELATIVE_TOLERANCE * abs(current):
                f, now, current, improved = trial, pair, e, True
        if not improved:
            break
    return f, False
