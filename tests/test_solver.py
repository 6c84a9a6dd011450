"""The rig solver on synthetic drawings with known answers."""

from __future__ import annotations

import threading

import numpy as np
import pytest

from toonrig.core import geometry as geo
from toonrig.core.config import Config
from toonrig.core.drawing import drawing_from_curves
from toonrig.core.sampling import sample_curves
from toonrig.core.solver import STAGES, iter_solve, solve
from toonrig.core.solver.neighbors import neighbor_edges

FAST = Config(samples_per_curve=6, iterations=3)


def chain(start, steps, wobble, rng):
    """Connected cubic curves starting at ``start`` following ``steps`` (k, 2)."""
    curves, pt = [], np.asarray(start, float)
    for step in steps:
        nxt = pt + step
        c1 = pt + step / 3 + rng.normal(0, wobble, 2)
        c2 = pt + 2 * step / 3 + rng.normal(0, wobble, 2)
        curves.append([pt, c1, c2, nxt])
        pt = nxt
    return np.array(curves)


def figure(seed=0, parts=3, curves_per_part=5):
    """A drawing of separate wiggly shapes; returns curves (n, 4, 2) and part per curve."""
    rng = np.random.default_rng(seed)
    out, part = [], []
    for k in range(parts):
        start = np.array([120.0 * k, 40.0 * (k % 2)])
        steps = rng.normal(0, 25, (curves_per_part, 2)) + [12, 18]
        c = chain(start, steps, 9.0, rng)
        out.append(c)
        part += [k] * len(c)
    return np.concatenate(out), np.array(part)


def deform(curves, part, transforms, seed=0, split=0):
    """Apply one transform per part, shuffle curve order, reverse some, split some."""
    rng = np.random.default_rng(seed)
    moved = np.stack([geo.apply(transforms[part[i]], c) for i, c in enumerate(curves)])
    moved = moved[rng.permutation(len(moved))]
    flip = rng.random(len(moved)) < 0.4
    moved[flip] = moved[flip][:, ::-1]
    pieces = []
    for k, c in enumerate(moved):
        if k < split:  # de Casteljau at t = 0.5
            a = (c[:-1] + c[1:]) / 2
            b = (a[:-1] + a[1:]) / 2
            mid = (b[0] + b[1]) / 2
            pieces += [np.array([c[0], a[0], b[0], mid]), np.array([mid, b[1], a[2], c[3]])]
        else:
            pieces.append(c)
    return np.array(pieces)


def predicted(result):
    h = result.handles[result.ref_labels]
    return np.einsum("nij,nj->ni", h[:, :, :2], result.ref_samples.xy) + h[:, :, 2]


def truth(result, part, transforms):
    s = result.ref_samples
    return np.stack([geo.apply(transforms[part[c]], x) for c, x in zip(s.curve, s.xy, strict=True)])


def within(result, part, transforms, curves, tol=0.02):
    err = np.linalg.norm(predicted(result) - truth(result, part, transforms), axis=1)
    return float(np.mean(err < tol * geo.diagonal(curves)))


def rand_index_agreement(a, b):
    """Share of sample pairs on which two labellings agree (same / different)."""
    same_a = a[:, None] == a[None, :]
    same_b = b[:, None] == b[None, :]
    return float(np.mean(same_a == same_b))


def test_drawing_against_itself_gives_identity():
    curves, _ = figure(1)
    d = drawing_from_curves(curves)
    result = solve(d, d, FAST)
    assert result.n_handles == 1
    np.testing.assert_allclose(result.handles[0], geo.IDENTITY, atol=1e-6)
    np.testing.assert_array_equal(result.correspondence, np.arange(len(result.ref_samples)))


