"""Posing: identity changes nothing, moves/rotations, joints stay closed, fast skinning."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from toonrig.core.config import Config
from toonrig.core.geometry import apply, rigid
from toonrig.core.pose import Pose, Skinner
from toonrig.core.rig import build_rig

sys.path.insert(0, str(Path(__file__).parent))
import rigkit  # noqa: E402


@pytest.fixture(scope="module")
def rig():
    ref, de, res = rigkit.arm(angle=0.7)
    return build_rig(ref, de, res, Config())


def test_identity_pose_changes_nothing(rig) -> None:
    pose = Pose.identity(rig.n_handles)
    assert pose.is_identity()
    assert np.array_equal(rig.posed_curves(pose), rig.reference.curves)
    # the skinning itself (not just the shortcut) reproduces the drawing
    np.testing.assert_allclose(rig.skinner.skin(pose.transforms), rig.reference.curves,
                               atol=1e-12)


def test_move_and_rotate_a_handle(rig) -> None:
    pose = Pose.identity(2).moved(1, 3.0, -2.0)
    curves = rig.posed_curves(pose)
    np.testing.assert_allclose(curves[7], rig.reference.curves[7] + [3.0, -2.0], atol=1e-12)
    np.testing.assert_allclose(curves[0], rig.reference.curves[0], atol=1e-12)
    pivot = rig.pivots[1]
    turned = pose.rotated(1, np.pi / 2, pivot)
    # the pivot stays where the pose put it; the rest turns about it
    np.testing.assert_allclose(apply(turned.transforms[1], pivot), pivot + [3, -2], atol=1e-12)
    np.testing.assert_allclose(turned.transforms[1][:, :2], [[0, -1], [1, 0]], atol=1e-12)
    assert pose.transforms is not turned.transforms  # poses are values
    with pytest.raises(ValueError):
        pose.transforms[0, 0, 0] = 5.0


def test_joints_stay_closed_under_random_poses(rig) -> None:
    rng = np.random.default_rng(7)
    for _ in range(20):
        angles = rng.uniform(-np.pi, np.pi, 2)
        shifts = rng.uniform(-50, 50, (2, 2))
        pose = Pose(rigid(angles, shifts, pivot=rig.pivots))
        curves = rig.posed_curves(pose)
        # every joint of the chain (end of curve c == start of curve c+1) stays shut
        np.testing.assert_allclose(curves[:-1, 3], curves[1:, 0], atol=1e-9)


def test_timeline_to_a_posed_target(rig) -> None:
    target = Pose.identity(2).rotated(1, 1.0, rig.pivots[1])
    np.testing.assert_array_equal(rig.frame(0.0, target=target), rig.reference.curves)
    np.testing.assert_allclose(rig.frame(1.0, target=target), rig.posed_curves(target))
    half = target.at(0.5, rig.pivots)
    np.testing.assert_allclose(rig.posed_curves(half), rig.frame(0.5, target=target))
    assert rig.with_pose(target).target(posed=True) is target
    assert rig.target(posed=True).transforms is rig.result.handles or np.array_equal(
        rig.target(posed=True).transforms, rig.result.handles)


def test_skinner_matches_per_point_blend() -> None:
    rng = np.random.default_rng(1)
    curves = rng.normal(size=(5, 4, 2))
    weights = rng.random((5, 4, 3))
    weights /= weights.sum(-1, keepdims=True)
    transforms = rigid(rng.normal(size=3), rng.normal(size=(3, 2)))
    expected = np.einsum("nkh,hij,nkj->nki", weights, transforms[:, :, :2], curves) \
        + np.einsum("nkh,hi->nki", weights, transforms[:, :, 2])
    np.testing.assert_allclose(Skinner(curves, weights).skin(transforms), expected, atol=1e-12)


def test_joints_of_a_bundled_drawing_stay_closed() -> None:
    from toonrig.core.sampling import sample_curves
    from toonrig.core.svg import read_svg
    from toonrig.core.weights import control_weights
    from toonrig.resources import example_pairs

    drawing = read_svg(example_pairs()["person"][0])
    config = Config()
    samples = sample_curves(drawing.curves, config)
    rng = np.random.default_rng(3)
    weights = rng.random((len(samples), 4)) ** 4  # arbitrary, uneven weights on 4 handles
    weights /= weights.sum(1, keepdims=True)
    cw = control_weights(samples, weights, drawing.curves, config)
    ends = drawing.curves[:, [0, 3]].reshape(-1, 2)
    touching = np.argwhere(np.linalg.norm(ends[:, None] - ends[None], axis=2) < 1e-9)
    touching = touching[touching[:, 0] < touching[:, 1]]
    assert len(touching) > drawing.n_curves // 2  # the drawing has many joints
    skinner = Skinner(drawing.curves, cw)
    for _ in range(10):
        pose = Pose(rigid(rng.uniform(-3, 3, 4), rng.uniform(-40, 40, (4, 2)),
                          pivot=rng.uniform(0, 100, (4, 2))))
        posed = skinner.skin(pose.transforms)[:, [0, 3]].reshape(-1, 2)
        gaps = np.linalg.norm(posed[touching[:, 0]] - posed[touching[:, 1]], axis=1)
        assert gaps.max() < 1e-9
