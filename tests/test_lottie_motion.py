"""Real-motion ground truth from Lottie layers (core/testing/lottie_motion.py, issue 12 item 5).

The animation is our own drawing, written here: a body (a rectangle) sliding right, a head
(an ellipse) parented to it, and an arm (a path) parented to the body and turned about its
anchor point from 0 to 40°. The truth is computed by hand from the layer transforms.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("lottie", reason="the `lottie` package (pip install -e '.[bench]') reads "
                    "Lottie files for the real-motion benchmark")

from toonrig.core.geometry import bezier_points  # noqa: E402
from toonrig.core.testing.lottie_motion import lottie_case  # noqa: E402

LINEAR = {"i": {"x": [1], "y": [1]}, "o": {"x": [0], "y": [0]}}
ARM = [(0.0, -4.0), (40.0, -4.0), (44.0, 0.0), (40.0, 4.0), (0.0, 4.0)]


def _static(value):
    return {"a": 0, "k": value}


def _keys(pairs):
    return {"a": 1, "k": [dict({"t": t, "s": s}, **LINEAR) for t, s in pairs[:-1]]
            + [{"t": pairs[-1][0], "s": pairs[-1][1]}]}


def _transform(p, r=None):
    return {"o": _static(100), "r": _static(0) if r is None else r, "p": p,
            "a": _static([0, 0, 0]), "s": _static([100, 100, 100])}


def _group(shape, colour):
    return {"ty": "gr", "nm": "g", "it": [
        shape,
        {"ty": "fl", "c": _static(colour + [1]), "o": _static(100)},
        {"ty": "tr", "p": _static([0, 0]), "a": _static([0, 0]), "s": _static([100, 100]),
         "r": _static(0), "o": _static(100)}]}


def _animation() -> dict:
    arm_path = {"ty": "sh", "ks": _static({
        "c": True, "v": [list(p) for p in ARM], "i": [[0, 0]] * len(ARM),
        "o": [[0, 0]] * len(ARM)})}
    layer = {"ddd": 0, "ty": 4, "ip": 0, "op": 20, "st": 0, "sr": 1}
    body = dict(layer, ind=1, nm="body",
                ks=_transform(_keys([(0, [100, 100, 0]), (10, [120, 100, 0])])),
                shapes=[_group({"ty": "rc", "p": _static([0, 0]), "s": _static([40, 60]),
                                "r": _static(0)}, [0.2, 0.4, 0.8])])
    head = dict(layer, ind=2, nm="head", parent=1, ks=_transform(_static([0, -45, 0])),
                shapes=[_group({"ty": "el", "p": _static([0, 0]), "s": _static([24, 30])},
                               [0.9, 0.7, 0.5])])
    arm = dict(layer, ind=3, nm="arm", parent=1,
               ks=_transform(_static([20, -20, 0]), r=_keys([(0, [0]), (10, [40])])),
               shapes=[_group(arm_path, [0.8, 0.3, 0.3])])
    return {"v": "5.5.2", "fr": 10, "ip": 0, "op": 20, "w": 240, "h": 200,
            "layers": [arm, head, body]}


def _arm_world(points: np.ndarray, frame: float) -> np.ndarray:
    """The arm's points at ``frame`` by hand: turned about its anchor, carried by the body."""
    theta = np.radians(4.0 * frame)
    rot = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    body_x = 100.0 + 2.0 * frame
    return points @ rot.T + [20.0, -20.0] + [body_x, 100.0]


@pytest.fixture(scope="module")
def case(tmp_path_factory):
    path = Path(tmp_path_factory.mktemp("lottie")) / "figure.json"
    path.write_text(json.dumps(_animation()), encoding="utf-8")
    return lottie_case(path, 0, 10, seed=3)


def test_layers_become_parts_of_the_reference(case):
    assert set(case.layers) == {"body#2", "head#1", "arm#0"}
    assert case.n_parts == 3
    arm = case.layers.index("arm#0")
    curves = case.reference.curves[case.parts == arm]
    # the straight path: 5 segments, first vertex at anchor + (0, -4) in the body at x = 100
    assert curves.shape[0] == 5
    np.testing.assert_allclose(curves[0, 0], [120.0, 76.0], atol=1e-9)


