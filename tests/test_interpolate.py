"""Interpolation (Algorithm 5 corrected): t = 0 / 1 exact, pivots, easing, origin independence."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from toonrig.core.config import Config
from toonrig.core.geometry import IDENTITY, apply, rigid
from toonrig.core.interpolate import (
    EASINGS,
    blend,
    ease,
    frame_times,
    inbetween,
    interpolate_handles,
)
from toonrig.core.rig import build_rig

sys.path.insert(0, str(Path(__file__).parent))
import rigkit  # noqa: E402


@pytest.fixture(scope="module")
def rig():
    ref, de, res = rigkit.arm(angle=np.pi / 2)
    return build_rig(ref, de, res, Config())


def test_t0_is_the_reference_exactly_and_t1_the_solved_fit(rig) -> None:
    curves = rig.reference.curves
    assert np.array_equal(rig.frame(0.0), curves)
    h, c = rig.result.handles, rig.pivots
    assert np.array_equal(interpolate_handles(h, c, 1.0), h)
    assert np.array_equal(interpolate_handles(h, c, 0.0), np.broadcast_to(IDENTITY, h.shape))
    # at t = 1 the blended transforms are the handles': parts fully on one handle land exactly
    fit = rig.frame(1.0)
    expected = np.einsum("nkh,hij,nkj->nki", rig.control_weights, h[:, :, :2], curves) \
        + np.einsum("nkh,hi->nki", rig.control_weights, h[:, :, 2])
    np.testing.assert_allclose(fit, expected, atol=1e-12)
    np.testing.assert_allclose(fit[6:], rig.deformed.curves[6:], atol=1e-9)


def test_handles_rotate_about_their_pivots() -> None:
    pivot = np.array([[10.0, 5.0]])
    target = rigid(np.array([np.pi / 2]), np.array([[4.0, -2.0]]), pivot=pivot)
    half = interpolate_handles(target, pivot, 0.5)
    # the pivot travels half its displacement; the rotation is half the angle
    np.testing.assert_allclose(apply(half[0], pivot[0]), pivot[0] + [2.0, -1.0], atol=1e-12)
    np.testing.assert_allclose(np.arctan2(half[0, 1, 0], half[0, 0, 0]), np.pi / 4)


def test_interpolation_does_not_depend_on_the_document_origin(rig) -> None:
    offset = np.array([1234.5, -678.25])
    ref, de, res = rigkit.arm(angle=np.pi / 2, offset=offset)
    moved = build_rig(ref, de, res, Config())
    for t in (0.25, 0.5, 0.8):
        np.testing.assert_allclose(moved.frame(t), rig.frame(t) + offset, atol=1e-8)


def test_half_way_part_is_rigid_at_half_the_angle(rig) -> None:
    curve = rig.frame(0.5)[7]  # forearm's last curve, fully on handle 1
    d = curve[3] - curve[0]
    np.testing.assert_allclose(np.arctan2(d[1], d[0]), np.pi / 4, atol=1e-9)
    np.testing.assert_allclose(np.hypot(*d), 10.0, atol=1e-9)
    # its pivot (the cluster centroid) has travelled half-way, on a straight line
    h, c = rig.result.handles[1], rig.pivots[1]
    half = interpolate_handles(rig.result.handles, rig.pivots, 0.5)[1]
    np.testing.assert_allclose(apply(half, c), (c + apply(h, c)) / 2, atol=1e-12)


def test_easing_and_frame_times() -> None:
    for name in EASINGS:
        assert ease(0.0, name) == 0.0 and ease(1.0, name) == 1.0
    assert ease(0.5, "ease-in") == 0.25 and ease(0.5, "ease-out") == 0.75
    assert ease(0.5, "ease-in-out") == 0.5 and ease(0.25, "ease-in-out") < 0.25
    assert ease(2.0) == 1.0
    with pytest.raises(ValueError, match="unknown easing"):
        ease(0.5, "bounce")
    np.testing.assert_allclose(frame_times(3), [0, 0.25, 0.5, 0.75, 1.0])
    assert frame_times(0).tolist() == [0.0, 1.0]


def test_blend_and_inbetween_shapes(rig) -> None:
    w = np.array([[0.25, 0.75]])
    b = blend(w, rig.result.handles)
    np.testing.assert_allclose(b[0], 0.25 * rig.result.handles[0] + 0.75 * rig.result.handles[1])
    out = inbetween(rig.reference.curves, rig.control_weights, rig.result.handles, rig.pivots,
                    0.5, "ease-in")
    np.testing.assert_allclose(out, rig.frame(0.5, "ease-in"))


def mirrored_target(turn: float, axis: float, pivot: np.ndarray, shift: np.ndarray) -> np.ndarray:
    """Flip across the line through ``pivot`` at ``axis``, then turn by ``turn`` about the
    pivot and move by ``shift``: the motion of a part drawn mirrored in the second key."""
    from toonrig.core.geometry import compose
    from toonrig.core.interpolate import reflection

    return compose(rigid(turn, shift, pivot=pivot), reflection(np.array(axis), pivot))


def test_a_mirrored_handle_turns_then_flips_half_way_about_its_axis() -> None:
    pivot = np.array([10.0, 5.0])
    axis, turn = 0.3, 2.0
    target = mirrored_target(turn, axis, pivot, np.array([4.0, -2.0]))[None]
    np.testing.assert_allclose(interpolate_handles(target, pivot[None], 1.0, axes=[axis]), target)
    for t in (0.2, 0.49, 0.5, 0.8):
        m = interpolate_handles(target, pivot[None], t, axes=[axis])[0]
        det = np.linalg.det(m[:, :2])
        assert det == pytest.approx(-1.0 if t >= 0.5 else 1.0)
        # the pivot travels in a straight line, a t-th of the way
        np.testing.assert_allclose(apply(m, pivot), pivot + t * np.array([4.0, -2.0]))
        # the part turns by t of the turn that is left once it is flipped across its axis
        along = np.array([np.cos(axis), np.sin(axis)])
        moved = apply(m, pivot + along) - apply(m, pivot)
        assert np.arctan2(moved[1], moved[0]) == pytest.approx(axis + t * turn)


def test_a_mirrored_child_stays_on_its_joint_at_every_in_between() -> None:
    from toonrig.core.geometry import compose

    joint = np.array([5.0, 0.0])
    parent = rigid(0.4, np.array([1.0, 2.0]), pivot=np.zeros(2))
    child = compose(parent, mirrored_target(2.5, 0.0, joint, np.zeros(2)))
    targets = np.stack([parent, child])
    pivots = np.stack([np.zeros(2), joint])
    for t in np.linspace(0.0, 1.0, 11):
        out = interpolate_handles(targets, pivots, float(t), np.array([-1, 0]), [0.0, 0.0])
        np.testing.assert_allclose(apply(out[1], joint), apply(out[0], joint), atol=1e-9)
