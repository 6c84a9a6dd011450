"""The joint repair: the exact tree pass frees chains that one-by-one repair cannot move."""

from __future__ import annotations

import dataclasses
import functools

import numpy as np

from toonrig.core.config import Config
from toonrig.core.geometry import rigid
from toonrig.core.solver.joints import spanning_tree
from toonrig.core.solver.repair import cluster_tree, contact_pairs, repair_joints


def chain() -> tuple[np.ndarray, ...]:
    """A torso, an upper arm and a forearm in a row, 10 units each, one sample per unit.

    Labels 0 and 3 keep a part in place (the truth); labels 1 and 2 move it 30 units to the
    right (the other arm's place, say), where the limb's shape happens to fit a little better.
    The upper arm starts on label 1 and the forearm on label 2: their elbow is closed, the
    shoulder open.
    """
    xy = np.stack([np.arange(30, dtype=float) + 0.5, np.zeros(30)], 1)
    curve = np.repeat([0, 1, 2], 10)
    stay, away = rigid(0.0, np.zeros(2)), rigid(0.0, np.array([30.0, 0.0]))
    matrices = np.stack([stay, away, away, stay])
    costs = np.full((30, 4), 10.0)
    costs[:10, 0] = 0.5  # the torso only fits in place
    costs[10:20, [0, 1]] = [1.2, 1.0]  # the upper arm, in place or away
    costs[20:, [3, 2]] = [1.2, 1.0]  # the forearm, in place or away
    labels = np.repeat([0, 1, 2], 10)
    pairs, middle = contact_pairs(xy, curve, 1.5)
    return xy, curve, matrices, costs, labels, pairs, middle


def test_one_by_one_repair_is_stuck_but_the_tree_pass_rejoins_the_chain() -> None:
    xy, _, matrices, costs, labels, pairs, middle = chain()
    config = Config()
    stuck = repair_joints(labels, costs, matrices, pairs, middle,
                          dataclasses.replace(config, repair_tree_options=0), xy)
    assert np.array_equal(stuck, labels)  # moving either limb part alone opens a joint
    fixed = repair_joints(labels, costs, matrices, pairs, middle, config, xy)
    assert np.array_equal(fixed, np.repeat([0, 0, 3], 10))


def test_tree_repair_keeps_a_fit_that_is_much_better_than_its_joint() -> None:
    xy, _, matrices, costs, labels, pairs, middle = chain()
    costs[10:20, 0] = costs[20:, 3] = 6.0  # beyond repair_ambiguity: the limb really went
    fixed = repair_joints(labels, costs, matrices, pairs, middle, Config(), xy)
    assert np.array_equal(fixed, labels)


def mirrored_arm() -> tuple[np.ndarray, ...]:
    """A torso (x = 0) and an arm hanging beside it (x = 1), 10 units each, one sample per
    unit: Kenney's zombie in the second iteration, by its measured numbers.

    Label 0 keeps the torso; label 1 is the arm drawn mirrored, raised across the shoulder line
    y = 9.5 onto its own place, where it fits at 3.8 data units per sample plus the mirror
    penalty (4.3) and holds the shoulder 5.7 units open (the arm is longer in the raised
    key); label 2 is the other arm's place, reached by a turn of 160 degrees: 3.55 per
    sample, its shoulder 20 units open. The arm starts on label 2.
    """
    torso = np.stack([np.zeros(10), np.arange(10.0)], 1)
    arm = np.stack([np.ones(10), np.arange(10.0)], 1)
    xy = np.concatenate([torso, arm])
    curve = np.repeat([0, 1], 10)
    mirror = np.array([[1.0, 0.0, 5.7], [0.0, -1.0, 19.0]])
    turned = rigid(np.radians(160.0), np.array([40.0, 0.0]), pivot=np.array([0.5, 4.5]))
    matrices = np.stack([rigid(0.0, np.zeros(2)), mirror, turned])
    penalty = Config().mirror_penalty
    costs = np.full((20, 3), 10.0)
    costs[:10, 0] = 0.5
    costs[10:, [1, 2]] = [3.8 + penalty, 3.55]
    labels = np.repeat([0, 2], 10)
    pairs, middle = contact_pairs(xy, curve, 1.5)
    return xy, matrices, costs, labels, pairs, middle


