"""Joint repair: among labels that fit a cluster equally well, take the one that keeps it attached.

The thesis's energy is local: data terms and Potts smoothness. A left and a right forearm, or
two round hands, fit each other's places equally well, and nothing in that energy says that a
forearm must stay at the end of *its own* upper arm — the thesis's chapter 5 reports exactly
such wrong matches of ambiguous shapes and suggests "logic that adjusts the incorrect choices
based on global parameters" (chapter 6). This stage is that logic. Clusters that touch in the
reference (samples of two clusters within ``joint_radius``) have a joint somewhere among
their contacts. For each cluster, the labels whose data cost is within ``repair_ambiguity`` per
sample of the best are its *ambiguous alternatives*; among them it takes the one that best keeps
its joints together — the gap ``min_c |T_a(c) - T_b(c)|`` over the contacts ``c`` between its
own and its neighbours' transforms — by iterated conditional modes over the clusters. A
cluster whose shape is unambiguous is never moved: only the gating alternatives compete.
Before that one-by-one repair, :func:`tree_repair` solves the same choice exactly over the tree
of clusters, so that chains of clusters that must change together can.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from ..config import Config
from ..geometry import Array, rotation_angle
from .candidates import first_rows
from .distance import NearestField
from .joints import depth_order, spanning_tree, symmetric_sums
from .progress import checkpoint


def contact_pairs(xy: Array, curve: NDArray[np.int64], radius: float
                  ) -> tuple[NDArray[np.int64], Array]:
    """Pairs of samples on different curves closer than ``radius``, and their midpoints.

    Returns
    -------
    pairs : (K, 2) int64
    middle : (K, 2) float64
    """
    pairs = cKDTree(xy).query_pairs(radius, output_type="ndarray")
    if pairs.size == 0:
        return np.zeros((0, 2), np.int64), np.zeros((0, 2))
    pairs = pairs[curve[pairs[:, 0]] != curve[pairs[:, 1]]].astype(np.int64)
    return pairs, 0.5 * (xy[pairs[:, 0]] + xy[pairs[:, 1]])


def cluster_joints(labels: NDArray[np.int64], pairs: NDArray[np.int64], middle: Array,
                   most: int) -> dict[int, list[tuple[int, Array]]]:
    """For each label, its touching labels and their contact points (at most ``most`` each).

    Returns
    -------
    dict
        ``{a: [(b, points (k, 2)), ...]}`` for every pair of touching labels, both ways.
    """
    la, lb = labels[pairs[:, 0]], labels[pairs[:, 1]]
    cross = la != lb
    la, lb, mid = la[cross], lb[cross], middle[cross]
    out: dict[int, list[tuple[int, Array]]] = {}
    if la.size == 0:
        return out
    span = int(max(la.max(), lb.max())) + 1
    # (min, max) label pairs packed in one integer: the same order as the rows' lexicographic
    # one, and a 1-D unique is many times faster than np.unique(axis=0).
    packed, inverse = np.unique(np.minimum(la, lb) * span + np.maximum(la, lb),
                                return_inverse=True)
    uniq = np.stack([packed // span, packed % span], 1)
    inverse = inverse.ravel()
    order = np.argsort(inverse, kind="stable")
    starts = np.searchsorted(inverse[order], np.arange(len(uniq)))
    ends = np.append(starts[1:], order.size)
    for (a, b), lo, hi in zip(uniq.tolist(), starts, ends, strict=True):
        members = order[lo:hi]
        if members.size > most:
            members = members[np.linspace(0, members.size - 1, most).astype(np.int64)]
        points = mid[members]
        out.setdefault(a, []).append((b, points))
        out.setdefault(b, []).append((a, points))
    return out


def joint_gaps(matrices: Array, neighbours: list[tuple[int, Array]], cap: float,
               labels: NDArray[np.int64] | None = None) -> Array:
    """Mean over a cluster's neighbours of how far each label opens its joint with them.

    A joint with neighbour ``b`` is measured where it holds best: the smallest
    ``|T_l(c) - T_b(c)|`` over their contact points ``c`` (a long overlap, such as an upper arm
    along the torso, has one point — the shoulder — that stays put under the right motion).

    Parameters
    ----------
    labels : (K,) int64, optional
        The labels to measure (default: all ``L``).

    Returns
    -------
    (K,) or (L,) float64
        Capped at ``cap``.
    """
    rows = np.arange(matrices.shape[0]) if labels is None else np.asarray(labels)
    total = np.zeros(rows.size)
    for b, points in neighbours:
        total += pair_gaps(matrices, rows, np.array([b]), points, cap)[:, 0]
    return total / max(1, len(neighbours))


def pair_gaps(matrices: Array, mine: NDArray[np.int64], theirs: NDArray[np.int64],
              points: Array, cap: float) -> Array:
    """``(len(mine), len(theirs))`` joint gaps ``min_c |T_a(c) - T_b(c)|`` over ``points``
    ``(k, 2)``, capped at ``cap``."""
    def moved(labels: NDArray[np.int64]) -> Array:
        return np.einsum("lij,kj->lki", matrices[labels, :, :2], points) + matrices[
            labels, None, :, 2]

    gap = np.linalg.norm(moved(mine)[:, None] - moved(theirs)[None], axis=-1).min(-1)
    return np.minimum(gap, cap)


def claims(labels: NDArray[np.int64], points: Array, matrices: Array, field: NearestField,
           radius: float) -> NDArray[np.int64]:
    """Which label claims each of the other frame's samples (``-1``: none, ``-2``: several).

    A label claims the samples nearest to its transformed points (within ``radius``). One
    ``np.unique`` over the (sample, label) hits, not a pass over the samples per label (issue
    16: that was clusters x samples).
    """
    moved = np.einsum("nij,nj->ni", matrices[labels, :, :2], points) + matrices[labels, :, 2]
    dense, inside = field.nearest(moved)
    near = inside & (np.linalg.norm(field.points[dense] - moved, axis=1) < radius)
    total = int(field.sample.max()) + 1
    owner = np.full(total, -1, dtype=np.int64)
    span = int(labels.max()) + 1 if labels.size else 1
    hit = np.unique(field.sample[dense[near]] * span + labels[near])  # (sample, label) pairs
    if hit.size:
        sample, first, count = np.unique(hit // span, return_index=True, return_counts=True)
        owner[sample] = np.where(count == 1, hit[first] % span, -2)
    return owner


def _taken(labels: NDArray[np.int64], own: int, points: Array, matrices: Array,
           field: NearestField, owner: NDArray[np.int64], n_labels: int) -> Array:
    """Share of the points' matches claimed by another label, for each of ``labels``."""
    out = np.zeros(n_labels)
    mats = matrices[labels]
    moved = np.einsum("lij,nj->lni", mats[:, :, :2], points) + mats[:, None, :, 2]
    who = owner[field.sample[field.nearest(moved)[0]]]  # (l, n)
    out[labels] = ((who != -1) & (who != own)).mean(1)
    return out


