"""The joint-gap labelling (``core/solver/gapcut.py``, ``Config.gap_weight``)."""

from __future__ import annotations

import dataclasses
import itertools
import sys
import threading
from pathlib import Path

import numpy as np
import pytest

from toonrig.core import geometry as geo
from toonrig.core.config import Config
from toonrig.core.drawing import drawing_from_curves
from toonrig.core.solver import solve
from toonrig.core.solver.gapcut import _move_graph, gap_energy, pair_costs, refine
from toonrig.core.solver.graphcut_maxflow import _cut_batch

sys.path.insert(0, str(Path(__file__).parent))
from test_solver import FAST, deform, figure, within  # noqa: E402


def _problem(rng, sites=7, labels=4):
    data = rng.uniform(0, 5, (sites, labels))
    edges = np.array([[i, i + 1] for i in range(sites - 1)] + [[0, 3], [2, sites - 1]])
    weights = rng.uniform(0, 3, len(edges))
    points = rng.uniform(-5, 5, (sites, 2))
    mats = np.stack([geo.rigid(a, rng.uniform(-2, 2, 2)) for a in rng.uniform(-1, 1, labels)])
    return data, edges, weights, points, mats


def _energy(data, edges, weights, points, mats, gap, cap, label_cost, labels):
    mid = 0.5 * (points[edges[:, 0]] + points[edges[:, 1]])
    pair = pair_costs(mats, mid, weights, gap, cap, labels[edges[:, 0]], labels[edges[:, 1]])
    return gap_energy(data, edges, pair, label_cost, labels)


@pytest.mark.parametrize("seed", range(40))
def test_each_expansion_move_is_the_best_move_of_that_label(seed):
    rng = np.random.default_rng(seed)
    data, edges, weights, points, mats = _problem(rng)
    gap, cap, label_cost = rng.uniform(0, 3), rng.uniform(1, 10), float(rng.choice([0.0, 2.0]))
    mid = 0.5 * (points[edges[:, 0]] + points[edges[:, 1]])

    def cost(a, b):
        return pair_costs(mats, mid, weights, gap, cap, a, b)

    start = rng.integers(0, data.shape[1], data.shape[0])
    for alpha in range(data.shape[1]):
        graph = _move_graph(data, edges, cost, start, label_cost, alpha)
        if graph[0].size == 0:
            continue
        got = start.copy()
        got[graph[0][_cut_batch([graph])[0]]] = alpha
        best = min(
            _energy(data, edges, weights, points, mats, gap, cap, label_cost,
                    np.where(np.isin(np.arange(len(start)), graph[0][np.array(pick, bool)]),
                             alpha, start))
            for pick in itertools.product([0, 1], repeat=graph[0].size))
        # the cut's capacities are integers (1000 steps a unit): equal up to rounding
        assert _energy(data, edges, weights, points, mats, gap, cap, label_cost,
                       got) <= best + 0.01


@pytest.mark.parametrize("seed", range(10))
def test_refining_never_raises_the_energy(seed):
    rng = np.random.default_rng(100 + seed)
    data, edges, weights, points, mats = _problem(rng, sites=12, labels=6)
    start = rng.integers(0, 6, 12)
    labels, cancelled = refine(data, edges, weights, points, mats, 1.0, start, 2.0, 5.0, 6, 3)
    assert not cancelled
    before = _energy(data, edges, weights, points, mats, 2.0, 5.0, 1.0, start)
    after = _energy(data, edges, weights, points, mats, 2.0, 5.0, 1.0, labels)
    assert after <= before
    same, _ = refine(data, edges, weights, points, mats, 1.0, start, 0.0, 5.0, 6, 3)
    np.testing.assert_array_equal(same, start)  # gap_weight 0: Potts only, nothing moves


def test_a_look_alike_that_opens_the_joint_loses_to_the_one_that_keeps_it():
    # ten samples on a line; the left five are fixed on label 0 (identity). The right five
    # fit label 2 (a copy 5 units away: a look-alike's place) slightly better than label 1
    # (identity again), so Potts, which only counts that the labels differ, takes label 2.
    points = np.stack([np.arange(10.0), np.zeros(10)], 1)
    edges = np.stack([np.arange(9), np.arange(1, 10)], 1)
    weights = np.ones(9)
    mats = np.stack([geo.IDENTITY, geo.IDENTITY, geo.rigid(0.0, [5.0, 0.0])])
    data = np.full((10, 3), 5.0)
    data[:5, 0] = 0.0
    data[5:, 1], data[5:, 2] = 1.0, 0.9
    data[9, 1] = 0.8  # label 1 is the cheapest somewhere, so the short list has it
    potts = np.array([0] * 5 + [2] * 5)
    labels, _ = refine(data, edges, weights, points, mats, 0.0, potts, 1.0, 10.0, 3, 3)
    np.testing.assert_array_equal(labels, [0] * 5 + [1] * 5)


def test_a_cancel_stops_the_moves_with_the_best_labels_so_far():
    rng = np.random.default_rng(7)
    data, edges, weights, points, mats = _problem(rng, sites=12, labels=6)
    start = rng.integers(0, 6, 12)
    stop = threading.Event()
    stop.set()
    labels, cancelled = refine(data, edges, weights, points, mats, 1.0, start, 2.0, 5.0, 6, 3,
                               stop)
    assert cancelled
    np.testing.assert_array_equal(labels, start)


def test_the_solver_with_the_gap_term_still_recovers_three_rigid_parts():
    curves, part = figure(10)
    rng = np.random.default_rng(0)
    transforms = [geo.rigid(rng.uniform(-0.8, 0.8), rng.normal(0, 20, 2),
                            pivot=curves[part == k].reshape(-1, 2).mean(0)) for k in range(3)]
    deformed = deform(curves, part, transforms, seed=0, split=3)
    config = dataclasses.replace(FAST, gap_weight=4.0)
    result = solve(drawing_from_curves(curves), drawing_from_curves(deformed), config)
    assert within(result, part, transforms, curves) > 0.95


@pytest.mark.parametrize("field,value", [("gap_weight", -1.0), ("gap_weight", float("nan")),
                                         ("gap_cap", 0.0), ("gap_candidates", 0),
                                         ("gap_cycles", 0)])
def test_the_config_checks_the_gap_settings(field, value):
    with pytest.raises(ValueError, match=field):
        Config(**{field: value})
