"""The solver's stages, one pure function each over the frozen :class:`~.state.State`.

Per iteration (thesis 4.5-4.8): :func:`.oneway.unidirectional` forward (reference sites) and
reverse (deformed sites, inverse transforms, same label ids; both at once with
:func:`.oneway.both_ways`), :func:`bidirectional` over both frames
with reliable and unreliable neighbours (Algorithm 4) and the joint repair, :func:`refit` of the
clusters, then :func:`next_pool`: the labels in use plus random ones from the initial pool.
:func:`finish` turns the last state into a :class:`~.result.SolveResult`. ``loop.iter_solve``
only calls them in order and yields snapshots.
"""

from __future__ import annotations

import threading

import numpy as np
from numpy.typing import NDArray

from ..config import Config
from ..corrections import Corrections
from ..geometry import Array, invert
from . import candidates as cand
from . import constraints
from .alternatives import flipped, kinematic, tree, upright_children, upright_roots
from .distance import NearestField, mirror_contexts
from .elastic import target_candidates
from .elastic import targets as elastic_targets
from .graphcut import CutProblem
from .joints import free_from_mirrors, handle_motion, handle_tree
from .oneway import CostHook
from .progress import checkpoint, sub
from .refit import curve_majority, dissolve_small, drop_orphans, refit_handle
from .repair import repair_joints
from .result import Snapshot, SolveResult
from .reuse import Reuse
from .state import Setup, State, stopped

IntArray = NDArray[np.int64]


def cross_pairs(fwd_nearest: IntArray, rev_nearest: IntArray, mutual: bool) -> IntArray:
    """Algorithm 4: pairs (i, j) matched by the unidirectional labellings.

    Parameters
    ----------
    fwd_nearest : (n,) int64
        Deformed sample nearest to each transformed reference sample.
    rev_nearest : (m,) int64
        Reference sample nearest to each inversely transformed deformed sample.
    mutual : bool
        Keep only pairs found in both directions.
    """
    a = np.stack([np.arange(fwd_nearest.size), fwd_nearest], 1)
    b = np.stack([rev_nearest, np.arange(rev_nearest.size)], 1)
    if mutual:
        b_set = {tuple(x) for x in b.tolist()}
        rows = [x for x in a.tolist() if tuple(x) in b_set]
        return np.asarray(rows, dtype=np.int64).reshape(-1, 2)
    return np.unique(np.concatenate([a, b]), axis=0).astype(np.int64)


def follow_repair(before: IntArray, after: IntArray, def_ids: IntArray, d_rev: Array,
                  def_curve: IntArray, n_def_curves: int, by_curve: bool = True) -> IntArray:
    """Deformed labels after a joint repair changed reference labels ``before`` -> ``after``.

    Deformed samples whose label the reference no longer uses, or for which a label the repair
    brought in is now the cheapest, take their cheapest label in use (curve by curve when
    ``by_curve``).
    """
    keep = np.unique(after)
    new = np.setdiff1d(keep, np.unique(before))
    best = keep[np.argmin(d_rev[:, keep], axis=1)]
    move = ~np.isin(def_ids, keep) | np.isin(best, new)
    out = np.where(move, best, def_ids)
    if not by_curve:
        return out
    majority = curve_majority(out, def_curve, n_def_curves)
    touched = np.zeros(n_def_curves, dtype=bool)
    touched[def_curve[move]] = True
    return np.where(touched[def_curve], majority, out)


def coverage(transforms: Array, labels: IntArray, points: Array, other: NearestField) -> float:
    """Share of the other frame's samples that are the nearest to some transformed point (4.7).

    Parameters
    ----------
    transforms : (L, 2, 3) float64
        Label transforms (solver units).
    labels : (N,) int64
        Label of each point.
    points : (N, 2) float64
        The frame's samples.
    other : NearestField
        The other frame.
    """
    moved = np.einsum("nij,nj->ni", transforms[labels, :, :2], points) + transforms[labels, :, 2]
    hit = other.sample[other.nearest(moved)[0]]
    total = int(other.sample.max()) + 1 if other.sample.size else 1
    return np.unique(hit).size / total


