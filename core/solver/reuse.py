"""What one solve leaves for the next solve of the same drawings (issue 13: fast re-solves).

A re-solve after a correction changes little: pins only add candidate transforms and data
costs near the pins; *together*, *apart*, *lock* and *parent* only constrain labels (a lock
also adds its transform); names change nothing the solver reads. So the samples, fields and
shape contexts (:class:`~.state.Setup`), the pruned initial pool of candidate transforms
(Algorithm 3) with the random generator's state after it, the data costs (eq. 4.3) of every
initial candidate in both directions and the graph cuts of byte-identical problems are the
same as in the previous solve, and :class:`Reuse` keeps them.

Everything is keyed exactly — the drawings' curves and the whole :class:`~toonrig.core.config.
Config` for the set-up, each candidate's parameters (bytes) for a data-cost column, the
digest of the whole problem for a graph cut — so a re-solve with a cache returns exactly what
a full solve with the same corrections returns; a changed drawing or setting misses and
solves from scratch. Used by ``loop.iter_solve(reuse=...)``: the app keeps one per window.

That exact re-solve still runs every iteration's graph cuts, since a pin changes their
costs (a 250-curve sprite: ~5 s). So with ``Config.resolve_iterations`` > 0 (the default) a
re-solve with other corrections is *warm*: it starts from the state the newest previous solve
ended in (its handles and labels, :meth:`Reuse.warm_state`, ``stages.warm_start``) and runs
only the last ``resolve_iterations`` iterations of Algorithm 1 with the new constraints — the
animator's next correction refines the rig on screen instead of re-deriving it, and takes
about a second. Its result is then not bit for bit a solve from scratch's (docs/solver.md
compares them); ``resolve_iterations=0`` restores the exact re-solve.
"""

from __future__ import annotations

import hashlib
import threading
from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Any

import numpy as np
from numpy.typing import NDArray

from ..config import Config
from ..corrections import Corrections
from ..drawing import Drawing
from ..geometry import Array
from . import candidates as cand
from .graphcut import CutProblem, Labelling
from .state import Setup, State, filled_curves, prepare

#: ``Config`` fields that do not change what is kept (the cache's own bound).
UNKEYED = frozenset({"reuse_megabytes", "resolve_iterations"})
#: Most finished states kept (one per set of label-changing corrections, newest kept).
KEPT_STATES = 8
#: Most graph-cut results kept (newest kept; a solve makes 3 per iteration).
KEPT_CUTS = 64


def corrections_key(corrections: Corrections | None) -> bytes:
    """Digest of the corrections that change the solve before its last stage (pins,
    *together*, *apart*, locks); *parent* and names change only ``stages.finish``."""
    if corrections is None:
        corrections = Corrections()
    text = repr((corrections.pins, corrections.together, corrections.apart, corrections.lock))
    return hashlib.blake2b(text.encode(), digest_size=20).digest()


def key_of(reference: Drawing, deformed: Drawing, config: Config) -> bytes:
    """Digest of what the kept set-up depends on: both drawings' curves, which of them are
    filled (``state.filled_curves``: mirrored candidates, branch targets) and every setting."""
    digest = hashlib.blake2b(digest_size=20)
    for drawing in (reference, deformed):
        for array in (drawing.curves, drawing.subpath_start, drawing.subpath_closed,
                      filled_curves(drawing)):
            digest.update(np.ascontiguousarray(array).tobytes())
            digest.update(repr(array.shape).encode())
    digest.update(repr([(f.name, getattr(config, f.name)) for f in fields(config)
                        if f.name not in UNKEYED]).encode())
    return digest.digest()


def column_keys(pool: cand.Candidates) -> list[bytes]:
    """One exact key per candidate: its angle, shift and mirror flag as bytes."""
    rows = np.concatenate([pool.angle[:, None], pool.shift, pool.mirror[:, None]], axis=1)
    rows = np.ascontiguousarray(rows, dtype=np.float64)
    return [row.tobytes() for row in rows]


@dataclass(frozen=True, eq=False)
class Kept:
    """What a finished solve leaves (picklable: the app's solver child sends it back).

    Attributes
    ----------
    key : bytes
        :func:`key_of` the drawings and settings.
    setup : Setup
        Samples, fields, shape contexts and neighbour graphs.
    initial : Candidates
        The pruned initial pool (``L0`` candidates).
    rng_state : dict
        The random generator's state right after the initial pool was made.
    fwd, rev : (n, L0), (m, L0) float64 or None
        Forward data costs of ``initial`` and reverse data costs of its inverses (no pins);
        ``None`` when they did not fit in ``Config.reuse_megabytes``.
    cuts : dict of bytes -> Labelling
        The graph cuts of the solve, by problem digest.
    finals : dict of bytes -> State
        The state each recent solve reached before ``stages.finish`` (without its data costs),
        by :func:`corrections_key`: a re-solve that only re-parents or names goes straight to
        the finish.
    """

    key: bytes
    setup: Setup
    initial: cand.Candidates
    rng_state: dict[str, Any]
    fwd: Array | None
    rev: Array | None
    cuts: dict[bytes, Labelling] = field(default_factory=dict)
    finals: dict[bytes, State] = field(default_factory=dict)


