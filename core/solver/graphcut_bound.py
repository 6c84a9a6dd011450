"""A lower bound on the best expansion move of many labels at once, by dynamic programming.

Used by :mod:`.graphcut_maxflow` to skip labels whose move cannot lower the energy, without a
cut. Switching a set of sites (x_p = 1) to α changes the energy (graphcut.energy) by

    ΔE(x) = Σ x_p (D(p, α) − D(p, l_p)) + Σ_edges ΔV + h [α unused, x ≠ 0] − h #{l : P_l ⊆ x}.

Per edge (p, q) with weight w: same labels (neither α): ΔV = w [x_p ≠ x_q] ≥ 0; different labels,
neither α: ΔV = −w x_p x_q; q labelled α: ΔV = −w x_p. The bound keeps every term exactly on a
spanning forest of the neighbour graph and bounds the rest from below: a same-label edge off
the forest by 0, a different-label one by −w/2 (x_p + x_q), and each label's saving by a share
h / n_l per site (it is saved only when all n_l switch). The forest problem is solved exactly by
min-sum dynamic programming from the leaves up, all labels at once as columns, one tree level
per step. Its minimum, plus h if α is unused, is a lower bound of the best move's ΔE.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..geometry import Array


@dataclass(frozen=True, eq=False)
class Forest:
    """A spanning forest of the neighbour graph, rooted, by levels.

    Attributes
    ----------
    parent : (S,) int64
        Parent site, or -1 for a root.
    levels : list of (k,) int64
        Non-root sites by depth, deepest first, split so no two in one array share a parent
        (the messages are then added with plain fancy indexing).
    roots : (R,) int64
    weight : (S,) float64
        Weight of the edge to the parent.
    same : (S,) bool
        Whether that edge joins two sites of the same label.
    loose : (S,) float64
        Half the weight of different-label edges not in the forest, per site.
    depth : (S,) int64
        1 for a root.
    edge : (S,) int64
        Index of the edge to the parent (-1 for a root).
    in_tree : (E,) bool
    """

    parent: NDArray[np.int64]
    levels: list[NDArray[np.int64]]
    roots: NDArray[np.int64]
    weight: Array
    same: NDArray[np.bool_]
    loose: Array
    depth: NDArray[np.int64]
    edge: NDArray[np.int64]
    in_tree: NDArray[np.bool_]


def relabel(tree: Forest, edges: NDArray[np.int64], weights: Array,
            labels: NDArray[np.int64]) -> Forest:
    """The same forest for another labelling (any spanning forest gives a valid bound)."""
    same_edge = labels[edges[:, 0]] == labels[edges[:, 1]]
    same = np.zeros(labels.size, bool)
    child = np.flatnonzero(tree.edge >= 0)
    same[child] = same_edge[tree.edge[child]]
    return Forest(tree.parent, _levels(tree.depth, tree.parent, same), tree.roots, tree.weight,
                  same, _loose(edges, weights, tree.in_tree, same_edge, labels.size),
                  tree.depth, tree.edge, tree.in_tree)


def deepest_first(tree: Forest) -> NDArray[np.int64]:
    """The forest's non-root sites, deepest first (the compiled message passes' order)."""
    inner = np.flatnonzero(tree.depth > 1)
    return inner[np.argsort(-tree.depth[inner], kind="stable")]


def compiled(name: str) -> Any:
    """The compiled bound ``name`` of :mod:`.graphcut_jit`, or ``None`` (``TOONRIG_NO_NUMBA``
    set, as for ``kernels.py``, or numba missing): then the numpy bound."""
    if os.environ.get("TOONRIG_NO_NUMBA"):
        return None
    try:
        from . import graphcut_jit
    except Exception:  # pragma: no cover - numba missing: the numpy bound
        return None
    return getattr(graphcut_jit, name)


def kernel_inputs(data: Array, edges: NDArray[np.int64], weights: Array, label_cost: float,
                  labels: NDArray[np.int64], counts: NDArray[np.int64], tree: Forest,
                  site_in: NDArray[np.bool_] | None = None
                  ) -> tuple[Array, NDArray[np.int64], NDArray[np.int64], Array]:
    """What the compiled bounds need of one labelling: each site's own cost ``base`` (its data
    cost, half its different-label edges outside the forest, its share of its label's cost)
    and the different-label edges in both directions (``cut_p, cut_q, cut_w``; only those
    that start at a site of ``site_in`` when given)."""
    sites = data.shape[0]
    same_edge = labels[edges[:, 0]] == labels[edges[:, 1]]
    base = data[np.arange(sites), labels] + _loose(edges, weights, tree.in_tree, same_edge,
                                                  sites)
    if label_cost > 0.0:
        base = base + label_cost / counts[labels]
    cut = ~same_edge if site_in is None else ~same_edge & site_in[edges[:, 0]]
    at = np.flatnonzero(cut)
    cut_p = np.concatenate([edges[at, 0], edges[at, 1]])
    cut_q = np.concatenate([edges[at, 1], edges[at, 0]])
    cut_w = np.concatenate([weights[at], weights[at]]).astype(np.float64)
    return base, cut_p, cut_q, cut_w


def _loose(edges: NDArray[np.int64], weights: Array, in_tree: NDArray[np.bool_],
           same_edge: NDArray[np.bool_], sites: int) -> Array:
    off = ~in_tree & ~same_edge
    a, b = edges[off, 0], edges[off, 1]
    return np.asarray(0.5 * (np.bincount(a, weights[off], sites)
                             + np.bincount(b, weights[off], sites)), np.float64)


def forest(edges: NDArray[np.int64], weights: Array, labels: NDArray[np.int64]) -> Forest:
    """The spanning forest that keeps same-label edges first (their terms matter most)."""
    from scipy.sparse import csr_array
    from scipy.sparse.csgraph import (
        connected_components,
        minimum_spanning_tree,
        shortest_path,
    )

    sites = labels.size
    a, b = edges[:, 0], edges[:, 1]
    same_edge = labels[a] == labels[b]
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    key = lo * sites + hi
    # One edge per site pair (a same-label one first), then the spanning tree of those.
    order = np.lexsort((~same_edge, key))
    first = np.ones(order.size, bool)
    first[1:] = key[order][1:] != key[order][:-1]
    pick = order[first & (lo[order] != hi[order])]
    cost = np.where(same_edge[pick], 1.0, 2.0)
    tree = minimum_spanning_tree(csr_array((cost, (lo[pick], hi[pick])), shape=(sites, sites)))
    tree = tree.tocoo()
    in_tree = np.zeros(edges.shape[0], bool)
    by_key = np.argsort(key[pick])
    t_key = np.minimum(tree.row, tree.col) * sites + np.maximum(tree.row, tree.col)
    in_tree[pick[by_key[np.searchsorted(key[pick], t_key, sorter=by_key)]]] = True
    # Root each tree at its centre (half the levels of rooting it at an end).
    t_a, t_b = a[in_tree], b[in_tree]
    comps = connected_components(
        csr_array((np.ones(t_a.size), (t_a, t_b)), shape=(sites, sites)), directed=False)[1]

    def from_virtual(starts):
        """Hops from a virtual site joined to ``starts``, and each site's predecessor."""
        rows = np.concatenate([t_a, t_b, np.full(starts.size, sites)])
        cols = np.concatenate([t_b, t_a, starts])
        g = csr_array((np.ones(rows.size), (rows, cols)), shape=(sites + 1, sites + 1))
        dist, pred = shortest_path(g, unweighted=True, indices=sites, return_predecessors=True)
        return dist[:sites].astype(np.int64), pred[:sites]

    def farthest(dist):
        last = np.lexsort((dist, comps))
        ends = np.r_[np.flatnonzero(comps[last][1:] != comps[last][:-1]), sites - 1]
        return last[ends]

    hops, _ = from_virtual(np.unique(comps, return_index=True)[1])
    u = farthest(hops)
    hops, pred = from_virtual(u)
    centre = farthest(hops)
    steps = (hops[centre] - 1) // 2
    for i in range(int(steps.max(initial=0))):
        centre = np.where(i < steps, pred[centre], centre)
    depth, pred = from_virtual(centre)
    parent = np.where(pred == sites, -1, pred).astype(np.int64)
    weight = np.zeros(sites)
    same = np.zeros(sites, bool)
    edge = np.full(sites, -1, np.int64)
    child = np.where(parent[t_a] == t_b, t_a, t_b)
    weight[child] = weights[in_tree]
    same[child] = same_edge[in_tree]
    edge[child] = np.flatnonzero(in_tree)
    loose = _loose(edges, weights, in_tree, same_edge, sites)
    levels = _levels(depth, parent, same)
    return Forest(parent, levels, np.flatnonzero(depth == 1), weight, same, loose, depth, edge,
                  in_tree)


