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