def test_pure_rigid_motion_gives_one_handle_equal_to_it():
    curves, part = figure(2)
    motion = geo.rigid(0.6, [40.0, -25.0], pivot=[150.0, 50.0])
    deformed = deform(curves, np.zeros_like(part), [motion], seed=3)
    result = solve(drawing_from_curves(curves), drawing_from_curves(deformed), FAST)
    assert result.n_handles == 1
    np.testing.assert_allclose(result.handles[0], motion, atol=1e-3 * geo.diagonal(curves))


@pytest.mark.parametrize("seed", [0, 1])
def test_three_part_motion_is_recovered(seed):
    curves, part = figure(10 + seed)
    rng = np.random.default_rng(seed)
    transforms = [
        geo.rigid(rng.uniform(-0.8, 0.8), rng.normal(0, 20, 2),
                  pivot=curves[part == k].reshape(-1, 2).mean(0))
        for k in range(3)
    ]
    deformed = deform(curves, part, transforms, seed=seed, split=3)
    result = solve(drawing_from_curves(curves), drawing_from_curves(deformed), FAST)
    assert within(result, part, transforms, curves) > 0.95
    true_part = part[result.ref_samples.curve]
    assert rand_index_agreement(result.ref_labels, true_part) > 0.95


def test_same_seed_same_result_and_different_curve_counts():
    curves, part = figure(5)
    transforms = [geo.rigid(0.3 * k, [10.0 * k, 0.0]) for k in range(3)]
    deformed = deform(curves, part, transforms, split=4)
    ref, dfm = drawing_from_curves(curves), drawing_from_curves(deformed)
    assert ref.n_curves != dfm.n_curves
    a = solve(ref, dfm, FAST)
    b = solve(ref, dfm, FAST)
    np.testing.assert_array_equal(a.ref_labels, b.ref_labels)
    np.testing.assert_array_equal(a.handles, b.handles)
    assert len(a.def_samples) != len(a.ref_samples) or ref.n_curves != dfm.n_curves


def test_different_seeds_give_the_same_rig():
    """Issue 20: no seed enters the default solve (Config.random_choices off): the bundled
    person, whose seeds 0-7 gave 10-12 handles with random choices, gives one rig."""
    from toonrig.core.svg import read_svg
    from toonrig.resources import example_pairs

    ref_path, def_path = example_pairs()["person"]
    ref, dfm = read_svg(ref_path), read_svg(def_path)
    config = Config(iterations=3)
    a, b = solve(ref, dfm, config.replace(seed=0)), solve(ref, dfm, config.replace(seed=5))
    np.testing.assert_array_equal(a.ref_labels, b.ref_labels)
    np.testing.assert_array_equal(a.def_labels, b.def_labels)
    np.testing.assert_array_equal(a.handles, b.handles)
    assert a.energies == b.energies
    # the thesis's random draws stay available, and then the seed does enter
    draws = [solve(ref, dfm, config.replace(seed=s, random_choices=True)) for s in (0, 5)]
    assert any(not np.array_equal(d.handles, a.handles) for d in draws) or \
        not np.array_equal(draws[0].handles, draws[1].handles)


