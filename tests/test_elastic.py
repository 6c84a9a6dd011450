"""Elastic targets along the strokes (core/solver/elastic.py): strokes in order, the warp of
their turning signatures, the targets of a known motion, and the data-cost hook."""

from __future__ import annotations

import numpy as np
import pytest

from toonrig.core.config import Config
from toonrig.core.geometry import diagonal
from toonrig.core.solver import candidates as cand
from toonrig.core.solver import elastic
from toonrig.core.solver.state import prepare
from toonrig.core.testing import drawings
from toonrig.core.testing.soft import make_soft_case


def _ring(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A loop of ``n`` samples whose indices are shuffled: (edges, true order)."""
    order = rng.permutation(n)
    return np.stack([order, np.roll(order, -1)], 1), order


def test_strokes_come_in_order_and_branches_are_left_out():
    rng = np.random.default_rng(0)
    edges, order = _ring(12, rng)
    path = np.stack([np.arange(12, 19), np.arange(13, 20)], 1)  # an open stroke 12..19
    branch = np.array([[20, 21], [21, 22], [22, 23], [21, 24], [24, 25]])  # a Y
    strokes = elastic.ordered_strokes(26, np.concatenate([edges, path, branch]))
    assert len(strokes) == 2
    (loop, closed), (line, open_) = sorted(strokes, key=lambda s: -int(s[1]))
    assert closed and not open_
    start = int(np.flatnonzero(order == loop[0])[0])
    ahead, behind = np.roll(order, -start), np.roll(order[::-1], -(11 - start))
    assert (loop == ahead).all() or (loop == behind).all()
    assert (line == np.arange(12, 20)).all() or (line == np.arange(19, 11, -1)).all()


def test_the_warp_finds_a_loop_turned_round_and_a_stretch():
    t = np.linspace(0.0, 2 * np.pi, 60, endpoint=False)
    signature = np.sin(3 * t) + 0.5 * np.cos(t)
    path, cost = elastic.warp(signature, np.roll(signature, -17), closed=True, penalty=0.3)
    assert cost < 1e-9
    assert ((path - np.arange(60)) % 60 == 43).all()  # index i sits at i - 17 (mod 60)
    # an open stroke stretched to twice its length in its second half
    ref = np.sin(np.linspace(0, 3, 40))
    stretched = np.concatenate([ref[:20], np.interp(np.linspace(20, 39, 40), np.arange(40), ref)])
    path, _ = elastic.warp(ref, stretched, closed=False, penalty=0.3)
    assert path[0] == 0 and path[-1] == stretched.size - 1
    assert (np.diff(path) >= 0).all()
    assert abs(int(path[19]) - 19) <= 2  # the unstretched half maps one to one


def test_targets_of_a_turned_and_scrambled_outline_are_its_true_places():
    case = make_soft_case(drawings.limb(), seed=2, angle_range_deg=(0.0, 0.0))  # rigid motion
    config = Config()
    setup = prepare(case.reference, case.deformed, config)
    s = setup.ref_samples
    true1 = setup.norm.to_units(case.points_at(s.curve, s.t, 1.0))
    # the handles' guess: the truth slid along the outline by several units
    guess = np.roll(true1, 5, axis=0)
    goal = elastic.targets(setup.p, setup.q, *setup.paths, guess, config)
    assert not np.isnan(goal).any()
    tol = 0.02 * diagonal(case.reference.curves) * setup.norm.scale
    off = np.linalg.norm(goal - true1, axis=1)
    assert np.mean(off < tol) > 0.97
    assert np.mean(np.linalg.norm(guess - true1, axis=1) < tol) < 0.5
    short = elastic.targets(setup.p, setup.q, *setup.paths, guess,
                            Config(elastic_min_length=1e6))
    assert np.isnan(short).all()  # strokes shorter than elastic_min_length get none


def test_the_hook_charges_the_distance_to_the_targets_in_each_direction():
    config = Config(elastic_weight=2.0, elastic_cap=3.0)
    p = np.array([[0.0, 0.0], [1.0, 0.0], [5.0, 5.0]])
    goal = np.array([[0.0, 0.0], [1.0, 1.0], [np.nan, np.nan]])
    labels = cand.from_matrices(np.stack([np.eye(2, 3), [[1.0, 0.0, 10.0], [0.0, 1.0, 0.0]]]))
    hook = elastic.target_hook(goal, p, config)
    costs = np.ones((3, 2))
    out = hook(costs, labels, False)
    np.testing.assert_allclose(out, [[1.0, 1.0 + 2.0 * 3.0], [1.0 + 2.0, 1.0 + 2.0 * 3.0],
                                     [1.0, 1.0]])
    np.testing.assert_array_equal(hook(costs, labels, True), costs)
    assert elastic.target_hook(goal, p, Config(elastic_weight=0.0)) is None  # off
    # with reverse targets (the deformed samples' own), the reverse costs are charged too
    q = np.array([[10.0, 0.0], [3.0, 3.0]])
    back = np.array([[0.0, 0.0], [np.nan, np.nan]])
    both = elastic.target_hook(goal, p, config, reverse=(q, back))
    inverse = labels.inverse()
    np.testing.assert_allclose(both(np.ones((2, 2)), inverse, True),
                               [[1.0 + 2.0 * 3.0, 1.0], [1.0, 1.0]])
    np.testing.assert_allclose(both(costs, labels, False), out)


def test_a_solve_with_elastic_targets_keeps_a_rigid_answer():
    """The targets are wired into the solve's forward data costs (``Config.elastic_weight``):
    on a turned, scrambled copy of an outline the targets are the truth, so even a strong
    weight keeps every sample on its true place; and they change the costs, so a bent case
    solves differently than without."""
    from toonrig.core.solver import solve

    rigid = make_soft_case(drawings.limb(), seed=2, angle_range_deg=(0.0, 0.0))
    config = Config(elastic_weight=3.0)
    result = solve(rigid.reference, rigid.deformed, config)
    s = result.ref_samples
    h = result.handles[result.ref_labels]
    placed = np.einsum("nij,nj->ni", h[:, :, :2], s.xy) + h[:, :, 2]
    tol = 0.02 * diagonal(rigid.reference.curves)
    assert np.mean(np.linalg.norm(placed - rigid.points_at(s.curve, s.t, 1.0), axis=1) < tol) > 0.98
    bent = make_soft_case(drawings.limb(), seed=1)
    plain = solve(bent.reference, bent.deformed,
                  Config(curve_level_clusters=False, elastic_weight=0.0))
    pulled = solve(bent.reference, bent.deformed,
                   Config(curve_level_clusters=False, elastic_weight=1.0))
    assert not (np.array_equal(plain.ref_labels, pulled.ref_labels)
                and np.allclose(plain.handles, pulled.handles))
    one_way = solve(bent.reference, bent.deformed,
                    Config(curve_level_clusters=False, elastic_reverse=False))
    assert not (np.array_equal(one_way.def_labels, pulled.def_labels)
                and np.allclose(one_way.handles, pulled.handles))  # the reverse ones too


def test_target_candidates_are_the_rigid_motion_of_rigid_targets():
    rng = np.random.default_rng(3)
    p = rng.uniform(0, 50, (40, 2))
    motion = np.array([[np.cos(0.4), -np.sin(0.4), 3.0], [np.sin(0.4), np.cos(0.4), -2.0]])
    goal = p @ motion[:, :2].T + motion[:, 2]
    goal[:5] = np.nan  # no target: not used
    config = Config(elastic_candidate_stride=5)
    pool = elastic.target_candidates(p, goal, config)
    assert len(pool) == 7  # every 5th of the 35 covered samples
    np.testing.assert_allclose(pool.matrices(), np.broadcast_to(motion, (7, 2, 3)), atol=1e-9)
    assert len(elastic.target_candidates(p, goal, Config(elastic_candidate_stride=0))) == 0


def test_a_circle_gets_no_targets_it_would_match_anywhere():
    t = np.linspace(0.0, 2 * np.pi, 200, endpoint=False)
    p = 40.0 * np.column_stack([np.cos(t), np.sin(t)])
    q = 40.0 * np.column_stack([np.cos(t + 0.3), np.sin(t + 0.3)]) + 5.0
    ring = np.stack([np.arange(200), (np.arange(200) + 1) % 200], 1)
    loop = elastic.ordered_strokes(200, ring)
    flat = elastic.targets(p, q, loop, loop, q, Config(elastic_min_bend=0.05))
    assert np.isnan(flat).all()
    kept = elastic.targets(p, q, loop, loop, q, Config(elastic_min_bend=0.0))
    assert not np.isnan(kept).any()
    # with no bend to go by, the targets keep where the handles put the points
    assert np.median(np.linalg.norm(kept - q, axis=1)) < 1.5


def test_branches_are_the_runs_between_junctions():
    """``split=True`` gives the runs of the branching components only, junctions left out."""
    loop, _ = _ring(12, np.random.default_rng(1))
    y = np.array([[20, 21], [21, 22], [22, 23], [21, 24], [24, 25], [24, 26]])
    y = np.concatenate([y, [[22, 27], [27, 28], [28, 29]]])  # 21 and 22 are junctions...
    edges = np.concatenate([loop, y])
    branches = elastic.ordered_strokes(30, edges, split=True, min_samples=1)
    runs = sorted(sorted(map(int, order)) for order, _ in branches)
    assert [20] in runs and [27, 28, 29] in runs and [23] in runs  # ...and 24 one too
    assert all(21 not in r and 22 not in r and 24 not in r for r in runs)
    assert all(max(r) >= 20 for r in runs)  # the simple loop is not a branch
    assert elastic.ordered_strokes(12, loop, split=True) == []


def test_a_stick_figure_moved_rigidly_gets_its_true_places_on_its_branches():
    """Line art whose strokes meet at junctions (hips, shoulders): with
    ``elastic_branches`` the runs between junctions get targets, and on a rigid motion they
    are the true places though the handles' guess is off along them."""
    case = make_soft_case(drawings.stick_figure(), seed=2, angle_range_deg=(0.0, 0.0))
    config = Config(elastic_branches=True, elastic_min_branch_length=20.0)
    setup = prepare(case.reference, case.deformed, config)
    assert len(setup.branches[0]) >= 3
    s = setup.ref_samples
    true1 = setup.norm.to_units(case.points_at(s.curve, s.t, 1.0))
    ref, deformed = setup.paths[0] + setup.branches[0], setup.paths[1] + setup.branches[1]
    shortest = np.array([config.elastic_min_length] * len(setup.paths[0])
                        + [config.elastic_min_branch_length] * len(setup.branches[0]))
    tol = 0.02 * diagonal(case.reference.curves) * setup.norm.scale
    guess = true1 + 1.5 * tol * np.array([0.8, -0.6])  # the handles off by 1.5 tolerances
    goal = elastic.targets(setup.p, setup.q, ref, deformed, guess, config, shortest)
    on_branch = np.concatenate([o for o, _ in setup.branches[0]])
    have = on_branch[~np.isnan(goal[on_branch, 0])]
    assert have.size > 0.5 * on_branch.size
    assert np.mean(np.linalg.norm(goal[have] - true1[have], axis=1) < tol) > 0.9
    assert np.mean(np.linalg.norm(guess[have] - true1[have], axis=1) < tol) == 0.0
    # the per-stroke lengths are the branches' own: above their length, they get none
    longer = shortest.copy()
    longer[len(setup.paths[0]):] = 1e6
    none = elastic.targets(setup.p, setup.q, ref, deformed, guess, config, longer)
    assert np.isnan(none[on_branch]).all()


def _rigid_state(case, config):
    """The set-up of a rigidly moved case and a state whose one handle is the true motion."""
    from toonrig.core.geometry import kabsch
    from toonrig.core.solver.state import State

    setup = prepare(case.reference, case.deformed, config)
    s = setup.ref_samples
    true1 = setup.norm.to_units(case.points_at(s.curve, s.t, 1.0))
    motion = kabsch(setup.p, true1)
    state = State(pool=cand.from_matrices(motion[None]), ref_ids=np.zeros(setup.n, np.int64),
                  def_ids=np.zeros(setup.m, np.int64), handles=motion[None])
    return setup, state, true1, motion


def test_the_stage_gives_both_frames_their_true_places_and_branches_when_asked():
    """``stages.elastic`` on the true handle of a rigidly moved stick figure: the forward
    targets are the reference samples' true places, the reverse ones the deformed samples'
    (by the inverted handle), and the branches get targets only with ``elastic_branches``."""
    from toonrig.core.geometry import apply, invert
    from toonrig.core.solver import stages

    case = make_soft_case(drawings.stick_figure(), seed=2, angle_range_deg=(0.0, 0.0))
    config = Config(elastic_min_branch_length=20.0)
    setup, state, true1, motion = _rigid_state(case, config)
    tol = 0.02 * diagonal(case.reference.curves) * setup.norm.scale
    _, (goal, back) = stages.elastic(setup, state, config)
    have = ~np.isnan(goal[:, 0])
    assert have.mean() > 0.25  # the head is a circle: no targets
    assert np.mean(np.linalg.norm(goal[have] - true1[have], axis=1) < tol) > 0.95
    home = apply(invert(motion), setup.q)
    assert back is not None
    back_have = ~np.isnan(back[:, 0])
    assert back_have.mean() > 0.25
    assert np.mean(np.linalg.norm(back[back_have] - home[back_have], axis=1) < tol) > 0.95
    on_branch = np.concatenate([o for o, _ in setup.branches[0]])
    assert (~np.isnan(goal[on_branch, 0])).mean() > 0.5
    _, (plain, none) = stages.elastic(setup, state, config.replace(elastic_branches=False,
                                                                    elastic_reverse=False))
    assert np.isnan(plain[on_branch]).all() and none is None



def test_branches_of_filled_shapes_get_forward_targets_only():
    """Cut-out parts whose outlines meet at shared points branch too (Kenney's zombie's
    hands on its arms); by default (``elastic_filled_branches="forward"``) their branches
    get targets in the forward labelling only, with ``"both"`` in the reverse one too, with
    ``"off"`` in neither; line art's branches get them both ways."""
    from dataclasses import replace

    from toonrig.core.solver import stages

    case = make_soft_case(drawings.stick_figure(), seed=2, angle_range_deg=(0.0, 0.0))
    config = Config(elastic_min_branch_length=20.0)
    assert config.elastic_filled_branches == "forward"
    setup, state, _, _ = _rigid_state(case, config)
    on_branch = np.concatenate([o for o, _ in setup.branches[0]])
    on_def_branch = np.concatenate([o for o, _ in setup.branches[1]])
    filled = replace(setup, ref_filled=np.ones(setup.n, bool), def_filled=np.ones(setup.m, bool))

    def covered(s, mode: str) -> tuple[float, float]:
        _, (goal, back) = stages.elastic(s, state, config.replace(elastic_filled_branches=mode))
        return (float((~np.isnan(goal[on_branch, 0])).mean()),
                float((~np.isnan(back[on_def_branch, 0])).mean()))

    fwd, rev = covered(filled, "forward")
    assert fwd > 0.5 and rev == 0.0
    assert covered(filled, "off") == (0.0, 0.0)
    assert min(covered(filled, "both")) > 0.5
    assert min(covered(setup, "off")) > 0.5  # line art: both ways whatever the setting
    with pytest.raises(ValueError, match="elastic_filled_branches"):
        Config(elastic_filled_branches="yes")


def test_bad_elastic_settings_are_refused_with_their_names():
    """Settings come from rig files and ``--set``: a spacing of 0 would resample a stroke
    into unbounded points, a NaN length would let every stroke through."""
    import pytest

    for bad, name in ((dict(elastic_spacing=0.0), "elastic_spacing"),
                      (dict(elastic_min_branch_length=float("nan")), "elastic_min_branch_length"),
                      (dict(elastic_weight=-1.0), "elastic_weight"),
                      (dict(elastic_cells=-5), "elastic_cells")):
        with pytest.raises(ValueError, match=name):
            Config(**bad)
