"""The handle tree and hierarchical (forward-kinematics) interpolation."""

from __future__ import annotations

import numpy as np

from toonrig.core import geometry as geo
from toonrig.core.interpolate import interpolate_handles
from toonrig.core.solver.joints import depth_order, handle_motion, handle_tree


def arm_samples():
    """Upper arm (0 -> 10 on x), forearm (10 -> 20), and a lone shape far away."""
    upper = np.stack([np.linspace(0, 9.5, 20), np.zeros(20)], 1)
    fore = np.stack([np.linspace(10.5, 20, 20), np.zeros(20)], 1)
    lone = np.stack([np.linspace(50, 55, 6), np.full(6, 30.0)], 1)
    xy = np.concatenate([upper, fore, lone])
    labels = np.repeat([0, 1, 2], [20, 20, 6])
    return xy, labels


def test_tree_hangs_the_forearm_from_the_upper_arm_at_the_elbow():
    xy, labels = arm_samples()
    parents, pivots = handle_tree(xy, labels, 3, radius=1.5)
    assert parents.tolist() == [-1, 0, -1]
    np.testing.assert_allclose(pivots[1], [10.0, 0.0], atol=0.5)
    np.testing.assert_allclose(pivots[0], xy[labels == 0].mean(0))
    np.testing.assert_allclose(pivots[2], xy[labels == 2].mean(0))
    order = depth_order(parents).tolist()
    assert order.index(0) < order.index(1)


def test_hierarchical_interpolation_keeps_the_joint_attached_and_hits_both_keys():
    elbow = np.array([10.0, 0.0])
    upper = geo.rigid(0.6, [3.0, -2.0], pivot=[0.0, 0.0])
    fore = geo.compose(upper, geo.rigid(1.4, [0.0, 0.0], pivot=elbow))  # bent at the elbow
    targets = np.stack([upper, fore])
    pivots = np.array([[5.0, 0.0], elbow])
    parents = np.array([-1, 0])
    for t in np.linspace(0, 1, 11):
        out = interpolate_handles(targets, pivots, float(t), parents)
        np.testing.assert_allclose(geo.apply(out[0], elbow), geo.apply(out[1], elbow), atol=1e-9)
    np.testing.assert_allclose(interpolate_handles(targets, pivots, 1.0, parents), targets)
    np.testing.assert_allclose(interpolate_handles(targets, pivots, 0.0, parents),
                               np.stack([geo.IDENTITY] * 2))
    # Without the tree the elbow opens mid-way: the tree is what keeps it closed.
    flat = interpolate_handles(targets, pivots, 0.5)
    gap = np.linalg.norm(geo.apply(flat[0], elbow) - geo.apply(flat[1], elbow))
    assert gap > 0.1


def test_hierarchical_interpolation_does_not_depend_on_the_origin():
    elbow = np.array([10.0, 0.0])
    targets = np.stack([geo.rigid(0.3, [1.0, 2.0]), geo.rigid(-0.9, [4.0, 1.0], pivot=elbow)])
    pivots = np.array([[5.0, 0.0], elbow])
    parents = np.array([-1, 0])
    shift = np.array([123.0, -77.0])
    move = geo.rigid(0.0, shift)
    moved_targets = np.stack([geo.compose(move, geo.compose(T, geo.invert(move))) for T in targets])
    for t in (0.25, 0.5, 0.8):
        a = interpolate_handles(targets, pivots, t, parents)
        b = interpolate_handles(moved_targets, pivots + shift, t, parents)
        x = np.array([[3.0, 4.0], [15.0, -2.0]])
        np.testing.assert_allclose(geo.apply(a[1], x) + shift, geo.apply(b[1], x + shift),
                                   atol=1e-9)


