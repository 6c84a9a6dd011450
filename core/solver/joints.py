"""Handle hierarchy: which handle hangs from which, and where they join.

The thesis interpolates every handle on its own (Algorithm 5), and DESIGN step 13 turns each
about its cluster's centroid. For an articulated character that makes a forearm slide along a
straight line between its keys instead of swinging about the elbow, so the joint region is
squeezed mid-way. toonrig instead finds a tree of handles — the cluster touching the most
others is the root, and each other handle hangs from the neighbour it touches most (a maximum
spanning tree of the contact counts) — and pivots a child handle at its joint, the centre of
its contact with its parent. :func:`toonrig.core.interpolate.interpolate_handles` then
interpolates each child relative to its parent (forward kinematics), so joints stay attached
at every in-between.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from ..geometry import Array, apply, compose, invert, rotation_angle


def handle_tree(xy: Array, labels: NDArray[np.int64], n_handles: int, radius: float,
                transforms: Array | None = None, min_turn: float = 0.0,
                angle_scale: float = 0.0, mirror_turn: float | None = None,
                gap_scale: float = 0.0, edges: NDArray[np.int64] | None = None,
                max_gap: float | None = None, motion: Array | None = None,
                motion_first: bool = False) -> tuple[NDArray[np.int64], Array]:
    """Parents and pivots of the handles from their reference clusters.

    Parameters
    ----------
    xy : (N, 2) float64
        Reference samples.
    labels : (N,) int64
        Handle of each sample (``0 .. n_handles - 1``).
    n_handles : int
        Number of handles ``H``.
    radius : float
        Samples of two clusters closer than this are in contact (same units as ``xy``).
    transforms : (H, 2, 3) float64, optional
        The handles' transforms. A child then pivots at the contact point its motion
        *relative to its parent* moves least — the true joint of a limb, even where it overlaps
        its parent along its length (an upper arm drawn over the torso's side) — provided the
        relative rotation exceeds ``min_turn`` radians; otherwise at the contacts' centre.
    min_turn : float
        See ``transforms``.
    angle_scale : float
        With ``transforms``, a contact between two handles counts ``exp(-|Δθ| / angle_scale)``
        times, ``Δθ`` their relative rotation: handles hang from the neighbour they move with.
    mirror_turn : float, optional
        ``Δθ`` of two handles whose relative motion is mirrored (default: its rotation angle).
    gap_scale : float
        With ``transforms``, a contact between two handles also counts ``exp(-g / gap_scale)``
        times, ``g`` the least distance their two motions put one of their contact points
        apart (0: off): a joint is a contact that holds in both keys (a shoulder), not one that
        opens (a hand that rested on a hip).
    edges : (E, 2) int64, optional
        Neighbour pairs of samples (eq. 4.5's graph) that are in contact whatever their
        distance: two handles meeting inside one curve, where consecutive samples lie
        farther apart than ``radius``.
    max_gap : float, optional
        With ``gap_scale``, two handles whose motions put every contact point farther apart
        than this are not joined at all (the child becomes a root): a handle solved in the
        wrong place (a look-alike's) then carries no correctly solved neighbour through the
        in-betweens, as it would as their parent.
    motion : (H,) float64, optional
        How far each handle moves its samples between the keys: of the handles touching the
        most others, the root is then the one that moves least (:func:`spanning_tree`).
    motion_first : bool
        With ``motion``, the root is the handle with the least motion per neighbour it touches
        (``motion / degree``), whatever the others touch.

    Returns
    -------
    parents : (H,) int64
        Parent handle of each handle, ``-1`` for a root (in each group of touching clusters,
        the one touching the most others).
    pivots : (H, 2) float64
        The joint with the parent for a child handle; for a root, the cluster's centroid, or
        with ``transforms`` and a turn over ``min_turn``, its sample that its motion moves least.
    """
    sizes = np.bincount(labels, minlength=n_handles).astype(np.float64)
    centroid = np.zeros((n_handles, 2))
    np.add.at(centroid, labels, xy)
    centroid /= np.maximum(sizes, 1.0)[:, None]
    contact = np.zeros((n_handles, n_handles))
    middle = np.zeros((n_handles, n_handles, 2))
    la = lb = np.zeros(0, np.int64)
    mid = np.zeros((0, 2))
    if xy.shape[0] > 1 and n_handles > 1:
        pairs = cKDTree(xy).query_pairs(radius, output_type="ndarray")
        if edges is not None and len(edges):
            pairs = merge_pairs(pairs, edges, xy.shape[0])
        if pairs.size:
            la, lb = labels[pairs[:, 0]], labels[pairs[:, 1]]
            cross = la != lb
            la, lb, pairs = la[cross], lb[cross], pairs[cross]
            mid = 0.5 * (xy[pairs[:, 0]] + xy[pairs[:, 1]])
            contact = symmetric_sums(la, lb, np.ones(la.size), n_handles)
            middle = np.stack([symmetric_sums(la, lb, mid[:, k], n_handles) for k in (0, 1)],
                              -1)
    if transforms is not None and angle_scale > 0.0:
        # Prefer to hang a handle from the neighbour it moves with (a head from the torso it
        # barely turns against, not from the arm drawn over its chin).
        relative = compose(invert(transforms)[:, None], transforms[None, :])
        # With ``mirror_turn``, a mirrored relative motion (one of the two flips between the
        # keys) counts as that much turn: the interpolation cannot follow a flipping parent.
        turn = np.abs(rotation_angle(relative))
        if mirror_turn is not None:
            turn = np.where(np.linalg.det(relative[..., :2]) < 0.0, mirror_turn, turn)
        weight = contact * np.exp(-turn / angle_scale)
    else:
        weight = contact
    if transforms is not None and gap_scale > 0.0 and la.size:
        apart = np.linalg.norm(np.einsum("kij,kj->ki", transforms[la, :, :2], mid)
                               + transforms[la, :, 2]
                               - np.einsum("kij,kj->ki", transforms[lb, :, :2], mid)
                               - transforms[lb, :, 2], axis=1)
        gap = symmetric_minima(la, lb, apart, n_handles)
        weight = weight * np.exp(-np.where(np.isfinite(gap), gap, 0.0) / gap_scale)
        if max_gap is not None:  # a contact the two motions tear this far apart is no joint
            weight = np.where(np.isfinite(gap) & (gap > max_gap), 0.0, weight)
    parents = spanning_tree(weight, sizes, motion, motion_first)
    pivots = centroid.copy()
    for child in np.flatnonzero(parents >= 0).tolist():
        parent = int(parents[child])
        pivots[child] = middle[child, parent] / contact[child, parent]
        if transforms is not None:
            pivots[child] = _joint(transforms, parent, child, la, lb, mid, pivots[child],
                                   min_turn)
    if transforms is not None:
        for root in np.flatnonzero(parents < 0).tolist():
            pivots[root] = _anchor(transforms[root], xy[labels == root], pivots[root], min_turn)
        # A handle that flips (relative to its parent) turns over about its long axis through
        # its pivot: keep the pivot on that axis, or the part would jump sideways at the flip.
        relative = relative_motions(transforms, parents)
        flips = np.flatnonzero(np.linalg.det(relative[:, :, :2]) < 0.0)
        if flips.size:
            axes = long_axes(xy, labels, n_handles)
            along = np.stack([np.cos(axes[flips]), np.sin(axes[flips])], 1)
            offset = pivots[flips] - centroid[flips]
            pivots[flips] = centroid[flips] + (offset * along).sum(1, keepdims=True) * along
    return parents, pivots


def merge_pairs(pairs: NDArray[np.int64], edges: NDArray[np.int64], n: int
                ) -> NDArray[np.int64]:
    """The distinct sample pairs of ``pairs`` and ``edges`` (each ``(k, 2)``, indices below
    ``n``), as sorted rows in lexicographic order: ``np.unique(np.sort(..., axis=1), axis=0)``
    by one packed integer per row, many times faster on a dense drawing's millions of
    contacts (boy.svg: 2 M within the contact radius)."""
    both = np.sort(np.concatenate([pairs.reshape(-1, 2), edges]), axis=1).astype(np.int64)
    packed = np.sort(both[:, 0] * n + both[:, 1])
    # Distinct by sorting: numpy 2.4's np.unique of a plain 1-D array hashes, 6 s for 4 M
    # integers here against 0.1 s for the sort.
    packed = packed[np.concatenate([[True], packed[1:] != packed[:-1]])]
    return np.stack([packed // n, packed % n], 1)


def symmetric_sums(a: NDArray[np.int64], b: NDArray[np.int64], values: Array, n: int
                   ) -> Array:
    """``(n, n)`` table with ``values[k]`` added at ``[a[k], b[k]]`` and at ``[b[k], a[k]]``:
    ``np.add.at`` at both, in the same order (so the same float sums), by one ``np.bincount``
    (``np.add.at`` took seconds on a dense drawing's millions of contacts)."""
    flat = np.concatenate([a * n + b, b * n + a])
    out = np.bincount(flat, np.concatenate([values, values]), minlength=n * n)
    return np.asarray(out, dtype=np.float64).reshape(n, n)


def free_from_mirrors(transforms: Array, parents: NDArray[np.int64]) -> NDArray[np.int64]:
    """Parents with every *turning* handle unhooked from a *flipping* parent.

    A handle drawn by a rotation (``det > 0``) under a mirrored parent (``det < 0``) moves,
    relative to that parent, by a mirror: the in-betweens then turn it over with the parent
    and back again, and at ``t = ½`` it swings through wherever the two flips put it (soft
    cases ``kid#102``, ``plant#101``: a leg correct at ``t = 1`` was 57 % of the diagonal off
    at ``t = ½``, hanging from a wrongly mirrored body). Such a handle becomes a root turning
    about its pivot (its joint with the former parent), its own children staying with it. A
    mirrored handle under a turning parent (a Kenney arm drawn flipped on the torso) keeps its
    parent, and so does a mirrored handle under a mirrored one (relative motion a rotation).

    Parameters
    ----------
    transforms : (H, 2, 3) float64
    parents : (H,) int64

    Returns
    -------
    (H,) int64
    """
    det = np.linalg.det(np.asarray(transforms)[:, :, :2])
    out = np.array(parents, dtype=np.int64, copy=True)
    child = np.flatnonzero(out >= 0)
    unhook = child[(det[child] > 0.0) & (det[out[child]] < 0.0)]
    out[unhook] = -1
    return out


def symmetric_minima(a: NDArray[np.int64], b: NDArray[np.int64], values: Array, n: int
                     ) -> Array:
    """``(n, n)`` table of the least ``values[k]`` at ``[a[k], b[k]]`` and ``[b[k], a[k]]``
    (``inf`` where none): ``np.minimum.at`` at both, by one sort and ``reduceat``."""
    out = np.full(n * n, np.inf)
    if a.size:
        key = np.minimum(a, b) * n + np.maximum(a, b)  # one entry per unordered pair
        order = np.argsort(key)  # any order: a minimum does not depend on it
        ranked = key[order]
        start = np.flatnonzero(np.concatenate([[True], ranked[1:] != ranked[:-1]]))
        out[ranked[start]] = np.minimum.reduceat(values[order], start)
    table = out.reshape(n, n)
    return np.minimum(table, table.T)


def spanning_tree(contact: Array, sizes: Array, motion: Array | None = None,
                  motion_first: bool = False) -> NDArray[np.int64]:
    """Parents of a maximum spanning forest of the contact weights (Prim's algorithm).

    Without ``motion``, the root of each group of touching clusters is the one touching the
    most others (a torso touches head, arms and legs; a long-haired head is bigger but touches
    fewer), then the one with the most contact, then the biggest.

    Parameters
    ----------
    contact : (H, H) float64
        Symmetric non-negative contact weights between clusters.
    sizes : (H,) float64
        Cluster sizes (the last tie-break).
    motion : (H,) float64, optional
        How far each cluster moves: if given, of the clusters touching the most others the
        root is the one moving least (the others swing from it).
    motion_first : bool
        With ``motion``, the root is the cluster with the least motion per neighbour (its
        motion over the clusters it touches), the rules above breaking ties.

    Returns
    -------
    (H,) int64
        Parent of each cluster, ``-1`` for roots.
    """
    n = contact.shape[0]
    parents = np.full(n, -1, dtype=np.int64)
    placed = np.zeros(n, dtype=bool)
    degree = (contact > 0).sum(1)
    total = contact.sum(1)
    if motion is None:
        rank = sorted(range(n), key=lambda h: (-degree[h], -total[h], -sizes[h], h))
    elif motion_first:
        rank = sorted(range(n), key=lambda h: (motion[h] / max(int(degree[h]), 1), -degree[h],
                                               -total[h], -sizes[h], h))
    else:
        rank = sorted(range(n), key=lambda h: (-degree[h], motion[h], -total[h], -sizes[h], h))
    while not placed.all():
        root = int(next(h for h in rank if not placed[h]))
        placed[root] = True
        while True:
            links = np.where(placed[:, None] & ~placed[None, :], contact, 0.0)
            if links.max(initial=0.0) <= 0.0:
                break
            parent, child = np.unravel_index(int(np.argmax(links)), links.shape)
            parents[child] = parent
            placed[child] = True
    return parents


def _anchor(transform: Array, points: Array, centre: Array, min_turn: float) -> Array:
    """A root's pivot: its sample that its motion moves least (where a turning part is held,
    like an arm turning at the shoulder), or its centre when it hardly turns."""
    if points.shape[0] == 0 or abs(float(rotation_angle(transform))) < min_turn:
        return centre
    moved = np.linalg.norm(apply(transform, points) - points, axis=1)
    return points[int(np.argmin(moved))]


def _joint(transforms: Array, parent: int, child: int, la: NDArray[np.int64],
           lb: NDArray[np.int64], mid: Array, centre: Array, min_turn: float) -> Array:
    """The contact point between two handles that their relative motion moves least."""
    relative = compose(invert(transforms[parent]), transforms[child])
    if abs(float(rotation_angle(relative))) < min_turn:
        return centre
    pick = ((la == parent) & (lb == child)) | ((la == child) & (lb == parent))
    points = mid[pick]
    if points.shape[0] == 0:
        return centre
    moved = np.linalg.norm(apply(relative, points) - points, axis=1)
    return points[int(np.argmin(moved))]


def handle_motion(transforms: Array, labels: NDArray[np.int64], xy: Array) -> Array:
    """Mean distance ``(H,)`` each handle moves its own samples between the keys.

    Parameters
    ----------
    transforms : (H, 2, 3) float64
    labels : (N,) int64
        Handle of each sample.
    xy : (N, 2) float64
        The samples (the transforms' space).
    """
    h = transforms[labels]
    moved = np.einsum("nij,nj->ni", h[:, :, :2], xy) + h[:, :, 2]
    count = np.bincount(labels, minlength=transforms.shape[0])
    return (np.bincount(labels, np.linalg.norm(moved - xy, axis=1),
                        minlength=transforms.shape[0]) / np.maximum(count, 1))


def relative_motions(transforms: Array, parents: NDArray[np.int64]) -> Array:
    """Each handle's motion relative to its parent, ``T_p⁻¹ T_h`` (a root's own motion).

    Parameters
    ----------
    transforms : (H, 2, 3) float64
    parents : (H,) int64
        ``-1`` for a root.

    Returns
    -------
    (H, 2, 3) float64
    """
    relative = np.array(transforms, dtype=np.float64, copy=True)
    child = parents >= 0
    relative[child] = compose(invert(relative[parents[child]]), relative[child])
    return relative


def long_axes(xy: Array, labels: NDArray[np.int64], n_handles: int) -> Array:
    """Angle (radians) of the long axis of each handle's reference cluster.

    A handle that flips between the keys (a mirrored transform) turns over about this axis
    through its pivot, as an arm turns over about its length (see
    :func:`toonrig.core.interpolate.interpolate_handles`).

    Parameters
    ----------
    xy : (N, 2) float64
        Reference samples; ``labels`` (N,) their handles.

    Returns
    -------
    (H,) float64
        0 for a handle with fewer than two samples.
    """
    out = np.zeros(n_handles)
    for h in range(n_handles):
        points = xy[labels == h]
        if points.shape[0] < 2:
            continue
        direction = np.linalg.svd(points - points.mean(0), full_matrices=False)[2][0]
        out[h] = float(np.arctan2(direction[1], direction[0]))
    return out


def depth_order(parents: NDArray[np.int64]) -> NDArray[np.int64]:
    """Handles ordered so that every parent comes before its children."""
    depth = np.zeros(parents.size, dtype=np.int64)
    for h in range(parents.size):
        k, d = h, 0
        while parents[k] >= 0 and d <= parents.size:
            k, d = int(parents[k]), d + 1
        depth[h] = d
    return np.argsort(depth, kind="stable")


def descendants(parents: NDArray[np.int64], handle: int) -> list[int]:
    """``handle`` and every handle below it in the tree, parents first."""
    out = [handle]
    for h in depth_order(parents).tolist():
        if h != handle and parents[h] >= 0 and int(parents[h]) in out:
            out.append(h)
    return out
