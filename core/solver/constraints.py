"""The animator's corrections as solver constraints (issue 13): small hooks called by the loop.

:func:`prepare` turns a :class:`~toonrig.core.corrections.Corrections` into sample indices and
solver-unit geometry once per solve; the loop then calls, at few points:

* :func:`with_candidates` — every pool gets the transforms fitted to the pins' point pairs
  (Kabsch over each pin and its nearest pins, Algorithm 3) and the locked transforms;
* :func:`pin_costs` — a pin adds ``pin_weight · max(0, |T_l a - b| - pin_tolerance)`` to the
  data cost (eq. 4.3) of the samples within ``pin_radius`` of it, in both directions, so the
  labellings strongly favour labels that carry the pinned point onto its partner;
* :func:`enforce_labels` — after the bidirectional labelling and its repairs: a locked group
  takes its locked label, a *together* group the label of least total data cost over its
  samples, the curves of an *apart* group distinct labels (least-cost assignment);
* :func:`keep_locked` — after the re-fit, a locked handle gets its transform back;
* :func:`override_tree` — *parent* corrections replace edges of the handle tree;
* :func:`report` — what the result does not satisfy, one line per correction, by name.

Every hook returns its input unchanged when there are no corrections (``active is None``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from ..config import Config
from ..corrections import Corrections, CurveRef, describe_curves, resolve_curves
from ..drawing import Drawing
from ..geometry import Array, apply, compose, invert, kabsch, kabsch_mirrored, rotation_angle
from ..sampling import Samples
from . import candidates as cand
from .scale import Normalization


@dataclass(frozen=True, eq=False)
class Group:
    """Resolved curves of one correction: their reference samples and a name for messages."""

    name: str
    samples: NDArray[np.int64]


@dataclass(frozen=True, eq=False)
class Active:
    """Corrections resolved against one solve's samples (solver units).

    Attributes
    ----------
    pin_ref, pin_def : (P, 2) float64
        Pinned points, reference and deformed.
    ref_site, ref_pin : (K,) int64
        Reference samples near a pin, and which pin.
    def_site, def_pin : (K',) int64
        Deformed samples near a pin, and which pin.
    pin_pool : Candidates
        Transforms fitted to the pins (added to every pool).
    pinned : tuple of (Group, (k,) int64)
        Each curve holding a pin's nearest reference sample: its samples and its pins.
    together : tuple of Group
    apart : tuple of (str, tuple of Group)
        Name and one group per curve of each *apart* correction.
    locks : tuple of (Group, (2, 3) float64, (2, 3) float64)
        Locked samples and their transform (solver units, root user space).
    parents : tuple of (Group, Group)
        Child and parent curves' samples.
    scale : float
        Solver units per root user unit.
    """

    pin_ref: Array
    pin_def: Array
    ref_site: NDArray[np.int64]
    ref_pin: NDArray[np.int64]
    def_site: NDArray[np.int64]
    def_pin: NDArray[np.int64]
    pin_pool: cand.Candidates
    pinned: tuple[tuple[Group, NDArray[np.int64]], ...]
    together: tuple[Group, ...]
    apart: tuple[tuple[str, tuple[Group, ...]], ...]
    locks: tuple[tuple[Group, Array, Array], ...]
    parents: tuple[tuple[Group, Group], ...]
    scale: float


def _samples_of(refs: tuple[CurveRef, ...], drawing: Drawing, samples: Samples, name: str
                ) -> Group:
    curves = resolve_curves(refs, drawing)
    return Group(name, np.flatnonzero(np.isin(samples.curve, curves)).astype(np.int64))


def _sites(points: Array, pins: Array, radius: float) -> tuple[NDArray[np.int64],
                                                                NDArray[np.int64]]:
    """Samples within ``radius`` of each pin (at least the nearest one): (sample, pin) pairs."""
    tree = cKDTree(points)
    site: list[int] = []
    pin: list[int] = []
    for k, near in enumerate(tree.query_ball_point(pins, radius)):
        near = near or [int(tree.query(pins[k])[1])]
        site += near
        pin += [k] * len(near)
    return np.asarray(site, np.int64), np.asarray(pin, np.int64)


def pin_transforms(pin_ref: Array, pin_def: Array, ref_tangent: Array, def_tangent: Array,
                   neighbours: int) -> Array:
    """Rigid (and mirrored) transforms fitted to the pins (solver units).

    For each pin: the two pair transforms of Algorithm 3 ({a, a + v} -> {b, b ± u}, the
    tangents of the nearest samples), and Kabsch over the pin and its 1 … ``neighbours``
    nearest pins (rigid and mirrored): three pins on one part give that part's motion.

    Returns
    -------
    (K, 2, 3) float64
    """
    out = []
    for a, b, v, u in zip(pin_ref, pin_def, ref_tangent, def_tangent, strict=True):
        for sign in (1.0, -1.0):
            out.append(kabsch(np.stack([a, a + v]), np.stack([b, b + sign * u])))
    if len(pin_ref) > 1 and neighbours > 0:
        k = min(neighbours, len(pin_ref) - 1) + 1
        _, near = cKDTree(pin_ref).query(pin_ref, k=k)
        for row in np.atleast_2d(near):
            for count in range(2, k + 1):
                idx = row[:count]
                out.append(kabsch(pin_ref[idx], pin_def[idx]))
                if count >= 3:
                    out.append(kabsch_mirrored(pin_ref[idx], pin_def[idx]))
    return np.asarray(out, dtype=np.float64).reshape(-1, 2, 3)


def transform_to_units(matrix: Array, norm: Normalization) -> Array:
    """A root-space transform acting in solver units (inverse of ``transforms_to_root``)."""
    m = np.asarray(matrix, dtype=np.float64)
    lin = m[:, :2]
    shift = norm.scale * (m[:, 2] + lin @ norm.origin - norm.origin)
    return np.concatenate([lin, shift[:, None]], axis=1)


def prepare(corrections: Corrections | None, reference: Drawing, ref_s: Samples,
            def_s: Samples, norm: Normalization, config: Config) -> Active | None:
    """Resolve ``corrections`` for one solve (``None`` when there are none).

    Raises
    ------
    CorrectionsError
        If a correction names a curve the reference drawing lacks.
    """
    if corrections is None or corrections.is_empty:
        return None
    p, q = norm.to_units(ref_s.xy), norm.to_units(def_s.xy)
    pin_ref = norm.to_units(np.array([k.ref for k in corrections.pins]).reshape(-1, 2))
    pin_def = norm.to_units(np.array([k.deformed for k in corrections.pins]).reshape(-1, 2))
    empty = np.zeros(0, np.int64)
    ref_site, ref_pin, def_site, def_pin = empty, empty, empty, empty
    pool = cand.from_matrices(np.zeros((0, 2, 3)))
    pinned: list[tuple[Group, NDArray[np.int64]]] = []
    if len(pin_ref):
        ref_site, ref_pin = _sites(p, pin_ref, config.pin_radius)
        def_site, def_pin = _sites(q, pin_def, config.pin_radius)
        near_ref = cKDTree(p).query(pin_ref)[1]
        near_def = cKDTree(q).query(pin_def)[1]
        pool = cand.from_matrices(pin_transforms(
            pin_ref, pin_def, ref_s.tangent[near_ref], def_s.tangent[near_def],
            config.pin_neighbours))
        pin_curve = ref_s.curve[near_ref]
        for c in np.unique(pin_curve).tolist():
            samples = np.flatnonzero(ref_s.curve == c).astype(np.int64)
            pinned.append((Group(f"curve {c}", samples),
                           np.flatnonzero(pin_curve == c).astype(np.int64)))
    together = tuple(_samples_of(g, reference, ref_s, f"together {k + 1} "
                                 f"({describe_curves(g)})")
                     for k, g in enumerate(corrections.together))
    apart = tuple((f"apart {k + 1} ({describe_curves(g)})",
                   tuple(_samples_of((c,), reference, ref_s, str(c)) for c in g))
                  for k, g in enumerate(corrections.apart))
    locks = []
    for k, lock in enumerate(corrections.lock):
        if lock.matrix is None:
            continue  # nothing to keep: reported by ``report``
        group = _samples_of(lock.curves, reference, ref_s,
                            f"lock {k + 1} ({describe_curves(lock.curves)})")
        root = np.array(lock.matrix, dtype=np.float64)
        locks.append((group, transform_to_units(root, norm), root))
    parents = tuple((_samples_of((c,), reference, ref_s, f"parent {c} -> {pa}"),
                     _samples_of((pa,), reference, ref_s, str(pa)))
                    for c, pa in corrections.parent)
    return Active(pin_ref, pin_def, ref_site, ref_pin, def_site, def_pin, pool, tuple(pinned),
                  together,
                  apart, tuple(locks), parents, norm.scale)


def with_candidates(pool: cand.Candidates, active: Active | None) -> cand.Candidates:
    """``pool`` plus the pins' and locks' transforms (at its end)."""
    if active is None:
        return pool
    extra = [active.pin_pool]
    if active.locks:
        extra.append(cand.from_matrices(np.stack([m for _, m, _ in active.locks])))
    return cand.concat([pool, *extra])


def pin_costs(costs: Array, labels: cand.Candidates, active: Active | None, reverse: bool,
              config: Config) -> Array:
    """Data costs ``(N, L)`` plus the pins' penalty on the samples near each pin.

    ``labels`` are the labelling's transforms (the inverse pool when ``reverse``: the sites are
    then the deformed samples and a pin is read from its deformed end).
    """
    if active is None or not len(active.pin_ref):
        return costs
    site, pin = (active.def_site, active.def_pin) if reverse else (active.ref_site,
                                                                    active.ref_pin)
    src, dst = (active.pin_def, active.pin_ref) if reverse else (active.pin_ref, active.pin_def)
    mats = labels.matrices()  # (L, 2, 3)
    moved = np.einsum("lij,pj->pli", mats[:, :, :2], src) + mats[None, :, :, 2]  # (P, L, 2)
    miss = np.linalg.norm(moved - dst[:, None, :], axis=2)
    penalty = config.pin_weight * np.clip(miss - config.pin_tolerance, 0.0,
                                          config.data_cost_cap)
    out = costs.copy()
    np.add.at(out, site, penalty[pin])
    return out


def cost_hook(active: Active | None, config: Config
              ) -> Callable[[Array, cand.Candidates, bool, Any], Array | None] | None:
    """:func:`pin_costs` as the ``adjust`` hook of ``stages.unidirectional`` (``None``
    without pins)."""
    if active is None or not len(active.pin_ref):
        return None

    def adjust(costs: Array, labels: cand.Candidates, reverse: bool, cancel: Any = None
               ) -> Array:
        return pin_costs(costs, labels, active, reverse, config)

    return adjust


def _lock_label(pool: cand.Candidates, matrix: Array) -> int:
    return int(np.argmin(np.abs(pool.matrices() - matrix).sum((1, 2))))


def enforce_labels(ref_ids: NDArray[np.int64], d_fwd: Array, pool: cand.Candidates,
                   active: Active | None, config: Config) -> NDArray[np.int64]:
    """Reference labels (pool indices) that obey the locks, pins, *together* and *apart*.

    In that order of precedence: a locked group takes its locked label; each curve holding a
    pin takes, among the labels that carry all its pins within ``pin_tolerance``, the one of
    least data cost over the curve (pins count by curve, as the clusters do); a *together*
    group takes the label most of its locked or pinned samples have, else most of its
    samples; the curves of an *apart* group then get distinct labels (least total cost).

    Parameters
    ----------
    ref_ids : (n,) int64
        Label of each reference sample (index into ``pool``).
    d_fwd : (n, L) float64
        Forward data costs over ``pool`` (pins included).
    """
    if active is None:
        return ref_ids
    out = ref_ids.copy()
    locked = np.zeros(out.size, dtype=bool)
    for group, matrix, _ in active.locks:
        out[group.samples] = _lock_label(pool, matrix)
        locked[group.samples] = True
    if active.pinned:
        mats = pool.matrices()
        moved = np.einsum("lij,pj->pli", mats[:, :, :2], active.pin_ref) + mats[None, :, :, 2]
        miss = np.linalg.norm(moved - active.pin_def[:, None, :], axis=2)  # (P, L)
        for group, pins in active.pinned:
            if locked[group.samples].any():
                continue
            cost = d_fwd[group.samples].sum(0)
            fits = (miss[pins] <= config.pin_tolerance).all(0)
            if fits.any():
                cost = np.where(fits, cost, np.inf)
            out[group.samples] = int(np.argmin(cost))
            locked[group.samples] = True
    for group in active.together:
        if group.samples.size == 0:
            continue
        held = group.samples[locked[group.samples]]
        # The label most of the group (or of its locked / pinned part) already has: merging
        # is "these curves move with the handle most of them follow". (The label of least
        # summed cost over the whole pool picked a wrong one on Kenney's mirrored hand.)
        label = int(np.bincount(out[held if held.size else group.samples]).argmax())
        out[group.samples] = label
    for _, groups in active.apart:
        parts = tuple(g for g in groups if g.samples.size)
        majors = [int(np.bincount(out[g.samples]).argmax()) for g in parts]
        if len(set(majors)) == len(majors):
            continue
        cost = np.stack([d_fwd[g.samples].sum(0) for g in parts])  # (k, L)
        from scipy.optimize import linear_sum_assignment  # local: scipy.optimize is slow to import

        rows, cols = linear_sum_assignment(cost)
        for r, c in zip(rows.tolist(), cols.tolist(), strict=True):
            out[parts[r].samples] = c
    return out


def keep_locked(handles: Array, ref_ids: NDArray[np.int64], active: Active | None) -> Array:
    """Handles ``(H, 2, 3)`` (solver units) with each locked one's transform put back."""
    if active is None or not active.locks:
        return handles
    out = handles.copy()
    for group, matrix, _ in active.locks:
        if group.samples.size:
            out[int(np.bincount(ref_ids[group.samples]).argmax())] = matrix
    return out


