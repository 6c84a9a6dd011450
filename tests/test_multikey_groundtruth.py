"""Ground truth with N poses (toonrig.core.testing.multikey): one rig, N keys, known answers."""

from __future__ import annotations

import numpy as np
import pytest

from toonrig.core.geometry import IDENTITY, apply, bezier_points
from toonrig.core.testing import drawings
from toonrig.core.testing.groundtruth import drawing_from_curves
from toonrig.core.testing.multikey import make_multikey_case, make_soft_multikey_case


def seg(a, b, bow=0.0):
    a, b = np.asarray(a, float), np.asarray(b, float)
    d = b - a
    n = np.array([-d[1], d[0]]) * bow
    return np.array([a, a + d / 3 + n, a + 2 * d / 3 + n, b])


def figure():
    """A closed square 'body', an arm of two parts (upper arm, hand) and a loose dot."""
    sq = [seg((0, 0), (40, 0)), seg((40, 0), (40, 20)), seg((40, 20), (40, 40)),
          seg((40, 40), (0, 40)), seg((0, 40), (0, 0))]
    arm = [seg((40, 20), (70, 20), 0.1), seg((70, 20), (100, 20), -0.1),
           seg((100, 20), (130, 25))]
    dot = [seg((10, 80), (20, 90), 0.3), seg((20, 90), (10, 80), 0.3)]
    closed = np.zeros(10, bool)
    closed[[4, 9]] = True
    return drawing_from_curves(np.array(sq + arm + dot), np.array([0, 0, 0, 0, 0, 1, 2, 3, 4, 4]),
                               closed=closed)


PARTS = np.array([0, 0, 0, 0, 0, 1, 1, 2, 3, 3])


def _drawn_vs_truth(case, k):
    """Largest gap between key k's drawn curves and the truth at their reference origin."""
    key = case.drawings[k]
    u = np.broadcast_to(np.linspace(0, 1, 7), (key.n_curves, 7))
    got = bezier_points(key.curves, u).reshape(-1, 2)
    origin = case.keys[k - 1]
    curve = np.repeat(np.arange(key.n_curves), 7)
    t0, t1 = origin.origin_t[curve, 0], origin.origin_t[curve, 1]
    src_t = t0 + u.reshape(-1) * (t1 - t0)
    return np.abs(case.true_points_at(k, origin.origin_curve[curve], src_t) - got).max()


@pytest.fixture(scope="module")
def cutout():
    return make_multikey_case(figure(), n_keys=4, seed=3, parts=PARTS, n_moving=2)


def test_key_zero_is_the_reference(cutout):
    ref = cutout.reference
    assert cutout.n_keys == 4 and len(cutout.drawings) == 4
    assert cutout.drawings[0] is ref
    assert np.allclose(cutout.part_transforms(0), IDENTITY)
    assert np.allclose(cutout.angles()[0], 0.0)
    curve = np.repeat(np.arange(ref.n_curves), 5)
    t = np.tile(np.linspace(0, 1, 5), ref.n_curves)
    expect = bezier_points(ref.curves[curve], t[:, None])[:, 0]
    assert np.allclose(cutout.true_points_at(0, curve, t), expect, atol=1e-12)
    with pytest.raises(IndexError):
        cutout.part_transforms(4)


def test_every_key_is_the_one_rig_posed_and_drawn_exactly(cutout):
    ref = cutout.reference
    for k in range(1, cutout.n_keys):
        key = cutout.keys[k - 1]
        # the same parts, tree and joints in every key
        assert key.skeleton is cutout.skeleton
        assert np.array_equal(key.skeleton.parts, PARTS)
        # the drawn key IS the posed rig (read back through the SVG reader)
        assert _drawn_vs_truth(cutout, k) < 1e-6
        # away from the contacts a point moves rigidly with its part's transform at key k
        tf = cutout.part_transforms(k)
        pts = bezier_points(ref.curves, np.full((ref.n_curves, 1), 0.5))[:, 0]
        far = np.linalg.norm(pts[:, None] - key.contacts[None], axis=-1).min(1) > key.skin_radius
        assert far.sum() >= 4
        truth = cutout.true_points_at(k, np.arange(ref.n_curves), np.full(ref.n_curves, 0.5))
        for c in np.flatnonzero(far):
            assert np.allclose(truth[c], apply(tf[PARTS[c]], pts[c]), atol=1e-9)


