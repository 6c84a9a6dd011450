"""Posed curves subdivided to follow a bend inside a stroke (core/subdivide.py, issue 12)."""

from __future__ import annotations

import numpy as np
import pytest

from toonrig.core.geometry import bezier_points, rigid
from toonrig.core.subdivide import breakpoints, hermite_pieces, skinned_stroke

#: A straight stroke 100 units long along x, as one cubic.
LINE = np.array([[[0.0, 0.0], [100 / 3, 0.0], [200 / 3, 0.0], [100.0, 0.0]]])


def _elbow(angle_deg: float = 70.0):
    """Two handles: the identity, and a turn about the stroke's middle (an elbow at x = 50);
    weights ramp from the first to the second across 40 < x < 60 (samples at 16 parameters)."""
    transforms = np.stack([rigid(0.0, np.zeros(2)),
                           rigid(np.radians(angle_deg), np.zeros(2), np.array([50.0, 0.0]))])
    t = (np.arange(16) + 0.5) / 16
    ramp = np.clip((t - 0.4) / 0.2, 0.0, 1.0)
    sample_w = np.stack([1 - ramp, ramp], 1)
    control_w = np.stack([[1.0, 0.0], [1.0, 0.0], [0.0, 1.0], [0.0, 1.0]])[None]
    profile = (np.concatenate([[0.0], t, [1.0]]),
               np.concatenate([control_w[0, :1], sample_w, control_w[0, 3:]]))
    posed = np.einsum("nkh,hij,nkj->nki", control_w, transforms[:, :, :2], LINE) \
        + np.einsum("nkh,hi->nki", control_w, transforms[:, :, 2])
    return transforms, profile, posed


def _error(pieces, cuts, truth_of):
    probe = np.linspace(0, 1, 33)
    drawn = bezier_points(pieces, np.broadcast_to(probe, (len(pieces), probe.size)))
    u = cuts[:-1, None] + np.diff(cuts)[:, None] * probe[None, :]
    return float(np.linalg.norm(drawn - truth_of(u.ravel()).reshape(drawn.shape), axis=2).max())


def test_one_piece_is_the_posed_cubic_itself():
    transforms, profile, posed = _elbow()
    piece = hermite_pieces(LINE[0], profile, transforms, posed[0], np.array([0.0, 1.0]))
    np.testing.assert_allclose(piece[0], posed[0], atol=1e-9)


def test_a_stroke_bent_at_an_elbow_is_cut_until_it_follows_the_bend():
    transforms, profile, posed = _elbow()
    tolerance = 0.1  # 0.1 % of the stroke's length

    def truth(u):
        return skinned_stroke(LINE[0], profile, transforms, u)

    whole = _error(posed, np.array([0.0, 1.0]), truth)
    assert whole > 10 * tolerance, "one cubic cannot follow an elbow of 70 degrees"
    cuts = breakpoints(LINE, [profile], [(transforms, posed)], tolerance, 16)[0]
    assert cuts[0] == 0.0 and cuts[-1] == 1.0 and np.all(np.diff(cuts) > 0)
    assert 2 < cuts.size <= 17
    pieces = hermite_pieces(LINE[0], profile, transforms, posed[0], cuts)
    assert _error(pieces, cuts, truth) <= tolerance * 1.5
    # the curve's own ends and end tangents are the posed cubic's: joints stay as they were
    np.testing.assert_allclose(pieces[0, 0], posed[0, 0], atol=1e-9)
    np.testing.assert_allclose(pieces[-1, 3], posed[0, 3], atol=1e-9)
    first = (pieces[0, 1] - pieces[0, 0]) / (cuts[1] - cuts[0])
    np.testing.assert_allclose(first, posed[0, 1] - posed[0, 0], atol=1e-6)
    # consecutive pieces share a point and a tangent direction (no kink)
    for a, b in zip(pieces[:-1], pieces[1:], strict=True):
        np.testing.assert_allclose(a[3], b[0], atol=1e-9)
        ta, tb = a[3] - a[2], b[1] - b[0]
        cross = ta[0] * tb[1] - ta[1] * tb[0]
        assert abs(cross) <= 1e-6 * np.linalg.norm(ta) * np.linalg.norm(tb)
        assert ta @ tb > 0


def test_the_number_of_pieces_is_bounded():
    transforms, profile, posed = _elbow(150.0)
    cuts = breakpoints(LINE, [profile], [(transforms, posed)], 1e-9, 4)[0]
    assert cuts.size == 5


@pytest.mark.parametrize("angle", [0.0, 35.0])
def test_a_curve_with_one_blend_along_it_is_never_cut(angle):
    transforms, _, _ = _elbow(angle)
    t = np.array([0.0, 0.25, 0.75, 1.0])
    profile = (t, np.tile([0.3, 0.7], (4, 1)))
    w = np.array([0.3, 0.7])
    posed = (np.einsum("h,hij,kj->ki", w, transforms[:, :, :2], LINE[0])
             + w @ transforms[:, :, 2])[None]
    assert breakpoints(LINE, [profile], [(transforms, posed)], 1e-6, 8) == {}


def test_svg_writer_writes_pieces_in_the_same_element():
    from toonrig.core.svg import svg_bytes
    from toonrig.core.svg.reader import parse_svg

    doc = (b'<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 120 120">'
           b'<path id="arm" style="fill:none;stroke:#000" d="M0,0 C33,0 66,0 100,0 '
           b'C100,30 100,60 100,100"/><rect id="box" x="0" y="50" width="10" height="10"/>'
           b'</svg>')
    drawing = parse_svg(doc)
    transforms, profile, posed = _elbow()
    curves = drawing.curves.copy()
    curves[0] = posed[0]
    curves[1] = curves[1] + (posed[0, 3] - curves[1, 0])  # the second curve follows its joint
    cuts = np.array([0.0, 0.25, 0.5, 0.75, 1.0])
    pieces = hermite_pieces(LINE[0], profile, transforms, posed[0], cuts)
    back = parse_svg(svg_bytes(drawing, curves, pieces={0: pieces}))
    assert [e.id for e in back.elements] == [e.id for e in drawing.elements]
    assert [e.tag for e in back.elements] == ["path", "rect"]
    assert back.n_curves == drawing.n_curves + 3
    np.testing.assert_allclose(back.curves[:4], pieces, atol=1e-6)
    np.testing.assert_allclose(back.curves[4], curves[1], atol=1e-6)
    assert b'style="fill:none;stroke:#000"' in svg_bytes(drawing, curves, pieces={0: pieces})
