"""Short-list expansion (graphcut_shortlist): the compiled bound, the certificate, the short list.

* the compiled forest bound equals the numpy one (graphcut_bound.move_bound), which
  test_graphcut checks against enumeration, for random problems and labellings;
* after a short-list expansion no single label's expansion move lowers the energy: checked by
  enumerating every move on tiny problems, and by gco's own moves on larger ones;
* the short list is each site's cheapest labels plus the start label, and is not used where it
  would not pay.
"""

from __future__ import annotations

import itertools
import sys
from pathlib import Path

import numpy as np
import pytest

from toonrig.core.config import Config
from toonrig.core.solver import graphcut
from toonrig.core.solver import graphcut_shortlist as gs
from toonrig.core.solver.graphcut_bound import move_bound, relabel

sys.path.insert(0, str(Path(__file__).parent))
from cutkit import chains  # noqa: E402

HAS_GCO = graphcut.gco_available()
needs_gco = pytest.mark.skipif(not HAS_GCO, reason="gco is not installed")


def energies_of_moves(data, edges, weights, label_cost, labels, alpha):
    """Energy after every expansion move of ``alpha`` from ``labels`` (enumerated)."""
    free = np.flatnonzero(labels != alpha)
    out = []
    for mask in itertools.product((False, True), repeat=free.size):
        moved = labels.copy()
        moved[free[np.array(mask, bool)]] = alpha
        out.append(graphcut.energy(data, edges, weights, label_cost, moved))
    return np.array(out)


@pytest.mark.parametrize("seed", range(6))
def test_compiled_bound_equals_the_numpy_bound(seed) -> None:
    pytest.importorskip("numba")
    data, edges, weights, label_cost = chains(seed, 90, 25, [0.0, 8.0][seed % 2])
    rng = np.random.default_rng(100 + seed)
    first = rng.integers(0, 4, data.shape[0])
    check = gs.Certificate(data, edges, weights, label_cost, first)
    assert check._kernel is not None
    for labels in (first, rng.integers(0, 25, data.shape[0]), np.zeros(data.shape[0], int)):
        counts = np.bincount(labels, minlength=data.shape[1])
        expected = move_bound(data, edges, weights, label_cost, labels, counts,
                              relabel(check.tree, edges, weights, labels),
                              np.arange(data.shape[1]))
        np.testing.assert_allclose(check.bounds(labels), expected, rtol=1e-12, atol=1e-9)


@pytest.mark.parametrize("seed", range(8))
def test_bound_never_exceeds_the_best_move(seed) -> None:
    rng = np.random.default_rng(seed)
    sites, n_labels = 7, 4
    data = rng.uniform(0, 10, (sites, n_labels))
    pairs = np.array(list(itertools.combinations(range(sites), 2)), np.int64)
    edges = pairs[rng.random(len(pairs)) < 0.4]
    weights = rng.uniform(0.5, 6, len(edges))
    label_cost = float(rng.choice([0.0, 3.0, 9.0]))
    labels = rng.integers(0, n_labels, sites)
    check = gs.Certificate(data, edges, weights, label_cost, labels)
    now = graphcut.energy(data, edges, weights, label_cost, labels)
    lower = check.bounds(labels)
    for alpha in range(n_labels):
        best = energies_of_moves(data, edges, weights, label_cost, labels, alpha).min()
        assert lower[alpha] <= best - now + 1e-9


