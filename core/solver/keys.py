"""The solver over many keys (issue 14): one reference, ``N - 1`` keys, one set of handles.

:func:`iter_solve_keys` runs the pairwise solve (:func:`.loop.iter_solve`) reference -> key
``k`` for every key in turn, yielding its snapshots (``Snapshot.key`` says which key a snapshot
is about), then combines the pairwise labellings of the reference samples into one set of
handles (:mod:`.combine`), fits one transform per handle per key, and finds one handle tree
with its pivots. With one key it *is* the pairwise solve: the same snapshots and result.

A key whose pairwise rig fits it worse than ``key_min_fit`` (:func:`.combine.fit_share`: the
reference laid onto the key, and the key covered by it, within ``key_fit_distance``) shares
nothing plausible with the reference. Among three or more keys it is refused
(:class:`UnrelatedKeyError`, naming the file), not forced into the shared handles; a plain pair
is solved as before, with a warning naming the file (``KeysResult.warnings``).

Cost: one pairwise solve per key, plus a combine that is small beside one (a few Kabsch fits per
fragment pair): ``N`` keys cost about ``N - 1`` pairs (``docs/solver.md``, "Many keys").
"""

from __future__ import annotations

import threading
from collections.abc import Generator, Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ..config import DEFAULT_CONFIG, Config
from ..corrections import Corrections
from ..drawing import Drawing
from ..errors import ToonrigError
from ..geometry import Array, compose, invert, rotation_angle
from ..sampling import sample_within_budget
from . import combine
from .joints import handle_motion, handle_tree
from .loop import iter_solve, run_to_end
from .neighbors import neighbor_edges
from .progress import Progress, ProgressCallback
from .result import Snapshot, SolveResult
from .state import contact_radius

IntArray = NDArray[np.int64]


class UnrelatedKeyError(ToonrigError):
    """A key shares nothing plausible with the reference (the message names its file)."""


@dataclass(frozen=True, eq=False)
class KeysResult:
    """The solve over all keys: one :class:`SolveResult` per key, sharing the handles.

    Attributes
    ----------
    results : tuple of SolveResult
        Key ``k`` (1-based) is ``results[k - 1]``. Every one has the same ``ref_samples``,
        ``ref_labels``, ``pivots`` and ``parents``; its ``handles`` are that key's transforms,
        its ``def_samples``, ``correspondence`` and ``def_labels`` that key's.
    fits : tuple of float
        Per key: share of reference samples its pairwise rig put on its curves.
    pairwise : tuple of SolveResult
        Per key: its own pairwise result before combining (what a re-solve after adding a key
        can pass back as ``known``). For one key, the result itself.
    warnings : tuple of str
        One line each (a pair whose key fits implausibly badly).
    """

    results: tuple[SolveResult, ...]
    fits: tuple[float, ...] = ()
    pairwise: tuple[SolveResult, ...] = ()
    warnings: tuple[str, ...] = ()

    @property
    def pairwise_handles(self) -> tuple[int, ...]:
        """Per key: handles of its own pairwise solve (before combining)."""
        return tuple(r.n_handles for r in self.pairwise)

    @property
    def n_keys(self) -> int:
        """Keys including the reference (``N``)."""
        return len(self.results) + 1

    @property
    def n_handles(self) -> int:
        """Handles ``H`` (the same in every key)."""
        return self.results[0].n_handles


def _name(drawing: Drawing) -> str:
    return str(drawing.source) if drawing.source is not None else drawing.name


def unrelated_message(reference: Drawing, key: Drawing, index: int, share: float,
                      config: Config, pair: bool = False) -> str:
    """The one line saying a key shares nothing plausible with the reference (``pair``: the
    warning for a plain pair, against ``pair_min_fit``)."""
    name, bound = ("pair_min_fit", config.pair_min_fit) if pair else ("key_min_fit",
                                                                     config.key_min_fit)
    return (f"{_name(key)}: key {index} shares nothing plausible with the reference "
            f"{reference.name} (its best rig fits only {share:.0%} of the two drawings onto "
            f"each other, less than {name} = {bound:g}); leave it out or check the file")