def test_truth_is_the_layer_transforms_at_b_and_at_the_middle_frame(case):
    arm = case.parts == case.layers.index("arm#0")
    local = case.reference.curves[arm].reshape(-1, 2) - [120.0, 80.0]
    np.testing.assert_allclose(case.true_curves[arm].reshape(-1, 2), _arm_world(local, 10),
                               atol=1e-6)
    # the designer's in-between: the arm half-turned (20°) about its moving anchor, which is
    # not the blend of the two keys
    half = _arm_world(local, 5)
    np.testing.assert_allclose(case.half_curves[arm].reshape(-1, 2), half, atol=1e-6)
    np.testing.assert_allclose(case.mid_curves[arm].reshape(-1, 2), half, atol=1e-6)
    blend = 0.5 * (case.reference.curves[arm] + case.true_curves[arm]).reshape(-1, 2)
    assert np.abs(blend - half).max() > 0.5
    body = case.parts == case.layers.index("body#2")
    np.testing.assert_allclose(case.true_curves[body], case.reference.curves[body] + [20.0, 0.0],
                               atol=1e-9)
    # the arm's true motion is a rotation by 40° (SVG sense)
    m = case.layer_motion[case.layers.index("arm#0")]
    assert np.degrees(np.arctan2(m[1, 0], m[0, 0])) == pytest.approx(40.0)


def test_the_deformed_key_is_frame_b_scrambled(case):
    """Every deformed curve is (a piece of) a reference curve at B, reached through
    origin_curve / origin_t; together they cover every reference curve."""
    u = np.array([0.0, 0.3, 1.0])
    for k in range(case.deformed.n_curves):
        c = case.origin_curve[k]
        t0, t1 = case.origin_t[k]
        drawn = bezier_points(case.deformed.curves[k][None], u[:, None])[:, 0]
        true = case.true_points(np.full(3, c), t0 + u * (t1 - t0), 1.0)
        np.testing.assert_allclose(drawn, true, atol=1e-6)
    assert set(case.origin_curve.tolist()) == set(range(case.reference.n_curves))
    # scrambled: not simply the reference order
    assert case.origin_curve.tolist() != list(range(case.reference.n_curves))


def test_same_seed_same_case(tmp_path):
    path = tmp_path / "figure.json"
    path.write_text(json.dumps(_animation()), encoding="utf-8")
    a, b = lottie_case(path, 0, 10, seed=1), lottie_case(path, 0, 10, seed=1)
    assert a.deformed_svg == b.deformed_svg and a.reference_svg == b.reference_svg


def test_a_frame_with_nothing_drawn_is_refused(tmp_path):
    doc = _animation()
    for layer in doc["layers"]:
        layer["op"] = 5  # every layer gone before frame 10
    path = tmp_path / "gone.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    with pytest.raises(ValueError, match="no shape is drawn"):
        lottie_case(path, 0, 10)


def test_half_way_is_in_the_layer_parameters_not_in_time(tmp_path):
    """An arm that swings out to 60° and back to 40°: the middle frame in time shows it at 60°,
    while the in-between of the two keys (0° and 40°) turns it by 20° about its anchor."""
    doc = _animation()
    doc["layers"][0]["ks"]["r"] = _keys([(0, [0]), (5, [60]), (10, [40])])
    path = tmp_path / "swing.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    case = lottie_case(path, 0, 10)
    arm = case.parts == case.layers.index("arm#0")
    local = case.reference.curves[arm].reshape(-1, 2) - [120.0, 80.0]
    np.testing.assert_allclose(case.true_curves[arm].reshape(-1, 2), _arm_world(local, 10),
                               atol=1e-6)
    np.testing.assert_allclose(case.half_curves[arm].reshape(-1, 2), _arm_world(local, 5),
                               atol=1e-6)
    theta = np.radians(60.0)
    rot = np.array([[np.cos(theta), -np.sin(theta)], [np.sin(theta), np.cos(theta)]])
    np.testing.assert_allclose(case.mid_curves[arm].reshape(-1, 2),
                               local @ rot.T + [20.0, -20.0] + [110.0, 100.0], atol=1e-6)