def test_the_repair_weighs_a_mirror_in_its_own_place_without_the_mirror_penalty() -> None:
    """The penalty would break a tie with a rotation in the same place; charged against a
    look-alike's place it paid the arm to leave its shoulder (the zombie's 0.703)."""
    xy, matrices, costs, labels, pairs, middle = mirrored_arm()
    config = Config()
    gaps = [np.linalg.norm(m[:, :2] @ middle.T + m[:, 2:] - middle.T, axis=0).min()
            for m in matrices[1:]]
    assert 5.0 < gaps[0] < 6.0 and gaps[1] > config.data_cost_cap  # as described
    charged = repair_joints(labels, costs, matrices, pairs, middle, config, xy)
    assert np.array_equal(charged, labels)  # the penalty counted: the arm stays turned away
    relief = np.array([0.0, config.mirror_penalty, 0.0])
    fixed = repair_joints(labels, costs, matrices, pairs, middle, config, xy, relief=relief)
    assert np.array_equal(fixed, np.repeat([0, 1], 10))
    costs[10:, 1] = 4.6 + config.mirror_penalty  # a mirror that fits clearly worse stays out
    assert np.array_equal(repair_joints(labels, costs, matrices, pairs, middle, config, xy,
                                        relief=relief), labels)


def test_cluster_tree_follows_the_contacts() -> None:
    xy, _, matrices, _, _, pairs, _ = chain()
    labels = np.repeat([4, 7, 9], 10)
    parents = cluster_tree(labels, np.array([4, 7, 9]), pairs)
    # The middle cluster touches both others: it is the root.
    assert parents.tolist() == [1, -1, 1]


def test_spanning_tree_takes_the_strongest_contacts() -> None:
    contact = np.array([[0, 5, 1, 0], [5, 0, 0, 2], [1, 0, 0, 0], [0, 2, 0, 0]], float)
    parents = spanning_tree(contact, np.ones(4))
    assert parents.tolist() == [1, -1, 0, 1]


def test_the_tree_pass_weighs_a_mirrored_twin_as_a_different_option():
    from toonrig.core.solver.repair import _distinct

    flip = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0]])
    matrices = np.stack([rigid(0.0, np.zeros(2)), flip])
    kept = _distinct(np.array([0, 1]), matrices, np.zeros(2), Config())
    assert kept.tolist() == [0, 1]


def _reference_claims(labels, points, matrices, field, radius):
    """claims() as first written: one pass over the samples per label."""
    moved = np.einsum("nij,nj->ni", matrices[labels, :, :2], points) + matrices[labels, :, 2]
    dense, inside = field.nearest(moved)
    near = inside & (np.linalg.norm(field.points[dense] - moved, axis=1) < radius)
    owner = np.full(int(field.sample.max()) + 1, -1, dtype=np.int64)
    for lab in np.unique(labels):
        hit = np.unique(field.sample[dense[near & (labels == lab)]])
        owner[hit] = np.where(owner[hit] == -1, lab, -2)
    return owner


def _reference_repair(labels, costs, matrices, pairs, middle, config, points, field):
    """repair_joints() as first written (every sweep recomputes every cluster's terms)."""
    from toonrig.core.solver.repair import cluster_joints, joint_gaps, tree_repair

    labels = tree_repair(labels.copy(), costs, matrices, pairs, middle, config, points)
    cap = config.data_cost_cap
    for _ in range(config.repair_sweeps):
        changed = False
        joints = cluster_joints(labels, pairs, middle, config.repair_contact_points)
        owner = _reference_claims(labels, points, matrices, field, config.repair_claim_radius)
        for a in sorted(np.unique(labels).tolist(), key=lambda k: -int(np.sum(labels == k))):
            members = labels == a
            size = int(members.sum())
            data = costs[members].sum(0)
            allowed = data <= data.min() + config.repair_ambiguity * size
            allowed[a] = True
            if allowed.sum() < 2:
                continue
            total = data.copy()
            rows = np.flatnonzero(allowed)
            if a in joints:
                total[rows] += (config.repair_joint_weight * size
                                * joint_gaps(matrices, joints[a], cap, rows) / cap)
            mats = matrices[rows]
            moved = np.einsum("lij,nj->lni", mats[:, :, :2], points[members]) + mats[:, None, :, 2]
            who = owner[field.sample[field.nearest(moved)[0]]]
            taken = np.zeros(len(total))
            taken[rows] = ((who != -1) & (who != a)).mean(1)
            total += config.repair_overlap_weight * size * taken
            best = int(np.argmin(np.where(allowed, total, np.inf)))
            if best != a and total[best] < total[a] - 1e-9:
                labels[members] = best
                changed = True
                break
        if not changed:
            break
    return labels


