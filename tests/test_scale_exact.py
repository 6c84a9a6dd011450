"""Issue 16's speed-ups that are meant to be exact give the same numbers as the code they
replaced (the replaced code is written out here as the reference)."""

from __future__ import annotations

import numpy as np

from toonrig.core.solver.joints import merge_pairs
from toonrig.core.solver.repair import cluster_joints


def test_merge_pairs_is_np_unique_of_the_sorted_rows() -> None:
    rng = np.random.default_rng(0)
    pairs = rng.integers(0, 300, (5000, 2))
    edges = rng.integers(0, 300, (400, 2))
    want = np.unique(np.sort(np.concatenate([pairs, edges]), axis=1), axis=0)
    got = merge_pairs(pairs, edges, 300)
    assert got.dtype == np.int64 and np.array_equal(got, want)
    assert merge_pairs(np.zeros((0, 2), np.int64), edges, 300).shape == (len(np.unique(
        np.sort(edges, axis=1), axis=0)), 2)


def test_cluster_joints_as_with_np_unique_rows() -> None:
    rng = np.random.default_rng(1)
    labels = rng.integers(0, 40, 600)
    pairs = rng.integers(0, 600, (3000, 2))
    middle = rng.normal(size=(3000, 2))
    got = cluster_joints(labels, pairs, middle, 5)
    la, lb = labels[pairs[:, 0]], labels[pairs[:, 1]]
    cross = la != lb
    la, lb, mid = la[cross], lb[cross], middle[cross]
    key = np.stack([np.minimum(la, lb), np.maximum(la, lb)], 1)
    uniq, inverse = np.unique(key, axis=0, return_inverse=True)
    inverse = inverse.ravel()
    order = np.argsort(inverse, kind="stable")
    want: dict = {}
    for u, (a, b) in enumerate(uniq.tolist()):
        members = order[inverse[order] == u]
        if members.size > 5:
            members = members[np.linspace(0, members.size - 1, 5).astype(np.int64)]
        want.setdefault(a, []).append((b, mid[members]))
        want.setdefault(b, []).append((a, mid[members]))
    assert got.keys() == want.keys()
    for a in want:
        assert [b for b, _ in got[a]] == [b for b, _ in want[a]]
        for (_, x), (_, y) in zip(got[a], want[a], strict=True):
            assert np.array_equal(x, y)


def test_saved_costs_in_blocks_are_the_whole_table_sums_bit_for_bit() -> None:
    from toonrig.core.solver.stages import saved_costs

    rng = np.random.default_rng(2)
    for n, size, elements in ((500, 301, 5000), (500, 301, 1000), (37, 7, 60), (1000, 3, 10),
                              (200, 1, 10), (300, 64, 10**9)):
        now = rng.uniform(0, 20, n)
        table = rng.uniform(0, 20, (n, size + 5))[:, :size]  # a view, as the solver passes
        want = np.maximum(now[:, None] - table, 0.0).sum(0)
        assert np.array_equal(saved_costs(now, table, elements), want)


def test_symmetric_sums_are_np_add_at_bit_for_bit() -> None:
    from toonrig.core.solver.joints import symmetric_sums

    rng = np.random.default_rng(4)
    a, b = rng.integers(0, 9, 20000), rng.integers(0, 9, 20000)
    values = rng.normal(size=20000) * 1e3
    want = np.zeros((9, 9))
    np.add.at(want, (a, b), values)
    np.add.at(want, (b, a), values)
    assert np.array_equal(symmetric_sums(a, b, values, 9), want)


def test_symmetric_minima_are_np_minimum_at() -> None:
    from toonrig.core.solver.joints import symmetric_minima

    rng = np.random.default_rng(5)
    a, b = rng.integers(0, 12, 5000), rng.integers(0, 12, 5000)
    a[a == 3] = 4  # a row and column with no pair: inf
    b[b == 3] = 4
    values = rng.uniform(0, 10, 5000)
    want = np.full((12, 12), np.inf)
    np.minimum.at(want, (a, b), values)
    np.minimum.at(want, (b, a), values)
    assert np.array_equal(symmetric_minima(a, b, values, 12), want)
    assert np.isinf(symmetric_minima(a[:0], b[:0], values[:0], 3)).all()
