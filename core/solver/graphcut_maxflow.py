"""A permissive alpha-expansion backend: label costs and Potts weights on SciPy's max-flow.

The same energy as :func:`toonrig.core.solver.graphcut.energy` (eqs. 4.1-4.9 with a cost per
label in use), minimised by alpha-expansion (Boykov, Veksler & Zabih 2001) with the label-cost
construction of Delong, Osokin, Isack & Boykov (2012): each expansion move is one s-t minimum cut
of a graph with one node per site that may change and one auxiliary node per label in use.
The cuts are computed by ``scipy.sparse.csgraph.maximum_flow`` (Dinic; BSD licence).

Cutting is the cheap part; Python's per-call overhead is not. So the backend

* skips a label whose move provably cannot lower the energy: a per-site bound
  (:func:`_may_improve`), then the exact minimum over a spanning forest
  (:mod:`.graphcut_bound`) for the labels the first one keeps, and
* cuts several labels' moves in one call (their graphs side by side between one source and one
  sink), then applies the first that lowers the energy: the same sequence of moves as
  expanding one label at a time, label by label.

Capacities are integers (SciPy's max-flow takes int32), so each move's costs are scaled to
:data:`RESOLUTION` steps per unit where one call's capacities fit in int32, fewer when many
big graphs share a call; a move is applied only if the *exact* float energy drops, so rounding
can at worst miss a move worth less than the rounding, never raise the energy. The cycle
cap bounds the work as on the gco path (DESIGN, pitfalls).

References
----------
Y. Boykov, O. Veksler, R. Zabih, "Fast approximate energy minimization via graph cuts",
IEEE TPAMI 23(11), 2001.
A. Delong, A. Osokin, H. Isack, Y. Boykov, "Fast approximate energy minimization with label
costs", IJCV 96(1), 2012 (section 3: the expansion move with label costs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..geometry import Array
from .graphcut_bound import Forest, forest, move_bound, relabel

#: Largest total capacity of one max-flow call: SciPy's flows are int32.
CAPACITY_LIMIT = 2**30
#: Integer steps per unit of energy when the capacity limit allows it.
RESOLUTION = 1000.0
#: Most labels cut in one call.
MAX_BATCH = 128
#: With at most this many hopeful labels in a window of a small problem (at most
#: ``SMALL_SITES`` sites and ``8 * FEW_LABELS`` labels), cut them all at once (one call)
#: instead of screening them with the forest bound first (on big graphs a cut costs more).
FEW_LABELS = 8
SMALL_SITES = 1000
#: A move is applied when it lowers the energy by more than this fraction of it.
RELATIVE_TOLERANCE = 1e-9


@dataclass(frozen=True, eq=False)
class _State:
    """What every move of one labelling shares (recomputed after each applied move)."""

    labels: NDArray[np.int64]
    energy: float
    kept_cost: Array  # (S,) data cost of each site's current label
    counts: NDArray[np.int64]  # (L,) sites per label
    bound_base: Array  # (S,) subtracted from D(p, alpha) in the skip bound
    edge_a: NDArray[np.int64]  # (E,) current label at each edge's first and second site
    edge_b: NDArray[np.int64]
    cut: NDArray[np.int64]  # (C,) the edges whose sites have different labels now
    tree: list[Forest]  # the spanning forest of the tree bound, made when first needed


def move_energy(data: Array, edges: NDArray[np.int64], weights: Array, label_cost: float,
                labels: NDArray[np.int64]) -> float:
    """E = Σ D(s, l_s) + Σ w [l_a ≠ l_b] + label_cost · #labels used (as graphcut.energy)."""
    d = float(data[np.arange(data.shape[0]), labels].sum())
    s = float(weights[labels[edges[:, 0]] != labels[edges[:, 1]]].sum()) if edges.size else 0.0
    return d + s + label_cost * np.unique(labels).size


def _state(data: Array, edges: NDArray[np.int64], weights: Array, label_cost: float,
           labels: NDArray[np.int64], energy: float) -> _State:
    sites, n_labels = data.shape
    kept = data[np.arange(sites), labels]
    fa, fb = labels[edges[:, 0]], labels[edges[:, 1]]
    cut = fa != fb
    # Half the Potts weight on p's edges that are cut now (the other half: _may_improve).
    half = 0.5 * weights[cut]
    broken = np.bincount(edges[cut, 0], half, sites) + np.bincount(edges[cut, 1], half, sites)
    counts = np.bincount(labels, minlength=n_labels)
    base = kept + broken
    if label_cost > 0.0:
        base = base + label_cost / counts[labels]
    return _State(labels, energy, kept, counts, base, fa, fb, np.flatnonzero(cut), [])


