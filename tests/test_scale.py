"""Issue 16: the compiled kernels give the numpy code's numbers bit for bit, the driven gco
cycle gives ``expansion``'s labels, and every stage checks cancel/progress in bounded work."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from toonrig.core import geometry as geo
from toonrig.core.config import Config
from toonrig.core.drawing import drawing_from_curves
from toonrig.core.solver import candidates as cand
from toonrig.core.solver import kernels, stages
from toonrig.core.solver.graphcut import expand, gco_available
from toonrig.core.solver.state import prepare
from toonrig.core.testing.drawings import grid_strokes

needs_numba = pytest.mark.skipif(not kernels.available(), reason="numba is not installed")


def strokes(n_curves: int) -> np.ndarray:
    return grid_strokes(n_curves, seed=1)


@pytest.fixture(scope="module")
def problem():
    ref = strokes(60)
    dfm = ref.copy()
    left = ref[..., 0].mean(1) < 40.0
    dfm[left] = geo.apply(geo.rigid(0.4, np.array([4.0, -2.0])), ref[left])
    # reflect a few strokes: mirrored candidates and contexts get used too
    dfm[:5, :, 1] *= -1.0
    config = Config(mirror_filled_only=False)  # strokes: mirrored candidates only so
    setup = prepare(drawing_from_curves(ref), drawing_from_curves(dfm), config)
    return setup, config


def _numpy_only(monkeypatch):
    monkeypatch.setattr(kernels, "wanted", lambda entries, threshold: False)


def _compiled(monkeypatch):
    monkeypatch.setattr(kernels, "wanted", lambda entries, threshold: True)


@needs_numba
@pytest.mark.parametrize("with_contexts", [True, False])
def test_compiled_data_costs_equal_numpys_bit_for_bit(problem, monkeypatch, with_contexts):
    setup, config = problem
    pool = stages.initial_pool(setup, config, np.random.default_rng(0), None)
    assert pool is not None and pool.mirror.any() and (~pool.mirror).any()
    desc = setup.p_desc if with_contexts else None
    _compiled(monkeypatch)
    fast = cand.cost_matrix(pool, setup.p, setup.v, setup.def_field, config, None, desc)
    _numpy_only(monkeypatch)
    slow = cand.cost_matrix(pool, setup.p, setup.v, setup.def_field, config, None, desc)
    assert fast is not None and slow is not None
    assert (fast < config.data_cost_cap).any() and (fast == config.data_cost_cap).any()
    np.testing.assert_array_equal(fast, slow)
    # the reverse direction (inverse transforms, deformed points) too
    inv = pool.inverse()
    _compiled(monkeypatch)
    fast = cand.cost_matrix(inv, setup.q, setup.u, setup.ref_field, config, None, setup.q_desc)
    _numpy_only(monkeypatch)
    slow = cand.cost_matrix(inv, setup.q, setup.u, setup.ref_field, config, None, setup.q_desc)
    np.testing.assert_array_equal(fast, slow)


@needs_numba
def test_compiled_candidate_pool_equals_numpys(problem, monkeypatch):
    """Shape-context table and support scores compiled: the same pool, bit for bit."""
    setup, config = problem
    config = config.replace(pair_budget=1000)  # partners by the shape-context table
    _compiled(monkeypatch)
    fast = stages.initial_pool(setup, config, np.random.default_rng(3), None)
    _numpy_only(monkeypatch)
    slow = stages.initial_pool(setup, config, np.random.default_rng(3), None)
    assert fast is not None and slow is not None and len(fast) > 10
    for name in ("angle", "shift", "source", "mirror"):
        np.testing.assert_array_equal(getattr(fast, name), getattr(slow, name))


def test_float32_pairwise_sum_follows_numpy():
    if not kernels.available():
        pytest.skip("numba is not installed")
    rng = np.random.default_rng(0)
    for width in (1, 5, 8, 9, 16, 23, 24, 64, 100, 128):
        a = (rng.random((40, width)) * 0.1).astype(np.float32)
        b = (rng.random((30, width)) * 0.1).astype(np.float32)
        want = np.abs(a[:, None, :] - b[None, :, :]).sum(-1)
        np.testing.assert_array_equal(kernels.l1_table(a, b), want)


@pytest.mark.skipif(not gco_available(), reason="gco is not installed")
def test_driven_gco_cycles_give_expansions_labels(problem):
    """``_expand_gco`` runs each cycle label by label (cancel checks between moves); its
    labels equal gco's own ``expansion(1)`` cycles on the same problem."""
    import gco

    setup, config = problem
    pool = stages.initial_pool(setup, config, np.random.default_rng(0), None)
    data = cand.cost_matrix(pool, setup.p, setup.v, setup.def_field, config, None, setup.p_desc)
    edges = setup.ref_edges
    weights = np.full(len(edges), config.smooth_weight)
    ours = expand(data, edges, weights, config.label_cost, config.gco_max_cycles, None,
                  backend="gco")
    graph = gco.GCOGeneralGraph(*data.shape)
    graph.set_data_cost(np.ascontiguousarray(data))
    for (a, b), w in zip(edges.tolist(), weights.tolist(), strict=True):
        graph.set_neighbors(a, b, w)
    graph.set_label_cost(float(config.label_cost))
    start = int(np.argmin(data.sum(0)))
    for s in range(data.shape[0]):
        graph.set_label(s, start)
    previous = np.inf
    for _ in range(config.gco_max_cycles):
        current = graph.expansion(1)
        if current >= previous - 1e-9 * max(1.0, abs(previous)):
            break
        previous = current
    theirs = np.array([graph.get_label(s) for s in range(data.shape[0])])
    np.testing.assert_array_equal(ours.labels, theirs)


