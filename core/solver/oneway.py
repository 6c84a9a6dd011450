"""The one-way labellings of an iteration (thesis eqs. 4.1-4.5), one after the other or at once.

:func:`unidirectional` labels one frame's samples: ``"forward"`` the reference samples with
the pool's transforms, ``"reverse"`` the deformed samples with their inverses (same label
ids). The two are independent, so :func:`both_ways` runs a big drawing's reverse cut in the
helper process (:mod:`.helper`) while this process cuts forward; the labellings are the same.
"""

from __future__ import annotations

import threading
import time
from collections.abc import Callable, Iterator
from dataclasses import replace
from typing import Any

import numpy as np

from ..config import Config
from ..geometry import Array
from . import candidates as cand
from . import helper
from .gapcut import refine
from .graphcut import CutProblem, Labelling, energy
from .progress import checkpoint, sub
from .reuse import Reuse
from .state import Setup, State

#: ``adjust(costs, labels, reverse, cancel) -> costs``: a change to one direction's data costs;
#: ``cancel`` (a checkpoint, or ``None``) is asked between blocks of work, ``None`` if it stops.
CostHook = Callable[[Array, cand.Candidates, bool, Any], Array | None]
#: One direction's outcome: (direction, new state, energy), or ``None`` when cancelled.
Step = tuple[str, State, float] | None


def costs_of(setup: Setup, state: State, direction: str, config: Config, cancel,
             adjust: CostHook | None = None, reuse: Reuse | None = None) -> Array | None:
    """One direction's data costs ``(sites, labels)`` (eq. 4.2), ``adjust`` applied (the
    animator's pins); ``None`` if cancelled."""
    if direction == "forward":
        labels_of, pts, tangents = state.pool, setup.p, setup.v
        field, desc = setup.def_field, setup.p_desc
    else:
        labels_of, pts, tangents = state.pool.inverse(), setup.q, setup.u
        field, desc = setup.ref_field, setup.q_desc
    cost_matrix = cand.cost_matrix if reuse is None else reuse.cost_matrix(direction)
    costs = cost_matrix(labels_of, pts, tangents, field, config, cancel, desc)
    if costs is not None and adjust is not None:
        # the hooks rewrite the whole table (half a second at 20,000 samples): a check on
        # each side of them
        if checkpoint(cancel, 1.0):
            return None
        costs = adjust(costs, labels_of, direction == "reverse", cancel)
        if costs is None or checkpoint(cancel, 1.0):
            return None
    return costs


def _problem(setup: Setup, direction: str, costs: Array, config: Config) -> CutProblem:
    edges = setup.ref_edges if direction == "forward" else setup.def_edges
    return CutProblem(costs, edges, np.full(len(edges), config.smooth_weight),
                      config.label_cost, config.gco_max_cycles, config.graphcut_backend,
                      config.cut_shortlist, config.cut_skip)


def _cut(problem: CutProblem, cancel, reuse: Reuse | None) -> Labelling:
    return problem.solve(cancel) if reuse is None else reuse.cut(problem, cancel)


def _labelled(state: State, direction: str, costs: Array, run: Labelling) -> Step:
    if run.cancelled:
        return None
    if direction == "forward":
        return direction, state.but(d_fwd=costs, fwd_labels=run.labels,
                                    ref_ids=run.labels), run.energy
    return direction, state.but(d_rev=costs, rev_labels=run.labels,
                                def_ids=run.labels), run.energy


def unidirectional(setup: Setup, state: State, direction: str, config: Config,
                   cancel: threading.Event | None, adjust: CostHook | None = None,
                   reuse: Reuse | None = None) -> tuple[State, float] | None:
    """Eqs. 4.1-4.5 in one direction: ``"forward"`` labels the reference samples with the
    pool's transforms, ``"reverse"`` the deformed samples with their inverses (same label ids).
    ``adjust(costs, labels, reverse)`` may change the data costs (the animator's pins);
    ``reuse`` answers the data costs and the cut from the previous solve where they are the same.
    Returns the new state and the labelling's energy, ``None`` if cancelled."""
    costs = costs_of(setup, state, direction, config, sub(cancel, 0.0, 0.6), adjust, reuse)
    if costs is None:
        return None
    run = _gap_refined(setup, state, direction, costs, config,
                       _cut(_problem(setup, direction, costs, config), cancel, reuse), cancel)
    step = _labelled(state, direction, costs, run)
    return None if step is None else (step[1], step[2])


