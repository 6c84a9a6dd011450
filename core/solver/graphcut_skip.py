"""Per-tree move bounds kept up to date across expansion moves (issue 16).

Plain alpha-expansion (:func:`.graphcut._cycles`) tries every label in every cycle; after the
first cycle almost every move changes nothing (on the 250-curve Kenney sprite, 31 of 4,278 moves
of its first cut's later cycles do), yet each costs a max-flow. :mod:`.graphcut_bound`'s forest
bound proves, for all labels at once, which moves cannot lower the energy, and gco applies a
move only when it lowers the energy; so a cycle that skips those labels makes the moves of a
plain cycle, in the same order, with the same results. The bound holds for one labelling,
though, and a cycle changes the labelling many times.

The forest bound is a sum over the forest's trees, one per connected part of the neighbour
graph (14 on that sprite): :class:`TreeBounds` keeps each tree's share per label and after a
move recomputes only the trees it can have loosened — those holding a site that changed label
and those holding a site of a label that lost sites (whose label-cost share ``h / n_l`` per
site grew). Elsewhere nothing in a tree's share changed except the shares of labels that
*gained* sites, which only shrank: the kept value is still a lower bound.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..geometry import Array
from .graphcut_bound import compiled, deepest_first, forest, kernel_inputs, move_bound, relabel

#: Sites x labels of bound shares computed between two cancel checks (a first cut's shares at
#: 20,000 samples were 0.5 s of work in one call).
UPDATE_ENTRIES = 2_000_000


class TreeBounds:
    """Each forest tree's share of every label's move bound, for one cut's problem.

    Parameters
    ----------
    data : (S, L) float64
        Data costs.
    edges : (E, 2) int64
    weights : (E,) float64
    label_cost : float
    labels : (S,) int64
        The labelling the forest is built from (its same-label edges preferred) and the
        shares are first computed for.
    cancel : threading.Event, optional
        Asked between blocks of :data:`UPDATE_ENTRIES` (:attr:`cancelled` says if it stopped
        the first shares).
    """

    def __init__(self, data: Array, edges: NDArray[np.int64], weights: Array,
                 label_cost: float, labels: NDArray[np.int64], cancel: Any = None) -> None:
        self.data = np.ascontiguousarray(data, dtype=np.float64)
        self.edges, self.weights, self.label_cost = edges, weights, label_cost
        tree = self.tree = forest(edges, weights, labels)
        sites, n_labels = data.shape
        self.order = deepest_first(tree)
        #: (S,) index (into ``tree.roots``) of each site's tree
        self.tree_of = np.empty(sites, np.int64)
        self.tree_of[tree.roots] = np.arange(tree.roots.size)
        for level in reversed(tree.levels):  # shallowest first: each parent's tree is known
            self.tree_of[level] = self.tree_of[tree.parent[level]]
        self._kernel: Any = compiled("root_bounds")
        #: (R, L) each tree's share of each label's bound
        self.shares = np.zeros((tree.roots.size, n_labels))
        self.cancelled = self.update(labels, np.arange(tree.roots.size), 0, None, cancel)

    def update(self, labels: NDArray[np.int64], trees: NDArray[np.int64], first: int,
               counts: NDArray[np.int64] | None = None, cancel: Any = None) -> bool:
        """Recompute the shares of the trees ``trees`` (indices into ``tree.roots``) for the
        labels ``first, ..., L - 1``, for the labelling ``labels`` (``counts``: its sites per
        label, if the caller has them), a block of labels at a time (each label's share is
        its own, so the blocks give the whole update's numbers); whether ``cancel`` stopped
        it (the shares are then part old, part new: a stopped cut uses them no more)."""
        data, edges, weights, h = self.data, self.edges, self.weights, self.label_cost
        n_labels = data.shape[1]
        if trees.size == 0 or first >= n_labels:
            return False
        if counts is None:
            counts = np.bincount(labels, minlength=n_labels)
        if self._kernel is None:
            tree = relabel(self.tree, edges, weights, labels)
            rows, sites_in = np.arange(self.shares.shape[0]), data.shape[0]

            def shares(alphas: NDArray[np.int64]) -> Array:
                return move_bound(data, edges, weights, h, labels, counts, tree, alphas,
                                  by_tree=True)
        else:
            inside = np.zeros(self.tree.roots.size, bool)
            inside[trees] = True
            site_in = inside[self.tree_of]
            base, cut_p, cut_q, cut_w = kernel_inputs(data, edges, weights, h, labels, counts,
                                                      self.tree, site_in)
            sites, order = np.flatnonzero(site_in), self.order[site_in[self.order]]
            rows, sites_in = trees, sites.size

            def shares(alphas: NDArray[np.int64]) -> Array:
                return self._kernel(data, alphas, labels, base, cut_p, cut_q, cut_w, sites,
                                    order, self.tree.parent, self.tree.weight,
                                    self.tree.roots[trees])
        step = max(1, UPDATE_ENTRIES // max(1, sites_in))
        for lo in range(first, n_labels, step):
            if lo > first and cancel is not None and cancel.is_set():
                return True
            stop = min(lo + step, n_labels)
            self.shares[rows, lo:stop] = shares(np.arange(lo, stop))
        return False

    def lower(self, alpha: int, counts: NDArray[np.int64]) -> float:
        """A lower bound of the energy change of label ``alpha``'s best expansion move
        (``counts``: sites per label now)."""
        extra = self.label_cost if counts[alpha] == 0 else 0.0
        return float(self.shares[:, alpha].sum()) + extra

    def moved(self, before: NDArray[np.int64], after: NDArray[np.int64]) -> NDArray[np.int64]:
        """The trees whose shares a move from ``before`` to ``after`` can have loosened."""
        changed = before != after
        lost = np.zeros(self.shares.shape[1], bool)
        lost[before[changed]] = True
        touched = changed | lost[after]
        return np.unique(self.tree_of[touched])
