"""*Next alternative* for a solved handle (Qt-free): the usual look-alikes of its transform.

For handle ``h`` of a solved rig: the solved transform, its half-turn about the cluster's
centre, its mirror image across the cluster's long axis, and the other places the solver's own
candidates fit the cluster (the other arm's place: ``core.solver.alternatives.other_places``,
ranked by the data costs the solve kept, :mod:`toonrig.core.solver.reuse`), each re-fitted to
the deformed curves there (ICP). All in root user space.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from toonrig.core.geometry import Array, compose, reflection, rigid
from toonrig.core.solver import candidates as cand
from toonrig.core.solver.alternatives import other_places
from toonrig.core.solver.constraints import transform_to_units
from toonrig.core.solver.refit import refit_handle
from toonrig.core.solver.reuse import Reuse

#: Names of the alternatives, in the order :func:`alternatives` gives them.
NAMES = ("solved", "half-turn", "mirrored")


def look_alikes(rig: Any, h: int) -> list[Array]:
    """Solved, half-turned and mirrored transforms of handle ``h`` (root user space)."""
    base = rig.result
    pts = base.ref_samples.xy[base.ref_labels == h]
    centre = pts.mean(0) if pts.size else base.pivots[h]
    solved = base.handles[h]
    half = compose(solved, rigid(np.pi, np.zeros(2), pivot=centre))
    mirror = compose(solved, reflection(rig.axes[h], centre))
    return [solved, half, mirror]


def places(rig: Any, h: int, box: Reuse) -> list[Array]:
    """The other places the solver's candidates fit handle ``h``'s cluster (root user space).

    Uses (or makes, once: a rig opened from a file) the set-up and initial candidates kept in
    ``box`` for the rig's drawings and settings; empty if its samples are not the rig's.
    """
    config = rig.config
    kept = box.ensure(rig.reference, rig.deformed, config)
    setup, result = kept.setup, rig.result
    if len(setup.ref_samples) != len(result.ref_samples) or not np.array_equal(
            setup.ref_samples.xy, result.ref_samples.xy):
        return []
    rows = np.flatnonzero(result.ref_labels == h)
    if rows.size == 0:
        return []
    if kept.fwd is not None:
        costs = kept.fwd[rows]
    else:
        found = cand.cost_matrix(kept.initial, setup.p[rows], setup.v[rows], setup.def_field,
                                 config, None, setup.p_desc[rows])
        assert found is not None
        costs = found
    matrices = kept.initial.matrices()
    solved = transform_to_units(result.handles[h], setup.norm)
    picked = other_places(costs, matrices, setup.p[rows], solved, config)
    empty = np.zeros((0, 2))
    fitted = [refit_handle(matrices[k], setup.p[rows], empty, setup.ref_field, setup.def_field,
                           config) for k in picked.tolist()]
    if not fitted:
        return []
    return list(setup.norm.transforms_to_root(np.stack(fitted)))


def alternatives(rig: Any, h: int, box: Reuse | None) -> list[tuple[str, Array]]:
    """Every alternative of handle ``h``, named: :func:`look_alikes` then :func:`places`."""
    out = list(zip(NAMES, look_alikes(rig, h), strict=True))
    if box is not None:
        out += [(f"other place {k + 1}", m) for k, m in enumerate(places(rig, h, box))]
    return out