class CountingCancel(threading.Event):
    """A cancel event that counts its checks and sets itself after ``after`` of them."""

    def __init__(self, after: int) -> None:
        super().__init__()
        self.after, self.checks = after, 0

    def is_set(self) -> bool:
        self.checks += 1
        if self.checks >= self.after:
            self.set()
        return super().is_set()


@pytest.mark.skipif(not gco_available(), reason="gco is not installed")
def test_a_graph_cut_stops_within_one_move_of_a_cancel(problem):
    """Work, not time: after the cancel is set, at most one more expansion move runs."""
    setup, config = problem
    pool = stages.initial_pool(setup, config, np.random.default_rng(0), None)
    data = cand.cost_matrix(pool, setup.p, setup.v, setup.def_field, config, None, setup.p_desc)
    edges = setup.ref_edges
    weights = np.full(len(edges), config.smooth_weight)
    cancel = CountingCancel(after=5)
    run = expand(data, edges, weights, config.label_cost, config.gco_max_cycles, cancel,
                 backend="gco")
    assert run.cancelled and cancel.checks == 5


@pytest.mark.parametrize("compiled", [True, False])
def test_data_costs_check_cancel_every_chunk_of_work(problem, monkeypatch, compiled):
    """Work, not time: the data costs check cancel (and report progress) at least once per
    ``chunk_elements`` table entries in numpy, ``kernel_chunk_entries`` compiled."""
    setup, config = problem
    pool = stages.initial_pool(setup, config, np.random.default_rng(0), None)
    # ~20 labels per check, the other path's budget far above it
    config = (config.replace(chunk_elements=20 * setup.n, kernel_chunk_entries=10**9)
              if not compiled else
              config.replace(kernel_chunk_entries=20 * setup.n, chunk_elements=10**9))
    if compiled and not kernels.available():
        pytest.skip("numba is not installed")
    (_compiled if compiled else _numpy_only)(monkeypatch)
    fractions: list[float] = []

    def watch(fraction: float) -> bool:
        fractions.append(fraction)
        return False

    costs = cand.cost_matrix(pool, setup.p, setup.v, setup.def_field, config, watch,
                             setup.p_desc)
    assert costs is not None
    entries_per_check = setup.n * len(pool) / len(fractions)
    assert entries_per_check <= (config.kernel_chunk_entries if compiled
                                 else config.chunk_elements)
    assert fractions == sorted(fractions) and fractions[-1] < 1.0
    stop = cand.cost_matrix(pool, setup.p, setup.v, setup.def_field, config,
                            lambda fraction: fraction > 0.3, setup.p_desc)
    assert stop is None


@needs_numba
def test_two_threads_fill_the_data_costs_as_one_does(problem, monkeypatch):
    """``cost_threads=2`` hands every other block of a big table to a second thread: the
    same table, bit for bit (and the threshold is what decides)."""
    setup, config = problem
    pool = stages.initial_pool(setup, config, np.random.default_rng(0), None)
    _compiled(monkeypatch)
    monkeypatch.setattr(kernels, "THREAD_ENTRIES", 1)  # this small table counts as big
    monkeypatch.setattr(kernels, "cores", lambda: 2)
    calls = []
    real = kernels.other_thread

    def counted():
        calls.append(1)
        return real()

    monkeypatch.setattr(kernels, "other_thread", counted)
    small_chunks = config.replace(chunk_elements=setup.n * 7)  # many blocks
    two = cand.cost_matrix(pool, setup.p, setup.v, setup.def_field, small_chunks, None,
                           setup.p_desc)
    assert calls, "the second thread was not used"
    calls.clear()
    one = cand.cost_matrix(pool, setup.p, setup.v, setup.def_field,
                           small_chunks.replace(cost_threads=1), None, setup.p_desc)
    assert not calls
    np.testing.assert_array_equal(two, one)


