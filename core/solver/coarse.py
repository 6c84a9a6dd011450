"""Coarse to fine (issue 16): a big drawing's iterations on a subset of its samples.

Above ``Config.coarse_samples`` samples per frame, the iterations of Algorithm 1 run on an
evenly spaced subset of every curve's samples (about ``coarse_budget`` in all; every curve
keeps at least ``coarse_min_per_curve``), in the full solve's units; then
``Config.refine_iterations`` more run at full resolution, their first pool the coarse solve's
handles and their alternatives (:func:`.stages.warm_start`, as a warm re-solve starts, with
``refine_random_labels`` of the initial pool), their first labels the coarse labels carried
to every sample along its curve.
The graph cuts of the first iteration, whose ~2,000 labels made the cost grow with the
samples, then see only the subset, and the full samples only the handles and their
alternatives.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ..config import Config
from ..drawing import Drawing
from ..sampling import Samples
from .state import Setup, State, prepare

IntArray = NDArray[np.int64]


@dataclass(frozen=True, eq=False)
class Coarse:
    """The coarse problem of a big drawing.

    Attributes
    ----------
    setup : Setup
        The set-up on the subset (whole-curve clusters as the full one).
    ref_keep, def_keep : (n_c,), (m_c,) int64
        The full samples the subset keeps (sorted).
    ref_near, def_near : (n,), (m,) int64
        For every full sample, the kept sample (index into the subset) nearest to it along
        its own curve.
    """

    setup: Setup
    ref_keep: IntArray
    def_keep: IntArray
    ref_near: IntArray
    def_near: IntArray

    def carry(self, state: State) -> State:
        """``state`` of the coarse solve with its labels carried to every full sample."""
        initial = state.initial_costs
        return self.labels(state).but(
            d_fwd=None, d_rev=None, fwd_labels=None, rev_labels=None,
            initial_costs=None if initial is None else initial[self.ref_near])

    def labels(self, state: State) -> State:
        """``state`` with only its labels carried (for the snapshots)."""
        return state.but(ref_ids=state.ref_ids[self.ref_near],
                         def_ids=state.def_ids[self.def_near])


def evenly(curve: IntArray, budget: int, least: int) -> IntArray:
    """Indices of an evenly spaced subset of each curve's samples.

    Parameters
    ----------
    curve : (N,) int64
        Curve of each sample (a curve's samples consecutive, in order).
    budget : int
        About how many to keep in all: each curve keeps ``round(c * budget / N)`` of its ``c``
        samples, at least ``min(c, least)`` (so a drawing of more curves than ``budget /
        least`` keeps more than ``budget``).

    Returns
    -------
    (K,) int64, sorted
    """
    n = curve.size
    starts = np.flatnonzero(np.r_[True, curve[1:] != curve[:-1]])
    counts = np.diff(np.r_[starts, n])
    keep = np.clip(np.rint(counts * (budget / max(n, 1))), np.minimum(counts, least), counts)
    keep = keep.astype(np.int64)
    owner = np.repeat(np.arange(starts.size), keep)
    rank = np.arange(owner.size) - np.repeat(np.cumsum(keep) - keep, keep)
    # the j-th of k kept samples sits at the centre of the j-th of k equal parts of the curve
    offset = np.floor((rank + 0.5) * counts[owner] / keep[owner]).astype(np.int64)
    return starts[owner] + np.minimum(offset, counts[owner] - 1)


def nearest_kept(curve: IntArray, kept: IntArray) -> IntArray:
    """For every sample, the index into ``kept`` of the kept sample of its own curve nearest
    to it in sample order (ties to the earlier one). Every curve must keep one."""
    n = curve.size
    right = np.minimum(np.searchsorted(kept, np.arange(n)), kept.size - 1)
    left = np.maximum(right - 1, 0)
    idx = np.arange(n)
    ok_l = curve[kept[left]] == curve
    ok_r = curve[kept[right]] == curve
    d_l = np.where(ok_l, np.abs(idx - kept[left]), n + 1)
    d_r = np.where(ok_r, np.abs(idx - kept[right]), n + 1)
    out = np.where(d_l <= d_r, left, right)
    assert np.all(ok_l | ok_r), "every curve keeps a sample"
    return out.astype(np.int64)


def _take(samples: Samples, keep: IntArray) -> Samples:
    return Samples(xy=samples.xy[keep], tangent=samples.tangent[keep],
                   curve=samples.curve[keep], t=samples.t[keep])


def applies(setup: Setup, config: Config) -> bool:
    """Whether ``setup`` is big enough for the coarse solve."""
    return 0 < config.coarse_samples < max(setup.n, setup.m)


def coarse_problem(reference: Drawing, deformed: Drawing, setup: Setup, config: Config
                   ) -> Coarse:
    """The subset set-up of the full ``setup`` (see :func:`applies`)."""
    budget, least = config.coarse_budget, config.coarse_min_per_curve
    ref_keep = evenly(setup.ref_samples.curve, budget, least)
    def_keep = evenly(setup.def_samples.curve, budget, least)
    small = prepare(reference, deformed, config,
                    samples=(_take(setup.ref_samples, ref_keep),
                             _take(setup.def_samples, def_keep), setup.per_curve),
                    norm=setup.norm)
    return Coarse(setup=small, ref_keep=ref_keep, def_keep=def_keep,
                  ref_near=nearest_kept(setup.ref_samples.curve, ref_keep),
                  def_near=nearest_kept(setup.def_samples.curve, def_keep))


__all__ = ["Coarse", "applies", "coarse_problem", "evenly", "nearest_kept"]