def check_plausible(reference: Drawing, key: Drawing, result: SolveResult, config: Config,
                    index: int, strict: bool = True) -> float:
    """The key's fit share (:func:`.combine.fit_share`); below ``key_min_fit``
    :class:`UnrelatedKeyError` when ``strict`` (else the caller warns)."""
    from .scale import shared_normalization

    scale = shared_normalization(result.ref_samples.xy, config.scale_size).scale
    share = combine.fit_share(result, combine.key_cloud(key, scale), scale,
                              config.key_fit_distance)
    if strict and share < config.key_min_fit:
        raise UnrelatedKeyError(unrelated_message(reference, key, index, share, config))
    return share


def common_config(reference: Drawing, keys: Sequence[Drawing], config: Config) -> Config:
    """``config`` with the samples per curve every pair can afford (``max_samples``), so that
    every pairwise solve samples the reference the same way."""
    per_curve = min(sample_within_budget(reference, key, config)[2] for key in keys)
    return config if per_curve == config.samples_per_curve else config.replace(
        samples_per_curve=per_curve,
        min_samples_per_curve=min(config.min_samples_per_curve, per_curve))


def for_key(corrections: Corrections | None, key: int) -> Corrections | None:
    """The corrections of the pairwise solve of key ``key``: its own pins, the curve
    corrections, key 1's locks (:meth:`~toonrig.core.corrections.Corrections.for_key`)."""
    return None if corrections is None else corrections.for_key(key)


def iter_solve_keys(
    reference: Drawing,
    keys: Sequence[Drawing],
    config: Config = DEFAULT_CONFIG,
    cancel: threading.Event | None = None,
    corrections: Corrections | None = None,
    progress: ProgressCallback | None = None,
    known: Sequence[SolveResult | None] = (),
) -> Generator[Snapshot, None, KeysResult | None]:
    """Solve one rig over ``reference`` and ``keys``, yielding every pairwise snapshot.

    Parameters
    ----------
    reference : Drawing
        Key 0.
    keys : sequence of Drawing
        Keys 1 … N-1 (at least one), each drawn independently.
    config, cancel, progress
        As :func:`.loop.iter_solve`; snapshots and progress events cover the whole set
        (``Snapshot.progress`` and ``Progress.overall`` run 0 → 1 once over all keys).
    corrections : Corrections, optional
        Curve corrections apply to every pair; a pin to the pair of the key it names
        (``Pin.key``); locks to key 1 only.
    known : sequence of SolveResult or None, optional
        Pairwise results already solved (``KeysResult.pairwise`` of an earlier solve), one per
        key, ``None`` (or missing) for a key to solve: a key added to a solved set costs one
        pair and the combine. They must come from the same reference and settings.

    Returns
    -------
    KeysResult or None
        Through ``StopIteration.value``; ``None`` when cancelled.

    Raises
    ------
    UnrelatedKeyError
        A key shares nothing plausible with the reference.
    """
    keys = list(keys)
    if not keys:
        raise ValueError("a rig needs at least one key besides the reference")
    n_pairs = len(keys)
    if n_pairs > 1:
        config = common_config(reference, keys, config)
    results: list[SolveResult] = []
    fits: list[float] = []
    for index, key in enumerate(keys, start=1):
        reuse = known[index - 1] if index - 1 < len(known) else None
        if reuse is not None:
            fits.append(check_plausible(reference, key, reuse, config, index, n_pairs > 1))
            results.append(reuse)
            continue

        def scaled(event: Progress, index: int = index) -> None:
            if progress is not None:
                progress(replace(event, overall=(index - 1 + event.overall) / n_pairs))

        generator = iter_solve(reference, key, config, cancel,
                               for_key(corrections, index),
                               scaled if progress is not None else None)
        while True:
            try:
                snap = next(generator)
            except StopIteration as stop:
                result = stop.value
                break
            yield snap if n_pairs == 1 else replace(snap, key=index, n_keys=n_pairs + 1)
        if result is None:
            return None
        fits.append(check_plausible(reference, key, result, config, index, n_pairs > 1))
        results.append(result)
    if n_pairs == 1:
        warnings = () if fits[0] >= config.pair_min_fit else (
            unrelated_message(reference, keys[0], 1, fits[0], config, pair=True),)
        return KeysResult(tuple(results), tuple(fits), tuple(results), warnings)
    return combine_results(reference, keys, results, config, tuple(fits))


