"""In-betweens that move as an animator would draw them (issue 12): the smaller turn for
symmetric parts, rigid parts rigid at every t."""

from __future__ import annotations

import numpy as np
import pytest

from toonrig.core.config import Config
from toonrig.core.geometry import IDENTITY, bezier_points, compose, diagonal, rigid
from toonrig.core.rig import build_rig
from toonrig.core.solver import solve
from toonrig.core.solver.alternatives import interpolated_turns, joint_gaps, upright_children
from toonrig.core.testing.turns import lamp_case, rigidity_error, symmetric_figure, turn_case


def _square(centre, size=2.0):
    c = np.asarray(centre, dtype=np.float64)
    return np.array([c + [-size, -size], c + [size, -size], c + [size, size], c + [-size, size]])


def _equal_costs(matrices, rows):
    return np.zeros((len(rows), len(matrices)))


def test_child_matched_end_for_end_takes_the_smaller_turn():
    points = np.concatenate([_square((0, 0)), _square((10, 0))])
    labels = np.array([0] * 4 + [1] * 4)
    parents = np.array([-1, 0])
    centre = np.array([10.0, 0.0])
    true_child = rigid(np.radians(20.0), np.zeros(2), pivot=(6.0, 0.0))
    wrong = compose(true_child, rigid(np.pi, np.zeros(2), pivot=centre))  # end for end
    handles = np.stack([IDENTITY, wrong])
    out = upright_children(handles, parents, points, labels, _equal_costs, 3.0)
    np.testing.assert_allclose(out[1], true_child, atol=1e-9)
    np.testing.assert_allclose(out[0], IDENTITY)


def test_child_keeps_its_turn_when_the_half_turn_fits_worse():
    points = np.concatenate([_square((0, 0)), _square((10, 0))])
    labels = np.array([0] * 4 + [1] * 4)
    wrong = rigid(np.radians(160.0), np.zeros(2), pivot=(10.0, 0.0))
    handles = np.stack([IDENTITY, wrong])

    def costs(matrices, rows):  # the half-turn costs 5 per sample more
        return np.tile([0.0, 5.0], (len(rows), 1))

    out = upright_children(handles, np.array([-1, 0]), points, labels, costs, 3.0)
    np.testing.assert_allclose(out, handles)


def _raised_arm():
    """A torso (identity) and an arm hanging from its shoulder at the origin, raised by 150°
    about the shoulder (bundled person): its half-turn about the arm's centre turns only 30°
    relative to the torso, but puts the shoulder where the hand is."""
    torso = np.array([[x, y] for x in (-6.0, -3.0, 0.0) for y in (-6.0, -3.0, 0.0)])
    arm = np.array([[dx, y] for y in np.arange(0.5, 11.0, 2.0) for dx in (-0.5, 0.5)])
    points = np.concatenate([torso, arm])
    labels = np.array([0] * len(torso) + [1] * len(arm))
    raised = rigid(np.radians(150.0), np.zeros(2), pivot=(0.0, 0.0))
    return points, labels, np.stack([IDENTITY, raised])


def test_joint_gaps_measure_how_far_an_option_opens_the_joint():
    points, labels, handles = _raised_arm()
    flipped = compose(handles[1], rigid(np.pi, np.zeros(2), pivot=points[labels == 1].mean(0)))
    gaps = joint_gaps(np.stack([handles[1], flipped]), handles[0], points[labels == 1],
                      points[labels == 0], radius=1.0)
    assert gaps[0] == pytest.approx(np.hypot(0.5, 0.5) * 2 * np.sin(np.radians(75)), rel=1e-6)
    assert gaps[1] > 8.0  # the shoulder contact lands at the hand's end
    # no contact within the radius: no evidence either way
    assert joint_gaps(np.stack([flipped]), handles[0], points[labels == 1] + [50.0, 0.0],
                      points[labels == 0], radius=1.0).tolist() == [0.0]