def test_spread_choice_is_even_distinct_and_seedless():
    from toonrig.core.solver.candidates import spread_choice

    for n, k in ((234, 64), (64, 64), (1000, 200), (5, 1)):
        for offset in (0.0, 0.5, 0.99):
            got = spread_choice(n, k, offset)
            assert got.size == k == np.unique(got).size
            assert got.min() >= 0 and got.max() < n
            assert np.all(np.diff(got) >= n // k)  # evenly spread, none bunched up


def test_snapshots_arrive_in_stage_order_and_are_immutable_copies():
    curves, part = figure(6)
    transforms = [geo.rigid(0.2 * k, [0.0, 5.0 * k]) for k in range(3)]
    ref = drawing_from_curves(curves)
    dfm = drawing_from_curves(deform(curves, part, transforms))
    gen = iter_solve(ref, dfm, FAST)
    seen = []
    while True:
        try:
            snap = next(gen)
        except StopIteration as stop:
            result = stop.value
            break
        seen.append((snap.iteration, snap.stage))
        assert snap.ref_labels.shape == (len(sample_curves(curves, FAST)),)
        assert snap.ref_labels.max() < max(1, len(snap.handles))
        assert 0.0 < snap.progress <= 1.0
    # the whole-curve iterations, then the hybrid's iterations with labels below the curve
    runs = FAST.iterations + FAST.sample_label_iterations
    assert seen == [(it, st) for it in range(runs) for st in STAGES]
    assert result is not None and result.n_handles >= 1


def test_the_first_snapshot_carries_the_samples_the_labels_refer_to():
    # over the sample budget the solver samples more coarsely than sample_curves would: a
    # viewer that sampled on its own would disagree (issue 12), so the samples come along
    curves, _ = figure(8, parts=4, curves_per_part=10)  # 40 curves
    config = Config(samples_per_curve=8, iterations=1, adaptive_samples=False, max_samples=200)
    gen = iter_solve(drawing_from_curves(curves), drawing_from_curves(curves), config)
    snaps = []
    while True:
        try:
            snaps.append(next(gen))
        except StopIteration as stop:
            result = stop.value
            break
    first = snaps[0]
    assert first.ref_samples is not None and first.def_samples is not None
    assert len(first.ref_samples) == 200 != len(sample_curves(curves, config))
    np.testing.assert_array_equal(first.ref_samples.xy, result.ref_samples.xy)
    np.testing.assert_array_equal(first.def_samples.curve, result.def_samples.curve)
    assert all(s.ref_samples is None and s.def_samples is None for s in snaps[1:])
    assert all(s.ref_labels.shape == (200,) for s in snaps)


def test_cancel_returns_none_promptly():
    curves, part = figure(7)
    ref = drawing_from_curves(curves)
    cancel = threading.Event()
    gen = iter_solve(ref, ref, FAST, cancel)
    next(gen)
    cancel.set()
    with pytest.raises(StopIteration) as stop:
        for _ in range(100):
            next(gen)
    assert stop.value.value is None


def test_neighbour_graph_links_consecutive_samples_and_shared_endpoints():
    curves = np.array([
        [[0, 0], [1, 0], [2, 0], [3, 0]],
        [[3, 0], [4, 0], [5, 0], [6, 0]],  # shares an endpoint with curve 0
        [[10, 10], [11, 10], [12, 10], [13, 10]],
    ], float)
    s = sample_curves(curves, Config(samples_per_curve=3, adaptive_samples=False))
    edges = {tuple(e) for e in neighbor_edges(s, curves, 0.01).tolist()}
    assert {(0, 1), (1, 2), (3, 4), (4, 5), (6, 7), (7, 8)} <= edges
    assert (2, 3) in edges  # end sample of curve 0 to start sample of curve 1
    assert not any(a < 6 <= b for a, b in edges)  # curve 2 is alone


def test_sampling_is_uniform_in_arc_length():
    curves = np.array([[[0, 0], [0, 0], [0, 0], [90, 0]]], float)  # speed varies wildly along t
    s = sample_curves(curves, Config(samples_per_curve=9, adaptive_samples=False))
    gaps = np.diff(s.xy[:, 0])
    np.testing.assert_allclose(gaps, 10.0, rtol=0.02)
    np.testing.assert_allclose(s.tangent, [[1.0, 0.0]] * 9, atol=1e-9)


def test_a_drawing_over_the_sample_budget_is_sampled_more_coarsely():
    curves, part = figure(8, parts=4, curves_per_part=10)  # 40 curves
    config = Config(samples_per_curve=8, iterations=1, adaptive_samples=False, max_samples=200)
    result = solve(drawing_from_curves(curves), drawing_from_curves(curves), config)
    assert result.samples_per_curve == 5
    assert len(result.ref_samples) == 200
    from toonrig.core.errors import LimitError

    with pytest.raises(LimitError, match=r"even at 2 per curve.*--set max_samples=80"):
        solve(drawing_from_curves(curves), drawing_from_curves(curves),
              config.replace(max_samples=70))


def test_a_match_is_scored_with_the_shape_context_of_its_own_curve():
    """Where two curves overlap, the dense points of one keep their own curve's samples."""
    from toonrig.core.solver.distance import build_field, dense_points

    flat = np.array([[0, 0], [10, 0], [20, 0], [30, 0]], float)  # along y = 0
    steep = np.array([[15, -15], [15, -5], [15, 5], [15, 15]], float)  # crosses it at x = 15
    curves = np.stack([flat, steep])
    xy = np.array([[0, 0], [10, 0], [20, 0], [30, 0], [15, -15], [15, 0.2], [15, 15]], float)
    tangent = np.array([[1, 0]] * 4 + [[0, 1]] * 3, float)
    sample_curve = np.array([0, 0, 0, 0, 1, 1, 1])
    field = build_field(curves, xy, tangent, Config(), None, sample_curve)
    _, _, dense_curve = dense_points(curves, 0.5 * field.cell)
    near_crossing = np.linalg.norm(field.points - [15, 0], axis=1) < 0.5
    mine = near_crossing & (dense_curve == 0)
    assert mine.any()
    assert np.all(sample_curve[field.context_sample[mine]] == 0)
    assert np.any(sample_curve[field.sample[mine]] == 1)  # the nearest sample overall is not


def test_a_part_drawn_mirrored_gets_a_mirrored_handle_on_its_own_place():
    """Two look-alike filled wiggles; the artist flipped one of them between the keys."""
    curves, part = figure(21)
    centre = curves[part == 1].reshape(-1, 2).mean(0)
    flip = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 2.0 * centre[1]]])  # across y = centre
    transforms = [geo.IDENTITY, geo.compose(geo.rigid(0.3, [5.0, 0.0], pivot=centre), flip),
                  geo.rigid(-0.2, [0.0, 6.0], pivot=curves[part == 2].reshape(-1, 2).mean(0))]
    deformed = deform(curves, part, transforms, seed=4)
    filled = {"fill": "#c08040", "stroke": "#000000", "stroke-width": "1"}
    result = solve(drawing_from_curves(curves, style=filled),
                   drawing_from_curves(deformed, style=filled), FAST)
    assert within(result, part, transforms, curves) > 0.95
    dets = np.linalg.det(result.handles[:, :, :2])
    labels_of_flipped = np.unique(result.ref_labels[part[result.ref_samples.curve] == 1])
    assert labels_of_flipped.size == 1 and dets[labels_of_flipped[0]] < 0
    assert np.sum(dets < 0) == 1  # nothing else flips

    unflipped = solve(drawing_from_curves(curves, style=filled),
                      drawing_from_curves(deform(curves, part, [transforms[0], transforms[0],
                                                                transforms[2]], seed=4),
                                          style=filled), FAST)
    assert np.all(np.linalg.det(unflipped.handles[:, :, :2]) > 0)
    # Drawn as line art (strokes, no fill), a flip is not proposed unless asked for
    # (``mirror_filled_only``: strokes fit their look-alikes' mirror images).
    lines = solve(drawing_from_curves(curves), drawing_from_curves(deformed), FAST)
    assert np.all(np.linalg.det(lines.handles[:, :, :2]) > 0)
    asked = solve(drawing_from_curves(curves), drawing_from_curves(deformed),
                  FAST.replace(mirror_filled_only=False))
    assert within(asked, part, transforms, curves) > 0.95
    assert np.sum(np.linalg.det(asked.handles[:, :, :2]) < 0) == 1


