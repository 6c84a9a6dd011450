"""The app's cache of pairwise solves for re-solving many keys (issue 14). Qt-free.

A solve over many keys (:func:`toonrig.core.solver.keys.iter_solve_keys`) solves every key
against the reference, then combines. Its ``KeysResult.pairwise`` are kept here, keyed by what
they depend on — the reference, the key, the settings every pair is solved with (the common
samples per curve, :func:`effective_config`) and the corrections that pair takes (its own
pins and the curve corrections: a pin on key 3 re-solves key 3's pair only) — and handed back as
``known=`` to the next solve: adding a key to a solved set then costs one pair and a combine.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from toonrig.core.config import Config
from toonrig.core.drawing import Drawing


def effective_config(reference: Drawing, keys: Sequence[Drawing], config: Config) -> Config:
    """The settings every pair is solved with (the core's common samples per curve)."""
    from toonrig.core.solver.keys import common_config

    return common_config(reference, keys, config) if len(keys) > 1 else config


def _for_key(corrections: Any, key: int) -> Any:
    """What key ``key``'s pair depends on of the corrections (its pins, the curve ones)."""
    return corrections.for_key(key) if corrections is not None else None


class PairwiseCache:
    """Pairwise results by (reference, key, effective settings, corrections)."""

    def __init__(self) -> None:
        self._results: dict[tuple[int, int, Config, Any], Any] = {}

    def known(self, reference: Drawing, keys: Sequence[Drawing], config: Config,
              corrections: Any) -> list[Any]:
        """One entry per key: a reusable pairwise result, or ``None`` to solve it."""
        cfg = effective_config(reference, keys, config)
        return [self._results.get((id(reference), id(k), cfg, _for_key(corrections, i + 1)))
                for i, k in enumerate(keys)]

    def remember(self, reference: Drawing, keys: Sequence[Drawing], config: Config,
                 corrections: Any, pairwise: Sequence[Any]) -> None:
        cfg = effective_config(reference, keys, config)
        for i, (key, result) in enumerate(zip(keys, pairwise, strict=False)):
            self._results[(id(reference), id(key), cfg, _for_key(corrections, i + 1))] = result

    def __len__(self) -> int:
        return len(self._results)