class Reuse:
    """A box for the :class:`Kept` of the last solve, read and refilled by each solve.

    ``kept`` may be set from outside (the app moves it between processes). Not thread-safe:
    one solve at a time per box.
    """

    def __init__(self, kept: Kept | None = None) -> None:
        self.kept = kept
        #: how much the last solve reused: ``"setup"``, ``"columns"`` (count), ``"cuts"``
        self.stats: dict[str, int] = {}
        self._run: _Run | None = None

    def matches(self, reference: Drawing, deformed: Drawing, config: Config) -> bool:
        """Whether the kept state is for these drawings and settings."""
        return self.kept is not None and self.kept.key == key_of(reference, deformed, config)

    # --- hooks called by loop.iter_solve -----------------------------------------------------

    def prepare(self, reference: Drawing, deformed: Drawing, config: Config) -> Setup:
        """The kept set-up if it is for these drawings and settings, else a new one."""
        key = key_of(reference, deformed, config)
        old = self.kept if self.kept is not None and self.kept.key == key else None
        self._run = _Run(key, old, config)
        self.stats = {"setup": int(old is not None), "columns": 0, "cuts": 0, "final": 0,
                      "warm": 0}
        if self._run.setup is None:
            self._run.setup = prepare(reference, deformed, config)
        return self._run.setup

    def initial_pool(self, make: Callable[[], cand.Candidates | None],
                     rng: np.random.Generator) -> cand.Candidates | None:
        """The kept initial pool (``rng`` set to its state after making it), else ``make()``."""
        run = self._require()
        if run.old is not None:
            rng.bit_generator.state = run.old.rng_state
            run.start(run.old.initial, run.old.fwd, run.old.rev)
            return run.old.initial
        pool = make()
        if pool is not None:
            run.rng_state = dict(rng.bit_generator.state)
            run.start(pool, None, None)
        return pool

    def cost_matrix(self, direction: str) -> Callable[..., Array | None]:
        """``candidates.cost_matrix`` for one direction, the initial candidates' columns kept."""
        run = self._require()

        def costs(pool: cand.Candidates, points: Array, tangents: Array, nearest: Any,
                  config: Config, cancel: threading.Event | None = None,
                  descriptors: NDArray[np.float32] | None = None) -> Array | None:
            out = run.costs(direction, pool, points, tangents, nearest, config, cancel,
                            descriptors)
            if out is not None:
                self.stats["columns"] = run.hits
            return out

        return costs

    def cut(self, problem: CutProblem, cancel: threading.Event | None = None) -> Labelling:
        """``problem.solve(cancel)``, answered from the last solve when it is the same cut."""
        result = self.kept_cut(problem)
        if result is None:
            result = problem.solve(cancel)
            self.keep_cut(problem, result)
        return result

    def kept_cut(self, problem: CutProblem) -> Labelling | None:
        """The last solve's answer to this very cut (kept for the next solve too), or
        ``None``."""
        run = self._require()
        result = run.old.cuts.get(problem.digest) if run.old is not None else None
        if result is not None:
            self.stats["cuts"] += 1
            self.keep_cut(problem, result)
        return result

    def keep_cut(self, problem: CutProblem, result: Labelling) -> None:
        """Keep ``result`` of ``problem`` for the next solve (not when it was cancelled)."""
        if result.cancelled:
            return
        run = self._require()
        run.cuts.pop(problem.digest, None)
        run.cuts[problem.digest] = result

    def finished_state(self, corrections: Corrections | None) -> State | None:
        """The state a previous solve with the same pins, *together*, *apart* and locks
        reached before its finish (``None`` if there is none): the loop then only finishes."""
        run = self._require()
        key = corrections_key(corrections)
        state = run.old.finals.get(key) if run.old is not None else None
        if state is not None:
            self.stats["final"] = 1
        return state

    def warm_state(self, config: Config) -> State | None:
        """The state the newest previous solve of these drawings and settings reached before
        its finish, to start a re-solve from (``None`` when ``config.resolve_iterations`` is
        0, there is none, or it asks for every iteration anyway)."""
        run = self._require()
        runs = config.iterations + config.fine_iterations
        if (config.resolve_iterations <= 0 or run.old is None or not run.old.finals
                or config.resolve_iterations >= runs):
            return None
        self.stats["warm"] = 1
        return list(run.old.finals.values())[-1]

    def keep_state(self, corrections: Corrections | None, state: State) -> None:
        """Remember the state before the finish, for :meth:`finished_state` (and as the newest,
        for :meth:`warm_state`)."""
        run = self._require()
        run.finals.pop(corrections_key(corrections), None)
        run.finals[corrections_key(corrections)] = state.but(d_fwd=None, d_rev=None,
                                                             fwd_labels=None, rev_labels=None)

    def finish(self) -> None:
        """Keep this solve's state for the next one (called once the solve completed)."""
        run = self._require()
        kept = run.kept()
        if kept is not None:
            self.kept = kept
        self._run = None

    def ensure(self, reference: Drawing, deformed: Drawing, config: Config) -> Kept:
        """The kept state for these drawings and settings, made now (set-up and initial
        pool, no data costs) when the box holds none: e.g. for a rig opened from a file,
        whose candidates the app ranks for *Next alternative*. The next solve reuses it."""
        if self.kept is not None and self.matches(reference, deformed, config):
            return self.kept
        from .stages import initial_pool

        setup = self.prepare(reference, deformed, config)
        rng = np.random.default_rng(config.seed)  # as loop.iter_solve seeds it
        self.initial_pool(lambda: initial_pool(setup, config, rng, None), rng)
        run = self._require()
        kept = run.kept()
        assert kept is not None
        self.kept, self._run = kept, None
        return kept

    def _require(self) -> _Run:
        if self._run is None:
            raise RuntimeError("Reuse.prepare must be called first")
        return self._run