def cluster_tree(labels: NDArray[np.int64], clusters: NDArray[np.int64],
                 pairs: NDArray[np.int64]) -> NDArray[np.int64]:
    """Parent (an index into ``clusters``, ``-1`` for a root) of every cluster.

    The maximum spanning forest of the numbers of reference contacts between clusters
    (:func:`toonrig.core.solver.joints.spanning_tree`). Unlike the handle tree, contacts are not
    weighted by how the clusters' current labels turn against each other: those labels are
    what the repair may change (weighting by them kept wrong labels in place on the Kenney walk).
    """
    k = clusters.size
    compact = np.searchsorted(clusters, labels)
    la, lb = compact[pairs[:, 0]], compact[pairs[:, 1]]
    cross = la != lb
    contact = symmetric_sums(la[cross], lb[cross], np.ones(int(cross.sum())), k)
    return spanning_tree(contact, np.bincount(compact, minlength=k).astype(np.float64))


def _distinct(ranked: NDArray[np.int64], matrices: Array, centre: Array, config: Config
              ) -> NDArray[np.int64]:
    """The first of the ``ranked`` labels in each cell of (where they put the cluster's
    ``centre``, their turn, mirrored or not), cells ``repair_tree_spacing`` units by
    ``coarse_angle`` radians:
    the cheapest labels of a cluster are mostly near-copies of one motion, and the tree repair
    needs the different ones."""
    mats = matrices[ranked]
    landed = mats[:, :, :2] @ centre + mats[:, :, 2]
    mirrored = np.linalg.det(mats[:, :, :2]) < 0.0
    key = np.column_stack([np.rint(landed / config.repair_tree_spacing),
                           np.rint(rotation_angle(mats) / config.coarse_angle), mirrored])
    return ranked[np.sort(first_rows(key.astype(np.int64)))]