def keep_pinned(handles: Array, solved: Array, ref_ids: NDArray[np.int64],
                active: Active | None) -> Array:
    """Handles ``(H, 2, 3)`` with every handle that holds a pinned reference sample put back
    to its ``solved`` transform (both solver units): the finishing half-turns and merges
    (``upright_roots``, ``upright_children``) choose between look-alike fits by the data
    alone, so they must not undo a fit the animator asked for with a pin."""
    if active is None or active.ref_site.size == 0:
        return handles
    out = handles.copy()
    held = np.unique(ref_ids[active.ref_site])
    out[held] = solved[held]
    return out


def _handle(group: Group, labels: NDArray[np.int64]) -> int:
    return int(np.bincount(labels[group.samples]).argmax()) if group.samples.size else -1


def override_tree(parents: NDArray[np.int64], pivots: Array,
                  pairs: tuple[tuple[Group, Group], ...], xy: Array, labels: NDArray[np.int64],
                  handles: Array, radius: float) -> tuple[NDArray[np.int64], Array]:
    """Apply the *parent* corrections to the handle tree (root user space).

    ``pairs`` are ``Active.parents``: (child curves, parent curves) samples. A child takes
    its new parent and pivots where the two clusters touch (the contact point
    their relative motion moves least, or the closest pair of samples if they do not touch).
    If the new parent hung below the child, the path between them turns round: the handle
    just below the child on it becomes a root. A correction that would hang a handle from
    itself is left out (``report`` names it).
    """
    if not pairs:
        return parents, pivots
    parents, pivots = parents.copy(), pivots.copy()
    changed: list[int] = []
    for child_g, parent_g in pairs:
        child, parent = _handle(child_g, labels), _handle(parent_g, labels)
        if child < 0 or parent < 0 or child == parent:
            continue
        k = parent
        while parents[k] >= 0 and parents[k] != child:
            k = int(parents[k])
        if parents[k] == child:  # the parent hangs below the child: turn the path round
            parents[k] = -1
            pivots[k] = xy[labels == k].mean(0)
        parents[child] = parent
        changed.append(child)
    for child in changed:
        if parents[child] >= 0:  # (a cycle of parent corrections turned this one into a root)
            pivots[child] = _joint_point(xy, labels, child, int(parents[child]), handles,
                                         radius)
    return parents, pivots