def test_mirrored_candidates_invert_and_round_trip():
    from toonrig.core.solver import candidates as cand

    rng = np.random.default_rng(0)
    pool = cand.Candidates(rng.uniform(-3, 3, 6), rng.normal(0, 10, (6, 2)),
                           np.arange(6), np.array([True, False] * 3))
    mats = pool.matrices()
    np.testing.assert_allclose(np.linalg.det(mats[:, :, :2]), np.where(pool.mirror, -1, 1))
    back = pool.inverse().matrices()
    for m, b in zip(mats, back, strict=True):
        np.testing.assert_allclose(geo.compose(b, m), geo.IDENTITY, atol=1e-12)
    again = cand.from_matrices(mats)
    np.testing.assert_allclose(again.matrices(), mats, atol=1e-12)
    points, tangents = rng.normal(0, 5, (4, 2)), rng.normal(0, 1, (4, 2))
    moved, _ = cand.transform(pool, points, tangents)
    np.testing.assert_allclose(moved, np.stack([geo.apply(m, points) for m in mats]), atol=1e-12)


def test_kabsch_mirrored_recovers_a_flip():
    rng = np.random.default_rng(1)
    src = rng.normal(0, 10, (20, 2))
    flip = geo.compose(geo.rigid(0.7, [3.0, -4.0]), np.array([[1.0, 0, 0], [0, -1.0, 0]]))
    np.testing.assert_allclose(geo.kabsch_mirrored(src, geo.apply(flip, src)), flip, atol=1e-9)