def test_a_limb_that_really_turned_far_keeps_its_joint():
    points, labels, handles = _raised_arm()
    parents = np.array([-1, 0])
    # without the joint test the half-turn (30° relative to the torso) wins: the arm would
    # swing up through the body in the in-betweens
    loose = upright_children(handles, parents, points, labels, _equal_costs, 3.0)
    assert abs(np.degrees(interpolated_turns(loose[1:], 0.0)[0])) == pytest.approx(30.0)
    kept = upright_children(handles, parents, points, labels, _equal_costs, 3.0,
                            radius=1.0, joint_slack=1.0)
    np.testing.assert_allclose(kept, handles)


def test_a_symmetric_part_over_its_parent_still_takes_the_smaller_turn():
    """An oval eye drawn over the face: contacts all round it, so both ways keep the joint and
    the smaller turn wins (the end-for-end match is undone)."""
    face = np.array([[x, y] for x in np.arange(-4.0, 4.5, 1.0) for y in np.arange(-4.0, 4.5, 1.0)])
    phi = np.linspace(0, 2 * np.pi, 12, endpoint=False)
    eye = np.stack([2.0 * np.cos(phi), 1.0 * np.sin(phi)], 1)
    points = np.concatenate([face, eye])
    labels = np.array([0] * len(face) + [1] * len(eye))
    true_eye = rigid(np.radians(15.0), np.zeros(2), pivot=(0.0, 0.0))
    wrong = compose(true_eye, rigid(np.pi, np.zeros(2), pivot=(0.0, 0.0)))
    out = upright_children(np.stack([IDENTITY, wrong]), np.array([-1, 0]), points, labels,
                           _equal_costs, 3.0, radius=1.0, joint_slack=1.0)
    np.testing.assert_allclose(out[1], true_eye, atol=1e-9)


def test_turn_is_measured_past_a_mirrored_parent():
    # the parent flipped (det -1) and half-turned: relative to it, the wrong child looks right;
    # relative to the grandparent (the identity) the half-turn is the smaller turn
    points = np.concatenate([_square((0, 0)), _square((10, 0)), _square((20, 0))])
    labels = np.repeat([0, 1, 2], 4)
    flip = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    mirrored = compose(rigid(np.pi, np.zeros(2), pivot=(10.0, 0.0)), flip)
    child = rigid(np.radians(170.0), np.zeros(2), pivot=(20.0, 0.0))
    handles = np.stack([IDENTITY, mirrored, child])
    out = upright_children(handles, np.array([-1, 0, 1]), points, labels, _equal_costs, 3.0)
    assert abs(np.degrees(interpolated_turns(out[2:3], 0.0)[0])) == pytest.approx(10.0)


