"""Re-solving a rig without solving where nothing the solve depends on changed (issue 13).

``toonrig rig --from RIG`` re-solves a rig with its corrections. A rig file keeps the solve's
*result* (the combined handles, labels and correspondences, the weights) but not what the
solve was made from (the candidate transforms and data costs, or for many keys the pairwise
solves before they were combined), and a fresh process has no in-memory cache
(:mod:`toonrig.core.solver.reuse` lives in the app's process). So what can be reused cheaply
is the whole result, when the inputs of the solve are unchanged:

* the settings are equal (every field: any change re-solves), and
* the corrections that act before the solve's last stage are equal — pins (with the key
  they name), *together*, *apart* and locks (:func:`~toonrig.core.solver.reuse.corrections_key`);
* *parent* corrections only added (an added parent re-hangs the tree at once, as the app's
  preview does; one taken away needs the solver's own tree, which the file does not keep).

Then the rig is the old one with the new timing, names and tree — no solve, no weights QP —
and keeps the animator's pose. :func:`preview_rig` is also what the app shows while
corrections are edited.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .config import Config
from .corrections import Corrections, fill_locks
from .rig import Rig
from .timeline import Timing


def reusable(old: Rig, config: Config, corrections: Corrections) -> bool:
    """Whether re-solving ``old`` with ``config`` and ``corrections`` (locks filled) would
    solve the same problem again (module docstring)."""
    from .solver.reuse import corrections_key

    if config != old.config:
        return False
    before = fill_locks(old.corrections, old.reference, old.curve_handles(), old.result.handles)
    if corrections_key(before) != corrections_key(corrections):
        return False
    return set(old.corrections.parent) <= set(corrections.parent)


def reuse_solve(old: Rig, config: Config, corrections: Corrections, timing: Timing
                ) -> Rig | None:
    """``old`` re-made with the new timing, tree and names, or ``None``: solve again."""
    if not reusable(old, config, corrections):
        return None
    rig = preview_rig(old, corrections) if corrections.parent != old.corrections.parent else \
        replace(old, corrections=corrections)
    return replace(rig, timing=timing)


def preview_rig(base: Rig, corrections: Corrections) -> Rig:
    """The solved rig ``base`` with what corrections change without a solve: locked
    transforms, the handle tree's *parent* edges and the names (re-skinned at once).

    Pins, *together* and *apart* need a Re-solve. Curves the drawing lacks are skipped.
    """
    from .corrections import CorrectionsError, handle_of_curves, resolve_curves
    from .solver.constraints import Group, override_tree

    res, ref = base.result, base.reference
    curve_handle = base.curve_handles()
    handles = np.array(res.handles, copy=True)
    for lock in corrections.lock:
        if lock.matrix is None:
            continue
        try:
            h = handle_of_curves(resolve_curves(lock.curves, ref), curve_handle)
        except CorrectionsError:
            continue
        handles[h] = np.asarray(lock.matrix, dtype=np.float64)
    parents = res.parents if res.parents is not None else np.full(res.n_handles, -1, np.int64)
    pairs = []
    labels = res.ref_labels
    for child, parent in corrections.parent:
        try:
            groups = [np.flatnonzero(np.isin(res.ref_samples.curve, resolve_curves((c,), ref)))
                      for c in (child, parent)]
        except CorrectionsError:
            continue
        pairs.append((Group(str(child), groups[0]), Group(str(parent), groups[1])))
    span = float(np.ptp(res.ref_samples.xy, axis=0).max()) if len(res.ref_samples) else 1.0
    new_parents, pivots = override_tree(parents, res.pivots, tuple(pairs), res.ref_samples.xy,
                                        labels, handles, 0.02 * span)
    result = replace(res, handles=handles, parents=new_parents, pivots=pivots)
    return replace(base, result=result, corrections=corrections)