def test_mirrored_shape_contexts_are_the_contexts_of_the_mirror_image():
    from toonrig.core.solver.distance import build_field, mirror_contexts

    curves, _ = figure(5)
    config = Config()
    s = sample_curves(curves, config)
    field = build_field(curves, s.xy, s.tangent, config, None, s.curve)
    flip = np.array([1.0, -1.0])
    image = build_field(curves * flip, s.xy * flip, s.tangent * flip, config, None, s.curve)
    n = len(s.xy)
    diff = np.abs(mirror_contexts(field.descriptors[:n], config) - image.descriptors[:n]).sum(1)
    assert np.mean(diff) < 0.1  # only samples on a bin boundary differ


@pytest.mark.parametrize("degrees", [4.0, 37.0])
def test_rigid_shape_contexts_turn_with_the_drawing(degrees):
    """With ``rigid_contexts`` a turned copy has the original's contexts at every sample.

    The default counts every k-th point of the distance grid's points, whose spacing follows
    the frame's axis-aligned box: there a copy turned 4 degrees keeps other points (L1 0.28
    of 2 here, 0.76 on boy.svg), the known limit the option is for.
    """
    from toonrig.core.solver.distance import build_field

    curves, _ = figure(5)
    curves = 10.0 * curves  # grid cells of 15 units, 30 times the contexts' point spacing
    a = np.deg2rad(degrees)
    turn = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])

    def mean_l1(config: Config) -> float:
        s = sample_curves(curves, config)
        field = build_field(curves, s.xy, s.tangent, config, None, s.curve)
        turned = build_field(curves @ turn.T, s.xy @ turn.T, s.tangent @ turn.T, config, None,
                             s.curve)
        n = len(s.xy)
        return float(np.abs(field.descriptors[:n] - turned.descriptors[:n]).sum(1).mean())

    assert mean_l1(Config(rigid_contexts=True)) < 0.02
    assert mean_l1(Config()) > 0.1  # the default's known limit (see Config.rigid_contexts)


def test_rigid_contexts_bound_their_pairs_stroke_by_stroke():
    """The thinning bound counts a sample's own stroke only, so far strokes do not thin it."""
    from toonrig.core.solver.distance import context_stride

    rng = np.random.default_rng(0)
    xy = rng.uniform(0, 10, (400, 2))  # 400 samples and 400 points in one radius-sized box
    dense = rng.uniform(0, 10, (400, 2))
    stroke = np.arange(400) % 100  # ... on 100 strokes of 4 points each
    assert context_stride(xy, dense, 20.0, 10_000) == 16  # 160,000 pairs without strokes
    assert context_stride(xy, dense, 20.0, 10_000, stroke, stroke) == 1  # 1,600 with them


