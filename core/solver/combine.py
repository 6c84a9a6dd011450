"""One set of handles over many keys (issue 14): combine the pairwise labellings of the reference.

Each key ``k`` (1 … N-1) was solved against the reference on its own (:func:`.loop.iter_solve`),
which labels every reference sample with one of *that* pair's handles. A part that moves in any
key must be its own handle, so the labellings are intersected (two samples share a fragment
only if they share a handle in every key), then tidied:

1. a fragment smaller than ``key_min_fragment`` samples joins the touching fragment whose
   motions fit it best (slivers where two keys put a boundary one curve apart);
2. touching fragments are merged greedily, cheapest first, while one rigid motion per key
   fitted to their union moves *each* of the two within ``key_merge_tolerance`` (RMS, units)
   of how well it fits alone, in every key (parts that one pair split for no reason become one
   handle again; a head turned in one key only stays its own handle);
3. every handle gets one rigid transform per key, fitted (Kabsch, Algorithm 3, then a few ICP
   rounds onto the key's curves) to the samples the pairwise solve matched them with; mirrored
   when most of the handle's samples were mirrored in that pair.

Distances are in the solver's units (reference diagonal ``Config.scale_size``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.spatial import cKDTree

from ..config import Config
from ..drawing import Drawing
from ..geometry import Array, apply, bezier_points, kabsch, kabsch_mirrored
from .result import SolveResult
from .scale import shared_normalization

IntArray = NDArray[np.int64]
#: Points per curve of the dense cloud a key's curves are measured against.
_DENSE = 64


@dataclass(frozen=True, eq=False)
class KeyCloud:
    """A key's curves as a dense point cloud (units) for distances to them."""

    tree: cKDTree
    points: Array


def key_cloud(drawing: Drawing, scale: float) -> KeyCloud:
    """Dense points on ``drawing``'s curves, scaled to units by ``scale``."""
    if drawing.n_curves == 0:
        points = np.zeros((1, 2))
    else:
        t = np.broadcast_to(np.linspace(0.0, 1.0, _DENSE), (drawing.n_curves, _DENSE))
        points = bezier_points(drawing.curves, t).reshape(-1, 2) * scale
    return KeyCloud(cKDTree(points), points)


def fit_share(result: SolveResult, cloud: KeyCloud, scale: float, distance: float) -> float:
    """How plausible a key is as a pose of the reference, 0 … 1 (1: a perfect pose).

    The smaller of two shares: of the reference samples that the pairwise handles put within
    ``distance`` (units) of the key's curves, and of the key's samples that have a moved
    reference sample within ``distance``. With a handle per cluster the solver can lay parts
    of any drawing onto some curves of another (a stick figure over a fish covers 74 % of it),
    but it cannot cover the other drawing too (46 %); a real pose covers both (≈ 100 %).
    """
    if len(result.ref_samples) == 0 or result.n_handles == 0 or len(result.def_samples) == 0:
        return 0.0
    labels = np.clip(result.ref_labels, 0, result.n_handles - 1)
    moved = apply(result.handles[labels], result.ref_samples.xy) * scale
    gap, _ = cloud.tree.query(moved)
    back, _ = cKDTree(moved).query(result.def_samples.xy * scale)
    return float(min(np.mean(gap <= distance), np.mean(back <= distance)))


@dataclass(frozen=True, eq=False)
class Evidence:
    """What the pairwise solves say about every reference sample, in units.

    Attributes
    ----------
    p : (n, 2) float64
        Reference samples.
    matched : (K, n, 2) float64
        Each sample's matched point in every key.
    mirrored : (K, n) bool
        Whether the pairwise handle of the sample was mirrored in that key.
    clouds : list of KeyCloud
    rounds : int
        ICP rounds of a fit.
    """

    p: Array
    matched: Array
    mirrored: NDArray[np.bool_]
    clouds: list[KeyCloud]
    rounds: int

    def fits(self, rows: IntArray) -> tuple[Array, Array]:
        """The group's best fit to its matches in every key (Kabsch, mirrored when most of its
        samples were): transforms ``(K, 2, 3)`` (units) and :meth:`residuals` ``(K,)``."""
        mats = []
        for k in range(len(self.clouds)):
            fit = kabsch_mirrored if self.mirrored[k, rows].mean() > 0.5 else kabsch
            mats.append(fit(self.p[rows], self.matched[k, rows]) if rows.size >= 2
                        else np.eye(2, 3))
        transforms = np.stack(mats)
        return transforms, self.residuals(transforms, rows)

    def residuals(self, transforms: Array, rows: IntArray) -> Array:
        """RMS distance ``(K,)`` (units) of ``rows`` moved by ``transforms`` (K, 2, 3) to the
        points the pairwise solves matched them with (a part sliding along its own outline
        still counts as moved)."""
        out = np.zeros(len(self.clouds))
        for k in range(len(self.clouds)):
            gap = apply(transforms[k], self.p[rows]) - self.matched[k, rows]
            out[k] = float(np.sqrt(np.mean(np.square(gap).sum(1)))) if rows.size else 0.0
        return out