def cluster_data(costs: Array, members: NDArray[np.int64] | NDArray[np.bool_],
                 relief: Array | None, cap: float) -> Array:
    """A cluster's data cost under every label: ``costs[members].sum(0)`` ``(L,)``, less
    ``relief[l]`` per member whose cost under ``l`` is below the cap ``cap`` (where the cap cut
    the relief off, nothing is taken back).

    The repair passes the mirror penalty of each mirrored label as ``relief``
    (:func:`repair_joints`).
    """
    block = costs[members]
    return _relieved(block, block.sum(0), relief, cap)


def _relieved(block: Array, data: Array, relief: Array | None, cap: float) -> Array:
    """``data`` (the sum of ``block``'s rows) less the relief of its entries below ``cap``."""
    if relief is None:
        return data
    cols = np.flatnonzero(relief > 0.0)
    if cols.size == 0:
        return data
    out = data.copy()
    out[cols] -= relief[cols] * (block[:, cols] < cap).sum(0)
    return out


def placed_data(data: Array, relieved: Array, relief: Array, window: float, matrices: Array,
                points: Array, tolerance: float, turn: float = -1.0) -> Array:
    """A cluster's repair data: ``relieved`` for a mirrored label without a rigid rival in its
    place, ``data`` (the mirror penalty counted) for every other label.

    The mirror penalty breaks ties between a mirror and a rotation that put the cluster in the
    same place (a symmetric part fits itself flipped as well as turned); there it stays
    counted, if the rotation fits no worse than the mirror with its penalty (where the penalty
    decides between them; a rotation that fits worse anyway is no tie). A mirrored label with
    no such rival — every rotation that fits about as well puts the cluster somewhere else, a
    look-alike's place — is relieved of it, and the joints judge
    (Kenney's zombie: its arms' best rotations turn them 160 degrees onto their twins). So is
    none of a cluster whose best-fitting rotation turns it by at most ``turn``: a small turn
    explains the part without a mirror (soft.py's person_ref#2 lost its limbs to mirrors in
    other places, rotations of 13-62 degrees given up).

    Parameters
    ----------
    data : (L,) float64
        The cluster's data cost under every label, the penalty counted
        (:func:`cluster_data` without relief).
    relieved : (L,) float64
        The same with ``relief`` left out (:func:`cluster_data` with it).
    relief : (L,) float64
        Data cost per sample left out, per label (positive on the mirrored labels).
    window : float
        Rivals: rigid labels whose ``data`` is within this of the least ``relieved`` (the
        cluster's ``repair_ambiguity`` times its size) and at most the mirrored label's.
    matrices : (L, 2, 3) float64
        The labels' transforms.
    points : (k, 2) float64
        The cluster's reference samples.
    tolerance : float
        Same place: a rival lands the cluster's centre within this many of its RMS radii of
        where the mirrored label lands it (negative: no rivals).
    turn : float
        Radians; no relief at all where the best rigid label (least ``data``) turns the
        cluster by at most this (negative: any turn).

    Returns
    -------
    (L,) float64
    """
    mirrored = np.flatnonzero(relief > 0.0)
    rigid = np.flatnonzero(relief <= 0.0)
    if mirrored.size == 0:
        return relieved
    if rigid.size and turn >= 0.0:
        best = rigid[np.argmin(data[rigid])]
        if abs(np.arctan2(matrices[best, 1, 0], matrices[best, 0, 0])) <= turn:
            return data  # the best rotation turns the cluster less than end for end
    if tolerance < 0.0:
        return relieved
    low = relieved.min() + window
    mine = mirrored[relieved[mirrored] <= low]
    rivals = np.flatnonzero((data <= low) & (relief <= 0.0))
    out = data.copy()
    out[mine] = relieved[mine]
    if mine.size == 0 or rivals.size == 0:
        return out
    centre = points.mean(0)
    radius = max(float(np.sqrt(((points - centre) ** 2).sum(1).mean())), 1e-12)
    landed = matrices[:, :, :2] @ centre + matrices[:, :, 2]
    apart = np.linalg.norm(landed[mine][:, None] - landed[rivals][None], axis=-1)
    tipped = data[rivals][None] <= data[mine][:, None]  # the penalty decides between them
    held = mine[((apart <= tolerance * radius) & tipped).any(1)]
    out[held] = data[held]
    return out


