"""Skinning weights (eq. 4.10 + smoothness): constraints, known answers, joints, graph."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from toonrig.core.config import Config
from toonrig.core.weights import (
    cap_handles,
    control_weights,
    endpoint_groups,
    neighbor_edges,
    solve_weights,
)

sys.path.insert(0, str(Path(__file__).parent))
import rigkit  # noqa: E402


def test_weights_are_a_partition_of_unity_and_follow_the_parts() -> None:
    ref, _, res = rigkit.arm()
    w = solve_weights(res, ref.curves, Config())
    assert w.shape == (40, 2)
    assert w.min() >= 0.0
    np.testing.assert_allclose(w.sum(1), 1.0, atol=1e-12)
    # Far from the elbow each part is fully on its own handle (the data term decides).
    assert np.all(w[res.ref_samples.curve <= 1, 0] > 0.999)
    assert np.all(w[res.ref_samples.curve >= 6, 1] > 0.999)
    # Near the elbow (where the handles agree) the smoothness term blends them.
    elbow = np.flatnonzero(np.linalg.norm(res.ref_samples.xy - [40, 0], axis=1) < 1e-9)
    assert np.all((w[elbow, 1] > 0.05) & (w[elbow, 1] < 0.95))


def test_zero_smoothness_gives_the_thesis_fit_and_scale_does_not_matter() -> None:
    ref, _, res = rigkit.arm()
    w0 = solve_weights(res, ref.curves, Config(weight_smoothness=0.0))
    far = np.linalg.norm(res.ref_samples.xy - [40, 0], axis=1) > 5
    np.testing.assert_allclose(w0[far], np.eye(2)[res.ref_labels[far]], atol=1e-5)
    # The same drawing 10x larger gives the same weights (the data term is normalised).
    big_ref, _, big = rigkit.arm()
    scaled = _scaled(big, 10.0)
    w_small = solve_weights(res, ref.curves, Config())
    w_big = solve_weights(scaled, big_ref.curves * 10.0, Config())
    np.testing.assert_allclose(w_big, w_small, atol=1e-4)


def _scaled(res, s):
    from dataclasses import replace

    from toonrig.core.sampling import Samples

    def sc(samples):
        return Samples(samples.xy * s, samples.tangent, samples.curve, samples.t)

    handles = res.handles.copy()
    handles[:, :, 2] *= s
    return replace(res, ref_samples=sc(res.ref_samples), def_samples=sc(res.def_samples),
                   handles=handles, pivots=res.pivots * s)


def test_single_handle_is_all_ones_without_a_solve() -> None:
    ref, _, res = rigkit.arm()
    from dataclasses import replace

    one = replace(res, handles=res.handles[:1], pivots=res.pivots[:1],
                  ref_labels=np.zeros_like(res.ref_labels))
    assert np.array_equal(solve_weights(one, ref.curves, Config()), np.ones((40, 1)))


def test_cap_keeps_top_k_and_renormalises() -> None:
    w = np.array([[0.5, 0.3, 0.2], [0.1, 0.1, 0.8]])
    capped = cap_handles(w, 1)
    assert np.array_equal(capped, [[1, 0, 0], [0, 0, 1]])
    np.testing.assert_allclose(cap_handles(w, 2), [[0.625, 0.375, 0], [1 / 9, 0, 8 / 9]])
    assert cap_handles(w, None) is w


def test_neighbour_graph_links_curve_chains_and_shared_endpoints() -> None:
    ref, _, res = rigkit.arm(k=3, inset=True)  # no sample sits on an endpoint
    edges = {tuple(e) for e in neighbor_edges(res.ref_samples, ref.curves, Config()).tolist()}
    # consecutive samples of curve 0
    assert (0, 1) in edges and (1, 2) in edges
    # last sample of curve 0 (index 2) and first of curve 1 (index 3): shared endpoint
    assert (2, 3) in edges
    # nothing links curve 0 to curve 2
    assert not any(a < 3 and 6 <= b < 9 for a, b in edges)
    assert len(edges) == 8 * 2 + 7


def test_endpoint_groups_respect_tolerance() -> None:
    curves = rigkit.line_curves(np.array([[0, 0], [10, 0]]))
    other = rigkit.line_curves(np.array([[10.001, 0], [20, 5]]))
    far = rigkit.line_curves(np.array([[30, 30], [40, 40]]))
    g = endpoint_groups(np.concatenate([curves, other, far]), 0.01)
    assert g[0, 1] == g[1, 0] and len(set(g.ravel().tolist())) == 5


def test_control_weights_interpolate_along_t_and_share_joints() -> None:
    ref, _, res = rigkit.arm(k=3, inset=True)
    n_samples = len(res.ref_samples)
    # weight of handle 1 = sample's t on curves 3-4, 0 elsewhere on the left, 1 on the right
    w1 = np.where(res.ref_samples.curve >= 4, 1.0, 0.0)
    w1[res.ref_samples.curve == 3] = res.ref_samples.t[res.ref_samples.curve == 3]
    w = np.stack([1 - w1, w1], 1)
    cw = control_weights(res.ref_samples, w, ref.curves, Config())
    assert cw.shape == (8, 4, 2) and n_samples == 24
    np.testing.assert_allclose(cw.sum(-1), 1.0)
    # interior control points of curve 3 get the linear interpolation of t (clamped at ends)
    np.testing.assert_allclose(cw[3, 1:3, 1], [1 / 3, 2 / 3])
    # the elbow: end of curve 3 and start of curve 4 get identical (averaged) weights
    assert np.array_equal(cw[3, 3], cw[4, 0])
    np.testing.assert_allclose(cw[3, 3, 1], (5 / 6 + 1.0) / 2)


def test_support_limits_which_handles_a_sample_may_use() -> None:
    ref, _, res = rigkit.arm()
    full = solve_weights(res, ref.curves, Config(weight_support=None))
    tight = solve_weights(res, ref.curves, Config(weight_support=0.5))
    np.testing.assert_allclose(tight.sum(1), 1.0, atol=1e-12)
    # a far forearm tip cannot use handle 0 (which leaves it 50+ units from its match) ...
    tip = np.argmax(res.ref_samples.xy[:, 0])
    assert tight[tip, 0] == 0.0 and full[tip, 0] < 1e-5
    # ... the elbow samples, which both handles fit exactly, still blend ...
    elbow = np.flatnonzero(np.linalg.norm(res.ref_samples.xy - [40, 0], axis=1) < 1e-9)
    assert np.all(tight[elbow].min(1) > 0.05)
    # ... and the default support only removes options the full problem does not use
    default = solve_weights(res, ref.curves, Config())
    np.testing.assert_allclose(default, full, atol=1e-4)


def test_a_failed_qp_is_warned_not_silent(monkeypatch) -> None:
    from toonrig.core import weights as weights_module
    from toonrig.core.rig import build_rig

    ref, dfm, res = rigkit.arm()
    notes: list[str] = []
    solve_weights(res, ref.curves, Config(), notes)
    assert notes == []  # a QP that solves says nothing
    monkeypatch.setattr(weights_module, "_solve_qp", lambda *a, **k: (None, "infeasible"))
    rig = build_rig(ref, dfm, res, Config())
    assert len(rig.warnings) == 1 and "did not solve (infeasible)" in rig.warnings[0]
    np.testing.assert_array_equal(rig.weights, np.eye(2)[res.ref_labels])  # the one-hot fallback
    w = np.eye(2)[res.ref_labels] * 0.5 + 0.25
    monkeypatch.setattr(weights_module, "_solve_qp", lambda *a, **k: (w, "optimal_inaccurate"))
    assert "inaccurately" in build_rig(ref, dfm, res, Config()).warnings[0]


def test_the_handles_cap_is_a_sparse_support_of_the_qp() -> None:
    """Four handles where two would do (each handle of the arm doubled by a near twin): with
    ``max_handles_per_point = 2`` every sample keeps its own handle and at most one other, the
    rows sum to 1 without renormalising, and the elbow still blends the two arm parts."""
    from dataclasses import replace

    from toonrig.core.geometry import apply, rigid
    from toonrig.core.weights import sparse_support

    ref, _, res = rigkit.arm()
    nudge = rigid(0.002, np.array([0.01, 0.0]))
    twins = np.stack([res.handles[0], res.handles[1],
                      nudge @ np.vstack([res.handles[0], [0, 0, 1]]),
                      nudge @ np.vstack([res.handles[1], [0, 0, 1]])])
    pivots = np.concatenate([res.pivots, res.pivots])
    four = replace(res, handles=twins, pivots=pivots)
    free = solve_weights(four, ref.curves, Config(weight_support=None))
    assert np.any((free > 1e-3).sum(1) > 2)  # uncapped, the twins share the samples
    capped = solve_weights(four, ref.curves, Config(weight_support=None,
                                                    max_handles_per_point=2))
    assert np.all((capped > 0).sum(1) <= 2)
    np.testing.assert_allclose(capped.sum(1), 1.0, atol=1e-9)
    own = res.ref_labels
    assert np.all(capped[np.arange(len(own)), own] > 0)  # its own handle always stays
    elbow = np.flatnonzero(np.linalg.norm(res.ref_samples.xy - [40, 0], axis=1) < 1e-9)
    assert np.all(capped[elbow][:, [0, 2]].sum(1) > 0.05)
    assert np.all(capped[elbow][:, [1, 3]].sum(1) > 0.05)
    # the support itself: own handle first, then the nearest fits; None leaves it alone
    p = res.ref_samples.xy
    predicted = np.stack([apply(h, p) for h in twins], 1)
    q = res.def_samples.xy[res.correspondence]
    full = np.ones((len(p), 4), dtype=bool)
    assert sparse_support(full, [predicted], [q], own, None) is full
    one = sparse_support(full, [predicted], [q], own, 1)
    assert np.array_equal(np.flatnonzero(one.ravel()) % 4, own)
