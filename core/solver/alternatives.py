"""Extra candidate labels that keep a handle's joints: half-turns and turns about the joint.

Added to the pool at the end of each iteration (thesis 4.8 adds random labels; these are
targeted ones). The joint repair (:mod:`toonrig.core.solver.repair`) then weighs them.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from ..config import Config
from ..geometry import Array, compose, rigid
from .joints import handle_tree


def flipped(handles: Array, points: Array, labels: NDArray[np.int64]) -> Array:
    """Each handle turned half a circle about its cluster's centre, ``(H, 2, 3)``.

    A limb outline is nearly symmetric end to end, so a handle and its half-turn fit the limb
    almost equally well; offering both lets the joints decide (``repair.py``) instead of the
    first match, which would swing the limb the wrong way round in every in-between.
    """
    counts = np.bincount(labels, minlength=len(handles)).astype(np.float64)
    centre = np.zeros((len(handles), 2))
    np.add.at(centre, labels, points)
    centre /= np.maximum(counts, 1.0)[:, None]
    half_turn = rigid(np.full(len(handles), np.pi), np.zeros((len(handles), 2)), pivot=centre)
    return compose(handles, half_turn)


def kinematic(handles: Array, points: Array, labels: NDArray[np.int64], radius: float,
              config: Config) -> Array:
    """Joint-keeping alternatives: each child handle turned about its joint with its parent.

    For every handle with a parent in the current tree, ``joint_angles`` transforms ``T_p ∘
    R(φ, J)`` (the parent's motion, then a turn by φ about their joint ``J``) over the full
    circle. A limb whose best local match lies elsewhere (a mirrored arm matching the other arm)
    then still has candidates that keep it on its own shoulder; the joint repair weighs them.

    Returns
    -------
    (K, 2, 3) float64
    """
    parents, pivots = handle_tree(points, labels, len(handles), radius, handles,
                                  config.joint_min_turn, config.tree_angle_scale)
    child = np.flatnonzero(parents >= 0)
    if child.size == 0:
        return np.zeros((0, 2, 3))
    angles = np.linspace(-np.pi, np.pi, config.joint_angles, endpoint=False)
    turn = rigid(np.tile(angles, child.size), np.zeros((child.size * angles.size, 2)),
                 pivot=np.repeat(pivots[child], angles.size, axis=0))
    base = np.repeat(handles[parents[child]], angles.size, axis=0)
    return compose(base, turn)
