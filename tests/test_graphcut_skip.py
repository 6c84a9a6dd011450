"""Skipping cycles (graphcut_skip, graphcut._skipping_cycles): bounds per tree, same labellings.

* each tree's share of the forest bound, summed (plus the label cost of unused labels), is the
  bound of graphcut_bound.move_bound, compiled and in numpy;
* after a move, the shares kept for the trees it did not touch are still lower bounds (never
  above the fresh ones), and the trees it touched are recomputed;
* expansion with ``skip`` gives the labelling and energy of plain cycles, on problems of many
  strokes (several neighbour-graph trees), with and without label costs;
* ``Config.cut_skip`` is on by default.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from toonrig.core.config import Config
from toonrig.core.solver import graphcut
from toonrig.core.solver import graphcut_shortlist as gs
from toonrig.core.solver.graphcut_bound import move_bound, relabel
from toonrig.core.solver.graphcut_skip import TreeBounds

sys.path.insert(0, str(Path(__file__).parent))
from cutkit import chains  # noqa: E402

needs_gco = pytest.mark.skipif(not graphcut.gco_available(), reason="gco is not installed")


def strokes(seed: int, sites: int, labels: int, label_cost: float = 8.0):
    """Separate figures of 36 sites (three strokes joined end to end): one tree each."""
    data, edges, weights, label_cost = chains(seed, sites, labels, label_cost, joints=False)
    ends = np.arange(11, sites - 1, 12)
    ends = ends[(ends + 1) % 36 != 0]
    edges = np.concatenate([edges, np.stack([ends, ends + 1], 1)])
    weights = np.concatenate([weights, np.full(ends.size, 5.0)])
    return data, edges, weights, label_cost


def fresh_bound(data, edges, weights, label_cost, labels, tree):
    counts = np.bincount(labels, minlength=data.shape[1])
    return move_bound(data, edges, weights, label_cost, labels, counts,
                      relabel(tree, edges, weights, labels), np.arange(data.shape[1]))


@pytest.mark.parametrize("numba", [True, False])
@pytest.mark.parametrize("seed", range(4))
def test_tree_shares_sum_to_the_forest_bound(monkeypatch, seed, numba) -> None:
    if numba:
        pytest.importorskip("numba")
    else:
        monkeypatch.setenv("TOONRIG_NO_NUMBA", "1")
    data, edges, weights, label_cost = strokes(seed, 180, 30, [0.0, 8.0][seed % 2])
    rng = np.random.default_rng(seed)
    labels = rng.integers(0, 5, data.shape[0])
    bounds = TreeBounds(data, edges, weights, label_cost, labels)
    assert (bounds._kernel is not None) == numba
    assert bounds.shares.shape == (5, 30)  # 180 sites in strokes of 36: five trees
    counts = np.bincount(labels, minlength=30)
    ours = [bounds.lower(a, counts) for a in range(30)]
    np.testing.assert_allclose(ours, fresh_bound(data, edges, weights, label_cost, labels,
                                                 bounds.tree), rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("seed", range(4))
def test_kept_shares_stay_lower_bounds_after_a_move(seed) -> None:
    data, edges, weights, label_cost = strokes(seed, 180, 30)
    rng = np.random.default_rng(10 + seed)
    figure = np.arange(data.shape[0]) // 36  # figure f labelled f (and 7 on half of the last)
    before = np.where((figure == 4) & (rng.random(data.shape[0]) < 0.5), 7, figure)
    before[(figure == 2) & (np.arange(data.shape[0]) % 36 < 6)] = 1  # label 1 in two trees
    bounds = TreeBounds(data, edges, weights, label_cost, before)
    after = before.copy()
    after[np.flatnonzero(figure == 1)[:20]] = 7  # part of figure 1 takes label 7
    trees = bounds.moved(before, after)
    # the tree that changed, and the one holding the rest of label 1 (it lost sites); not
    # the last, though label 7 gained sites there
    assert trees.tolist() == [1, 2]
    bounds.update(after, trees, 0)
    kept = bounds.shares.copy()
    fresh = TreeBounds(data, edges, weights, label_cost, after)
    fresh.tree = bounds.tree  # the same forest, so the shares compare tree by tree
    fresh.update(after, np.arange(bounds.shares.shape[0]), 0)
    np.testing.assert_allclose(kept[trees], fresh.shares[trees], rtol=1e-12, atol=1e-9)
    assert np.all(kept <= fresh.shares + 1e-9)
    assert not np.allclose(kept, fresh.shares)  # label 7 gained sites: its shares changed


@needs_gco
@pytest.mark.parametrize("label_cost", [0.0, 8.0])
@pytest.mark.parametrize("seed", range(4))
def test_skipping_cycles_give_the_labelling_of_plain_cycles(monkeypatch, seed,
                                                            label_cost) -> None:
    monkeypatch.setattr(gs, "MIN_ENTRIES", 0)
    monkeypatch.setattr(gs, "MIN_SITES", 0)
    make = chains if seed % 2 else strokes
    data, edges, weights, label_cost = make(seed, 360, 120, label_cost)
    plain = graphcut.expand(data, edges, weights, label_cost, 8, backend="gco")
    fast = graphcut.expand(data, edges, weights, label_cost, 8, backend="gco", skip=True)
    assert fast.labels.tolist() == plain.labels.tolist()
    assert fast.energy == plain.energy


def counted_moves(monkeypatch) -> list[int]:
    """The labels of every gco expansion move made from now on (in call order)."""
    import gco

    calls: list[int] = []
    original = gco.GCOGeneralGraph.alpha_expansion

    def counting(self, alpha):
        calls.append(alpha)
        return original(self, alpha)

    monkeypatch.setattr(gco.GCOGeneralGraph, "alpha_expansion", counting)
    return calls


@needs_gco
def test_skipping_moves_fewer_labels(monkeypatch) -> None:
    monkeypatch.setattr(gs, "MIN_ENTRIES", 0)
    monkeypatch.setattr(gs, "MIN_SITES", 0)
    data, edges, weights, label_cost = strokes(0, 360, 120)
    tried = counted_moves(monkeypatch)
    graphcut.expand(data, edges, weights, label_cost, 8, backend="gco")
    plain = len(tried)
    tried.clear()
    graphcut.expand(data, edges, weights, label_cost, 8, backend="gco", skip=True)
    assert 120 <= len(tried) < plain  # the first cycle tries every label


def test_skip_is_on_by_default() -> None:
    assert Config().cut_skip is True
    assert Config(cut_skip=False).cut_skip is False


@needs_gco
@pytest.mark.parametrize("skip", [False, True])
@pytest.mark.parametrize("seed", range(4))
def test_moves_known_to_change_nothing_are_skipped_with_the_same_labelling(
        monkeypatch, seed, skip) -> None:
    # a label whose move left this very labelling unchanged is not tried again until another
    # move changes it (graphcut.Tried); trying every label every cycle gives the same cut
    monkeypatch.setattr(gs, "MIN_ENTRIES", 0)
    monkeypatch.setattr(gs, "MIN_SITES", 0)
    make = chains if seed % 2 else strokes
    data, edges, weights, label_cost = make(seed, 360, 120, 8.0 * (seed % 3 > 0))
    calls = counted_moves(monkeypatch)
    known = graphcut.Tried.known
    monkeypatch.setattr(graphcut.Tried, "known", lambda self, alpha: False)
    every = graphcut.expand(data, edges, weights, label_cost, 8, backend="gco", skip=skip)
    every_calls = len(calls)
    calls.clear()
    monkeypatch.setattr(graphcut.Tried, "known", known)
    fewer = graphcut.expand(data, edges, weights, label_cost, 8, backend="gco", skip=skip)
    assert fewer.labels.tolist() == every.labels.tolist()
    assert fewer.energy == every.energy
    if skip:  # the bounds may already skip every label after the first cycle
        assert len(calls) <= every_calls
    else:  # at least the last cycle's confirmations were skipped
        assert len(calls) < every_calls


class _TieGraph:
    """A gco graph whose next move to ``alpha`` relabels ``sites`` without changing any cost
    (labels of equal cost there, no neighbours) and answers True, as gco does when the
    max-flow's value rounds below the energy before; other moves are the real ones."""

    def __init__(self, graph, alpha: int, sites: list[int]) -> None:
        self._graph, self._alpha, self._sites = graph, alpha, sites

    def __getattr__(self, name):
        return getattr(self._graph, name)

    def alpha_expansion(self, alpha: int) -> bool:
        if alpha != self._alpha:
            return self._graph.alpha_expansion(alpha)
        for s in self._sites:
            self._graph.set_label(s, alpha)
        return True