def test_posing_a_parent_carries_its_descendants():
    from toonrig.core.pose import Pose
    from toonrig.core.solver.joints import descendants

    parents = np.array([-1, 0, 1, -1])
    assert descendants(parents, 0) == [0, 1, 2]
    assert descendants(parents, 1) == [1, 2]
    pose = Pose(np.stack([geo.IDENTITY] * 4))
    turned = pose.rotated(0, 0.5, np.array([1.0, 2.0]), parents)
    for h in (0, 1, 2):
        np.testing.assert_allclose(turned.transforms[h], geo.rigid(0.5, [0, 0], pivot=[1.0, 2.0]))
    np.testing.assert_allclose(turned.transforms[3], geo.IDENTITY)
    moved = pose.moved(1, 3.0, 4.0, parents)
    np.testing.assert_allclose(moved.transforms[2][:, 2], [3.0, 4.0])
    np.testing.assert_allclose(moved.transforms[0], geo.IDENTITY)


def test_no_handle_hangs_from_a_neighbour_it_moves_mirrored_against():
    """A torso with a leg, a head, and an arm drawn along the head that flips between the keys."""
    torso = np.stack([np.linspace(0, 10, 21), np.zeros(21)], 1)
    leg = np.stack([np.linspace(0, 3, 7), np.full(7, -0.5)], 1)
    head = np.stack([np.full(12, 5.0), np.linspace(0.2, 6, 12)], 1)
    arm = np.concatenate([np.stack([np.full(12, 5.6), np.linspace(0.2, 6, 12)], 1),
                          np.stack([np.linspace(6.1, 7.6, 4), np.full(4, 0.3)], 1)])
    xy = np.concatenate([torso, head, arm, leg])
    labels = np.repeat([0, 1, 2, 3], [21, 12, 16, 7])
    flip = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])  # no turn, but a mirror image
    transforms = np.stack([geo.IDENTITY, geo.IDENTITY, flip, geo.IDENTITY])
    plain, _ = handle_tree(xy, labels, 4, 0.8, transforms, 0.1, 1.0)
    aware, _ = handle_tree(xy, labels, 4, 0.8, transforms, 0.1, 1.0, mirror_turn=np.pi)
    assert plain[1] == 2  # by its angle alone the flip looks like moving together
    assert aware.tolist() == [-1, 0, 1, 0]  # the head hangs from the torso it moves with


def test_long_axes_follow_each_cluster():
    from toonrig.core.solver.joints import long_axes

    xy, labels = arm_samples()
    tilted = xy @ geo.rigid(0.5, np.zeros(2))[:, :2].T
    axes = long_axes(tilted, labels, 3)
    assert np.allclose(np.abs(np.angle(np.exp(2j * (axes[:2] - 0.5)))), 0.0, atol=1e-6)


def test_a_flipping_handle_pivots_on_its_long_axis():
    """A bar flipped across its own length must not jump sideways at the flip."""
    from toonrig.core.interpolate import interpolate_handles

    bar = np.array([[x, y] for y in np.linspace(-2, 2, 9) for x in (-0.5, 0.5)])
    flip = np.array([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])  # across x = 0, the bar's axis
    parents, pivots = handle_tree(bar, np.zeros(len(bar), np.int64), 1, 0.3, flip[None], 0.1,
                                  1.0, np.pi)
    assert abs(pivots[0, 0]) < 1e-9
    from toonrig.core.solver.joints import long_axes

    axes = long_axes(bar, np.zeros(len(bar), np.int64), 1)
    before = interpolate_handles(flip[None], pivots, 0.49, parents, axes)[0]
    after = interpolate_handles(flip[None], pivots, 0.51, parents, axes)[0]
    centre = bar.mean(0)
    jump = np.linalg.norm(geo.apply(after, centre) - geo.apply(before, centre))
    assert jump < 0.05


