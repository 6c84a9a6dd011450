"""The forest bound of :mod:`.graphcut_bound` as one compiled loop (numba; imported only when
the short-list expansion of :mod:`.graphcut` certifies a labelling).

:func:`tree_bounds` returns, for each label α, the same lower bound on the best α-expansion
move's energy change as :func:`.graphcut_bound.move_bound` (a test compares them), without
its ``(S, A)`` temporaries: labels are taken in blocks of :data:`BLOCK` so the two message
tables of a block stay in cache.
"""

from __future__ import annotations

from typing import Any

import numba
import numpy as np

#: Labels bounded together (two ``(S, BLOCK)`` float64 tables: 0.8 MB at 3,000 sites).
BLOCK = 16

njit = numba.njit(cache=True, nogil=True, error_model="numpy")


@njit
def _messages(data: Any, alphas: Any, lo: int, width: int, labels: Any, base: Any,
              cut_p: Any, cut_q: Any, cut_w: Any, sites: Any, order: Any, parent: Any,
              weight: Any, m0: Any, m1: Any) -> None:  # pragma: no cover - compiled
    """The forest's min-sum messages for labels ``alphas[lo:lo + width]``, passed up to the
    roots: ``m0[r, k]``/``m1[r, k]`` the least ΔE of root ``r``'s tree with ``r`` keeping its
    label / taking the label (:func:`.graphcut_bound.move_bound`), over ``sites``."""
    for i in range(sites.shape[0]):
        p = sites[i]
        own = labels[p]
        for k in range(width):
            a = alphas[lo + k]
            m0[p, k] = 0.0
            m1[p, k] = np.inf if own == a else data[p, a] - base[p]
    for e in range(cut_p.shape[0]):  # a neighbour labelled α saves the whole weight
        q_label = labels[cut_q[e]]
        p = cut_p[e]
        for k in range(width):
            if alphas[lo + k] == q_label:
                m1[p, k] -= cut_w[e]
    for i in range(order.shape[0]):
        p = order[i]
        par = parent[p]
        w = weight[p]
        same = labels[p] == labels[par]
        for k in range(width):
            x0 = m0[p, k]
            x1 = m1[p, k]
            if same:  # w [x_child != x_parent]
                t0 = min(x0, x1 + w)
                t1 = min(x0 + w, x1)
            else:  # -w x_child x_parent
                t0 = min(x0, x1)
                t1 = min(x0, x1 - w)
            m0[par, k] += t0
            m1[par, k] += t1


@njit
def tree_bounds(data: Any, alphas: Any, labels: Any, base: Any, cut_p: Any, cut_q: Any,
                cut_w: Any, order: Any, parent: Any, weight: Any, roots: Any,
                counts: Any, label_cost: float) -> Any:  # pragma: no cover - compiled
    """(A,) lower bounds of the best expansion move's ΔE for the labels ``alphas``.

    ``base[p] = D(p, l_p) + loose[p] + h / n_{l_p}``; ``cut_p, cut_q, cut_w`` list every edge
    whose sites have different labels, in both directions; ``order`` the non-root sites of
    the forest deepest first; ``parent``/``weight`` the forest edge up from each site.
    """
    sites = np.arange(data.shape[0])
    n_alpha = alphas.shape[0]
    out = np.empty(n_alpha)
    m0 = np.empty((data.shape[0], BLOCK))
    m1 = np.empty((data.shape[0], BLOCK))
    for lo in range(0, n_alpha, BLOCK):
        width = min(lo + BLOCK, n_alpha) - lo
        _messages(data, alphas, lo, width, labels, base, cut_p, cut_q, cut_w, sites, order,
                  parent, weight, m0, m1)
        for k in range(width):
            total = 0.0
            for r in range(roots.shape[0]):
                total += min(m0[roots[r], k], m1[roots[r], k])
            if counts[alphas[lo + k]] == 0:
                total += label_cost
            out[lo + k] = total
    return out


@njit
def root_bounds(data: Any, alphas: Any, labels: Any, base: Any, cut_p: Any, cut_q: Any,
                cut_w: Any, sites: Any, order: Any, parent: Any, weight: Any,
                roots: Any) -> Any:  # pragma: no cover - compiled
    """(R, A) the forest minimum of :func:`tree_bounds` per tree, for the trees ``roots``
    only: ``sites`` lists their sites, ``order`` their non-root sites deepest first and
    ``cut_p``/``cut_q``/``cut_w`` their different-label edges (both directions). No label
    cost term: the caller sums the trees and adds ``h`` for unused labels."""
    n_alpha = alphas.shape[0]
    out = np.empty((roots.shape[0], n_alpha))
    m0 = np.empty((data.shape[0], BLOCK))
    m1 = np.empty((data.shape[0], BLOCK))
    for lo in range(0, n_alpha, BLOCK):
        width = min(lo + BLOCK, n_alpha) - lo
        _messages(data, alphas, lo, width, labels, base, cut_p, cut_q, cut_w, sites, order,
                  parent, weight, m0, m1)
        for r in range(roots.shape[0]):
            for k in range(width):
                out[r, lo + k] = min(m0[roots[r], k], m1[roots[r], k])
    return out