def _fragments(labels: IntArray) -> IntArray:
    """Intersection of the labellings ``(K, n)``: one id per distinct column."""
    _, ids = np.unique(labels.T, axis=0, return_inverse=True)
    return np.asarray(ids, dtype=np.int64).reshape(-1)


def _touching(p: Array, ids: IntArray, radius: float,
              edges: IntArray | None) -> set[tuple[int, int]]:
    pairs = cKDTree(p).query_pairs(radius, output_type="ndarray").reshape(-1, 2)
    if edges is not None and len(edges):
        pairs = np.concatenate([pairs, edges.reshape(-1, 2)])
    a, b = ids[pairs[:, 0]], ids[pairs[:, 1]]
    keep = a != b
    return {(int(min(x, y)), int(max(x, y))) for x, y in zip(a[keep], b[keep], strict=True)}


def combine_labels(evidence: Evidence, labels: IntArray, radius: float, config: Config,
                   edges: IntArray | None = None) -> IntArray:
    """The handles of the whole set: intersect, fold tiny fragments, merge agreeing ones.

    Parameters
    ----------
    evidence : Evidence
    labels : (K, n) int64
        Each key's pairwise handle of every reference sample.
    radius : float
        Samples closer than this (units) touch.
    config : Config
        ``key_min_fragment``, ``key_merge_tolerance``.
    edges : (E, 2) int64, optional
        Neighbour pairs that touch whatever their distance.

    Returns
    -------
    (n,) int64
        Handle of each reference sample, ``0 … H-1`` numbered by first sample.
    """
    ids = _fragments(labels)
    groups = {int(g): np.flatnonzero(ids == g) for g in np.unique(ids)}
    cache: dict[tuple[int, ...], tuple[Array, Array]] = {}

    def rows_of(members: tuple[int, ...]) -> IntArray:
        return np.concatenate([groups[g] for g in members])

    def fitted(members: tuple[int, ...]) -> tuple[Array, Array]:
        key = tuple(sorted(members))
        if key not in cache:
            cache[key] = evidence.fits(rows_of(key))
        return cache[key]

    def residual(members: tuple[int, ...]) -> Array:
        return fitted(members)[1]

    def merge_cost(a: tuple[int, ...], b: tuple[int, ...]) -> float:
        """How much worse, in the worst key, either part fits under one motion for both."""
        union = fitted(a + b)[0]
        return float(max((evidence.residuals(union, rows_of(x)) - residual(x)).max()
                         for x in (a, b)))

    # fragment -> the members of its current handle
    owner: dict[int, tuple[int, ...]] = {g: (g,) for g in groups}

    def current() -> IntArray:
        out = np.empty_like(ids)
        for g, rows in groups.items():
            out[rows] = min(owner[g])
        return out

    def merge(a: tuple[int, ...], b: tuple[int, ...]) -> None:
        both = tuple(sorted(a + b))
        for g in both:
            owner[g] = both

    def neighbours() -> set[tuple[tuple[int, ...], tuple[int, ...]]]:
        handle = current()
        out: set[tuple[tuple[int, ...], tuple[int, ...]]] = set()
        for x, y in _touching(evidence.p, handle, radius, edges):
            out.add((owner[x], owner[y]))
        return out

    # 1. tiny fragments join the touching handle that fits them best (smallest union residual)
    for g in sorted(groups, key=lambda g: groups[g].size):
        if groups[g].size >= config.key_min_fragment or len(owner[g]) > 1:
            continue
        options = [b for a, b in neighbours() if a == owner[g]] + \
                  [a for a, b in neighbours() if b == owner[g]]
        if not options:
            continue
        best = min(options, key=lambda o: float(
            evidence.residuals(fitted(owner[g] + o)[0], groups[g]).max()))
        merge(owner[g], best)
    # 2. merge touching handles whose union one motion per key fits as well as the parts
    while True:
        best_pair, best_cost = None, np.inf
        for a, b in neighbours():
            cost = merge_cost(a, b)
            if cost <= config.key_merge_tolerance and cost < best_cost:
                best_pair, best_cost = (a, b), cost
        if best_pair is None:
            break
        merge(*best_pair)
    handle = current()
    _, first = np.unique(handle, return_index=True)
    order = np.argsort(first)
    renumber = np.empty(order.size, np.int64)
    renumber[order] = np.arange(order.size)
    return renumber[np.searchsorted(np.unique(handle), handle)]