def test_a_turning_limb_is_freed_from_a_mirrored_parent():
    """A forearm turning 60° about its elbow, hanging from an upper arm solved as a mirror
    image: relative to it the forearm flips, so at t = ½ it would swing through wherever the
    two flips put it. Freed (a root about its elbow), it is half-way along its own turn."""
    from toonrig.core.solver.joints import free_from_mirrors

    elbow = np.array([10.0, 0.0])
    # the upper arm, solved as a mirror image turned and put elsewhere (a look-alike's place)
    flip = geo.compose(geo.rigid(0.8, [30.0, 20.0], pivot=[5.0, 0.0]),
                       np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0]]))
    fore = geo.rigid(np.pi / 3, [0.0, 0.0], pivot=elbow)
    hand = geo.compose(fore, geo.rigid(0.2, [0.0, 0.0], pivot=[20.0, 0.0]))
    targets = np.stack([flip, fore, hand, flip])
    parents = np.array([-1, 0, 1, 0])  # the hand under the forearm, a mirrored part under 0
    freed = free_from_mirrors(targets, parents)
    assert freed.tolist() == [-1, -1, 1, 0]  # only the turning child of a mirror is freed
    pivots = np.array([[5.0, 0.0], elbow, [20.0, 0.0], [5.0, 0.0]])
    tip = np.array([20.0, 0.0])
    want = geo.apply(geo.rigid(np.pi / 6, [0.0, 0.0], pivot=elbow), tip)
    half = interpolate_handles(targets, pivots, 0.5, freed)
    np.testing.assert_allclose(geo.apply(half[1], tip), want, atol=1e-9)
    hooked = interpolate_handles(targets, pivots, 0.5, parents)
    assert np.linalg.norm(geo.apply(hooked[1], tip) - want) > 1.0  # what it fixes
    np.testing.assert_allclose(interpolate_handles(targets, pivots, 1.0, freed), targets)


def test_a_torn_contact_is_no_joint():
    """A small handle between two others, solved in a look-alike's place far away: by its
    contacts it would be their root and swing both through the in-betweens; with ``max_gap``
    its torn contacts are no joints and the two correct handles stay roots of their own."""
    left = np.stack([np.linspace(0, 9, 10), np.zeros(10)], 1)
    middle = np.stack([np.linspace(10, 12, 3), np.zeros(3)], 1)
    right = np.stack([np.linspace(13, 22, 10), np.zeros(10)], 1)
    xy = np.concatenate([left, middle, right])
    labels = np.repeat([0, 1, 2], [10, 3, 10])
    turn = geo.rigid(0.3, [0.0, 0.0], pivot=[11.0, 0.0])
    transforms = np.stack([turn, geo.rigid(2.5, [40.0, 30.0]), turn])
    joined, _ = handle_tree(xy, labels, 3, 1.5, transforms, 0.1, 1.0, np.pi, 6.0)
    assert joined.tolist() == [1, -1, 1]  # the misplaced handle is everybody's parent
    torn, _ = handle_tree(xy, labels, 3, 1.5, transforms, 0.1, 1.0, np.pi, 6.0, max_gap=12.0)
    assert torn.tolist() == [-1, -1, -1]
    held, _ = handle_tree(xy, labels, 3, 1.5, np.stack([turn] * 3), 0.1, 1.0, np.pi, 6.0,
                          max_gap=12.0)
    assert (held >= 0).sum() == 2  # joints that hold are kept



def leg_chain():
    """A hip (0 -> 10 on x) and a bigger foot (10 -> 30): the hip turns 40° about the origin,
    the foot 40° back about their joint, so the foot keeps its angle and swings along an arc;
    the true in-between at ``s`` turns both joints by ``s`` of their angles."""
    xy = np.stack([np.concatenate([np.linspace(0, 9.5, 20), np.linspace(10.5, 30, 40)]),
                   np.zeros(60)], 1)
    labels = np.repeat([0, 1], [20, 40])

    def pose(s: float) -> np.ndarray:
        hip = geo.rigid(s * np.radians(40.0), [0.0, 0.0], pivot=[0.0, 0.0])
        foot = geo.compose(hip, geo.rigid(-s * np.radians(40.0), [0.0, 0.0],
                                          pivot=[10.0, 0.0]))
        return np.stack([hip, foot])

    return xy, labels, pose