def _joint_point(xy: Array, labels: NDArray[np.int64], child: int, parent: int,
                 handles: Array, radius: float) -> Array:
    a, b = xy[labels == child], xy[labels == parent]
    dist, idx = cKDTree(b).query(a)
    close = dist <= max(radius, float(dist.min()))
    mids = 0.5 * (a[close] + b[idx[close]])
    relative = compose(invert(handles[parent]), handles[child])
    if abs(float(rotation_angle(relative))) < 1e-6:
        return mids.mean(0)
    moved = np.linalg.norm(apply(relative, mids) - mids, axis=1)
    return mids[int(np.argmin(moved))]


def report(active: Active | None, corrections: Corrections | None, ref_xy: Array,
           labels: NDArray[np.int64], handles: Array, parents: NDArray[np.int64] | None,
           config: Config) -> tuple[str, ...]:
    """One line per correction the solved result does not satisfy (root user space).

    Parameters
    ----------
    ref_xy : (n, 2) float64
        Reference samples.
    labels : (n,) int64
        Final handle per reference sample.
    handles : (H, 2, 3) float64
        Final transforms.
    parents : (H,) int64 or None
        Final handle tree.
    """
    if corrections is None or corrections.is_empty:
        return ()
    out: list[str] = []
    for k, lock in enumerate(corrections.lock):
        if lock.matrix is None:
            out.append(f"lock {k + 1} ({describe_curves(lock.curves)}): no transform to keep "
                       "(give a matrix, or re-solve a rig with --from)")
    if active is None:
        return tuple(out)
    tol = config.pin_tolerance / active.scale
    tree = cKDTree(ref_xy)
    for k, pin in enumerate(corrections.pins):
        h = int(labels[tree.query(pin.ref)[1]])
        miss = float(np.linalg.norm(apply(handles[h], np.array(pin.ref)) - pin.deformed))
        if miss > tol:
            out.append(f"pin {k + 1} ({pin.ref[0]:.4g}, {pin.ref[1]:.4g} -> "
                       f"{pin.deformed[0]:.4g}, {pin.deformed[1]:.4g}): the solved part "
                       f"lands {miss:.3g} away")
    for group in active.together:
        count = np.unique(labels[group.samples]).size
        if count > 1:
            out.append(f"{group.name}: split over {count} handles")
    for name, groups in active.apart:
        majors = [_handle(g, labels) for g in groups if g.samples.size]
        if len(set(majors)) < len(majors):
            out.append(f"{name}: curves share a handle")
    for group, _, root in active.locks:
        h = _handle(group, labels)
        if h < 0 or np.unique(labels[group.samples]).size > 1:
            out.append(f"{group.name}: its curves are in more than one handle")
        elif not np.allclose(handles[h], root, atol=1e-6 * max(1.0, float(np.abs(root).max()))):
            out.append(f"{group.name}: another lock changed its transform")
    for child_g, parent_g in active.parents:
        child, parent = _handle(child_g, labels), _handle(parent_g, labels)
        if child == parent:
            out.append(f"{child_g.name}: both curves are in one handle")
        elif parents is None or parents[child] != parent:
            out.append(f"{child_g.name}: not kept in the handle tree")
    return tuple(out)