@needs_gco
@pytest.mark.parametrize(("flipped", "label_cost"),
                         [([], 2.0), ([3], 0.0), ([0, 5], 0.0), (list(range(6)), 2.0)])
def test_a_true_move_at_the_same_energy_is_checked_against_the_labels(flipped,
                                                                       label_cost) -> None:
    # labels 1 and 2 cost the same everywhere, so a move 1 -> 2 keeps the energy and each
    # of its parts: Tried must still see that labels changed (and not when none did)
    import gco

    data = np.tile(np.array([5.0, 1.0, 1.0, 3.0]), (6, 1))
    graph = gco.GCOGeneralGraph(6, 4)
    graph.set_data_cost(data)
    if label_cost:
        graph.set_label_cost(label_cost)
    for s in range(6):
        graph.set_label(s, 1)
    tie = _TieGraph(graph, 2, flipped)
    tried = graphcut.Tried(tie, data)
    energy = tried.energy
    assert tried.expand(2) is bool(flipped)
    assert tried.energy == energy == float(graph.energy)
    assert tried.version == int(bool(flipped))
    assert tried.known(2) is not bool(flipped)
    assert tried.labels.tolist() == [2 if s in flipped else 1 for s in range(6)]


@pytest.mark.parametrize("numba", [True, False])
def test_tree_shares_in_blocks_of_labels_are_the_whole_updates(monkeypatch, numba) -> None:
    # the shares are computed a block of labels at a time with a cancel check between
    # (graphcut_skip.UPDATE_ENTRIES): the same numbers, and a cancel stops the blocks
    import toonrig.core.solver.graphcut_skip as skip

    if numba:
        pytest.importorskip("numba")
    else:
        monkeypatch.setenv("TOONRIG_NO_NUMBA", "1")
    data, edges, weights, label_cost = strokes(1, 180, 30, 8.0)
    labels = np.random.default_rng(1).integers(0, 5, data.shape[0])
    whole = TreeBounds(data, edges, weights, label_cost, labels)
    monkeypatch.setattr(skip, "UPDATE_ENTRIES", 180 * 4)  # 4 labels a block
    asked: list[int] = []

    class Count:
        def is_set(self) -> bool:
            asked.append(1)
            return False

    blocks = TreeBounds(data, edges, weights, label_cost, labels, Count())
    assert not blocks.cancelled and len(asked) == 7  # 8 blocks of the 30 labels
    np.testing.assert_array_equal(blocks.shares, whole.shares)

    class Stop:
        def is_set(self) -> bool:
            return True

    assert TreeBounds(data, edges, weights, label_cost, labels, Stop()).cancelled