def test_the_root_is_the_handle_that_moves_least():
    xy, labels, pose = leg_chain()
    moves = handle_motion(pose(1.0), labels, xy)
    assert moves[0] < moves[1]
    tip = np.array([[30.0, 0.0]])
    true_half = geo.apply(pose(0.5)[1], tip)
    # By contacts alone the bigger foot is the root: it hardly turns, so its centre slides
    # along the straight line between its keys, off the arc it swings along.
    by_contact, contact_pivots = handle_tree(xy, labels, 2, radius=1.5,
                                             transforms=pose(1.0), min_turn=0.05)
    assert by_contact.tolist() == [1, -1]
    half = interpolate_handles(pose(1.0), contact_pivots, 0.5, by_contact)
    assert np.linalg.norm(geo.apply(half[1], tip) - true_half) > 0.4  # 2 % of the length
    # Rooted at the hip, which moves least, the in-between is the true half-way pose.
    parents, pivots = handle_tree(xy, labels, 2, radius=1.5, transforms=pose(1.0),
                                  min_turn=0.05, motion=moves)
    assert parents.tolist() == [-1, 0]
    np.testing.assert_allclose(pivots, [[0.0, 0.0], [10.0, 0.0]], atol=0.6)
    half = interpolate_handles(pose(1.0), pivots, 0.5, parents)
    np.testing.assert_allclose(geo.apply(half[1], tip), true_half, atol=0.1)


def test_an_unknown_tree_root_rule_is_refused_by_name():
    import pytest

    from toonrig.core.config import Config

    with pytest.raises(ValueError, match="tree_root"):
        Config(tree_root="biggest")
    assert Config().tree_root == "motion"


def test_a_bent_leg_swings_from_the_part_that_moves_least():
    """A leg bent at four soft joints (no part touches more than two others): rooted at its
    foot, whose chain of turns nearly cancels, the whole leg slides along the foot's straight
    path in the in-betweens; rooted at the part moving least, it swings as drawn."""
    import dataclasses

    from toonrig.core.config import Config
    from toonrig.core.geometry import bezier_points, diagonal
    from toonrig.core.rig import build_rig
    from toonrig.core.solver import solve
    from toonrig.core.testing import drawings
    from toonrig.core.testing.soft import make_soft_case

    case = make_soft_case(drawings.limb(), seed=0)

    def half_error(config: Config) -> float:
        result = solve(case.reference, case.deformed, config)
        assert result is not None
        rig = build_rig(case.reference, case.deformed, result, config)
        s = result.ref_samples
        drawn = bezier_points(rig.frame(0.5)[s.curve], s.t[:, None])[:, 0]
        gap = np.linalg.norm(drawn - case.points_at(s.curve, s.t, 0.5), axis=1)
        return float(gap.mean() / diagonal(case.reference.curves))

    assert half_error(dataclasses.replace(Config(), tree_root="contacts")) > 0.06
    assert half_error(Config()) < 0.03


def test_the_root_moves_least_per_neighbour():
    """``motion_first`` ranks by motion over the handles touched: a torso touching four limbs
    stays the root though one thigh, turning against the body's turn, moves less; in a chain
    the end that moves least is."""
    from toonrig.core.solver.joints import spanning_tree

    star = np.zeros((5, 5))
    star[0, 1:] = star[1:, 0] = 1.0
    sizes = np.ones(5)
    parents = spanning_tree(star, sizes, np.array([10.0, 8.0, 12.0, 15.0, 20.0]), True)
    assert parents.tolist() == [-1, 0, 0, 0, 0]
    chain = np.zeros((3, 3))
    chain[0, 1] = chain[1, 0] = chain[1, 2] = chain[2, 1] = 1.0
    motion = np.array([1.0, 5.0, 9.0])
    assert spanning_tree(chain, np.ones(3)).tolist() == [1, -1, 1]
    assert spanning_tree(chain, np.ones(3), motion, True).tolist() == [-1, 0, 1]
    assert spanning_tree(chain, np.ones(3), motion).tolist() == [1, -1, 1]  # contacts first