def _ambiguous_strokes(seed: int):
    """A real set-up of many look-alike strokes (limits.py's grid), half turned: the pool and
    costs of the first iteration and per-curve labels picked at random among cheap ones."""
    setup, config, matrices, costs = _strokes_setup()
    rng = np.random.default_rng(seed)
    curve = setup.ref_samples.curve
    per_curve = np.zeros((curve.max() + 1, costs.shape[1]))
    np.add.at(per_curve, curve, costs)
    cheap = np.argsort(per_curve, axis=1)[:, :6]
    labels = cheap[np.arange(cheap.shape[0]), rng.integers(0, 6, cheap.shape[0])][curve]
    return setup, config, matrices, costs, labels


@functools.lru_cache(maxsize=1)
def _strokes_setup():
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "benchmarks"))
    from limits import strokes

    from toonrig.core.drawing import drawing_from_curves
    from toonrig.core.geometry import apply
    from toonrig.core.solver import candidates as cand
    from toonrig.core.solver.stages import initial_pool
    from toonrig.core.solver.state import prepare

    config = Config(samples_per_curve=8, adaptive_samples=False)
    ref = strokes(64)
    de = ref.copy()
    left = ref[..., 0].mean(1) < 35.0
    de[left] = apply(rigid(0.3, np.array([5.0, -3.0])), ref[left])
    setup = prepare(drawing_from_curves(ref), drawing_from_curves(de), config)
    pool = initial_pool(setup, config, np.random.default_rng(0), None)
    costs = cand.cost_matrix(pool, setup.p, setup.v, setup.def_field, config, None,
                             setup.p_desc)
    return setup, config, pool.matrices(), costs


def test_the_cached_repair_is_the_sweep_by_sweep_one_exactly() -> None:
    for seed in range(3):
        setup, config, matrices, costs, labels = _ambiguous_strokes(seed)
        owner = _reference_claims(labels, setup.p, matrices, setup.def_field,
                                  config.repair_claim_radius)
        from toonrig.core.solver.repair import claims

        assert np.array_equal(claims(labels, setup.p, matrices, setup.def_field,
                                     config.repair_claim_radius), owner)
        assert (owner == -2).any() and (owner >= 0).any()
        want = _reference_repair(labels, costs, matrices, setup.contacts, setup.contact_mid,
                                 config, setup.p, setup.def_field)
        got = repair_joints(labels, costs, matrices, setup.contacts, setup.contact_mid, config,
                            setup.p, setup.def_field)
        assert not np.array_equal(want, labels)  # the repair did change something
        assert np.array_equal(got, want)


def test_distinct_keeps_the_first_of_each_cell_as_np_unique_did() -> None:
    from toonrig.core.solver.repair import _distinct

    rng = np.random.default_rng(3)
    angles = rng.choice([0.0, 0.01, 1.0, 2.0], 200)
    shifts = rng.choice([0.0, 0.1, 5.0, -7.0], (200, 2))
    matrices = np.stack([rigid(a, s) for a, s in zip(angles, shifts, strict=True)])
    ranked = rng.permutation(200)
    mats = matrices[ranked]
    centre = np.array([1.0, 2.0])
    landed = mats[:, :, :2] @ centre + mats[:, :, 2]
    key = np.column_stack([np.rint(landed / Config().repair_tree_spacing),
                           np.rint(angles[ranked] / Config().coarse_angle),
                           np.zeros(200)]).astype(np.int64)
    _, first = np.unique(key, axis=0, return_index=True)
    assert _distinct(ranked, matrices, centre, Config()).tolist() == ranked[np.sort(first)].tolist()