def repair_data(costs: Array, members: NDArray[np.int64] | NDArray[np.bool_],
                relief: Array | None, cap: float, window: float, matrices: Array | None = None,
                points: Array | None = None, tolerance: float = -1.0, turn: float = -1.0
                ) -> Array:
    """A cluster's data cost under every label for the repair.

    Parameters
    ----------
    costs, members, relief, cap
        As :func:`cluster_data`.
    window, tolerance, turn
        As :func:`placed_data`.
    matrices : (L, 2, 3) float64, optional
        The labels' transforms.
    points : (k, 2) float64, optional
        The cluster's reference samples.

    Returns
    -------
    (L,) float64
        :func:`cluster_data`, the relief given only where :func:`placed_data` gives it (with
        ``matrices`` and ``points``; without them, to every label as ``relief`` says).
    """
    block = costs[members]
    data = block.sum(0)
    relieved = _relieved(block, data, relief, cap)
    if relief is None or matrices is None or points is None:
        return relieved
    return placed_data(data, relieved, relief, window, matrices, points, tolerance, turn)


def tree_repair(labels: NDArray[np.int64], costs: Array, matrices: Array,
                pairs: NDArray[np.int64], middle: Array, config: Config, points: Array,
                relief: Array | None = None) -> NDArray[np.int64]:
    """Relabel all clusters at once to keep every child joined to its parent (exact on a tree).

    Iterated conditional modes (:func:`repair_joints`) changes one cluster at a time and gets
    stuck where a chain must change together: a forearm and hand that both took the other
    arm's place keep their elbow closed, so neither can move back alone — moving the forearm
    would open the wrist, moving the hand would open it too. Over the cluster tree
    (:func:`cluster_tree`) the energy ``Σ data + repair_joint_weight · |child| · gap / cap``,
    summed over the child-parent joints, is minimised exactly by dynamic programming (min-sum
    from the leaves up, then the choices back down). Each cluster chooses among its
    ``repair_tree_options`` cheapest *different* ambiguous labels (within ``repair_ambiguity``
    per sample of its best, see :func:`_distinct`), its own label always included.

    Parameters
    ----------
    labels, costs, matrices, pairs, middle, config
        As :func:`repair_joints`.
    points : (n, 2) float64
        The reference samples.
    relief : (L,) float64, optional
        As :func:`repair_joints`.

    Returns
    -------
    (n,) int64
        The new labels (the input where nothing lowers the energy).
    """
    clusters = np.unique(labels)
    if clusters.size < 2 or pairs.size == 0:
        return labels
    cap = config.data_cost_cap
    parents = cluster_tree(labels, clusters, pairs)
    joints = cluster_joints(labels, pairs, middle, config.repair_contact_points)
    options, unary, sizes = [], [], []
    for a in clusters.tolist():
        members = labels == a
        size = int(members.sum())
        data = repair_data(costs, members, relief, cap, config.repair_ambiguity * size,
                           matrices, points[members], config.repair_mirror_place,
                           config.repair_mirror_turn)
        allowed = np.flatnonzero(data <= data.min() + config.repair_ambiguity * size)
        allowed = allowed[np.argsort(data[allowed], kind="stable")]
        allowed = _distinct(allowed, matrices, points[members].mean(0), config)
        allowed = allowed[: config.repair_tree_options]
        if a not in allowed:
            allowed = np.append(allowed, a)
        options.append(allowed)
        unary.append(data[allowed])
        sizes.append(size)
    order = depth_order(parents)
    total = [u.copy() for u in unary]  # subtree energy per option, filled from the leaves up
    choice: dict[int, NDArray[np.int64]] = {}  # child -> its best option per parent option
    for c in order[::-1].tolist():
        p = int(parents[c])
        if p < 0:
            continue
        contact = next((pts for b, pts in joints.get(int(clusters[c]), [])
                        if b == int(clusters[p])), None)
        if contact is None:
            pair = np.zeros((options[c].size, options[p].size))
        else:
            gap = pair_gaps(matrices, options[c], options[p], contact, cap)
            pair = config.repair_joint_weight * sizes[c] * gap / cap
        below = total[c][:, None] + pair  # (child options, parent options)
        choice[c] = np.argmin(below, axis=0)
        total[p] = total[p] + below.min(0)
    pick = np.zeros(clusters.size, dtype=np.int64)
    for c in order.tolist():
        p = int(parents[c])
        pick[c] = int(np.argmin(total[c])) if p < 0 else int(choice[c][pick[p]])
    new = np.array([options[c][pick[c]] for c in range(clusters.size)])
    return new[np.searchsorted(clusters, labels)]