def _gap_refined(setup: Setup, state: State, direction: str, costs: Array, config: Config,
                 run: Labelling, cancel=None) -> Labelling:
    """``run`` lowered in the joint-gap energy (:mod:`.gapcut`); ``run`` itself when
    ``gap_weight`` is 0 or the cut was cancelled."""
    if config.gap_weight <= 0.0 or run.cancelled:
        return run
    forward = direction == "forward"
    edges = setup.ref_edges if forward else setup.def_edges
    points = setup.p if forward else setup.q
    mats = (state.pool if forward else state.pool.inverse()).matrices()
    weights = np.full(len(edges), config.smooth_weight)
    labels, cancelled = refine(costs, edges, weights, points, mats, config.label_cost,
                               run.labels, config.gap_weight, config.gap_cap,
                               config.gap_candidates, config.gap_cycles, sub(cancel, 1.0, 1.0))
    # the energy reported stays eq. 4.1's (Potts), now of the refined labels
    return replace(run, labels=labels, cancelled=cancelled,
                   energy=energy(costs, edges, weights, config.label_cost, labels))


def reverse_result(pending: helper.Pending, cancel) -> Labelling:
    """The reverse cut from the helper (waiting here is the reverse cut's time)."""
    return pending.result(cancel)


def both_ways(setup: Setup, state: State, config: Config, cancel,
              enter: Callable[[str], bool], adjust: CostHook | None = None,
              reuse: Reuse | None = None, pace: dict[str, tuple[float, int]] | None = None
              ) -> Iterator[Step]:
    """Forward, then reverse :func:`unidirectional` steps, yielded in that order.

    ``enter(direction)`` starts each direction's progress stage (``True``: cancelled). When
    the reverse cut is big enough (:func:`.helper.wanted`), the reverse data costs come
    first and their cut goes to the helper process, while the forward costs are computed
    and cut here; the reverse then waits for the helper: the same labellings as one after
    the other. ``pace`` (one per solve) keeps how long the last forward cut took and its
    entries, which decide whether a later reverse cut is worth the helper
    (:func:`.helper.wanted`).
    """
    if enter("forward"):
        yield None
        return
    pace = {} if pace is None else pace
    entries = setup.m * len(state.pool)
    if not helper.wanted(entries, config, pace.get("forward")):
        start = time.perf_counter()
        forward = unidirectional(setup, state, "forward", config, cancel, adjust, reuse)
        pace["forward"] = (time.perf_counter() - start, entries)
        if forward is None:
            yield None
            return
        yield ("forward", *forward)
        state = forward[0]
        if enter("reverse"):
            yield None
            return
        reverse = unidirectional(setup, state, "reverse", config, cancel, adjust, reuse)
        yield None if reverse is None else ("reverse", *reverse)
        return
    # the reverse table first, so the helper cuts it while this process computes the forward
    # table and cuts it (neither depends on the other's labelling)
    d_rev = costs_of(setup, state, "reverse", config, sub(cancel, 0.0, 0.3), adjust, reuse)
    if d_rev is None:
        yield None
        return
    rev = _problem(setup, "reverse", d_rev, config)
    kept = reuse.kept_cut(rev) if reuse is not None else None
    pending = None if kept is not None else helper.submit(rev)
    try:
        if pending is not None:  # the same table, in the memory the helper reads it from
            rev = pending.problem
            d_rev = rev.data
        start = time.perf_counter()  # the forward costs and cut, as timed without the helper
        d_fwd = costs_of(setup, state, "forward", config, sub(cancel, 0.3, 0.6), adjust, reuse)
        if d_fwd is None:
            _stop(pending)
            yield None
            return
        forward_step = _labelled(state, "forward", d_fwd, _gap_refined(
            setup, state, "forward", d_fwd, config,
            _cut(_problem(setup, "forward", d_fwd, config), cancel, reuse), cancel))
        pace["forward"] = (time.perf_counter() - start, entries)
        if forward_step is None:
            _stop(pending)
            yield None
            return
        yield forward_step
        if enter("reverse"):
            _stop(pending)
            yield None
            return
        if kept is not None:
            run = kept
        elif pending is None:  # the helper was busy or could not start: cut here
            run = _cut(rev, cancel, reuse)
        else:
            run = reverse_result(pending, cancel)
            if reuse is not None:
                reuse.keep_cut(rev, run)
        yield _labelled(forward_step[1], "reverse", d_rev,
                        _gap_refined(setup, forward_step[1], "reverse", d_rev, config, run,
                                     cancel))
    finally:  # an error or a closed generator: stop the helper's cut, free the helper
        _stop(pending)  # (nothing if it was waited for: a pending cut is waited for once)


def _stop(pending: helper.Pending | None) -> None:
    """Stop the helper's cut of ``pending`` (if any, and not waited for yet)."""
    if pending is not None:
        pending.result(_CANCELLED)


_CANCELLED = threading.Event()
_CANCELLED.set()

__all__ = ["both_ways", "costs_of", "reverse_result", "unidirectional"]
