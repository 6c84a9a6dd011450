"""The solver: Algorithm 1's main loop as a generator of immutable snapshots.

The stages are pure functions over a frozen state (:mod:`.stages`, :mod:`.state`); this module
only calls them in order, times them and yields a :class:`~.result.Snapshot` after each. The
first snapshot carries the samples the labels refer to, so a viewer needs no sampler of its own.
"""

from __future__ import annotations

import threading
from collections.abc import Generator
from dataclasses import replace
from typing import Any, TypeVar

import numpy as np

from ..config import DEFAULT_CONFIG, Config
from ..corrections import Corrections
from ..drawing import Drawing
from ..geometry import Array
from . import constraints, helper, oneway, stages
from .coarse import applies, coarse_problem
from .elastic import target_hook
from .progress import ProgressCallback, Watch
from .result import STAGES, Snapshot, SolveResult
from .reuse import Reuse
from .stages import coverage, cross_pairs, follow_repair
from .state import Clock, State, below_the_curve, contact_radius, prepare, stopped

T = TypeVar("T")

__all__ = ["contact_radius", "coverage", "cross_pairs", "follow_repair", "iter_solve", "solve"]


def iter_solve(
    reference: Drawing,
    deformed: Drawing,
    config: Config = DEFAULT_CONFIG,
    cancel: threading.Event | None = None,
    corrections: Corrections | None = None,
    progress: ProgressCallback | None = None,
    reuse: Reuse | None = None,
) -> Generator[Snapshot, None, SolveResult | None]:
    """Solve correspondence and handles, yielding a :class:`Snapshot` after every stage.

    Parameters
    ----------
    reference, deformed : Drawing
        The two key frames (any curve counts).
    config : Config
        Every parameter.
    cancel : threading.Event, optional
        When set, the generator stops at the next check (also inside long stages) and
        returns ``None``.
    corrections : Corrections, optional
        The animator's corrections, applied as constraints (:mod:`.constraints`); those the
        result does not satisfy are listed in ``SolveResult.unsatisfied``.
    progress : callable, optional
        Called with a :class:`~.progress.Progress` (stage name, fraction of it done, overall
        fraction) from inside the stages: at every stage's start and then at most every
        0.2 s, so a long stage still reports (and checks ``cancel``) well within a second.
    reuse : Reuse, optional
        What the previous solve of the same drawings and settings left (samples, initial
        candidates, their data costs, identical cuts: :mod:`.reuse`); refilled by this solve.
        The result is exactly the one without it.

    Returns
    -------
    SolveResult or None
        Through ``StopIteration.value``; ``None`` when cancelled.
    """
    clock = Clock()
    watch = Watch(cancel, progress)  # passed to the stages wherever they take ``cancel``
    # The hybrid: whole-curve iterations, then ``sample_label_iterations`` with labels below
    # the curve from where they left off (docs/solver.md, "Labels below the curve").
    fine = config.fine_iterations
    runs = config.iterations + fine
    total = runs * len(STAGES)
    watch.iterations = runs  # and the refinement's once the set-up says it is coarse to fine

    def enter(stage: str, it: int, index: int, lo: float = 0.0, hi: float = 1.0) -> bool:
        """``stage`` runs as the part ``[lo, hi]`` of snapshot stage ``index`` of ``it``."""
        base = it * len(STAGES) + index
        return watch.stage(stage, (base + lo) / total, (base + hi) / total, it)

    enter("sampling", 0, 0, 0.0, 0.2)
    coarse_setup = setup = (prepare if reuse is None else reuse.prepare)(reference, deformed,
                                                                         config)
    fine_setup = below_the_curve(setup) if fine else setup
    coarse, fine_config = config, config.replace(curve_level_clusters=False)
    rng = np.random.default_rng(config.seed)
    active = constraints.prepare(corrections, reference, setup.ref_samples, setup.def_samples,
                                 setup.norm, config)
    done = reuse.finished_state(corrections) if reuse is not None else None
    warm = reuse.warm_state(config) if reuse is not None and done is None else None
    # Coarse to fine (issue 16, :mod:`.coarse`): a big drawing's iterations on a subset of its
    # samples, then ``refine_iterations`` more at full resolution.
    small = (coarse_problem(reference, deformed, setup, config)
             if applies(setup, config) and warm is None and done is None else None)
    if small is not None:
        runs_all = runs + config.refine_iterations
        total = runs_all * len(STAGES)
        small_coarse = small.setup
        small_fine = below_the_curve(small_coarse) if fine else small_coarse
        small_active = constraints.prepare(corrections, reference, small_coarse.ref_samples,
                                           small_coarse.def_samples, small_coarse.norm, config)
    else:
        runs_all = runs
    watch.iterations = runs_all
    clock.tick("sampling")
    if enter("candidates", 0, 0, 0.2, 1.0):
        return None
    pool_setup = small.setup if small is not None else setup
    # the first iteration has about one label per sample (up to ``max_local_candidates``)
    helper.prestart(pool_setup.m * min(pool_setup.n, config.max_local_candidates), config)
    if reuse is None:
        initial = stages.initial_pool(pool_setup, config, rng, watch)
    else:
        initial = reuse.initial_pool(lambda: stages.initial_pool(pool_setup, config, rng, watch),
                                     rng)
    clock.tick("candidates")
    if initial is None:
        return None
    if reuse is not None and done is not None:
        # only parents or names changed since that solve: finish it again, with the set-up and
        # settings of its last iteration (below the curve when ``fine``)
        setup, config = (fine_setup, fine_config) if fine else (coarse_setup, coarse)
        yield stages.snapshot(setup, done, "refit", runs - 1, config.replace(iterations=runs),
                              float("nan"), clock.elapsed(), with_samples=True)
        result = stages.finish(setup, done, config, clock.timings, active, corrections)
        clock.tick("final")
        reuse.keep_state(corrections, done)
        reuse.finish()
        return replace(result, cpu_timings=clock.cpu)
    first = 0
    here = small_active if small is not None else active
    if warm is None:
        # ``initial`` is the pool random labels are drawn from in later iterations (4.8).
        state = State(pool=constraints.with_candidates(initial, here),
                      ref_ids=np.full(pool_setup.n, -1, np.int64),
                      def_ids=np.full(pool_setup.m, -1, np.int64))
    else:  # another correction: the last iterations again, from where the last solve ended
        first = runs - config.resolve_iterations
        warmed = stages.warm_start(setup, warm, initial, config, rng, watch.heartbeat)
        if warmed is None:
            return None
        state = warmed.but(pool=constraints.with_candidates(warmed.pool, active))
    full = small is None  # whether the iterations run at full resolution yet

    def snap(state: State, stage: str, it: int, energy: float) -> Snapshot:
        # always on every sample: the coarse iterations' labels carried along the curves
        shown = state if full or small is None else small.labels(state)
        return stages.snapshot(coarse_setup, shown, stage, it,
                               config.replace(iterations=runs_all), energy, clock.elapsed(),
                               with_samples=(it == first and stage == "candidates"))

    goal: tuple[Array, Array | None] | None = None  # elastic targets (forward, reverse)
    pace: dict[str, tuple[float, int]] = {}  # the last forward cut's seconds (helper's cue)
    for it in range(first, runs_all):
        # labels below the curve from ``coarse.iterations`` on; the refinement (``it >=
        # runs``) as the last coarse iteration
        below = it >= coarse.iterations and (it < runs or fine > 0)
        config = fine_config if below else coarse
        if not full and it == runs:  # the coarse solve is done: on to every sample
            assert small is not None
            full, here = True, active
        if full:
            setup = fine_setup if below else coarse_setup
        else:
            assert small is not None
            setup = small_fine if below else small_coarse
        if small is not None and it == runs:  # from the coarse handles and labels
            energies = state.energies
            # its pool: the coarse handles, their half-turns and joint-keeping alternatives and
            # ``refine_random_labels`` of the initial pool
            warmed = stages.warm_start(setup, small.carry(state), initial,
                                       config.replace(random_labels=config.refine_random_labels),
                                       rng, watch.heartbeat)
            if warmed is None:
                return None
            state = warmed.but(energies=energies,
                               pool=constraints.with_candidates(warmed.pool, active))
        hook = constraints.cost_hook(here, config)
        if small is None and it >= max(1, config.elastic_after):
            state, goal = stages.elastic(setup, state, config)
        if goal is not None:  # the elastic targets along the strokes (:mod:`.elastic`)
            fwd_goal, rev_goal = goal
            hook = target_hook(fwd_goal, setup.p, config, hook,
                               None if rev_goal is None else (setup.q, rev_goal))
        if below:  # a sample leaves its handle only for a clearly better fit
            locked = None
            if config.sample_label_targeted_only:  # only along strokes the warp matched
                fwd = np.isnan(goal[0][:, 0]) if goal is not None else np.ones(setup.n, bool)
                rev = (np.isnan(goal[1][:, 0]) if goal is not None and goal[1] is not None
                       else np.ones(setup.m, bool))
                locked = (fwd, rev)
            hook = stages.stay_hook(state, config.sample_label_margin,
                                    config.sample_label_free_cost, config.data_cost_cap, hook,
                                    locked, config.chunk_elements)
        yield snap(state, "candidates", it, float("nan"))
        # forward, then reverse; a big drawing's reverse cut beside the forward one
        def enter_way(direction: str, it: int = it) -> bool:
            return enter(direction, it, 1 if direction == "forward" else 2)

        for way in oneway.both_ways(setup, state, config, watch, enter_way, hook, reuse,
                                    pace):
            if way is None or stopped(watch):
                return None
            direction, state, energy = way
            clock.tick(direction)
            yield snap(state, direction, it, energy)
        if enter("bidirectional", it, 3):
            return None
        step = stages.bidirectional(setup, state, config, watch, reuse)
        clock.tick("bidirectional")
        if step is None or stopped(watch):
            return None
        state, energy = step
        state = stages.enforce(setup, state, here, config)
        yield snap(state, "bidirectional", it, energy)
        if enter("refit", it, 4):
            return None
        state = stages.lock(stages.refit(setup, state, config), here)
        clock.tick("refit")
        yield snap(state, "refit", it, energy)
        if stopped(watch):
            return None
        if it + 1 < runs_all and (full or it + 1 < runs):
            # the last iteration builds no next pool, nor the last coarse one (warm_start does)
            pooled = stages.next_pool(setup, state, initial, config, rng, watch.heartbeat)
            if pooled is None:
                return None
            state = pooled.but(pool=constraints.with_candidates(pooled.pool, here))
    state = stages.prefer_rotations(setup, state, config, initial)
    if reuse is not None:
        reuse.keep_state(corrections, state)
    result = stages.finish(setup, state, config, clock.timings, active, corrections)
    clock.tick("final")
    if reuse is not None:
        reuse.finish()
    return replace(result, cpu_timings=clock.cpu)


def solve(
    reference: Drawing, deformed: Drawing, config: Config = DEFAULT_CONFIG,
    cancel: threading.Event | None = None, corrections: Corrections | None = None,
    progress: ProgressCallback | None = None, reuse: Reuse | None = None,
) -> SolveResult | None:
    """Run :func:`iter_solve` to the end and return its result (``None`` if cancelled)."""
    return run_to_end(iter_solve(reference, deformed, config, cancel, corrections, progress,
                                 reuse))


def run_to_end(generator: Generator[Any, None, T]) -> T:
    """Drain a solver generator, dropping its snapshots, and return what it returns."""
    while True:
        try:
            next(generator)
        except StopIteration as stop:
            return stop.value  # type: ignore[no-any-return]