@dataclasses.dataclass
class _Terms:
    """One cluster's repair terms that do not change while its samples stay the same.

    Attributes
    ----------
    own : int
        The cluster's label.
    members : (k,) int64
        The cluster's samples (ascending).
    data : (L,) float64
        Its data cost under every label.
    allowed : (L,) bool
        Its ambiguous alternatives (within ``repair_ambiguity`` per sample of the best) and
        its own label.
    rows : (A,) int64
        ``flatnonzero(allowed)``.
    gaps : dict
        Neighbour label -> (its contact points, the joint gaps of ``rows`` with it).
    hits : (A, k) int32 or None
        Sample of the other frame each label of ``rows`` matches each member to.
    """

    own: int
    members: NDArray[np.int64]
    data: Array
    allowed: NDArray[np.bool_]
    rows: NDArray[np.int64]
    gaps: dict[int, tuple[Array, Array]] = dataclasses.field(default_factory=dict)
    hits: NDArray[np.int32] | None = None

    @classmethod
    def of(cls, own: int, members: NDArray[np.int64], costs: Array, ambiguity: float,
           relief: Array | None = None, cap: float = np.inf, matrices: Array | None = None,
           points: Array | None = None, tolerance: float = -1.0, turn: float = -1.0
           ) -> _Terms:
        data = repair_data(costs, members, relief, cap, ambiguity * members.size, matrices,
                           points, tolerance, turn)  # (L,)
        allowed = data <= data.min() + ambiguity * members.size
        allowed[own] = True
        return cls(own, members, data, allowed, np.flatnonzero(allowed))

    def joint_gaps(self, matrices: Array, neighbours: list[tuple[int, Array]], cap: float
                   ) -> Array:
        """:func:`joint_gaps` of ``rows``, each neighbour's gaps kept while its contacts stay."""
        total = np.zeros(self.rows.size)
        for b, contact in neighbours:
            kept = self.gaps.get(b)
            if kept is None or not np.array_equal(kept[0], contact):
                kept = self.gaps[b] = (contact, pair_gaps(matrices, self.rows, np.array([b]),
                                                          contact, cap)[:, 0])
            total += kept[1]
        return total / max(1, len(neighbours))

    def taken(self, points: Array, matrices: Array, field: NearestField,
              owner: NDArray[np.int64], n_labels: int) -> Array:
        """:func:`_taken` of ``rows`` for the cluster (its matches are kept; only who claims
        them changes from sweep to sweep)."""
        if self.hits is None:
            mats = matrices[self.rows]
            moved = (np.einsum("lij,nj->lni", mats[:, :, :2], points[self.members])
                     + mats[:, None, :, 2])
            self.hits = field.sample[field.nearest(moved)[0]].astype(np.int32)
        who = owner[self.hits]
        out = np.zeros(n_labels)
        out[self.rows] = ((who != -1) & (who != self.own)).mean(1)
        return out


