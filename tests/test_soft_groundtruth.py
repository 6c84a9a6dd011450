"""The soft articulated ground truth (toonrig.core.testing.soft) and its procedural drawings."""

from __future__ import annotations

import numpy as np
import pytest

from toonrig.core.geometry import bezier_points, diagonal
from toonrig.core.testing import drawings
from toonrig.core.testing.soft import make_soft_case


@pytest.fixture(scope="module")
def hand_case():
    return make_soft_case(drawings.hand(), seed=4)


def test_the_drawings_are_one_outline_or_long_strokes():
    hand, leg = drawings.hand(), drawings.limb()
    assert len(hand.elements) == 1 and hand.subpath_closed[-1] and hand.n_curves > 30
    assert len(leg.elements) == 1 and leg.subpath_closed[-1]
    stick = drawings.stick_figure()
    assert len(stick.elements) == 6  # head, spine, two arms, two legs
    assert not stick.subpath_closed[stick.curve_element == 2].any()  # an arm is an open stroke
    assert drawings.plant().n_curves >= 10


def test_parts_cut_across_curves_and_form_a_tree(hand_case):
    case = hand_case
    assert 3 <= case.n_parts <= 6
    t = np.linspace(0, 1, 9)
    pts = bezier_points(case.reference.curves, np.broadcast_to(t, (case.reference.n_curves, 9)))
    parts = case.parts_of(pts.reshape(-1, 2)).reshape(case.reference.n_curves, 9)
    assert (parts.min(1) != parts.max(1)).sum() >= 2  # some curves belong to two parts
    assert (case.skeleton.parent < 0).sum() == 1
    assert case.skeleton.order()  # a tree (raises otherwise)
    moving = np.abs(np.degrees(case.angles[case.skeleton.parent >= 0]))
    assert moving.min() >= 15.0 - 1e-9 and moving.max() <= 45.0 + 1e-9


def test_weights_are_soft_only_near_boundaries(hand_case):
    case = hand_case
    pts = case.reference.curves.reshape(-1, 2)
    w = case.weights(pts)
    np.testing.assert_allclose(w.sum(1), 1.0)
    assert w.min() >= 0.0
    own = case.parts_of(pts)
    assert np.all(w[np.arange(len(pts)), own] >= 0.5 - 1e-12)  # a point's own part leads
    assert (w.max(1) < 0.999).any() and (w.max(1) == 1.0).mean() > 0.5


def test_the_deformed_key_is_the_skinned_reference_scrambled(hand_case):
    case = hand_case
    assert np.allclose(case.curves_at(0.0), case.reference.curves)
    truth = case.curves_at(1.0)
    # every deformed curve is (a piece of) its origin's skinned curve
    c, t = case.origin_curve, case.origin_t
    start = bezier_points(truth[c], t[:, :1])[:, 0]
    end = bezier_points(truth[c], t[:, 1:])[:, 0]
    tol = 1e-6 * diagonal(case.reference.curves)
    np.testing.assert_allclose(case.deformed.curves[:, 0], start, atol=tol)
    np.testing.assert_allclose(case.deformed.curves[:, 3], end, atol=tol)
    again = make_soft_case(drawings.hand(), seed=4)
    assert again.deformed_svg == case.deformed_svg


def test_the_half_way_pose_is_between_the_keys(hand_case):
    case = hand_case
    c = np.arange(case.reference.n_curves)
    t = np.full(c.size, 0.5)
    a, m, b = (case.points_at(c, t, s) for s in (0.0, 0.5, 1.0))
    d = diagonal(case.reference.curves)
    assert np.linalg.norm(m - a, axis=1).mean() > 0.01 * d
    assert np.linalg.norm(m - b, axis=1).mean() > 0.01 * d


@pytest.mark.parametrize("labels", ["hybrid (default)", "per sample"])
def test_a_leg_drawn_as_one_outline_bends_at_its_knee(labels):
    # labels below the curve: one closed outline, two parts cut across its curves
    from toonrig.core.config import Config
    from toonrig.core.rig import build_rig
    from toonrig.core.solver import solve

    case = make_soft_case(drawings.limb(), seed=1, n_parts=2)
    config = Config() if labels.startswith("hybrid") else Config(curve_level_clusters=False)
    result = solve(case.reference, case.deformed, config)
    s = result.ref_samples
    split = [c for c in np.unique(s.curve) if np.unique(result.ref_labels[s.curve == c]).size > 1]
    assert split, "no curve belongs to two handles"
    rig = build_rig(case.reference, case.deformed, result, config)
    drawn = bezier_points(rig.frame(1.0)[s.curve], s.t[:, None])[:, 0]
    err = np.linalg.norm(drawn - case.points_at(s.curve, s.t), axis=1)
    assert np.mean(err < 0.02 * diagonal(case.reference.curves)) >= 0.9
    # whole-curve clusters cannot split the outline's curves
    whole = solve(case.reference, case.deformed,
                  config.replace(curve_level_clusters=True, sample_label_iterations=0))
    for c in np.unique(s.curve):
        assert np.unique(whole.ref_labels[whole.ref_samples.curve == c]).size == 1