def solve_keys(reference: Drawing, keys: Sequence[Drawing], config: Config = DEFAULT_CONFIG,
               cancel: threading.Event | None = None, corrections: Corrections | None = None,
               progress: ProgressCallback | None = None,
               known: Sequence[SolveResult | None] = ()) -> KeysResult | None:
    """Run :func:`iter_solve_keys` to the end and return its result (``None`` if cancelled)."""
    return run_to_end(iter_solve_keys(reference, keys, config, cancel, corrections, progress,
                                      known))


def combine_results(reference: Drawing, keys: Sequence[Drawing],
                    results: Sequence[SolveResult], config: Config,
                    fits: tuple[float, ...] = ()) -> KeysResult:
    """One set of handles from the pairwise results (:mod:`.combine`), a transform per handle
    per key, correspondences to every key, and one handle tree with its pivots."""
    evidence, scale = combine.evidence_of(results, keys, config)
    ref_s = results[0].ref_samples
    p_units = evidence.p
    radius = contact_radius(p_units, ref_s.curve, config)
    edges = None
    if not config.curve_level_clusters:
        edges = neighbor_edges(ref_s, reference.curves * scale, config.endpoint_tolerance)
    labels = np.stack([r.ref_labels for r in results])
    ref_labels = combine.combine_labels(evidence, labels, radius, config, edges)
    n_handles = int(ref_labels.max()) + 1 if ref_labels.size else 0
    transforms = combine.key_transforms(evidence, ref_labels, n_handles, scale, results,
                                         config.key_merge_tolerance)
    parents, pivots = key_tree(ref_s.xy, ref_labels, n_handles, transforms, radius / scale,
                               config, edges)
    out = []
    for k, result in enumerate(results):
        corr, def_labels = combine.match(transforms[k], ref_labels, ref_s.xy,
                                         result.def_samples.xy)
        out.append(replace(result, handles=transforms[k], pivots=pivots, ref_labels=ref_labels,
                           def_labels=def_labels, correspondence=corr, parents=parents))
    return KeysResult(tuple(out), fits, tuple(results))


def key_tree(xy: Array, labels: IntArray, n_handles: int, transforms: Array, radius: float,
             config: Config, edges: IntArray | None = None
             ) -> tuple[IntArray | None, Array]:
    """One handle tree and pivots for all keys (:func:`.joints.handle_tree` per key).

    The tree is the one most keys agree on (ties: the key that moves most). A child's joint is
    taken from the key where it turns most against its parent (its joint is best seen there),
    a root's anchor from the key where it turns most.

    Parameters
    ----------
    xy : (n, 2) float64
        Reference samples (root user space).
    transforms : (K, H, 2, 3) float64
    radius : float
        Contact radius (root user space).
    """
    if not config.handle_tree:
        centroid = np.zeros((n_handles, 2))
        np.add.at(centroid, labels, xy)
        centroid /= np.maximum(np.bincount(labels, minlength=n_handles), 1)[:, None]
        return None, centroid
    # One root for every key: the handle that moves least over all of them.
    motion = (np.sum([handle_motion(t, labels, xy) for t in transforms], axis=0)
              if config.tree_root != "contacts" else None)
    trees = [handle_tree(xy, labels, n_handles, radius, t, config.joint_min_turn,
                         config.tree_angle_scale, np.pi, config.tree_gap_scale * radius, edges,
                         motion=motion, motion_first=config.tree_root == "motion")
             for t in transforms]
    turn = np.abs(rotation_angle(transforms))  # (K, H)
    votes: dict[tuple[int, ...], list[int]] = {}
    for k, (parents, _) in enumerate(trees):
        votes.setdefault(tuple(parents.tolist()), []).append(k)
    best = max(votes.items(), key=lambda kv: (len(kv[1]), max(turn[k].sum() for k in kv[1])))
    parents = np.asarray(best[0], dtype=np.int64)
    pivots = trees[best[1][0]][1].copy()
    for h in range(n_handles):
        agree = [k for k, (p, _) in enumerate(trees) if p[h] == parents[h]]
        if parents[h] >= 0:
            rel = compose(invert(transforms[agree, parents[h]]), transforms[agree, h])
            amount = np.abs(rotation_angle(rel))
        else:
            amount = turn[agree, h]
        pivots[h] = trees[agree[int(np.argmax(amount))]][1][h]
    return parents, pivots
