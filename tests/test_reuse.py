"""Re-solves reuse the previous solve (core/solver/reuse.py): exactly the full solve's result
(``resolve_iterations=0``), or its last iterations from the previous solve's end."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from toonrig.core.config import Config
from toonrig.core.corrections import Corrections, Pin, resolve_curve
from toonrig.core.geometry import apply
from toonrig.core.solver import candidates as cand
from toonrig.core.solver import solve
from toonrig.core.solver.reuse import Reuse, key_of
from toonrig.core.svg import read_svg
from toonrig.resources import example_pairs

FAST = Config(iterations=2, samples_per_curve=5, resolve_iterations=0)
FIELDS = ("handles", "ref_labels", "def_labels", "correspondence", "parents", "pivots")


@pytest.fixture(scope="module")
def arm():
    ref, de = example_pairs()["arm"]
    return read_svg(ref), read_svg(de)


@pytest.fixture(scope="module")
def primed(arm):
    """A box filled by one plain solve, and that solve."""
    box = Reuse()
    first = solve(*arm, FAST, reuse=box)
    assert first is not None and box.kept is not None
    return box, first


def same(a, b) -> None:
    for name in FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        assert (x is None) == (y is None), name
        if x is not None:
            assert x.shape == y.shape and np.array_equal(x, y), name
    assert a.energies == b.energies
    assert a.unsatisfied == b.unsatisfied


def moved_pin(first, shift: tuple[float, float]) -> Pin:
    """A pin a third of the way along the samples, put ``shift`` off where the solve put it."""
    k = len(first.ref_samples) // 3
    x = first.ref_samples.xy[k]
    y = apply(first.handles[first.ref_labels[k]], x) + np.asarray(shift)
    return Pin((float(x[0]), float(x[1])), (float(y[0]), float(y[1])))


def pictures_and_result(arm, config: Config, corrections: Corrections, box: Reuse):
    """Every snapshot of a solve through ``iter_solve``, and its result."""
    from toonrig.core.solver.loop import iter_solve

    shots = []
    gen = iter_solve(*arm, config, corrections=corrections, reuse=box)
    try:
        while True:
            shots.append(next(gen))
    except StopIteration as stop:
        return shots, stop.value


def copy_of(box: Reuse) -> Reuse:
    return Reuse(pickle.loads(pickle.dumps(box.kept)))  # also: what the app's child sends back


def test_pin_resolve_equals_full_solve_and_reuses_the_setup(arm, primed):
    box, first = primed
    corrections = Corrections(pins=(moved_pin(first, (4.0, -3.0)),))
    run = copy_of(box)
    fast = solve(*arm, FAST, corrections=corrections, reuse=run)
    full = solve(*arm, FAST, corrections=corrections)
    same(fast, full)
    assert run.stats["setup"] == 1
    # every initial candidate's data costs came from the first solve, in both directions
    assert run.stats["columns"] >= 2 * len(box.kept.initial)


def test_label_only_corrections_reuse_the_first_cuts(arm, primed):
    box, first = primed
    ref = arm[0]
    upper = int(resolve_curve("upper-arm-outline:0", ref)[0])
    lower = int(resolve_curve("lower-arm-outline:0", ref)[0])
    corrections = Corrections(together=((upper, lower),), parent=((lower, upper),))
    run = copy_of(box)
    fast = solve(*arm, FAST, corrections=corrections, reuse=run)
    same(fast, solve(*arm, FAST, corrections=corrections))
    # nothing changes before the first labels are enforced: its three cuts are the old ones
    assert run.stats["cuts"] >= 3 and run.stats["final"] == 0
    # then re-parenting (or naming) only: the solve goes straight to its finish
    again = Corrections(together=corrections.together, parent=((upper, lower),),
                        names=((lower, "forearm"),))
    fast = solve(*arm, FAST, corrections=again, reuse=run)
    same(fast, solve(*arm, FAST, corrections=again))
    assert run.stats["final"] == 1


def test_a_changed_setting_or_drawing_solves_from_scratch(arm, primed):
    box, _ = primed
    other = FAST.replace(seed=3)
    assert not box.matches(*arm, other)
    assert key_of(*arm, FAST) != key_of(arm[1], arm[0], FAST)
    # the same curves painted without a fill (mirrored candidates and branch targets differ)
    from dataclasses import replace

    bare = replace(arm[0], elements=tuple(replace(e, style={**e.style, "fill": "none"})
                                          for e in arm[0].elements))
    assert key_of(bare, arm[1], FAST) != key_of(*arm, FAST)
    run = copy_of(box)
    same(solve(*arm, other, reuse=run), solve(*arm, other))
    assert run.stats["setup"] == 0 and run.stats["cuts"] == 0
    assert run.matches(*arm, other)  # and keeps the new solve's state
    assert not run.matches(*arm, FAST)


def test_the_cache_bound_keeps_costs_out_but_results_equal(arm):
    tight = FAST.replace(reuse_megabytes=0)
    assert key_of(*arm, tight) == key_of(*arm, FAST)  # the bound is not part of the key
    box = Reuse()
    first = solve(*arm, tight, reuse=box)
    corrections = Corrections(pins=(moved_pin(first, (0.0, 5.0)),))
    fast = solve(*arm, tight, corrections=corrections, reuse=box)
    same(fast, solve(*arm, tight, corrections=corrections))
    assert box.stats["setup"] == 1 and box.kept.fwd is None


def test_data_cost_columns_do_not_depend_on_the_other_candidates(primed):
    """The premise of keeping columns: a candidate's costs are the same in any pool."""
    box, _ = primed
    kept = box.kept
    setup, pool = kept.setup, kept.initial
    pick = np.arange(0, len(pool), 7)
    cols = cand.cost_matrix(pool.take(pick), setup.p, setup.v, setup.def_field, FAST, None,
                            setup.p_desc)
    assert cols is not None
    assert np.array_equal(cols, kept.fwd[:, pick])
    inv = pool.inverse()
    cols = cand.cost_matrix(inv.take(pick), setup.q, setup.u, setup.ref_field, FAST, None,
                            setup.q_desc)
    assert cols is not None
    assert np.array_equal(cols, kept.rev[:, pick])