def _along(setup: Setup, config: Config) -> IntArray | None:
    """Neighbour pairs the handle tree counts as contacts: with labels below the curve, two
    handles may meet between consecutive samples of one curve (farther apart than the contact
    radius). ``None`` with whole-curve clusters (the contact radius alone, as before)."""
    return None if config.curve_level_clusters else setup.ref_edges


def _moved(matrices: Array, labels: IntArray, points: Array) -> Array:
    return np.einsum("nij,nj->ni", matrices[labels, :, :2], points) + matrices[labels, :, 2]


def snapshot(setup: Setup, state: State, stage: str, iteration: int, config: Config,
             energy: float, elapsed: float, with_samples: bool = False) -> Snapshot:
    """The picture of ``state`` after ``stage`` (labels renumbered to the handles in use)."""
    used = np.unique(np.concatenate([state.ref_ids[state.ref_ids >= 0],
                                     state.def_ids[state.def_ids >= 0]]))
    lookup = np.full(len(state.pool), -1, np.int64)
    lookup[used] = np.arange(used.size)
    handles = setup.norm.transforms_to_root(state.pool.matrices()[used])

    def relabel(ids: IntArray) -> IntArray:
        return np.where(ids >= 0, lookup[np.maximum(ids, 0)], -1)

    return Snapshot(
        stage=stage, iteration=iteration, iterations=config.iterations,
        ref_labels=relabel(state.ref_ids), def_labels=relabel(state.def_ids), handles=handles,
        energy=float(energy), n_labels=len(state.pool), elapsed=elapsed,
        ref_samples=setup.ref_samples if with_samples else None,
        def_samples=setup.def_samples if with_samples else None)


def initial_pool(setup: Setup, config: Config, rng: np.random.Generator,
                 cancel: threading.Event | None) -> cand.Candidates | None:
    """Stage 4: candidate transforms from sample pairs (Algorithm 3), mirrored ones too, merged
    and pruned to the best explainers; ``None`` if cancelled."""
    p, v, q, u = setup.p, setup.v, setup.q, setup.u
    descriptors = setup.def_field.descriptors
    contexts = [(setup.p_desc, False)]
    # With mirrors on filled shapes only, a drawing with no fill in either key has none to seek.
    any_fill = bool(setup.ref_filled.any() and setup.def_filled.any())
    if config.mirror_candidates and (any_fill or not config.mirror_filled_only):
        # Parts drawn flipped between the keys: partners by the mirrored shape contexts.
        contexts.append((mirror_contexts(setup.p_desc, config), True))
    proposals = []
    for k, (desc, mirror) in enumerate(contexts):
        pairs = cand.candidate_pairs(p, v, q, u, config, desc, descriptors,
                                     sub(cancel, 0.2 * k, 0.2 * (k + 1)))
        if pairs is None:
            return None
        if mirror and config.mirror_filled_only:
            # Flipping a part is a cut-out practice (a layer scaled by -1); line art's
            # strokes fit their look-alikes' mirror images (a stick figure's other arm).
            keep = setup.ref_filled[pairs[0]] & setup.def_filled[pairs[1]]
            pairs = (pairs[0][keep], pairs[1][keep], pairs[2][keep])
        proposals.append(cand.pair_transforms(p, v, q, u, *pairs, mirror=mirror))
    pool_all = cand.deduplicate(cand.concat(proposals), config)
    return cand.prune(pool_all, p, v, setup.def_field, config, rng, setup.ref_strokes,
                      sub(cancel, 0.4, 1.0))