def _may_improve(data: Array, edges: NDArray[np.int64], weights: Array, state: _State,
                 label_cost: float, alphas: NDArray[np.int64]) -> NDArray[np.bool_]:
    """Which labels' moves might lower the energy (False: provably none can).

    Switching a set A of sites to α changes the energy by at least
    Σ_{p∈A} (D(p, α) − D(p, l_p) − b_p(α) − h / n_{l_p}) + h [α unused]. Only a cut edge can
    become uncut: one to a site labelled α when its other site switches (b_p(α) takes all its
    weight w), any other only when both its sites switch (each takes w / 2). h / n_l shares the
    label cost of l among its n_l sites (it is saved only when all of them switch). If no
    subset can make the sum negative, the move is skipped without a cut.
    """
    gain = data[:, alphas] - state.bound_base[:, None]
    column = np.full(data.shape[1], -1, np.int64)
    column[alphas] = np.arange(alphas.size)
    # The other half of the weight of cut edges whose far site is labelled α.
    for near, far in ((0, state.edge_b), (1, state.edge_a)):
        k = column[far[state.cut]]
        hit = k >= 0
        np.add.at(gain, (edges[state.cut[hit], near], k[hit]), -0.5 * weights[state.cut[hit]])
    own = column[state.labels]
    mine = own >= 0
    gain[np.flatnonzero(mine), own[mine]] = 0.0  # sites already labelled α do not move
    best = np.minimum(gain, 0.0).sum(0)
    if label_cost > 0.0:
        best = best + np.where(state.counts[alphas] == 0, label_cost, 0.0)
    limit = RELATIVE_TOLERANCE * max(1.0, abs(state.energy))
    return best < -limit


def _move_graph(data: Array, edges: NDArray[np.int64], weights: Array, label_cost: float,
                state: _State, alpha: int):
    """The s-t graph of one expansion move (x_p = 1: site p takes α; sink side).

    Returns ``(sites, n_nodes, tails, heads, caps, infinite)``: the sites that may change
    (node i is ``sites[i]``), the node count without source and sink (source and sink are
    the ids ``-1`` and ``-2`` in ``tails``/``heads``), and the arcs (``infinite`` marks the
    label-cost constraints, capacity set later).
    """
    f = state.labels
    sites_all = data.shape[0]
    active = f != alpha
    sites = np.flatnonzero(active)
    node = np.cumsum(active) - 1
    fa, fb = state.edge_a, state.edge_b
    aa, ab = fa == alpha, fb == alpha
    keep = state.kept_cost.copy()  # cost of x_p = 0
    # An edge to a site already labelled α costs w unless p takes α too.
    one = aa != ab
    keep += np.bincount(np.where(aa[one], edges[one, 1], edges[one, 0]), weights[one], sites_all)
    both = ~(aa | ab)
    same = both & (fa == fb)
    diff = both & (fa != fb)
    # E(0,0)=w, E(0,1)=E(1,0)=w, E(1,1)=0 = w [x_b = 0] + w [x_a = 0, x_b = 1].
    keep += np.bincount(edges[diff, 1], weights[diff], sites_all)
    u0 = keep[sites]
    u1 = data[sites, alpha]
    d = u1 - u0
    n = sites.size
    ids = np.arange(n)
    sa, sb = node[edges[same, 0]], node[edges[same, 1]]
    tails = [sa, sb, node[edges[diff, 0]], np.full(n, -1), ids]
    heads = [sb, sa, node[edges[diff, 1]], ids, np.full(n, -2)]
    caps = [weights[same], weights[same], weights[diff], np.maximum(d, 0.0), np.maximum(-d, 0.0)]
    return label_cost_graph(sites, f[sites], state.counts, label_cost, alpha, tails, heads, caps)


