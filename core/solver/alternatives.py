"""Extra candidate labels that keep a handle's joints: half-turns and turns about the joint.

Added to the pool at the end of each iteration (thesis 4.8 adds random labels; these are
targeted ones). The joint repair (:mod:`toonrig.core.solver.repair`) then weighs them.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..config import Config
from ..geometry import IDENTITY, Array, compose, invert, rigid
from .joints import depth_order, handle_tree, long_axes


def flipped(handles: Array, points: Array, labels: NDArray[np.int64],
            parents: NDArray[np.int64]) -> Array:
    """Each limb (a handle with a parent) turned half a circle about its cluster's centre.

    A limb outline is nearly symmetric end to end, so a handle and its half-turn fit the limb
    almost equally well; offering both lets the joints decide (``repair.py``) instead of the
    first match, which would swing the limb the wrong way round in every in-between. Roots
    (a torso) are left alone: all their children hold them the right way up, and a flipped
    root would turn the whole character round in the in-betweens.

    Returns
    -------
    (K, 2, 3) float64
        One per handle with a parent.
    """
    limbs = np.flatnonzero(parents >= 0)
    counts = np.bincount(labels, minlength=len(handles)).astype(np.float64)
    centre = np.zeros((len(handles), 2))
    np.add.at(centre, labels, points)
    centre /= np.maximum(counts, 1.0)[:, None]
    half_turn = rigid(np.full(limbs.size, np.pi), np.zeros((limbs.size, 2)), pivot=centre[limbs])
    return compose(handles[limbs], half_turn)


def tree(handles: Array, points: Array, labels: NDArray[np.int64], radius: float,
         config: Config, edges: NDArray[np.int64] | None = None
         ) -> tuple[NDArray[np.int64], Array]:
    """The current handle tree (parents, pivots) in solver units (see ``joints.handle_tree``;
    ``edges``: neighbour pairs always in contact), rooted by contacts whatever
    ``Config.tree_root`` says: the iterations' alternatives and the upright passes of
    ``stages.finish`` use this tree, only the final one follows ``tree_root`` (using it here
    too measured worse on the tuning split: docs/solver.md, session 13)."""
    return handle_tree(points, labels, len(handles), radius, handles, config.joint_min_turn,
                       config.tree_angle_scale, None, config.tree_gap_scale * radius, edges)


def kinematic(handles: Array, parents: NDArray[np.int64], pivots: Array,
              config: Config) -> Array:
    """Joint-keeping alternatives: each child handle turned about its joint with its parent.

    For every handle with a parent in the current tree, ``joint_angles`` transforms ``T_p ∘
    R(φ, J)`` (the parent's motion, then a turn by φ about their joint ``J``) over the full
    circle (fewer, but at least 8, when more than ``joint_budget`` would be made). A limb
    whose best local match lies elsewhere (a mirrored arm matching the other arm) then still
    has candidates that keep it on its own shoulder; the joint repair weighs them.

    Returns
    -------
    (K, 2, 3) float64
    """
    child = np.flatnonzero(parents >= 0)
    if child.size == 0:
        return np.zeros((0, 2, 3))
    # Many handles (a drawing of hundreds of loose strokes) share ``joint_budget`` turns, so the
    # pool, and the memory of every labelling, stays bounded.
    count = min(config.joint_angles, max(8, config.joint_budget // child.size))
    angles = np.linspace(-np.pi, np.pi, count, endpoint=False)
    turn = rigid(np.tile(angles, child.size), np.zeros((child.size * angles.size, 2)),
                 pivot=np.repeat(pivots[child], angles.size, axis=0))
    base = np.repeat(handles[parents[child]], angles.size, axis=0)
    return compose(base, turn)


def upright_roots(handles: Array, parents: NDArray[np.int64], points: Array,
                  labels: NDArray[np.int64], costs_of, tolerance: float) -> Array:
    """Undo needless half-turns of root handles.

    A root (a torso) often fits its place turned half a circle just as well (a rectangle, an
    oval), and nothing joins it to a parent to tell which. Both put it in the same place at
    t = 1, but a half-turned root spins the whole character round in every in-between. Each
    root whose half-turn about its cluster fits within ``tolerance`` data units per sample of
    its own fit, and turns less, takes the half-turn. Children keep their transforms (the pose
    at t = 1 is unchanged; only their motion relative to the root changes).

    Parameters
    ----------
    handles : (H, 2, 3) float64
    parents : (H,) int64
    points : (n, 2) float64
        Reference samples; ``labels`` (n,) their handles.
    costs_of : callable
        ``costs_of(matrices (k, 2, 3), rows) -> (len(rows), k)`` forward data costs.

    Returns
    -------
    (H, 2, 3) float64
    """
    out = handles.copy()
    for root in np.flatnonzero(parents < 0).tolist():
        rows = np.flatnonzero(labels == root)
        if rows.size == 0:
            continue
        centre = points[rows].mean(0)
        turned = compose(handles[root], rigid(np.pi, np.zeros(2), pivot=centre))
        both = np.stack([handles[root], turned])
        angle = np.arctan2(both[:, 1, 0], both[:, 0, 0])
        if np.linalg.det(handles[root, :, :2]) < 0.0:
            # A flipping root turns by θ - 2α in the in-betweens (α its long axis).
            axis = long_axes(points[rows], np.zeros(rows.size, np.int64), 1)[0]
            angle = angle - 2.0 * axis
        angle = np.abs(np.angle(np.exp(1j * angle)))
        if angle[1] >= angle[0]:
            continue
        cost = costs_of(both, rows).sum(0)
        if cost[1] <= cost[0] + tolerance * rows.size:
            out[root] = turned
    return out


def interpolated_turns(matrices: Array, axis: float) -> Array:
    """The turn (radians, in (-π, π]) the in-betweens give each of ``matrices`` (K, 2, 3):
    its rotation angle, or ``θ - 2α`` for a mirrored one (it turns, then flips across its long
    axis ``α``; see :func:`toonrig.core.interpolate.interpolate_handles`)."""
    angle = np.arctan2(matrices[:, 1, 0], matrices[:, 0, 0])
    mirrored = np.linalg.det(matrices[:, :, :2]) < 0.0
    angle = np.where(mirrored, angle - 2.0 * axis, angle)
    return np.angle(np.exp(1j * angle))


def joint_gaps(options: Array, parent: Array, child_points: Array, parent_points: Array,
               radius: float) -> Array:
    """How far each option ``(k, 2, 3)`` opens the child's joint with its parent ``(k,)``.

    The contacts are the child's samples ``child_points`` within ``radius`` of one of the
    parent's ``parent_points``; an option's gap is the least distance, over the contacts, between
    where it and the parent's transform put one (the joint is the contact the two motions keep
    together, as :func:`~.joints.handle_tree` picks pivots). No contact: zeros (no evidence).
    """
    if child_points.shape[0] == 0 or parent_points.shape[0] == 0:
        return np.zeros(options.shape[0])
    near = np.full(child_points.shape[0], np.inf)
    for lo in range(0, parent_points.shape[0], 512):  # bounded memory for big clusters
        d = np.linalg.norm(child_points[:, None] - parent_points[None, lo:lo + 512], axis=-1)
        near = np.minimum(near, d.min(1))
    contacts = child_points[near <= radius]
    if contacts.shape[0] == 0:
        return np.zeros(options.shape[0])
    held = contacts @ parent[:, :2].T + parent[:, 2]
    moved = np.einsum("kij,nj->kni", options[:, :, :2], contacts) + options[:, None, :, 2]
    return np.linalg.norm(moved - held[None], axis=-1).min(1)


def upright_children(handles: Array, parents: NDArray[np.int64], points: Array,
                     labels: NDArray[np.int64], costs_of, tolerance: float,
                     merge_tolerance: float = -1.0, radius: float = 0.0,
                     joint_slack: float = -1.0) -> Array:
    """Undo needless half-turns of child handles: the smaller turn relative to the parent.

    A capsule or oval limb fits its place turned half a circle about its centre just as well
    (end for end). Both cover the target at t = 1, but the half-turned one puts every point on
    the wrong end and swings the limb through a half circle in the in-betweens. An animator
    draws the smaller turn: parents first (:func:`~.joints.depth_order`), each child whose
    half-turn about its cluster fits within ``tolerance`` data units per sample of its own fit
    and turns less *relative to its (already settled) parent* takes the half-turn, as
    :func:`upright_roots` does for the roots.

    Parameters
    ----------
    handles : (H, 2, 3) float64
    parents : (H,) int64
        The handle tree (``-1``: root; roots are left to :func:`upright_roots`).
    points : (n, 2) float64
        Reference samples; ``labels`` (n,) their handles.
    costs_of : callable
        ``costs_of(matrices (k, 2, 3), rows) -> (len(rows), k)`` forward data costs.
    tolerance : float
    merge_tolerance : float
        A child that fits *another handle's* transform (its parent's, a neighbour's) within
        this many data units per sample of its own fit, and turns less that way, takes it
        (negative: never): a small handle that does not move relative to its neighbours (a
        face detail) moves with one of them instead of turning on its own.
    radius, joint_slack : float
        Coherence with the handle tree (``joint_slack`` negative: off). An option must keep
        the child's joint with its parent (:func:`joint_gaps`, contacts within ``radius``) no
        more than ``joint_slack * radius`` more open than the current transform does. A limb
        that really turned far (an arm raised from hanging to overhead) keeps its shoulder
        only the right way round: its half-turn, though a smaller turn relative to the torso,
        would put the shoulder at the hand's place, and is refused; a symmetric part that
        turns about its own centre (a ring, an oval eye, a wheel) keeps its contacts both
        ways, and takes the smaller turn.

    Returns
    -------
    (H, 2, 3) float64
    """
    out = handles.copy()
    for h in depth_order(parents).tolist():
        parent = int(parents[h])
        rows = np.flatnonzero(labels == h)
        if parent < 0 or rows.size == 0:
            continue
        centre = points[rows].mean(0)
        options = [out[h], compose(out[h], rigid(np.pi, np.zeros(2), pivot=centre))]
        slack = [0.0, tolerance]
        if merge_tolerance >= 0.0:  # move with a neighbour (the parent: no turn of its own)
            others = [k for k in range(len(out)) if k != h]
            options += [out[k] for k in others]
            slack += [merge_tolerance] * len(others)
        both = np.stack(options)
        axis = long_axes(points[rows], np.zeros(rows.size, np.int64), 1)[0]
        # a flipping ancestor (a mirrored handle) says little about which way is up
        base_h = parent
        while base_h >= 0 and np.linalg.det(out[base_h, :, :2]) < 0.0:
            base_h = int(parents[base_h])
        base = IDENTITY if base_h < 0 else invert(out[base_h])
        turn = np.abs(interpolated_turns(compose(base[None], both), axis))
        if turn[1:].min() >= turn[0]:
            continue
        cost = costs_of(both, rows).sum(0)
        allowed = cost <= cost[0] + np.asarray(slack) * rows.size
        if joint_slack >= 0.0:
            gaps = joint_gaps(both, out[parent], points[rows],
                              points[labels == parent], radius)
            allowed &= gaps <= gaps[0] + joint_slack * radius
        allowed[0] = True
        pick = int(np.flatnonzero(allowed)[np.argmin(turn[allowed])])
        if turn[pick] < turn[0]:
            out[h] = both[pick]
    return out


def other_places(costs: Array, matrices: Array, points: Array, solved: Array, config: Config
                 ) -> NDArray[np.int64]:
    """The best candidates that put a cluster somewhere else: *the other arm's place*.

    The solver ranks every initial candidate (Algorithm 3) by its data cost on the cluster
    (eq. 4.3); a limb with a symmetric twin (the other arm, the other leg) fits its twin's
    place almost as well as its own, and that is the ambiguity an animator most often has to
    undo. Greedily by mean cost, a candidate is taken when it carries the cluster's centroid
    farther than ``alternative_separation`` times the cluster's RMS radius from where the
    solved transform and every candidate taken so far carry it, and its mean cost is below
    ``alternative_cost`` times the cap; at most ``alternative_places``.

    Parameters
    ----------
    costs : (k, L) float64
        Data costs of the ``L`` candidates on the cluster's ``k`` reference samples.
    matrices : (L, 2, 3) float64
        The candidates (solver units).
    points : (k, 2) float64
        The cluster's reference samples (solver units).
    solved : (2, 3) float64
        The cluster's solved transform (solver units).

    Returns
    -------
    (P,) int64
        Indices into ``matrices``, best first (``P <= alternative_places``).
    """
    if points.shape[0] == 0 or matrices.shape[0] == 0:
        return np.zeros(0, np.int64)
    centre = points.mean(0)
    radius = max(float(np.sqrt(((points - centre) ** 2).sum(1).mean())), 1e-9)
    landed = matrices[:, :, :2] @ centre + matrices[:, :, 2]
    taken_at = [solved[:, :2] @ centre + solved[:, 2]]
    mean = costs.mean(0)
    out: list[int] = []
    for k in np.argsort(mean, kind="stable").tolist():
        if len(out) >= config.alternative_places:
            break
        if mean[k] > config.alternative_cost * config.data_cost_cap:
            break
        gap = np.linalg.norm(np.asarray(taken_at) - landed[k], axis=1).min()
        if gap > config.alternative_separation * radius:
            out.append(int(k))
            taken_at.append(landed[k])
    return np.asarray(out, dtype=np.int64)
