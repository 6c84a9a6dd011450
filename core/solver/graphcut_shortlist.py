"""Alpha-expansion over a short list of labels, then a certificate over all of them (issue 16).

On a 250-curve sprite the first forward cut has 1,426 candidate labels and ends up using 19;
gco's expansion cycle costs (labels) x (sites), so trying every label in every cycle was most
of the solve. Two phases give a labelling with the same guarantee as plain alpha-expansion
(no single label's expansion move lowers the energy), from far fewer moves:

1. **Short list.** One expansion cycle only over the labels that are the cheapest (by data
   cost, eq. 4.3) at some site (``Config.cut_shortlist`` best per site), plus the start
   label: a label that is nowhere among the best rarely wins a region.
2. **Certificate.** Every label's best move from that labelling is bounded from below at
   once (:mod:`.graphcut_bound`'s spanning-forest bound, compiled in :mod:`.graphcut_jit`);
   only the labels whose bound is negative — whose move *could* lower the energy — are
   expanded, and the round is repeated until one round changes nothing (at most the cycle
   cap). The thesis's Algorithm 1 grows its pool the same way between iterations; here it
   is done inside one cut, with a bound instead of random draws.

On the Kenney pair the labellings are those of plain expansion (docs/solver.md measures
them); elsewhere they are equally local minima, of equal or lower energy on the benchmarks.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..geometry import Array
from .graphcut_bound import compiled, deepest_first, forest, kernel_inputs, move_bound, relabel

#: Problems smaller than this (sites x labels) run plain cycles: the certificate's set-up
#: (a spanning forest, a compiled kernel) costs more than the expansions it saves.
MIN_ENTRIES = 200_000
#: ... and so do cuts over fewer sites: there plain cycles cost a fraction of a second, and
#: the short list's other local minima moved 4 of the 15 held-out soft cases (all under 250
#: samples; two better, two worse, -0.9 points within 2 % in all), so small drawings keep
#: exactly the labellings of plain expansion (docs/solver.md, "Round 4").
MIN_SITES = 500
#: The short list is used only when it is at most this share of the labels.
MAX_SHARE = 0.5


def big_problem(data: Array) -> bool:
    """Whether a cut with data costs ``data`` (S, L) is big enough for a bound's set-up to pay
    (:data:`MIN_ENTRIES`, :data:`MIN_SITES`): the short list here, the skipping cycles of
    :mod:`.graphcut_skip`."""
    sites, n_labels = data.shape
    return sites * n_labels >= MIN_ENTRIES and sites >= MIN_SITES


def shortlist(data: Array, k: int, start: int) -> NDArray[np.int64] | None:
    """The labels among the ``k`` cheapest at some site, plus ``start`` (sorted), or ``None``
    when the short list is not used (a small problem, few sites, or not much shorter).

    Parameters
    ----------
    data : (S, L) float64
        Data costs.
    k : int
        Best labels taken per site (0: no short list).
    start : int
        The label every site starts with.
    """
    sites, n_labels = data.shape
    if k <= 0 or not big_problem(data) or k >= n_labels:
        return None
    if k == 1:
        best = np.argmin(data, axis=1)
    else:
        best = np.argpartition(data, k - 1, axis=1)[:, :k].ravel()
    short = np.union1d(best, [start]).astype(np.int64)
    return short if short.size <= MAX_SHARE * n_labels else None


class Certificate:
    """Lower bounds of every label's best expansion move, for one problem.

    The spanning forest is made once, from the labelling given first (its same-label edges
    preferred); any spanning forest gives a valid bound for any labelling.
    """

    def __init__(self, data: Array, edges: NDArray[np.int64], weights: Array,
                 label_cost: float, labels: NDArray[np.int64]) -> None:
        self.data = np.ascontiguousarray(data, dtype=np.float64)
        self.edges, self.weights, self.label_cost = edges, weights, label_cost
        self.tree = forest(edges, weights, labels)
        self.order = deepest_first(self.tree)
        self._kernel: Any = compiled("tree_bounds")

    def bounds(self, labels: NDArray[np.int64]) -> Array:
        """(L,) lower bound of the energy change of each label's best expansion move from
        ``labels`` (``>= 0``: that move cannot lower the energy)."""
        data, edges, weights, h = self.data, self.edges, self.weights, self.label_cost
        n_labels = data.shape[1]
        counts = np.bincount(labels, minlength=n_labels)
        alphas = np.arange(n_labels)
        if self._kernel is None:
            tree = relabel(self.tree, edges, weights, labels)
            return move_bound(data, edges, weights, h, labels, counts, tree, alphas)
        base, cut_p, cut_q, cut_w = kernel_inputs(data, edges, weights, h, labels, counts,
                                                  self.tree)
        return self._kernel(data, alphas, labels, base, cut_p, cut_q, cut_w, self.order,
                            self.tree.parent, self.tree.weight, self.tree.roots, counts,
                            float(h))