def evidence_of(results: Sequence[SolveResult], keys: Sequence[Drawing], config: Config
                ) -> tuple[Evidence, float]:
    """The pairwise results as :class:`Evidence` (units), and the units-per-root scale."""
    p_root = results[0].ref_samples.xy
    scale = shared_normalization(p_root, config.scale_size).scale
    matched = np.stack([r.def_samples.xy[r.correspondence] for r in results]) * scale
    mirrored = np.stack([
        (np.linalg.det(r.handles[:, :, :2]) < 0.0)[np.clip(r.ref_labels, 0, r.n_handles - 1)]
        for r in results])
    clouds = [key_cloud(d, scale) for d in keys]
    return Evidence(p_root * scale, matched, mirrored, clouds, config.refit_rounds), scale


def key_transforms(evidence: Evidence, labels: IntArray, n_handles: int, scale: float,
                   results: Sequence[SolveResult], tolerance: float) -> Array:
    """One transform per handle per key ``(K, H, 2, 3)``, root user space.

    A handle that lies within one handle of key ``k``'s pairwise solve takes that handle's
    transform (the pairwise solve re-fitted it both ways); one spanning several is fitted to
    their matches (Kabsch, mirrored when most of its samples were). Then a few ICP rounds
    onto the key's curves (:func:`_refine`).
    """
    out = np.zeros((len(evidence.clouds), n_handles, 2, 3))
    for h in range(n_handles):
        rows = np.flatnonzero(labels == h)
        for k, result in enumerate(results):
            own = np.unique(result.ref_labels[rows])
            mirrored = bool(evidence.mirrored[k, rows].mean() > 0.5)
            if own.size == 1 and 0 <= own[0] < result.n_handles:
                start = result.handles[own[0]].copy()
                start[:, 2] *= scale  # root -> units
            else:
                fit = kabsch_mirrored if mirrored else kabsch
                start = fit(evidence.p[rows], evidence.matched[k, rows])
            m = _refine(evidence, k, rows, start, mirrored, tolerance)
            m[:, 2] /= scale  # units -> root: x_u = s x, so T_root = (A, t / s)
            out[k, h] = m
    return out


def _refine(evidence: Evidence, k: int, rows: IntArray, start: Array, mirrored: bool,
            tolerance: float) -> Array:
    """ICP of ``start`` onto key ``k``'s curves, kept only while it strays less than
    ``tolerance`` (RMS, units) from the pairwise matches: a round part (a head drawn as a
    circle) fits its outline at any turn, and must keep the turn its matches say."""
    if rows.size < 3:
        return start
    cloud = evidence.clouds[k]
    p = evidence.p[rows]
    trial, _ = _fit_from(p, start, mirrored, cloud, evidence.rounds)
    base = evidence.residuals(np.broadcast_to(start, (len(evidence.clouds), 2, 3)), rows)[k]
    moved = evidence.residuals(np.broadcast_to(trial, (len(evidence.clouds), 2, 3)), rows)[k]
    return trial if moved <= base + tolerance else start


def _fit_from(p: Array, start: Array, mirrored: bool, cloud: KeyCloud, rounds: int
              ) -> tuple[Array, float]:
    """ICP rounds from ``start`` onto ``cloud``; the best transform and its RMS (units)."""
    fit = kabsch_mirrored if mirrored else kabsch
    best = start
    gap, idx = cloud.tree.query(apply(best, p))
    best_rms = float(np.sqrt(np.mean(gap ** 2)))
    for _ in range(rounds):
        trial = fit(p, cloud.points[idx])
        gap, idx_new = cloud.tree.query(apply(trial, p))
        rms = float(np.sqrt(np.mean(gap ** 2)))
        if rms >= best_rms - 1e-12:
            break
        best, best_rms, idx = trial, rms, idx_new
    return best, best_rms


def match(transforms: Array, labels: IntArray, p_root: Array, key_xy: Array
          ) -> tuple[IntArray, IntArray]:
    """Each reference sample's nearest key sample under its handle, and each key sample's
    handle (that of the moved reference sample nearest to it)."""
    moved = apply(transforms[labels], p_root)
    if key_xy.shape[0] == 0:
        return np.zeros(labels.size, np.int64), np.zeros(0, np.int64)
    _, corr = cKDTree(key_xy).query(moved)
    _, back = cKDTree(moved).query(key_xy)
    return np.asarray(corr, np.int64), labels[np.asarray(back, np.int64)]
