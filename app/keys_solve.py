"""The app's solve over many keys, reusing the pairwise solves an earlier run already made.

:func:`iter_solve_keys_reusing` is :func:`toonrig.core.solver.keys.iter_solve_keys` with a
cache: each key's pairwise solve (reference -> key ``k``) is looked up in ``known`` (one entry
per key, ``None`` to solve it) and only the missing pairs are solved; then the pairwise results
are combined into one set of handles exactly as the core does. Adding a key to a solved set
thus costs one pair and a combine. A pairwise result is only reusable when the reference, the
key, the (common) settings and the corrections are the same — the caller keys its cache so.
Nothing here imports Qt (it runs in the solver's child process).
"""

from __future__ import annotations

import threading
from collections.abc import Generator, Sequence
from dataclasses import dataclass, replace
from typing import Any

from toonrig.core.config import Config
from toonrig.core.drawing import Drawing


@dataclass(frozen=True, eq=False)
class KeysSolve:
    """What a many-key solve hands back to the app.

    Attributes
    ----------
    result : KeysResult
        The combined solve (one set of handles over every key).
    pairwise : tuple of SolveResult
        Each key's own pairwise solve before combining (what a re-solve can reuse).
    config : Config
        The settings every pair was solved with (the common samples per curve).
    reused : tuple of bool
        Per key: its pair came from ``known``.
    """

    result: Any
    pairwise: tuple[Any, ...]
    config: Config
    reused: tuple[bool, ...]

    @property
    def results(self) -> tuple[Any, ...]:
        return self.result.results  # type: ignore[no-any-return]

    @property
    def n_handles(self) -> int:
        return int(self.result.n_handles)


def effective_config(reference: Drawing, keys: Sequence[Drawing], config: Config) -> Config:
    """The settings every pair is solved with (the core's common samples per curve)."""
    from toonrig.core.solver.keys import common_config

    return common_config(reference, keys, config) if len(keys) > 1 else config


def iter_solve_keys_reusing(
    reference: Drawing,
    keys: Sequence[Drawing],
    config: Config,
    cancel: threading.Event | None = None,
    corrections: Any = None,
    known: Sequence[Any] | None = None,
    progress: Any = None,
) -> Generator[Any, None, KeysSolve | None]:
    """Solve every key against the reference (reusing ``known`` pairs), then combine.

    Snapshots are yielded for the pairs actually solved, tagged with their key
    (``Snapshot.key``, ``Snapshot.n_keys``). Returns a :class:`KeysSolve` through
    ``StopIteration.value`` (``None`` when cancelled); raises
    :class:`~toonrig.core.solver.keys.UnrelatedKeyError` for a key that shares nothing
    plausible with the reference.
    """
    from toonrig.core.solver import iter_solve
    from toonrig.core.solver.keys import check_plausible, combine_results

    keys = list(keys)
    if len(keys) < 2:
        raise ValueError("a solve over many keys needs at least two keys besides the reference")
    cfg = effective_config(reference, keys, config)
    known = list(known or [None] * len(keys))
    n_pairs = len(keys)
    pairwise, fits, reused = [], [], []
    for index, key in enumerate(keys, start=1):
        mine = corrections if index == 1 else _without_key_one(corrections)
        result = known[index - 1] if index - 1 < len(known) else None
        reused.append(result is not None)
        if result is None:
            def scaled(event: Any, index: int = index) -> None:
                if progress is not None:
                    progress(replace(event, overall=(index - 1 + event.overall) / n_pairs))

            gen = iter_solve(reference, key, cfg, cancel, mine,
                             scaled if progress is not None else None)
            while True:
                try:
                    snap = next(gen)
                except StopIteration as stop:
                    result = stop.value
                    break
                yield replace(snap, key=index, n_keys=n_pairs + 1)
            if result is None:
                return None
        fits.append(check_plausible(reference, key, result, cfg, index))
        pairwise.append(result)
    combined = combine_results(reference, keys, pairwise, cfg, tuple(fits))
    return KeysSolve(combined, tuple(pairwise), cfg, tuple(reused))


def _without_key_one(corrections: Any) -> Any:
    """Keys 2 …: pins and locks name key 1's points (as the core does)."""
    if corrections is None:
        return None
    return replace(corrections, pins=(), lock=())