class _Run:
    """One solve's bookkeeping: the kept columns by candidate key, and what is new."""

    def __init__(self, key: bytes, old: Kept | None, config: Config) -> None:
        self.key, self.old, self.config = key, old, config
        self.rng_state: dict[str, Any] = old.rng_state if old is not None else {}
        self.initial: cand.Candidates | None = None
        self.index: dict[str, dict[bytes, int]] = {}
        self.tables: dict[str, Array | None] = {}
        self.cuts: dict[bytes, Labelling] = dict(old.cuts) if old is not None else {}
        self.finals: dict[bytes, State] = dict(old.finals) if old is not None else {}
        self.hits = 0
        self.decided: set[str] = set()
        self.setup: Setup | None = old.setup if old is not None else None

    def start(self, initial: cand.Candidates, fwd: Array | None, rev: Array | None) -> None:
        self.initial = initial
        self.index = {"forward": {k: i for i, k in enumerate(column_keys(initial))},
                      "reverse": {k: i for i, k in enumerate(column_keys(initial.inverse()))}}
        self.tables = {"forward": fwd, "reverse": rev}
        self.decided = {d for d, table in self.tables.items() if table is not None}

    def costs(self, direction: str, pool: cand.Candidates, points: Array, tangents: Array,
              nearest: Any, config: Config, cancel: threading.Event | None,
              descriptors: NDArray[np.float32] | None) -> Array | None:
        index, table = self.index.get(direction, {}), self.tables.get(direction)
        where = np.array([index.get(k, -1) for k in column_keys(pool)], dtype=np.int64)
        if table is not None and table.shape[0] == points.shape[0]:
            missing = np.flatnonzero(where < 0)
        else:
            table, missing = None, np.arange(len(pool))
        out = np.empty((points.shape[0], len(pool)))
        if table is not None:
            have = np.flatnonzero(where >= 0)
            out[:, have] = table[:, where[have]]
            self.hits += int(have.size)
        if missing.size:
            new = cand.cost_matrix(pool.take(missing), points, tangents, nearest, config,
                                   cancel, descriptors)
            if new is None:
                return None
            out[:, missing] = new
        if direction not in self.decided and self.initial is not None:
            self._keep(direction, out, where)
        return out

    def _keep(self, direction: str, costs: Array, where: NDArray[np.int64]) -> None:
        """Keep the initial candidates' columns once all of them were computed, within the
        ``reuse_megabytes`` bound."""
        assert self.initial is not None
        n0 = len(self.initial)
        have = np.flatnonzero(where >= 0)
        if np.unique(where[have]).size < n0:
            return  # not all of them in this pool (yet)
        self.decided.add(direction)
        if costs.shape[0] * n0 * 8 > self.config.reuse_megabytes * 2**20 / 2:
            return
        table = np.empty((costs.shape[0], n0))
        table[:, where[have]] = costs[:, have]
        self.tables[direction] = table

    def kept(self) -> Kept | None:
        if self.setup is None or self.initial is None:
            return None
        finals = dict(list(self.finals.items())[-KEPT_STATES:])
        cuts = dict(list(self.cuts.items())[-KEPT_CUTS:])
        return Kept(self.key, self.setup, self.initial, self.rng_state,
                    self.tables.get("forward"), self.tables.get("reverse"), cuts, finals)