def label_cost_graph(sites: NDArray[np.int64], site_labels: NDArray[np.int64],
                     counts: NDArray[np.int64], label_cost: float, alpha: int,
                     tails: list, heads: list, caps: list):
    """An expansion move's graph (:func:`_move_graph`'s tuple) from its site arcs, with the
    label-cost nodes and arcs of Delong et al. (2012) added.

    ``sites`` are the sites that may change (node ``i`` is ``sites[i]``), ``site_labels``
    their labels now, ``counts`` the sites per label now; ``tails``, ``heads`` and ``caps``
    the finite arcs so far (source ``-1``, sink ``-2``).
    """
    n = sites.size
    ids = np.arange(n)
    infinite_t: list[NDArray[np.int64]] = []
    infinite_h: list[NDArray[np.int64]] = []
    n_nodes = n
    if label_cost > 0.0:
        # Delong et al. (2012), eq. (8): α unused -> h [some x_p = 1]: node y paid when on the
        # sink side, with y -> p infinite (x_p = 1 forces y = 1).
        if counts[alpha] == 0:
            y = n_nodes
            n_nodes += 1
            tails.append(np.array([-1]))
            heads.append(np.array([y]))
            caps.append(np.array([label_cost]))
            infinite_t.append(np.full(n, y))
            infinite_h.append(ids)
        # Each other label l in use -> h [some x_p = 0, l_p = l]: node z_l paid when on the
        # source side, with p -> z_l infinite (x_p = 0 forces z_l = 0).
        others = np.flatnonzero(counts)
        others = others[others != alpha]
        z = np.full(counts.size, -1, np.int64)
        z[others] = n_nodes + np.arange(others.size)
        n_nodes += others.size
        tails.append(z[others])
        heads.append(np.full(others.size, -2))
        caps.append(np.full(others.size, label_cost))
        infinite_t.append(ids)
        infinite_h.append(z[site_labels])
    fin_t, fin_h, fin_c = np.concatenate(tails), np.concatenate(heads), np.concatenate(caps)
    inf_t = np.concatenate(infinite_t) if infinite_t else np.zeros(0, np.int64)
    inf_h = np.concatenate(infinite_h) if infinite_h else np.zeros(0, np.int64)
    return sites, n_nodes, fin_t, fin_h, fin_c, inf_t, inf_h


def _cut_batch(graphs: list) -> list[NDArray[np.bool_]]:
    """Minimum cuts of several move graphs in one max-flow call; x (sink side) per graph."""
    from scipy.sparse import csr_array
    from scipy.sparse.csgraph import breadth_first_order, maximum_flow

    share = CAPACITY_LIMIT // len(graphs)
    offsets = np.cumsum([0] + [g[1] for g in graphs])
    source, sink = int(offsets[-1]), int(offsets[-1]) + 1
    tails, heads, caps = [], [], []
    for (_, _, ft, fh, fc, it, ih), off in zip(graphs, offsets[:-1], strict=True):
        total = float(fc.sum())
        scale = min(RESOLUTION, (share - 1) / (2.0 * total)) if total > 0 else 1.0
        ci = np.rint(fc * scale).astype(np.int64)
        big = int(ci.sum()) + 1  # more than any finite cut of this graph
        ends = (ft, fh)
        t, h = (np.where(e == -1, source, np.where(e == -2, sink, e + off)) for e in ends)
        tails += [t, it + off]
        heads += [h, ih + off]
        caps += [ci, np.full(it.size, big, np.int64)]
    t, h, c = np.concatenate(tails), np.concatenate(heads), np.concatenate(caps)
    keep = c > 0
    t, h, c = t[keep], h[keep], c[keep]
    n = sink + 1
    # Both directions present (zero reverse arcs) so the flow has the capacities' structure.
    graph = csr_array((np.concatenate([c, np.zeros_like(c)]).astype(np.int32),
                       (np.concatenate([t, h]), np.concatenate([h, t]))), shape=(n, n))
    graph.sum_duplicates()
    flow = maximum_flow(graph, source, sink).flow
    if flow.nnz == graph.nnz and np.array_equal(flow.indices, graph.indices):
        open_ = (graph.data - flow.data) > 0
        indptr = np.concatenate([[0], np.cumsum(open_)])[graph.indptr]
        residual = csr_array((np.ones(int(open_.sum()), np.int8), graph.indices[open_], indptr),
                             shape=(n, n))
    else:  # pragma: no cover - SciPy changed its flow layout
        residual = csr_array(graph - flow)
        residual.data = (residual.data > 0).astype(np.int8)
        residual.eliminate_zeros()
    reached = breadth_first_order(residual, source, directed=True, return_predecessors=False)
    moves = np.ones(n, bool)
    moves[reached] = False
    return [moves[off:off + g[0].size] for g, off in zip(graphs, offsets[:-1], strict=True)]


