"""Property tests (hypothesis): transforms, sampling, weights and interpolation invariants."""

from __future__ import annotations

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from toonrig.core.config import Config
from toonrig.core.geometry import (
    IDENTITY,
    apply,
    bezier_points,
    compose,
    invert,
    kabsch,
    rigid,
    rotation_angle,
)
from toonrig.core.interpolate import interpolate_handles
from toonrig.core.sampling import arc_length_tables, sample_curves
from toonrig.core.solver.result import SolveResult
from toonrig.core.weights import solve_weights

SETTINGS = settings(max_examples=50, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])
coord = st.floats(-1000, 1000, allow_nan=False, allow_infinity=False)
angle = st.floats(-3.1, 3.1)
points = arrays(np.float64, st.tuples(st.integers(3, 30), st.just(2)), elements=coord)


@st.composite
def affine(draw) -> np.ndarray:
    """A well-conditioned invertible affine transform (2, 3)."""
    a = draw(angle)
    sx, sy = draw(st.floats(0.2, 5)), draw(st.floats(0.2, 5))
    shear = draw(st.floats(-1, 1))
    lin = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]) @ np.array(
        [[sx, shear], [0.0, sy]])
    t = np.array([draw(coord), draw(coord)])
    return np.concatenate([lin, t[:, None]], 1)


@st.composite
def rigid_motion(draw) -> np.ndarray:
    return rigid(draw(angle), np.array([draw(coord), draw(coord)]))


@st.composite
def curves(draw, max_curves: int = 6) -> np.ndarray:
    """Cubic Béziers (n, 4, 2) of real length, control points in [-100, 100]."""
    n = draw(st.integers(1, max_curves))
    out = draw(arrays(np.float64, (n, 4, 2), elements=st.floats(-100, 100)))
    out[:, 3] = out[:, 0] + np.where(np.abs(out[:, 3] - out[:, 0]) < 1.0, 5.0,
                                     out[:, 3] - out[:, 0])
    return out


# --- transforms (core/geometry.py) --------------------------------------------------------

@SETTINGS
@given(affine(), points)
def test_invert_then_transform_is_identity(transform, pts) -> None:
    np.testing.assert_allclose(compose(invert(transform), transform), IDENTITY, atol=1e-9)
    np.testing.assert_allclose(compose(transform, invert(transform)), IDENTITY, atol=1e-9)
    np.testing.assert_allclose(apply(invert(transform), apply(transform, pts)), pts,
                               atol=1e-7 * (1 + np.abs(pts).max()))


@SETTINGS
@given(affine(), affine(), points)
def test_compose_applies_inner_first(outer, inner, pts) -> None:
    np.testing.assert_allclose(apply(compose(outer, inner), pts),
                               apply(outer, apply(inner, pts)), rtol=1e-9, atol=1e-6)


@SETTINGS
@given(st.lists(affine(), min_size=1, max_size=5), points)
def test_stacked_apply_matches_one_at_a_time(transforms, pts) -> None:
    stack = np.stack(transforms)
    idx = np.arange(len(pts)) % len(stack)
    got = apply(stack[idx], pts)
    want = np.stack([apply(stack[i], p) for i, p in zip(idx, pts, strict=True)])
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9)


@SETTINGS
@given(rigid_motion(), points)
def test_kabsch_recovers_a_rigid_motion_exactly(motion, pts) -> None:
    spread = pts - pts.mean(0)
    if np.linalg.matrix_rank(spread, tol=1e-3) < 2:  # collinear points fix no rotation
        pts = pts + np.array([[0.0, 0.0]] + [[0.0, 10.0 * k] for k in range(1, len(pts))])
    fit = kabsch(pts, apply(motion, pts))
    np.testing.assert_allclose(fit[:, :2], motion[:, :2], atol=1e-9)
    np.testing.assert_allclose(fit[:, 2], motion[:, 2], atol=1e-7 * (1 + np.abs(pts).max()))
    np.testing.assert_allclose(np.linalg.det(fit[:, :2]), 1.0, atol=1e-12)


@SETTINGS
@given(angle, st.tuples(coord, coord), st.tuples(coord, coord))
def test_rigid_about_a_pivot_fixes_the_pivot_plus_translation(a, t, c) -> None:
    pivot, shift = np.array(c), np.array(t)
    m = rigid(a, shift, pivot=pivot)
    np.testing.assert_allclose(apply(m, pivot), pivot + shift, atol=1e-9)
    np.testing.assert_allclose(rotation_angle(m), a, atol=1e-12)


# --- sampling (core/sampling.py) ----------------------------------------------------------

@SETTINGS
@given(curves(), st.integers(1, 12), st.booleans())
def test_samples_lie_on_their_curves_with_unit_tangents(c, k, adaptive) -> None:
    config = Config(samples_per_curve=k, adaptive_samples=adaptive)
    s = sample_curves(c, config)
    assert len(s) >= c.shape[0] * min(k, config.min_samples_per_curve)
    assert np.all(np.diff(s.curve) >= 0) and set(s.curve.tolist()) == set(range(c.shape[0]))
    assert np.all((s.t >= 0) & (s.t <= 1))
    on_curve = bezier_points(c[s.curve], s.t[:, None])[:, 0]
    np.testing.assert_allclose(s.xy, on_curve, atol=1e-9)
    np.testing.assert_allclose(np.linalg.norm(s.tangent, axis=1), 1.0, atol=1e-9)