def _levels(depth: NDArray[np.int64], parent: NDArray[np.int64],
            same: NDArray[np.bool_]) -> list[NDArray[np.int64]]:
    """Non-root sites, deepest first, in groups where no two share a parent and all edges to
    the parent are of one kind (same labels or not)."""
    inner = np.flatnonzero(depth > 1)
    inner = inner[np.lexsort((parent[inner], -depth[inner]))]
    d, par = depth[inner], parent[inner]
    new = np.r_[True, (d[1:] != d[:-1]) | (par[1:] != par[:-1])]
    starts = np.flatnonzero(new)
    rank = np.arange(inner.size) - np.repeat(starts, np.diff(np.r_[starts, inner.size]))
    kind = same[inner]
    order = np.lexsort((kind, rank, -d))
    inner, d, rank, kind = inner[order], d[order], rank[order], kind[order]
    cuts = np.flatnonzero((d[1:] != d[:-1]) | (rank[1:] != rank[:-1])
                          | (kind[1:] != kind[:-1])) + 1
    return np.split(inner, cuts) if inner.size else []


def move_bound(data: Array, edges: NDArray[np.int64], weights: Array, label_cost: float,
               labels: NDArray[np.int64], counts: NDArray[np.int64], tree: Forest,
               alphas: NDArray[np.int64], by_tree: bool = False) -> Array:
    """(A,) lower bounds of the best expansion move's energy change, one per label in alphas;
    ``by_tree``: (R, A) each tree's share of it, without the label cost of unused labels
    (:mod:`.graphcut_skip`)."""
    sites = labels.size
    column = np.full(data.shape[1], -1, np.int64)
    column[alphas] = np.arange(alphas.size)
    unary = data[:, alphas] - data[np.arange(sites), labels][:, None] - tree.loose[:, None]
    if label_cost > 0.0:
        unary -= (label_cost / counts[labels])[:, None]
    # Different-label edges: q labelled α saves w when p switches (exact, any edge).
    cut = np.flatnonzero(labels[edges[:, 0]] != labels[edges[:, 1]])
    for p, q in ((edges[cut, 0], edges[cut, 1]), (edges[cut, 1], edges[cut, 0])):
        k = column[labels[q]]
        hit = k >= 0
        np.add.at(unary, (p[hit], k[hit]), -weights[cut[hit]])
    own = column[labels]
    mine = own >= 0
    unary[np.flatnonzero(mine), own[mine]] = np.inf  # sites labelled α do not move
    keep = np.zeros_like(unary)  # M(x = 0) per site and label
    take = unary  # M(x = 1)
    for level in tree.levels:
        m0, m1 = keep[level], take[level]
        w = tree.weight[level][:, None]
        if tree.same[level[0]]:  # w [x_child != x_parent]
            to0, to1 = np.minimum(m0, m1 + w), np.minimum(m0 + w, m1)
        else:  # -w x_child x_parent
            to0 = np.minimum(m0, m1)
            to1 = np.minimum(m0, m1 - w)
        par = tree.parent[level]
        keep[par] += to0
        take[par] += to1
    shares = np.minimum(keep[tree.roots], take[tree.roots])
    if by_tree:
        return shares
    best = shares.sum(0)
    return best + np.where(counts[alphas] == 0, label_cost, 0.0)