def expand_maxflow(data: Array, edges: NDArray[np.int64], weights: Array, label_cost: float,
                   max_cycles: int, cancel=None, start: int | None = None):
    """Alpha-expansion with label costs on SciPy's max-flow (the call shape of ``expand``).

    Parameters
    ----------
    data : (S, L) float64
        Data cost of each label at each site.
    edges : (E, 2) int64
        Undirected neighbour pairs, each listed once.
    weights : (E,) float64
        Potts weight of each edge (paid when its sites take different labels), >= 0.
    label_cost : float
        Cost of each label in use, >= 0.
    max_cycles : int
        Cap on expansion cycles (each cycle tries every label once, in order).
    cancel : threading.Event, optional
        Checked between cuts.
    start : int, optional
        Label every site starts with (default: the label with the least total data cost).

    Returns
    -------
    labels : (S,) int64
    energy : float
    cancelled : bool
    """
    data = np.asarray(data, np.float64)
    edges = np.asarray(edges, np.int64).reshape(-1, 2)
    weights = np.asarray(weights, np.float64)
    sites, n_labels = data.shape
    first = int(np.argmin(data.sum(0))) if start is None else start
    labels = np.full(sites, first, np.int64)
    state = _state(data, edges, weights, label_cost,
                   labels, move_energy(data, edges, weights, label_cost, labels))
    order = np.arange(n_labels)
    # Adaptive sizes: shrink after an applied move (the rest is stale), grow after none.
    batch, screen, span = 1, MAX_BATCH, 4 * MAX_BATCH
    topology: Forest | None = None
    for _ in range(max_cycles):
        improved = False
        pos = 0
        while pos < n_labels:
            if cancel is not None and cancel.is_set():
                return state.labels, state.energy, True
            window = order[pos:pos + span]
            hopeful = window[_may_improve(data, edges, weights, state, label_cost, window)]
            if hopeful.size == 0:
                pos += window.size
                span = min(4 * MAX_BATCH, 2 * span)
                continue
            if (hopeful.size <= FEW_LABELS and n_labels <= 8 * FEW_LABELS
                    and sites <= SMALL_SITES):
                batch = max(batch, int(hopeful.size))  # few labels: one call cuts them all
            elif edges.size:
                # The tighter bound (graphcut_bound) on the next few labels the first one kept
                # (few: after an applied move the rest would be screened again).
                hopeful = hopeful[:screen]
                if not state.tree:  # one spanning forest per call, relabelled per labelling
                    if topology is None:
                        topology = forest(edges, weights, state.labels)
                    state.tree.append(relabel(topology, edges, weights, state.labels))
                bound = move_bound(data, edges, weights, label_cost, state.labels,
                                   state.counts, state.tree[0], hopeful)
                passed = hopeful[bound < -RELATIVE_TOLERANCE * max(1.0, abs(state.energy))]
                if passed.size == 0:
                    pos = int(hopeful[-1]) + 1
                    screen = min(4 * MAX_BATCH, 2 * screen)
                    continue
                hopeful = passed
            tried = hopeful[:batch]
            graphs = [_move_graph(data, edges, weights, label_cost, state, int(a)) for a in tried]
            moves = _cut_batch(graphs)
            applied = False
            for alpha, graph, move in zip(tried.tolist(), graphs, moves, strict=True):
                if not move.any():
                    continue
                proposal = state.labels.copy()
                proposal[graph[0][move]] = alpha
                e = move_energy(data, edges, weights, label_cost, proposal)
                if e < state.energy - RELATIVE_TOLERANCE * max(1.0, abs(state.energy)):
                    state = _state(data, edges, weights, label_cost, proposal, e)
                    pos = alpha + 1
                    applied = improved = True
                    break
            if applied:
                batch, screen = max(1, batch // 2), max(8, screen // 2)
                span = max(MAX_BATCH // 2, span // 2)
            else:
                pos = int(tried[-1]) + 1
                batch = min(MAX_BATCH, 2 * batch)
        if not improved:
            break
    return state.labels, state.energy, False