@SETTINGS
@given(curves(max_curves=3), st.integers(2, 10))
def test_samples_are_uniform_in_arc_length(c, k) -> None:
    config = Config(samples_per_curve=k, adaptive_samples=False, arclength_resolution=512)
    s = sample_curves(c, config)
    t_table, cumulative = arc_length_tables(c, 4096)  # a finer measure than the sampler's
    for i in range(c.shape[0]):
        mine = s.curve == i
        length = cumulative[i, -1]
        at = np.interp(s.t[mine], t_table, cumulative[i]) / length
        want = (np.arange(k) + 0.5) / k  # the documented fractions (i + 0.5) / k
        np.testing.assert_allclose(at, want, atol=0.01)


# --- weights (core/weights.py) ------------------------------------------------------------

@st.composite
def solved(draw):
    """A SolveResult: curves, 1-3 rigid handles labelling whole curves, exact matches."""
    c = draw(curves(max_curves=4))
    config = Config(samples_per_curve=4)
    s = sample_curves(c, config)
    n_h = draw(st.integers(1, 3))
    handles = np.stack([rigid(draw(st.floats(-0.5, 0.5)), np.array([draw(st.floats(-20, 20)),
                                                                      draw(st.floats(-20, 20))]))
                        for _ in range(n_h)])
    of_curve = np.array([draw(st.integers(0, n_h - 1)) for _ in range(c.shape[0])])
    labels = of_curve[s.curve].astype(np.int64)
    moved = apply(handles[labels], s.xy)
    deformed = type(s)(moved, s.tangent, s.curve, s.t)
    pivots = np.stack([s.xy[labels == h].mean(0) if np.any(labels == h) else s.xy[0]
                       for h in range(n_h)])
    result = SolveResult(s, deformed, handles, pivots, labels, labels.copy(),
                         np.arange(len(s), dtype=np.int64), (0.0,), {})
    smooth = draw(st.sampled_from([0.0, 1.0]))
    cap = draw(st.sampled_from([None, 1, 2]))
    return result, c, Config(samples_per_curve=4, weight_smoothness=smooth,
                             max_handles_per_point=cap)


@settings(max_examples=15, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(solved())
def test_weights_are_non_negative_and_sum_to_one(case) -> None:
    result, c, config = case
    w = solve_weights(result, c, config)
    assert w.shape == (len(result.ref_samples), result.n_handles)
    assert np.all(np.isfinite(w)) and np.all(w >= 0)
    np.testing.assert_allclose(w.sum(1), 1.0, atol=1e-9)
    if config.max_handles_per_point is not None:
        assert np.all((w > 0).sum(1) <= config.max_handles_per_point)


# --- interpolation (core/interpolate.py) --------------------------------------------------

@st.composite
def handle_set(draw):
    n = draw(st.integers(1, 4))
    targets = np.stack([draw(rigid_motion()) for _ in range(n)])
    pivots = draw(arrays(np.float64, (n, 2), elements=coord))
    return targets, pivots


@SETTINGS
@given(handle_set())
def test_t0_is_identity_and_t1_is_the_targets(hs) -> None:
    targets, pivots = hs
    np.testing.assert_array_equal(interpolate_handles(targets, pivots, 0.0),
                                  np.broadcast_to(IDENTITY, targets.shape))
    np.testing.assert_array_equal(interpolate_handles(targets, pivots, 1.0), targets)
    # Continuity at both ends.
    np.testing.assert_allclose(interpolate_handles(targets, pivots, 1e-9),
                               np.broadcast_to(IDENTITY, targets.shape), atol=1e-5)
    np.testing.assert_allclose(interpolate_handles(targets, pivots, 1 - 1e-9), targets,
                               atol=1e-5)


@SETTINGS
@given(handle_set(), st.floats(0, 1), st.tuples(coord, coord))
def test_interpolation_does_not_depend_on_the_origin(hs, t, c) -> None:
    targets, pivots = hs
    shift = rigid(0.0, np.array(c))  # the same scene in a document with another origin
    moved_targets = compose(compose(shift, targets), invert(shift))
    got = interpolate_handles(moved_targets, pivots + np.array(c), t)
    want = compose(compose(shift, interpolate_handles(targets, pivots, t)), invert(shift))
    np.testing.assert_allclose(got, want, atol=1e-6)


@SETTINGS
@given(handle_set(), st.floats(0, 1))
def test_interpolated_handles_stay_rigid_and_pivots_move_linearly(hs, t) -> None:
    targets, pivots = hs
    out = interpolate_handles(targets, pivots, t)
    lin = out[:, :, :2]
    np.testing.assert_allclose(lin @ np.swapaxes(lin, 1, 2),
                               np.broadcast_to(np.eye(2), lin.shape), atol=1e-9)
    want = pivots + t * (apply(targets, pivots) - pivots)
    np.testing.assert_allclose(apply(out, pivots), want, atol=1e-6)