def test_cluster_data_takes_the_relief_back_only_below_the_cap() -> None:
    from toonrig.core.solver.repair import cluster_data

    costs = np.array([[1.0, 2.5, 10.0], [3.0, 10.0, 4.0], [9.0, 9.0, 9.0]])
    members = np.array([0, 1])
    relief = np.array([0.0, 0.5, 0.5])
    np.testing.assert_allclose(cluster_data(costs, members, None, 10.0), [4.0, 12.5, 14.0])
    # label 1: 2.5 -> 2.0, the capped 10 stays; label 2: the capped 10 stays, 4 -> 3.5
    np.testing.assert_allclose(cluster_data(costs, members, relief, 10.0), [4.0, 12.0, 13.5])


def test_the_mirror_penalty_stays_for_a_mirror_with_a_rotation_in_its_place() -> None:
    """``placed_data``: the penalty is a tie-break within one place, not between places."""
    from toonrig.core.solver.repair import placed_data

    points = np.stack([np.zeros(10), np.arange(10.0)], 1)  # centre (0, 4.5), RMS radius 2.87
    flip = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 9.0]])  # a mirror in place
    half = rigid(np.pi, np.zeros(2), pivot=np.array([0.0, 4.5]))  # a half turn in place
    away = rigid(np.radians(160.0), np.array([40.0, 0.0]), pivot=np.array([0.0, 4.5]))
    small = rigid(np.radians(30.0), np.array([40.0, 0.0]), pivot=np.array([0.0, 4.5]))
    relief = np.array([0.5, 0.0, 0.0])
    data = np.array([45.0, 42.0, 44.0])  # mirrored, best rotation, second rotation
    relieved = data - 5.0 * (relief > 0)
    window = 20.0

    def placed(rotations, tolerance=0.5, turn=np.pi / 2):
        return placed_data(data, relieved, relief, window, np.stack([flip, *rotations]),
                           points, tolerance, turn)

    # the best rotation turns 160 degrees elsewhere and no rotation is in the mirror's place
    np.testing.assert_allclose(placed([away, away]), [40.0, 42.0, 44.0])
    # a rotation in the mirror's place that the penalty puts ahead of it (44 < 45): counted
    np.testing.assert_allclose(placed([away, half]), data)
    # ... but one that fits worse than the mirror with its penalty (46) does not hold it back
    data[2] = 46.0
    np.testing.assert_allclose(placed([away, half]), [40.0, 42.0, 46.0])
    data[2] = 44.0
    # the best rotation turns only 30 degrees: counted, wherever the others are
    np.testing.assert_allclose(placed([small, away]), data)
    # both tests off: every mirror relieved (repair_mirror_penalty=False before them)
    np.testing.assert_allclose(placed([small, half], -1.0, -1.0), relieved)
    # a rival outside the window does not hold the mirror back
    data[2] = 70.0
    np.testing.assert_allclose(placed([away, half]), [40.0, 42.0, 70.0])


def test_the_repair_keeps_the_penalty_where_a_small_turn_explains_the_arm() -> None:
    """The zombie's arm again, but its look-alike's place is reached by a turn of 30 degrees:
    a small turn needs no mirror, and the default rule keeps the penalty (the arm stays)."""
    xy, matrices, costs, labels, pairs, middle = mirrored_arm()
    config = Config()
    relief = np.array([0.0, config.mirror_penalty, 0.0])
    fixed = repair_joints(labels, costs, matrices, pairs, middle, config, xy, relief=relief)
    assert np.array_equal(fixed, np.repeat([0, 1], 10))  # 160 degrees: relieved, mirrored
    matrices[2] = rigid(np.radians(30.0), np.array([40.0, 0.0]), pivot=np.array([0.5, 4.5]))
    kept = repair_joints(labels, costs, matrices, pairs, middle, config, xy, relief=relief)
    assert np.array_equal(kept, labels)
    anyway = dataclasses.replace(config, repair_mirror_turn=-1.0)
    assert np.array_equal(repair_joints(labels, costs, matrices, pairs, middle, anyway, xy,
                                        relief=relief), np.repeat([0, 1], 10))