def test_the_app_worker_moves_the_kept_state_through_its_solver_process(arm, qtbot):
    """The app's solves run in a child process: the kept state goes there and comes back."""
    from toonrig.app.controller import SolveController

    controller = SolveController()
    results = []
    controller.finished.connect(results.append)
    controller.failed.connect(lambda m, d: pytest.fail(m + d))
    with qtbot.waitSignal(controller.finished, timeout=120000):
        controller.start(*arm, FAST)
    assert controller.reuse.matches(*arm, FAST)
    first_kept = controller.reuse.kept
    corrections = Corrections(pins=(moved_pin(results[0], (3.0, 3.0)),))
    with qtbot.waitSignal(controller.finished, timeout=120000):
        controller.start(*arm, FAST, corrections=corrections)
    assert controller.wait(10000)
    qtbot.waitUntil(lambda: not controller._threads, timeout=10000)  # each thread deleted
    same(results[1], solve(*arm, FAST, corrections=corrections))
    kept = controller.reuse.kept
    assert kept is not first_kept and kept.key == first_kept.key
    np.testing.assert_array_equal(kept.fwd, first_kept.fwd)


def test_ensure_makes_what_a_solve_would_keep(arm):
    """A rig opened from a file: the candidates made for Next alternative are the solve's."""
    box = Reuse()
    kept = box.ensure(*arm, FAST)
    assert kept.fwd is None and box.ensure(*arm, FAST) is kept  # made once
    fast = solve(*arm, FAST, reuse=box)
    same(fast, solve(*arm, FAST))
    assert box.stats["setup"] == 1 and box.kept.fwd is not None


def test_a_warm_resolve_runs_the_last_iterations_from_the_last_solve(arm):
    warm = Config(iterations=3, samples_per_curve=5, resolve_iterations=1,
                  sample_label_iterations=0)  # whole curves (the hybrid: the next test)
    assert key_of(*arm, warm) == key_of(*arm, warm.replace(resolve_iterations=0))
    box = Reuse()
    first = solve(*arm, warm, reuse=box)
    assert first is not None and box.stats["warm"] == 0  # nothing to start from yet
    corrections = Corrections(pins=(moved_pin(first, (2.0, -1.5)),))
    shots, fast = pictures_and_result(arm, warm, corrections, box)
    assert box.stats["warm"] == 1 and box.stats["setup"] == 1
    # only the last iteration ran, and its first picture carries the samples (the app's)
    assert {s.iteration for s in shots} == {2} and shots[0].ref_samples is not None
    assert len(fast.energies) == 1
    full = solve(*arm, warm, corrections=corrections)
    assert fast.unsatisfied == full.unsatisfied == ()
    # the pinned sample lands where the full solve puts it, and the rig keeps its handles
    pin = corrections.pins[0]
    k = int(np.argmin(np.linalg.norm(fast.ref_samples.xy - pin.ref, axis=1)))

    def miss(result) -> float:
        landed = apply(result.handles[result.ref_labels[k]], result.ref_samples.xy[k])
        return float(np.linalg.norm(landed - np.asarray(pin.deformed)))

    assert miss(fast) <= miss(full) + 0.5
    assert len(fast.handles) == len(first.handles)
    # back to no corrections: that solve's own state is kept, so only the finish runs
    again = solve(*arm, warm, corrections=Corrections(), reuse=box)
    assert box.stats["final"] == 1 and box.stats["warm"] == 0
    same(again, first)
    with pytest.raises(ValueError, match="resolve_iterations"):
        Config(resolve_iterations=-1)


def test_a_hybrid_resolve_is_warm_too_and_runs_below_the_curve(arm):
    """With labels below the curve after the whole-curve iterations
    (``sample_label_iterations``), a re-solve after a correction starts from the last solve
    as well: it runs only the last of the sample-level iterations, and its pin holds."""
    hybrid = Config(iterations=2, samples_per_curve=5, resolve_iterations=1,
                    sample_label_iterations=2, sample_label_targeted_only=True)
    box = Reuse()
    first = solve(*arm, hybrid, reuse=box)
    assert first is not None and box.stats["warm"] == 0
    corrections = Corrections(pins=(moved_pin(first, (2.0, -1.5)),))
    shots, fast = pictures_and_result(arm, hybrid, corrections, box)
    assert box.stats["warm"] == 1
    assert {s.iteration for s in shots} == {3}  # the last of 2 + 2 iterations
    full = solve(*arm, hybrid, corrections=corrections)
    assert fast.unsatisfied == full.unsatisfied == ()
    assert len(fast.handles) == len(first.handles)