def test_keys_have_their_own_pose_and_their_own_scramble(cutout):
    angles = cutout.angles()
    assert len({tuple(np.round(a, 9)) for a in angles[1:]}) == 3  # three different angle sets
    assert all(np.count_nonzero(a) == 2 for a in angles[1:])
    assert len(set(cutout.svgs)) == 3
    orders = {tuple(key.origin_curve.tolist()) for key in cutout.keys}
    assert len(orders) == 3  # curve order scrambled independently per key
    again = make_multikey_case(figure(), n_keys=4, seed=3, parts=PARTS, n_moving=2)
    assert again.svgs == cutout.svgs
    other = make_multikey_case(figure(), n_keys=4, seed=4, parts=PARTS, n_moving=2)
    assert other.svgs != cutout.svgs


def test_key_parts_follow_the_scramble(cutout):
    for k in range(cutout.n_keys):
        drawing = cutout.drawings[k]
        curve = np.arange(drawing.n_curves)
        got = cutout.key_parts(k, curve, np.full(drawing.n_curves, 0.5))
        origin = curve if k == 0 else cutout.keys[k - 1].origin_curve
        assert np.array_equal(got, PARTS[origin])


def test_a_part_moving_in_any_key_is_its_own_group():
    # key 1 bends the shoulder only (arm and hand move as one); key 2 the wrist only
    angles = [np.array([0.0, 30.0, 0.0, 0.0]), np.array([0.0, 0.0, -20.0, 0.0])]
    case = make_multikey_case(figure(), n_keys=3, seed=1, parts=PARTS, angles_deg=angles)
    groups = case.motion_groups()
    assert groups[1] != groups[2] and groups[1] != groups[0] and groups[2] != groups[0]
    alone = make_multikey_case(figure(), n_keys=2, seed=1, parts=PARTS, angles_deg=angles[:1])
    assert alone.motion_groups()[1] == alone.motion_groups()[2]  # one key cannot split them


def test_bad_arguments_are_refused():
    with pytest.raises(ValueError):
        make_multikey_case(figure(), n_keys=1, parts=PARTS)
    with pytest.raises(ValueError):
        make_multikey_case(figure(), n_keys=3, parts=PARTS, angles_deg=[np.zeros(4)])
    with pytest.raises(ValueError):
        make_soft_multikey_case(drawings.limb(), n_keys=1)


def test_soft_keys_share_one_partition_and_bend_it_differently():
    case = make_soft_multikey_case(drawings.limb(), n_keys=4, seed=2, n_parts=3)
    assert case.n_keys == 4 and case.style == "soft silhouette"
    ref = case.reference
    for k in range(1, 4):
        key = case.keys[k - 1]
        assert key.seeds is case.keys[0].seeds and key.skeleton is case.skeleton
        assert _drawn_vs_truth(case, k) < 1e-6
    angles = case.angles()
    assert len({tuple(np.round(a, 9)) for a in angles[1:]}) == 3
    # every non-root part turns in every key, within the range
    moving = case.skeleton.parent >= 0
    assert np.all(np.abs(np.degrees(angles[1:, moving])) >= 15 - 1e-9)
    assert np.all(np.abs(np.degrees(angles[1:, moving])) <= 45 + 1e-9)
    assert len(set(case.svgs)) == 3
    # the truth is the same part for a reference point in every key, and key 0 is the reference
    pts = bezier_points(ref.curves, np.full((ref.n_curves, 1), 0.3))[:, 0]
    assert np.array_equal(case.true_parts(pts, np.arange(ref.n_curves)),
                          case.keys[0].parts_of(pts))
    assert np.allclose(case.true_points_at(0, np.arange(ref.n_curves),
                                           np.full(ref.n_curves, 0.3)), pts)
    assert make_soft_multikey_case(drawings.limb(), n_keys=4, seed=2, n_parts=3).svgs == case.svgs