def repair_joints(
    labels: NDArray[np.int64],
    costs: Array,
    matrices: Array,
    pairs: NDArray[np.int64],
    middle: Array,
    config: Config,
    points: Array | None = None,
    field: NearestField | None = None,
    cancel=None,
    relief: Array | None = None,
) -> NDArray[np.int64]:
    """Re-label ambiguous clusters so that touching clusters stay joined (ICM over clusters).

    With ``points`` (the reference samples) and ``field`` (the deformed frame), a second term
    counts the share of the cluster's matches already claimed by *another* cluster, so two
    reference parts do not both take the same deformed part (the thesis's overlapping
    correspondences, chapter 6).

    Parameters
    ----------
    labels : (n,) int64
        Label (column of ``costs``) of each reference sample.
    costs : (n, L) float64
        Forward data costs of every label at every reference sample.
    matrices : (L, 2, 3) float64
        The labels' transforms (solver units).
    pairs, middle
        Reference contacts from :func:`contact_pairs`.
    config : Config
        ``repair_ambiguity``, ``repair_joint_weight``, ``repair_overlap_weight``,
        ``repair_sweeps``, ``data_cost_cap``.
    cancel : threading.Event or checkpoint, optional
        Checked (and progress reported) before every sweep.
    relief : (L,) float64, optional
        Data cost per sample included in ``costs`` that the repair leaves out
        (:func:`cluster_data`): the stages pass each mirrored label's ``mirror_penalty``
        (``Config.repair_mirror_penalty`` off), and each cluster takes it only where
        :func:`placed_data` says (``repair_mirror_turn``, ``repair_mirror_place``; with
        ``points``). The penalty makes exact ties go to rotations;
        between a mirror in the cluster's own place and a rotation in a look-alike's place,
        which is what the repair decides, it is no tie-break, and the joints are the judge
        (Kenney's zombie: with it, both arms were taken by their twins turned 160 degrees,
        shoulders 20 % of the diagonal open). Mirror against rotation in one place is
        decided after the last iteration, penalty included (``stages.prefer_rotations``).

    Returns
    -------
    (n,) int64
        The repaired labels.
    """
    labels = labels.copy()
    cap = config.data_cost_cap
    if config.repair_tree_options > 0 and points is not None:
        labels = tree_repair(labels, costs, matrices, pairs, middle, config, points, relief)
    # What a cluster's terms need is kept while its samples stay the same: a sweep ends at its
    # first change, and the next one meets the same clusters again (issue 16: 20 sweeps redid
    # every cluster's data sums, joint gaps and matches; the numbers are the same ones).
    cache: dict[int, _Terms] = {}
    for sweep in range(config.repair_sweeps):
        if checkpoint(cancel, sweep / max(1, config.repair_sweeps)):
            break  # cancelled: the caller sees it and drops the result
        changed = False
        joints = cluster_joints(labels, pairs, middle, config.repair_contact_points)
        owner = None
        if points is not None and field is not None:
            owner = claims(labels, points, matrices, field, config.repair_claim_radius)
        clusters, compact = np.unique(labels, return_inverse=True)
        sizes = np.bincount(compact.ravel())
        by_cluster = np.argsort(compact.ravel(), kind="stable")
        starts = np.concatenate([[0], np.cumsum(sizes)])
        for c in np.argsort(-sizes, kind="stable").tolist():  # largest first, ties by label
            a = int(clusters[c])
            members = by_cluster[starts[c]:starts[c + 1]]
            size = int(members.size)
            terms = cache.get(a)
            if terms is None or not np.array_equal(terms.members, members):
                terms = cache[a] = _Terms.of(
                    a, members, costs, config.repair_ambiguity, relief, cap, matrices,
                    None if points is None else points[members], config.repair_mirror_place,
                    config.repair_mirror_turn)
            rows = terms.rows
            if rows.size < 2:
                continue
            total = terms.data.copy()
            if a in joints:
                # Only the labels that may win are measured (most of the pool is not).
                gap = terms.joint_gaps(matrices, joints[a], cap)
                total[rows] += config.repair_joint_weight * size * gap / cap
            if config.repair_turn_weight > 0.0:
                # Between fits that are otherwise equal (a point-symmetric S fits itself turned
                # half a circle), prefer the smaller turn: keys rarely turn a part right round.
                turn = np.abs(np.arctan2(matrices[:, 1, 0], matrices[:, 0, 0])) / np.pi
                total += config.repair_turn_weight * size * turn
            if owner is not None and points is not None and field is not None:
                total += config.repair_overlap_weight * size * terms.taken(
                    points, matrices, field, owner, len(total))
            best = int(np.argmin(np.where(terms.allowed, total, np.inf)))
            if best != a and total[best] < total[a] - 1e-9:
                labels[members] = best
                changed = True
                break  # the joints changed: recompute them
        if not changed:
            break
    return labels