def test_cost_threads_is_validated():
    with pytest.raises(ValueError, match="cost_threads"):
        Config(cost_threads=0)


def test_the_next_pools_table_checks_cancel_block_by_block():
    """The next pool's saved-cost table (``n x`` initial labels: over a second at 20,000
    samples) asks its checkpoint before each block, and stops when told."""
    rng = np.random.default_rng(5)
    now, table = rng.uniform(0, 20, 400), rng.uniform(0, 20, (400, 90))
    asked: list[float] = []
    want = stages.saved_costs(now, table, 4000)
    got = stages.saved_costs(now, table, 4000, lambda f: asked.append(f) or False)
    assert got is not None and np.array_equal(got, want)  # the same sums, bit for bit
    assert len(asked) == 9 and asked == sorted(asked)  # a check per block of 10 columns
    assert stages.saved_costs(now, table, 4000, lambda f: f > 0.5) is None


def test_a_cancel_during_the_next_pool_stops_the_solve(problem, monkeypatch):
    """Cancel set while the next pool is built: the solve stops there (``None``) instead of
    running that iteration's cuts."""
    from toonrig.core.solver import loop

    _, config = problem
    cancel = threading.Event()
    original = stages.saved_costs
    entered: list[bool] = []

    def cancelled_midway(now, initial, elements, checkpoint=None):
        cancel.set()
        entered.append(checkpoint is not None and bool(checkpoint(0.0)))
        return original(now, initial, elements, checkpoint)

    monkeypatch.setattr(stages, "saved_costs", cancelled_midway)
    ref, dfm = strokes(60), strokes(60)
    dfm = geo.apply(geo.rigid(0.2, np.array([1.0, 0.0])), dfm)
    result = loop.solve(drawing_from_curves(ref), drawing_from_curves(dfm),
                        config.replace(iterations=3, random_choices=False), cancel)
    assert result is None and entered == [True]


def test_the_cost_hooks_are_between_two_checks(problem):
    """``oneway.costs_of`` asks its checkpoint before and after the hooks that rewrite the
    whole table (the pins, the stay margin), so a cancel there stops before the cut."""
    from toonrig.core.solver import oneway
    from toonrig.core.solver.state import State

    setup, config = problem
    pool = stages.initial_pool(setup, config, np.random.default_rng(0), None)
    state = State(pool=pool, ref_ids=np.full(setup.n, -1, np.int64),
                  def_ids=np.full(setup.m, -1, np.int64))
    hooked: list[int] = []

    def hook(costs, labels, reverse, cancel=None):
        hooked.append(1)
        return costs

    asked: list[float] = []
    got = oneway.costs_of(setup, state, "forward", config,
                          lambda f: asked.append(f) or False, hook)
    assert got is not None and hooked == [1] and asked[-2:] == [1.0, 1.0]
    hooked.clear()
    stop = oneway.costs_of(setup, state, "forward", config, lambda f: f >= 1.0, hook)
    assert stop is None and hooked == []


def test_the_stay_margin_rewrites_the_table_block_by_block():
    """``stages.stay_hook`` adds its margin a block of labels at a time, asking the hook's
    checkpoint before each: the same table, and ``None`` when told to stop."""
    from toonrig.core.solver.state import State

    rng = np.random.default_rng(6)
    pool = cand.Candidates(rng.uniform(-1, 1, 50), rng.normal(0, 5, (50, 2)),
                           np.zeros(50, np.int64), rng.random(50) < 0.2)
    own = rng.integers(0, 50, 40)
    state = State(pool=pool, ref_ids=own, def_ids=own)
    costs = rng.uniform(0, 10, (40, 50))
    whole = stages.stay_hook(state, 3.0, 6.0, 10.0)
    blocks = stages.stay_hook(state, 3.0, 6.0, 10.0, elements=50 * 5)
    assert whole is not None and blocks is not None
    asked: list[float] = []
    want = whole(costs, pool, False)
    got = blocks(costs, pool, False, lambda f: asked.append(f) or False)
    assert got is not None and np.array_equal(got, want)
    assert len(asked) == 8 and asked == sorted(asked)  # 8 blocks of 5 rows
    assert blocks(costs, pool, False, lambda f: f > 0.5) is None