def _line(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.stack([a, a + (b - a) / 3, a + 2 * (b - a) / 3, b])


def test_overlap_owners_score_a_match_against_its_own_curve_under_another():
    """A line drawn along a square's bottom edge (closer than a grid cell): the grid's one
    point per cell is mostly the square's (drawn later), whose context is another shape; with
    ``overlap_owners`` the line's own points count too, and each cost is the cheaper one."""
    from toonrig.core.solver import candidates as cand
    from toonrig.core.solver.distance import build_field

    line = [_line((0, 0), (40, 0))]
    square = [_line((0, 0.01), (40, 0.01)), _line((40, 0.01), (40, 40)),
              _line((40, 40), (0, 40)), _line((0, 40), (0, 0.01))]
    curves = np.stack(line + square)
    stroke = np.array([0, 1, 1, 1, 1])
    costs = {}
    for owners in (1, 2):
        config = Config(overlap_owners=owners, samples_per_curve=16)
        s = sample_curves(curves, config)
        field = build_field(curves, s.xy, s.tangent, config, stroke, s.curve)
        mine = s.curve == 0
        identity = cand.from_matrices(np.array([[[1.0, 0, 0], [0, 1.0, 0]]]))
        desc = field.descriptors[: len(s.xy)][mine]
        costs[owners] = cand.cost_matrix(identity, s.xy[mine], s.tangent[mine], field, config,
                                         None, desc)[:, 0]
        assert len(field.overlaps) == owners - 1
    assert np.all(costs[2] <= costs[1])
    assert costs[1].mean() > 1.0  # scored against the square's contexts
    assert costs[2].mean() < 0.2  # against its own


def test_overlap_owners_change_nothing_where_curves_are_apart():
    from toonrig.core.solver import candidates as cand
    from toonrig.core.solver.distance import build_field

    curves, _ = figure(3)
    rng = np.random.default_rng(1)
    pool = cand.from_matrices(np.stack([geo.rigid(a, t) for a, t in
                                        zip(rng.uniform(-0.3, 0.3, 8),
                                            rng.uniform(-2, 2, (8, 2)), strict=True)]))
    out = []
    for owners in (1, 3):
        config = Config(overlap_owners=owners)
        s = sample_curves(curves, config)
        field = build_field(curves, s.xy, s.tangent, config, None, s.curve)
        out.append(cand.cost_matrix(pool, s.xy, s.tangent, field, config, None,
                                    field.descriptors[: len(s.xy)]))
    assert np.all(out[1] <= out[0])
    assert np.mean(out[1] == out[0]) > 0.5  # most cells hold one curve only


def test_a_mirrored_handle_no_rotation_can_replace_is_kept():
    """``prefer_rotations`` compares a mirrored handle with the rotations that land its
    cluster in the same place; when none does (here: the mirror sends the cluster far off
    the drawing, as a stack of pins far away can), the mirror stays and the solve goes on
    (it raised on an empty pool)."""
    from toonrig.core.solver import candidates as cand
    from toonrig.core.solver import stages
    from toonrig.core.solver.state import State, prepare
    from toonrig.core.testing import drawings

    drawing = drawings.limb()
    config = Config()
    setup = prepare(drawing, drawing, config)
    n = setup.p.shape[0]
    handles = np.stack([np.eye(2, 3), np.array([[1.0, 0.0, 500.0], [0.0, -1.0, 500.0]])])
    state = State(pool=cand.from_matrices(handles), ref_ids=(np.arange(n) >= n // 2).astype(
        np.int64), def_ids=np.zeros(setup.q.shape[0], np.int64), handles=handles)
    out = stages.prefer_rotations(setup, state, config)
    np.testing.assert_array_equal(out.handles, handles)
