"""Issue 16, coarse to fine (core/solver/coarse.py): the subset keeps every curve, the coarse
labels reach every sample, an identity pose stays the identity, and a drawing at or below the
threshold (or ``coarse_samples=0``) solves exactly as without it."""

from __future__ import annotations

import numpy as np
import pytest

from toonrig.core import geometry as geo
from toonrig.core.config import Config
from toonrig.core.drawing import drawing_from_curves
from toonrig.core.solver.coarse import evenly, nearest_kept
from toonrig.core.solver.loop import iter_solve, solve
from toonrig.core.testing.drawings import grid_strokes

#: 60 strokes at 8 samples: 480 samples per frame; a threshold of 200 makes it coarse.
SMALL = Config(samples_per_curve=8, adaptive_samples=False)


@pytest.fixture(scope="module")
def pair():
    ref = grid_strokes(60, seed=1)
    dfm = ref.copy()
    left = ref[..., 0].mean(1) < 40.0
    dfm[left] = geo.apply(geo.rigid(0.3, np.array([5.0, -3.0])), ref[left])
    return drawing_from_curves(ref), drawing_from_curves(dfm), left


def test_evenly_keeps_every_curve_spread_along_it():
    curve = np.repeat(np.arange(5), [1, 2, 8, 20, 3])
    kept = evenly(curve, budget=12, least=2)
    assert np.all(np.diff(kept) > 0)
    counts = np.bincount(curve[kept], minlength=5)
    np.testing.assert_array_equal(counts, [1, 2, 3, 7, 2])  # round(c * 12 / 34), at least 2
    # curve 3 (samples 11..30): the centres of 7 equal parts
    np.testing.assert_array_equal(kept[curve[kept] == 3], 11 + np.array([1, 4, 7, 10, 12, 15,
                                                                         18]))
    near = nearest_kept(curve, kept)
    assert np.all(curve[kept[near]] == curve)  # every sample to a kept one of its own curve
    np.testing.assert_array_equal(near[kept], np.arange(kept.size))  # a kept one to itself


def test_coarse_labels_reach_every_sample(pair):
    ref, dfm, left = pair
    config = SMALL.replace(coarse_samples=200, coarse_budget=200)
    run = iter_solve(ref, dfm, config)
    snaps = []
    while True:
        try:
            snaps.append(next(run))
        except StopIteration as stop:
            result = stop.value
            break
    n = 60 * 8
    assert snaps[0].ref_samples is not None and len(snaps[0].ref_samples) == n
    # the coarse iterations' snapshots show labels on every full sample, never -1 after a cut
    assert all(s.ref_labels.shape == (n,) and s.def_labels.shape == (n,) for s in snaps)
    assert all((s.ref_labels >= 0).all() for s in snaps if s.stage != "candidates")
    assert snaps[-1].iterations == (config.iterations + config.sample_label_iterations
                                    + config.refine_iterations)
    assert result is not None and result.ref_labels.shape == (n,)
    assert (result.ref_labels >= 0).all() and (result.def_labels >= 0).all()
    # the two rigid halves: each reference sample lands on its true partner's place
    xy = result.def_samples.xy
    diag = float(np.linalg.norm(xy.max(0) - xy.min(0)))
    err = np.linalg.norm(xy[result.correspondence] - xy, axis=1)
    assert np.mean(err <= 0.02 * diag) >= 0.95
    # and the halves get different handles
    per_curve = result.ref_labels.reshape(60, 8)[:, 0]
    assert not set(per_curve[left]) & set(per_curve[~left])


def test_coarse_identity_pose_is_the_identity(pair):
    ref, _, _ = pair
    result = solve(ref, ref, SMALL.replace(coarse_samples=200, coarse_budget=200))
    assert result is not None
    np.testing.assert_array_equal(result.correspondence, np.arange(60 * 8))
    # (a stroke that fits itself turned a little may keep that handle, as at full resolution)
    identity = np.array([np.allclose(h, [[1, 0, 0], [0, 1, 0]], atol=1e-6)
                         for h in result.handles])
    assert np.mean(identity[result.ref_labels]) >= 0.95


@pytest.mark.parametrize("coarse_samples", [0, 480])
def test_at_or_below_the_threshold_nothing_changes(pair, coarse_samples):
    """``coarse_samples=0`` and a threshold the drawing does not exceed: the solve from
    before coarse to fine existed (no subset), bit for bit, whatever ``refine_iterations``."""
    ref, dfm, _ = pair
    plain = solve(ref, dfm, SMALL.replace(coarse_samples=0))
    other = solve(ref, dfm, SMALL.replace(coarse_samples=coarse_samples, refine_iterations=3))
    assert plain is not None and other is not None
    np.testing.assert_array_equal(plain.ref_labels, other.ref_labels)
    np.testing.assert_array_equal(plain.def_labels, other.def_labels)
    np.testing.assert_array_equal(plain.handles, other.handles)
    assert plain.energies == other.energies


def test_the_default_threshold_leaves_the_scored_sprites_alone():
    """Kenney's 247-curve sprite is 1,578 samples per frame at the defaults, its 370-curve
    zombie 2,250: both under the default threshold (5,000), so their benchmarks are unchanged."""
    assert Config().coarse_samples >= 5000 > 2250


def test_progress_counts_the_refinement_among_the_iterations(pair):
    """Every progress event and snapshot of a coarse-to-fine solve says "iteration k of n"
    with the refinement in n (the CLI said "iteration 6/5" inside the refinement)."""
    ref, dfm, _ = pair
    config = SMALL.replace(coarse_samples=200, coarse_budget=200)
    events = []
    run = iter_solve(ref, dfm, config, progress=events.append)
    snaps = []
    while True:
        try:
            snaps.append(next(run))
        except StopIteration:
            break
    total = config.iterations + config.sample_label_iterations + config.refine_iterations
    # (sampling is reported before the samples say the solve is coarse to fine)
    assert {e.iterations for e in events if e.stage != "sampling"} == {total}
    assert {e.iterations for e in events} <= {config.iterations, total,
                                              config.iterations + config.sample_label_iterations}
    assert max(e.iteration for e in events) == total - 1
    assert {s.iterations for s in snaps} == {total}