@needs_gco
@pytest.mark.parametrize("seed", range(10))
def test_short_list_result_is_a_local_minimum_of_every_move(monkeypatch, seed) -> None:
    monkeypatch.setattr(gs, "MIN_ENTRIES", 0)
    monkeypatch.setattr(gs, "MIN_SITES", 0)
    monkeypatch.setattr(gs, "MAX_SHARE", 1.0)
    rng = np.random.default_rng(seed)
    sites, n_labels = 8, 5
    data = rng.uniform(0, 10, (sites, n_labels)) * (rng.random((sites, n_labels)) < 0.8)
    chain = np.arange(sites - 1)
    edges = np.stack([chain, chain + 1], 1)
    weights = rng.uniform(0.5, 6, len(edges))
    label_cost = float(rng.choice([0.0, 2.0, 7.0]))
    run = graphcut.expand(data, edges, weights, label_cost, 8, backend="gco", shortlist=1)
    assert run.energy == pytest.approx(
        graphcut.energy(data, edges, weights, label_cost, run.labels))
    for alpha in range(n_labels):
        moves = energies_of_moves(data, edges, weights, label_cost, run.labels, alpha)
        assert moves.min() >= run.energy - 1e-9 * max(1.0, run.energy)


def _gco_moves_lower(data, edges, weights, label_cost, labels) -> float:
    """The lowest energy any single gco expansion move reaches from ``labels``."""
    import gco

    best = np.inf
    for alpha in range(data.shape[1]):
        graph = gco.GCOGeneralGraph(*data.shape)
        graph.set_data_cost(np.ascontiguousarray(data))
        for (a, b), w in zip(edges.tolist(), weights.tolist(), strict=True):
            graph.set_neighbors(a, b, w)
        graph.set_label_cost(float(label_cost))
        for s, lab in enumerate(labels.tolist()):
            graph.set_label(s, lab)
        graph.alpha_expansion(alpha)
        best = min(best, graph.energy)
    return best


@needs_gco
@pytest.mark.parametrize("seed", range(3))
def test_short_list_matches_plain_expansion_on_strokes(monkeypatch, seed) -> None:
    # Bigger than enumeration allows: 240 sites on strokes, 150 labels (the solver's shape).
    monkeypatch.setattr(gs, "MIN_ENTRIES", 0)
    monkeypatch.setattr(gs, "MIN_SITES", 0)
    data, edges, weights, label_cost = chains(seed, 240, 150)
    short = gs.shortlist(data, 1, int(np.argmin(data.sum(0))))
    assert short is not None and short.size < 150
    plain = graphcut.expand(data, edges, weights, label_cost, 8, backend="gco")
    fast = graphcut.expand(data, edges, weights, label_cost, 8, backend="gco", shortlist=1)
    assert fast.energy == pytest.approx(plain.energy, rel=0.01)
    # the certificate: no label's move (short-listed or not) lowers the energy
    assert _gco_moves_lower(data, edges, weights, label_cost, fast.labels) >= (
        fast.energy - 1e-6 * fast.energy)


def test_short_list_is_the_cheapest_labels_plus_the_start(monkeypatch) -> None:
    monkeypatch.setattr(gs, "MIN_ENTRIES", 0)
    monkeypatch.setattr(gs, "MIN_SITES", 0)
    data = np.full((4, 10), 5.0)
    data[0, 3] = data[1, 3] = 0.0
    data[2, 7] = 1.0
    data[3, 1], data[3, 2] = 0.0, 0.5
    assert gs.shortlist(data, 1, 9).tolist() == [1, 3, 7, 9]
    assert gs.shortlist(data, 2, 9) is None  # 6 of 10 labels: not short enough
    assert gs.shortlist(data, 0, 9) is None
    monkeypatch.setattr(gs, "MIN_ENTRIES", 1000)
    assert gs.shortlist(data, 1, 9) is None  # small problems run plain cycles
    monkeypatch.setattr(gs, "MIN_ENTRIES", 0)
    monkeypatch.setattr(gs, "MIN_SITES", 5)
    assert gs.shortlist(data, 1, 9) is None  # ... and so do cuts over few sites


def test_config_checks_the_short_list() -> None:
    assert Config().cut_shortlist == 0  # off by default: docs/solver.md, "Round 4"
    assert Config(cut_shortlist=1).cut_shortlist == 1
    with pytest.raises(ValueError, match="cut_shortlist"):
        Config(cut_shortlist=-1)