def test_interpolated_turn_of_a_mirror_is_relative_to_its_axis():
    # R(θ) F_0 = R(θ - 2α) F_α: a flip across a vertical axis, no turn left
    flip_vertical = np.array([[-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    assert interpolated_turns(flip_vertical[None], np.pi / 2)[0] == pytest.approx(0.0, abs=1e-12)


def test_symmetric_figure_is_one_closed_path_per_part():
    drawing, skeleton = symmetric_figure()
    assert drawing.curve_element.max() + 1 == skeleton.parent.size == 12
    assert drawing.subpath_closed.sum() == 12
    case = turn_case(0)
    angles = np.degrees(np.abs(case.angles[case.skeleton.parent >= 0]))
    assert np.all((angles <= 30.0) & ((angles >= 8.0) | (angles <= 6.0)))


def test_sword_swings_the_short_way_at_half_time():
    """symmetric#0's sword fits its place end for end as well as the right way round; at
    t = 1/2 it must be half-way along the small turn, not swung through horizontal."""
    config = Config()
    case = turn_case(0, config=config)
    result = solve(case.reference, case.deformed, config)
    assert result is not None
    rig = build_rig(case.reference, case.deformed, result, config)
    s = result.ref_samples
    sword = case.true_parts(s.curve) == 6
    true = case.true_positions(s.xy, s.curve, 0.5)
    drawn = bezier_points(rig.frame(0.5)[s.curve], s.t[:, None])[:, 0]
    error = np.linalg.norm(drawn - true, axis=1)[sword] / diagonal(case.reference.curves)
    assert np.mean(error < 0.02) >= 0.9


def test_rigid_parts_stay_rigid_in_every_inbetween():
    """A lamp of rigid parts: every part of every in-between is rigid (issue 12's lamp bowed
    at t = 0.2 and its post skewed), and t = 1 still lands on the deformed key."""
    config = Config()
    case = lamp_case(config=config)
    result = solve(case.reference, case.deformed, config)
    assert result is not None
    rig = build_rig(case.reference, case.deformed, result, config)
    diag = diagonal(case.reference.curves)
    element = case.reference.curve_element
    for t in np.linspace(0.0, 1.0, 11):
        error = rigidity_error(case.reference.curves, rig.frame(float(t)), element)
        assert error.max() <= 1e-6 * diag, (t, error)
    s = result.ref_samples
    true = case.true_positions(s.xy, s.curve, 1.0)
    drawn = bezier_points(rig.frame(1.0)[s.curve], s.t[:, None])[:, 0]
    assert np.mean(np.linalg.norm(drawn - true, axis=1) < 0.02 * diag) >= 0.95


def test_blended_weights_bow_the_lamp_without_rigid_elements():
    """The same lamp with ``rigid_elements`` off bows: the test above can fail."""
    config = Config(rigid_elements=False)
    case = lamp_case(config=config)
    result = solve(case.reference, case.deformed, config)
    assert result is not None
    rig = build_rig(case.reference, case.deformed, result, config)
    error = rigidity_error(case.reference.curves, rig.frame(0.5), case.reference.curve_element)
    assert error.max() > 1e-3 * diagonal(case.reference.curves)


def test_distortion_warning_names_an_element_far_from_the_key():
    from toonrig.core.rigidity import distortion_warning

    square = np.array([[[0, 0], [1, 0], [2, 0], [3, 0]], [[3, 0], [3, 1], [3, 2], [3, 3]],
                       [[10, 10], [11, 10], [12, 10], [13, 10]]], dtype=np.float64)
    element = np.array([0, 0, 1])
    names = ["arm", "hand"]
    assert distortion_warning(square, square, element, names, square, 0.03) is None
    ballooned = square.copy()
    ballooned[2, 1:3] += [0.0, 4.0]  # the hand's middle control points pulled out
    note = distortion_warning(square, ballooned, element, names, square, 0.03)
    assert note is not None and "1 element(s)" in note and "first: hand" in note
    assert distortion_warning(square, ballooned, element, names, square, 0.0) is None


def test_rig_files_accept_the_negative_off_settings():
    """A rig saved with a turn option switched off (negative) must load again."""
    from toonrig.core.rigschema import Params, RigSchemaError  # noqa: F401

    params = Params.model_validate({"child_flip_tolerance": -1.0, "child_merge_tolerance": -1.0})
    assert params.child_flip_tolerance == -1.0  # type: ignore[attr-defined]
    with pytest.raises(Exception):  # noqa: B017 - other floats stay non-negative
        Params.model_validate({"root_flip_tolerance": -1.0})


def test_distortion_warning_sees_a_balloon_over_other_parts():
    """A hand blended into a bulge that lies over a filled body drawn in the key: near the key
    everywhere, so only the sample check (its handle alone puts it on its match, the blend
    does not) sees it."""
    from toonrig.core.rigidity import distortion_warning
    from toonrig.core.sampling import Samples

    hand = np.array([[[10, 10], [11, 10], [12, 10], [13, 10]]], dtype=np.float64)
    body = np.array([[[x, y], [x + 1 / 3, y], [x + 2 / 3, y], [x + 1, y]]
                     for y in range(21) for x in range(15)], dtype=np.float64)  # hatched
    reference = np.concatenate([hand, body])
    element = np.array([0] + [1] * len(body))
    names = ["hand", "body"]
    ballooned = reference.copy()
    ballooned[0, 1:3] += [0.0, 6.0]  # pulled out over the body
    t = np.linspace(0.05, 0.95, 6)
    samples = Samples(np.stack([10 + 3 * t, np.full(6, 10.0)], 1), np.tile([1.0, 0.0], (6, 1)),
                      np.zeros(6, np.int64), t)
    where = samples.xy  # its own handle (the identity) puts each sample on its match
    assert distortion_warning(reference, ballooned, element, names, reference, 0.03) is None
    note = distortion_warning(reference, ballooned, element, names, reference, 0.03,
                              samples=samples, alone=where, matched=where)
    assert note is not None and "first: hand" in note
    assert distortion_warning(reference, reference, element, names, reference, 0.03,
                              samples=samples, alone=where, matched=where) is None
    # a sample its own handle already misplaces is the solver's doing, not the blend's
    assert distortion_warning(reference, ballooned, element, names, reference, 0.03,
                              samples=samples, alone=where + [0.0, 6.0], matched=where) is None


def _person_half_way_share(config: Config) -> float:
    """Share of the bundled person's samples within 2 % of the true half-way pose (every
    joint angle halved; resources/examples/generate.py) in the rig's t = 1/2 frame."""
    import importlib.util
    import sys

    from toonrig.core.geometry import apply
    from toonrig.core.svg import read_svg
    from toonrig.core.testing.groundtruth import skeleton_from_groups
    from toonrig.resources import example_pairs, examples_dir

    spec = importlib.util.spec_from_file_location("toonrig_examples_gen",
                                                  examples_dir() / "generate.py")
    gen = importlib.util.module_from_spec(spec)  # type: ignore[arg-type]
    sys.modules[spec.name] = gen  # type: ignore[union-attr]
    spec.loader.exec_module(gen)  # type: ignore[union-attr]
    parts, root_ref, root_def = gen.person()
    gen.pose(parts, root_ref, root_ref)
    world_ref = {p.name: p.world_ref.copy() for p in parts}
    for p in parts:
        p.angle_ref = 0.5 * (p.angle_ref + p.angle_def)
        if hasattr(p, "joint_def"):
            p.joint = tuple(0.5 * (np.array(p.joint) + np.array(p.joint_def)))
    gen.pose(parts, 0.5 * (root_ref + root_def), root_def)
    half = {p.name: (p.world_ref @ np.linalg.inv(world_ref[p.name]))[:2] for p in parts}
    ref_path, def_path = example_pairs()["person"]
    ref, dfm = read_svg(ref_path, config), read_svg(def_path, config)
    result = solve(ref, dfm, config)
    assert result is not None
    rig = build_rig(ref, dfm, result, config)
    s = result.ref_samples
    skeleton = skeleton_from_groups(ref)
    names = [n.removeprefix("part-") for n in skeleton.names]
    true = np.empty_like(s.xy)
    for k, name in enumerate(names):
        m = skeleton.parts[s.curve] == k
        true[m] = apply(half[name], s.xy[m])
    drawn = bezier_points(rig.frame(0.5)[s.curve], s.t[:, None])[:, 0]
    return float(np.mean(np.linalg.norm(drawn - true, axis=1) < 0.02 * diagonal(ref.curves)))


def test_the_smaller_turn_keeps_the_raised_arm_on_its_shoulder():
    """On by default, the smaller-turn rule must not half-turn the bundled person's raised
    upper arm (a real 150° turn): without the joint test it did, and t = 1/2 swung the arm up
    through the body."""
    assert Config().child_flip_tolerance >= 0
    assert _person_half_way_share(Config()) >= 0.98
    assert _person_half_way_share(Config(child_flip_joint=-1.0)) < 0.95