def stay_hook(state: State, margin: float, free_cost: float = float("inf"),
              keep_flipped: float = 0.0, then: CostHook | None = None,
              locked: tuple[NDArray[np.bool_], NDArray[np.bool_]] | None = None,
              elements: int | None = None) -> CostHook | None:
    """Data costs that make a sample keep its label unless another is clearly better.

    For the iterations with labels below the curve that follow whole-curve ones
    (``Config.sample_label_iterations``): every label but a sample's own in ``state``
    (``ref_ids`` forward, ``def_ids`` reverse) costs ``margin`` more per sample, so a curve
    splits, or a sample changes handle, only where the fit gains more than that — a cut-out
    part that whole curves explain stays whole. Samples that their own label fits worse than
    ``free_cost`` (data units) pay no margin: they are free to move. Samples of a mirrored
    label pay ``keep_flipped`` instead, whatever their fit: a part symmetric about its long
    axis fits its mirror and a rotation about equally sample by sample, and the whole-curve
    vote that chose the mirror (Kenney's arms) is the better judge. So do the samples marked
    in ``locked`` (forward ``(n,)``, reverse ``(m,)`` bool). ``then`` (the pins' hook) is
    applied first. The table is rewritten about ``elements`` entries (whole rows) at a time
    (all at once if not given), the hook's checkpoint asked before each block (a
    20,000-sample table took over a second).
    """
    if margin <= 0:
        return then
    ref_ids, def_ids = state.ref_ids, state.def_ids

    def adjust(costs: Array, labels: cand.Candidates, reverse: bool, cancel=None
               ) -> Array | None:
        if then is not None:
            got = then(costs, labels, reverse, cancel)
            if got is None:
                return None
            costs = got
        own = def_ids if reverse else ref_ids
        rows = np.flatnonzero((own >= 0) & (own < costs.shape[1]))
        flipped = np.linalg.det(labels.matrices()[own[rows], :, :2]) < 0.0
        if locked is not None:
            flipped |= locked[1 if reverse else 0][rows]
        groups = ((rows[flipped], keep_flipped),
                  (rows[~flipped & (costs[rows, own[rows]] < free_cost)], margin))
        # one pass over the table (a copy, then adding to whole rows, read it three times)
        addend = np.zeros(costs.shape[0])
        for keep, extra in groups:
            addend[keep] = extra
        # by blocks of rows, each its own stretch of memory (blocks of columns would touch
        # every page of the new table at the first: 0.66 of 0.74 s at 20,000 samples)
        out = np.empty_like(costs)
        height = costs.shape[0]
        step = height if elements is None else max(1, elements // max(1, costs.shape[1]))
        for start in range(0, height, step):
            if checkpoint(cancel, start / max(1, height)):
                return None
            rows_now = slice(start, start + step)
            np.add(costs[rows_now], addend[rows_now, None], out=out[rows_now])
        for keep, extra in groups:
            out[keep, own[keep]] -= extra
        return out

    return adjust


def elastic_strokes(setup: Setup, config: Config, reverse: bool = False
                    ) -> tuple[list[tuple[IntArray, bool]], list[tuple[IntArray, bool]], Array,
                               Array]:
    """The strokes of each frame that get elastic targets and the shortest arc length of each
    that does: the simple strokes (``elastic_min_length``) and, with ``elastic_branches``, the
    branches of branching strokes (``elastic_min_branch_length``): line art's, and those of
    filled shapes as ``elastic_filled_branches`` says for the forward (or ``reverse``)
    labelling.

    Returns
    -------
    ref, deformed : list of (order, closed)
    shortest_ref, shortest_def : (len(ref),), (len(deformed),) float64
    """
    ref, deformed = setup.paths
    shortest = [config.elastic_min_length] * len(ref)
    shortest_def = [config.elastic_min_length] * len(deformed)
    if config.elastic_branches:
        ref_b, def_b = setup.branches
        if config.elastic_filled_branches == "off" or (
                reverse and config.elastic_filled_branches == "forward"):
            ref_b = [b for b in ref_b if not setup.ref_filled[b[0]].any()]
            def_b = [b for b in def_b if not setup.def_filled[b[0]].any()]
        ref, deformed = ref + ref_b, deformed + def_b
        shortest += [config.elastic_min_branch_length] * len(ref_b)
        shortest_def += [config.elastic_min_branch_length] * len(def_b)
    return ref, deformed, np.asarray(shortest, np.float64), np.asarray(shortest_def, np.float64)


def elastic(setup: Setup, state: State, config: Config
            ) -> tuple[State, tuple[Array, Array | None] | None]:
    """The elastic targets of the reference samples from the current handles
    (:func:`.elastic.targets`), with ``elastic_reverse`` those of the deformed samples from
    the handles' inverses (else ``None``), and the state with the forward targets'
    candidates among its labels (:func:`.elastic.target_candidates`); the state as it is and
    ``None`` when ``elastic_weight`` is 0 or no handles are fitted yet."""
    if config.elastic_weight <= 0.0 or state.handles.shape[0] == 0:
        return state, None
    if state.ref_ids.size == 0 or state.ref_ids.min() < 0:
        return state, None
    moved = _moved(state.handles, state.ref_ids, setup.p)
    ref, deformed, shortest, _ = elastic_strokes(setup, config)
    goal = elastic_targets(setup.p, setup.q, ref, deformed, moved, config, shortest)
    back = None
    if config.elastic_reverse and state.def_ids.size and state.def_ids.min() >= 0:
        ref, deformed, _, shortest_def = elastic_strokes(setup, config, reverse=True)
        back = elastic_targets(setup.q, setup.p, deformed, ref,
                               _moved(invert(state.handles), state.def_ids, setup.q), config,
                               shortest_def)
    extra = target_candidates(setup.p, goal, config, moved)
    return state.but(pool=cand.concat([state.pool, extra])), (goal, back)


def bidirectional(setup: Setup, state: State, config: Config,
                  cancel: threading.Event | None, reuse: Reuse | None = None
                  ) -> tuple[State, float] | None:
    """Eqs. 4.6-4.9 and Algorithm 4 over both frames, then clusters tidied (whole curves when
    ``curve_level_clusters``, small ones dissolved, orphans dropped) and the joint repair."""
    assert state.d_fwd is not None and state.d_rev is not None
    assert state.fwd_labels is not None and state.rev_labels is not None
    n = setup.n
    fwd_labels, rev_labels = state.fwd_labels, state.rev_labels
    used = np.unique(np.concatenate([fwd_labels, rev_labels]))
    mats, inv = state.pool.matrices(), state.pool.inverse().matrices()
    fwd_near = setup.def_field.sample[setup.def_field.nearest(_moved(mats, fwd_labels,
                                                                     setup.p))[0]]
    rev_near = setup.ref_field.sample[setup.ref_field.nearest(_moved(inv, rev_labels,
                                                                     setup.q))[0]]
    if stopped(cancel):  # the set-up is seconds' work on a big drawing: a check on each side
        return None
    cross = cross_pairs(fwd_near, rev_near, config.mutual_pairs_only)
    if stopped(cancel):
        return None
    data = np.concatenate([state.d_fwd[:, used], state.d_rev[:, used]])
    edges = np.concatenate([setup.ref_edges, setup.def_edges + n,
                            cross + np.array([0, n], dtype=np.int64)])
    def within(edges_: IntArray, curve: IntArray) -> Array:
        # eq. 4.9's reliable weight; with labels below the curve, a cheaper cut INSIDE a curve
        same = curve[edges_[:, 0]] == curve[edges_[:, 1]]
        along = config.reliable_weight if config.curve_level_clusters else config.along_weight
        return np.where(same, along, config.reliable_weight)

    edge_w = np.concatenate([
        within(setup.ref_edges, setup.ref_samples.curve),
        within(setup.def_edges, setup.def_samples.curve),
        np.full(len(cross), config.unreliable_weight),
    ])
    problem = CutProblem(data, edges, edge_w, config.label_cost, config.gco_max_cycles,
                         config.graphcut_backend, config.cut_shortlist, config.cut_skip)
    bi = problem.solve(cancel) if reuse is None else reuse.cut(problem, cancel)
    if bi.cancelled:
        return None
    local = bi.labels
    if config.curve_level_clusters:
        local = np.concatenate([
            curve_majority(local[:n], setup.ref_samples.curve, setup.n_ref_curves),
            curve_majority(local[n:], setup.def_samples.curve, setup.n_def_curves),
        ])
    local = dissolve_small(local, data, config.min_cluster_size)
    local = drop_orphans(local, n, data)
    ref_ids, def_ids = used[local[:n]], used[local[n:]]
    if config.repair_sweeps > 0:
        relief = (None if config.repair_mirror_penalty
                  else np.where(state.pool.mirror, config.mirror_penalty, 0.0))
        repaired = repair_joints(ref_ids, state.d_fwd, mats, setup.contacts, setup.contact_mid,
                                 config, setup.p, setup.def_field, cancel, relief)
        if not np.array_equal(repaired, ref_ids):
            def_ids = follow_repair(ref_ids, repaired, def_ids, state.d_rev,
                                    setup.def_samples.curve, setup.n_def_curves,
                                    config.curve_level_clusters)
            ref_ids = repaired
    return (state.but(ref_ids=ref_ids, def_ids=def_ids, energies=(*state.energies, bi.energy)),
            bi.energy)


def enforce(setup: Setup, state: State, active: constraints.Active | None,
            config: Config) -> State:
    """The animator's label constraints after the bidirectional labelling and its repairs
    (locks, pins, together, apart: :func:`.constraints.enforce_labels`); the deformed labels
    follow as after a joint repair."""
    if active is None:
        return state
    assert state.d_fwd is not None and state.d_rev is not None
    enforced = constraints.enforce_labels(state.ref_ids, state.d_fwd, state.pool, active, config)
    if np.array_equal(enforced, state.ref_ids):
        return state
    def_ids = follow_repair(state.ref_ids, enforced, state.def_ids, state.d_rev,
                            setup.def_samples.curve, setup.n_def_curves,
                            config.curve_level_clusters)
    return state.but(ref_ids=enforced, def_ids=def_ids)


def lock(state: State, active: constraints.Active | None) -> State:
    """Locked handles get their transform back after the re-fit."""
    if active is None or not active.locks:
        return state
    handles = constraints.keep_locked(state.handles, state.ref_ids, active)
    return state.but(pool=cand.from_matrices(handles), handles=handles)


def refit(setup: Setup, state: State, config: Config) -> State:
    """Clusters and re-fit (4.7): one handle per label in use, fitted to both directions at
    once, or the thesis's one direction chosen by coverage; labels renumbered to the handles
    and the pool becomes the handles."""
    ref_ids, def_ids = state.ref_ids, state.def_ids
    mats, inv = state.pool.matrices(), state.pool.inverse().matrices()
    final = np.unique(np.concatenate([ref_ids, def_ids]))
    use_ref, use_def = True, True
    if config.refit_mode == "coverage":
        use_ref = coverage(mats, ref_ids, setup.p, setup.def_field) >= coverage(
            inv, def_ids, setup.q, setup.ref_field)
        use_def = not use_ref
    handles = np.stack([
        refit_handle(mats[lab], setup.p[(ref_ids == lab) & use_ref],
                     setup.q[(def_ids == lab) & use_def], setup.ref_field, setup.def_field,
                     config)
        for lab in final
    ])
    remap = np.full(len(state.pool), -1, np.int64)
    remap[final] = np.arange(final.size)
    return state.but(pool=cand.from_matrices(handles), handles=handles, ref_ids=remap[ref_ids],
                     def_ids=remap[def_ids])


def _hopeful_labels(state: State, size: int, k: int, elements: int, cancel=None
                    ) -> tuple[State, IntArray] | None:
    """The ``k`` labels of the initial pool (its first ``size`` labels) that would fit the
    reference samples this iteration's forward labelling fits worst: by ``Σ_s max(0, D(s,
    l_s) - D0(s, l))``, the data cost they could save, ties in pool order. No seed enters
    (``Config.random_choices`` off); the initial pool's costs ``D0`` are those of the first
    iteration, whose pool it was, kept in the state. ``None`` if ``cancel`` stopped it."""
    d_fwd, labels, initial = state.d_fwd, state.fwd_labels, state.initial_costs
    assert d_fwd is not None and labels is not None
    if initial is None:
        initial = d_fwd[:, :size]
        state = state.but(initial_costs=initial)
    now = d_fwd[np.arange(labels.size), labels]
    gain = saved_costs(now, initial, elements, cancel)
    if gain is None:
        return None
    return state, np.sort(np.argsort(-gain, kind="stable")[:k])


def saved_costs(now: Array, initial: Array, elements: int, cancel=None) -> Array | None:
    """``np.maximum(now[:, None] - initial, 0.0).sum(0)`` ``(L,)`` for ``now`` ``(n,)`` and
    ``initial`` ``(n, L)``, in blocks of about ``elements`` entries (issue 16: two ``n x L``
    temporaries were 800 MB at 20,000 samples). Bit for bit the same: each block's column sums
    run down the rows as the whole table's did; no block is a single column (numpy would sum
    that one pairwise). ``cancel`` (a checkpoint) is asked before each block: ``None`` if it
    stops the work (20,000 samples' table took over a second without a check)."""
    n, size = initial.shape
    step = max(2, elements // max(1, n))
    if size <= step:
        return np.maximum(now[:, None] - initial, 0.0).sum(0)
    out = np.empty(size)
    for start in range(0, size, step):
        if checkpoint(cancel, start / size):
            return None
        lo, stop = min(start, size - 2), min(size, start + step)
        out[lo:stop] = np.maximum(now[:, None] - initial[:, lo:stop], 0.0).sum(0)
    return out


def next_pool(setup: Setup, state: State, initial: cand.Candidates, config: Config,
              rng: np.random.Generator, cancel=None) -> State | None:
    """Termination criteria (4.8): the labels in use plus random labels from the initial
    (pruned) pool, each handle's half-turn and joint-keeping alternatives; ``None`` if
    ``cancel`` (a checkpoint) stopped it."""
    k = min(config.random_labels, len(initial))
    if config.random_choices:
        chosen = rng.choice(len(initial), size=k, replace=False)
    else:
        hopeful = _hopeful_labels(state, len(initial), k, config.chunk_elements, cancel)
        if hopeful is None:
            return None
        state, chosen = hopeful
    extra = initial.take(chosen)
    pools = [state.pool, extra]
    parents, pivots = tree(state.handles, setup.p, state.ref_ids, setup.touch, config,
                           _along(setup, config))
    if config.flip_alternatives:
        pools.append(cand.from_matrices(flipped(state.handles, setup.p, state.ref_ids,
                                                parents)))
    if config.joint_angles > 0:
        pools.append(cand.from_matrices(kinematic(state.handles, parents, pivots, config)))
    return state.but(pool=cand.concat(pools))


def warm_start(setup: Setup, state: State, initial: cand.Candidates, config: Config,
               rng: np.random.Generator, cancel=None) -> State | None:
    """A re-solve's first pool from a previous solve's last state (``Config.resolve_iterations``,
    :mod:`.reuse`): its handles in use, then as :func:`next_pool` (labels that could fit the
    samples those handles fit worst, half-turns, joint-keeping alternatives). ``None`` if
    ``cancel`` (a checkpoint) stopped it: the initial pool's costs on every sample of a big
    drawing's refinement are seconds of work."""
    handles = state.handles
    d_fwd = _costs_on(setup, config, handles, np.arange(setup.n), cancel)
    if d_fwd is None:
        return None
    if state.initial_costs is None:
        initial_costs = _costs_on(setup, config, initial.matrices(), np.arange(setup.n), cancel)
        if initial_costs is None:
            return None
        state = state.but(initial_costs=initial_costs)
    start = state.but(pool=cand.from_matrices(handles), d_fwd=d_fwd, fwd_labels=state.ref_ids)
    pooled = next_pool(setup, start, initial, config, rng, cancel)
    return None if pooled is None else pooled.but(d_fwd=None, fwd_labels=None, energies=())


def _cluster_costs(setup: Setup, config: Config, matrices: Array, rows: IntArray) -> Array:
    """Data costs ``(len(rows), K)`` of transforms ``(K, 2, 3)`` on some reference samples."""
    costs = _costs_on(setup, config, matrices, rows, None)
    assert costs is not None
    return costs


def _costs_on(setup: Setup, config: Config, matrices: Array, rows: IntArray, cancel
              ) -> Array | None:
    """:func:`_cluster_costs`, ``None`` if ``cancel`` (a checkpoint) stopped them."""
    return cand.cost_matrix(cand.from_matrices(matrices), setup.p[rows], setup.v[rows],
                            setup.def_field, config, cancel, setup.p_desc[rows])


def _same_place(matrices: Array, reference: Array, points: Array, tolerance: float
                ) -> NDArray[np.bool_]:
    """Which of ``matrices`` (L, 2, 3) carry the centroid of ``points`` (k, 2) to within
    ``tolerance`` times the points' RMS radius of where ``reference`` (2, 3) carries it."""
    centre = points.mean(0)
    radius = float(np.sqrt(((points - centre) ** 2).sum(1).mean()))
    landed = matrices[:, :, :2] @ centre + matrices[:, :, 2]
    goal = reference[:, :2] @ centre + reference[:, 2]
    return np.linalg.norm(landed - goal, axis=1) <= tolerance * max(radius, 1e-12)


def prefer_rotations(setup: Setup, state: State, config: Config,
                     initial: cand.Candidates | None = None) -> State:
    """Replace each mirrored handle by the best rotation of its cluster unless the mirror fits
    clearly better (``mirror_margin`` data units per sample, its penalty included).

    The rotation is the cheapest on the cluster among the rigid candidates of the ``initial``
    pool, the other handles and the rigid Kabsch fit of the cluster to the points the mirrored
    handle matched it with, re-fitted (ICP, ``refit_handle``). A part drawn flipped (Kenney's arms)
    keeps its mirror: no rotation comes close. A part drawn by rotations only (the bundled
    person's shin) gets its rotation back and does not turn over half-way in the in-betweens.
    """
    handles = state.handles.copy()
    mirrored = np.flatnonzero(np.linalg.det(handles[:, :, :2]) < 0.0)
    if mirrored.size == 0 or config.mirror_margin < 0:
        return state
    from ..geometry import kabsch

    for h in mirrored.tolist():
        rows = np.flatnonzero(state.ref_ids == h)
        if rows.size < 3:
            continue
        ref_pts = setup.p[rows]
        moved = _moved(handles, state.ref_ids[rows], ref_pts)
        matched = setup.def_field.points[setup.def_field.nearest(moved)[0]]
        options = [kabsch(ref_pts, matched)[None], handles[np.linalg.det(handles[:, :, :2]) > 0]]
        if initial is not None:
            options.append(initial.take(np.flatnonzero(~initial.mirror)).matrices())
        pool = np.concatenate(options)
        # Only rotations that put the cluster where the mirror puts it may replace it: one that
        # lands it on its mirror twin's place (Kenney's other arm) fits as well but is wrong.
        pool = pool[_same_place(pool, handles[h], ref_pts, config.mirror_same_place)]
        if pool.shape[0] == 0:  # no rotation lands the cluster where its mirror does
            continue
        start = pool[int(np.argmin(_cluster_costs(setup, config, pool, rows).mean(0)))]
        rotation = refit_handle(start, ref_pts, setup.q[state.def_ids == h], setup.ref_field,
                                setup.def_field, config)
        if not _same_place(rotation[None], handles[h], ref_pts, config.mirror_same_place)[0]:
            continue
        costs = _cluster_costs(setup, config, np.stack([handles[h], rotation]), rows)
        mirror_cost, rotation_cost = costs.mean(0)
        if rotation_cost <= mirror_cost + config.mirror_margin:
            handles[h] = rotation
    return state.but(handles=handles)


def finish(setup: Setup, state: State, config: Config, timings: dict[str, float],
           active: constraints.Active | None = None, corrections: Corrections | None = None
           ) -> SolveResult:
    """The result: roots turned upright (the handle tree), handles in root user space, the
    correspondence by the handles, and the handle tree with its joints; locked handles keep
    their transform, *parent* corrections override the tree, and the corrections the result
    does not satisfy are listed (:mod:`.constraints`)."""
    p, ref_ids, handles_units = setup.p, state.ref_ids, state.handles
    if config.handle_tree:
        parents_now, _ = tree(handles_units, p, ref_ids, setup.touch, config,
                              _along(setup, config))

        def costs_of(matrices: Array, rows: IntArray) -> Array:
            return _cluster_costs(setup, config, matrices, rows)

        solved = handles_units
        handles_units = upright_roots(handles_units, parents_now, p, ref_ids, costs_of,
                                      config.root_flip_tolerance)
        if config.child_flip_tolerance >= 0:
            handles_units = upright_children(handles_units, parents_now, p, ref_ids, costs_of,
                                             config.child_flip_tolerance,
                                             config.child_merge_tolerance, setup.touch,
                                             config.child_flip_joint)
        handles_units = constraints.keep_pinned(handles_units, solved, ref_ids, active)
        handles_units = constraints.keep_locked(handles_units, ref_ids, active)
    handles = setup.norm.transforms_to_root(handles_units)
    moved = _moved(handles_units, ref_ids, p)
    correspondence = setup.def_field.sample[setup.def_field.nearest(moved)[0]]
    radius = setup.touch / setup.norm.scale if config.handle_tree else 0.0
    parents, pivots = handle_tree(setup.ref_samples.xy, ref_ids, len(handles), radius, handles,
                                  config.joint_min_turn, config.tree_angle_scale, np.pi,
                                  config.tree_gap_scale * radius, _along(setup, config),
                                  None if config.tree_open_joint < 0
                                  else config.tree_open_joint * config.tree_gap_scale * radius,
                                  handle_motion(handles, ref_ids, setup.ref_samples.xy)
                                  if config.tree_root != "contacts" else None,
                                  config.tree_root == "motion")
    if parents is not None and config.free_from_mirrors:
        parents = free_from_mirrors(handles, parents)
    if parents is not None:
        parents, pivots = constraints.override_tree(
            parents, pivots, active.parents if active else (), setup.ref_samples.xy, ref_ids,
            handles, radius)
    unsatisfied = constraints.report(active, corrections, setup.ref_samples.xy, ref_ids,
                                     handles, parents, config)
    return SolveResult(
        ref_samples=setup.ref_samples, def_samples=setup.def_samples, handles=handles,
        pivots=pivots, ref_labels=ref_ids, def_labels=state.def_ids,
        correspondence=correspondence, energies=state.energies, timings=timings,
        parents=parents, samples_per_curve=setup.per_curve, unsatisfied=unsatisfied,
    )
