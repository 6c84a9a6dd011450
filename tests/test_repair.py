"""The joint repair: the exact tree pass frees chains that one-by-one repair cannot move."""

from __future__ import annotations

import dataclasses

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
