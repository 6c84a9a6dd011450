"""What the solver yields (per-stage snapshots) and returns (the solved correspondence)."""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from ..geometry import Array
from ..sampling import Samples
from .joints import long_axes

#: Stage names, in the order a snapshot reports them within one iteration.
STAGES = ("candidates", "forward", "reverse", "bidirectional", "refit")


@dataclass(frozen=True, eq=False)
class Snapshot:
    """An immutable picture of the solver after one stage of one iteration.

    Attributes
    ----------
    stage : str
        One of :data:`STAGES`.
    iteration : int
        0-based iteration index.
    iterations : int
        Total number of iterations planned.
    ref_labels : (n,) int64
        Handle index per reference sample (``-1`` before any labelling). Handle indices refer
        to :attr:`handles` of this snapshot.
    def_labels : (m,) int64
        Handle index per deformed sample, same handle numbering.
    handles : (H, 2, 3) float64
        The handle transforms in play (reference -> deformed, root user space).
    energy : float
        Energy of the stage's optimisation (data + smoothness + label cost), ``nan`` if none.
    n_labels : int
        Number of candidate labels the stage optimised over.
    elapsed : float
        Seconds since the solve started.
    ref_samples, def_samples : Samples or None
        The samples the labels refer to (root user space): carried by the first snapshot of a
        solve only (``None`` in the others), so a viewer never samples a second time.
    """

    stage: str
    iteration: int
    iterations: int
    ref_labels: NDArray[np.int64]
    def_labels: NDArray[np.int64]
    handles: Array
    energy: float
    n_labels: int
    elapsed: float
    ref_samples: Samples | None = None
    def_samples: Samples | None = None
    key: int = 1
    n_keys: int = 2

    @property
    def progress(self) -> float:
        """Fraction of the whole solve (over every key) done, 0..1."""
        done = self.iteration * len(STAGES) + STAGES.index(self.stage) + 1
        pair = done / (self.iterations * len(STAGES))
        if self.n_keys <= 2:
            return pair
        return (self.key - 1 + pair) / (self.n_keys - 1)


@dataclass(frozen=True, eq=False)
class SolveResult:
    """The solved correspondence and handles (before skinning weights).

    Attributes
    ----------
    ref_samples, def_samples : Samples
        Samples of the reference (``n``) and deformed (``m``) frames, root user space.
    handles : (H, 2, 3) float64
        One rigid transform per handle, reference -> deformed, root user space.
    pivots : (H, 2) float64
        Each handle's pivot in the reference frame: its joint with its parent handle, or its
        cluster's centroid for a root handle (see :mod:`toonrig.core.solver.joints`).
    ref_labels : (n,) int64
        Handle of each reference sample.
    def_labels : (m,) int64
        Handle of each deformed sample.
    correspondence : (n,) int64
        Index of the deformed sample matched to each reference sample.
    energies : tuple of float
        Bidirectional energy per iteration.
    timings : dict
        Seconds spent per stage name, summed over iterations.
    parents : (H,) int64 or None
        Parent handle of each handle (``-1`` for roots); ``None`` means every handle is a root
        (each interpolated on its own about its pivot).
    samples_per_curve : int
        Samples per curve actually used (lower than asked when the drawing had to fit
        ``max_samples``; 0 when unknown, e.g. loaded from a rig file).
    unsatisfied : tuple of str
        The corrections the result does not satisfy, one line each, by name (issue 13).
    cpu_timings : dict
        CPU seconds (this process) per stage name, summed over iterations: on a shared
        machine a steadier measure than the wall-clock ``timings``.
    """

    ref_samples: Samples
    def_samples: Samples
    handles: Array
    pivots: Array
    ref_labels: NDArray[np.int64]
    def_labels: NDArray[np.int64]
    correspondence: NDArray[np.int64]
    energies: tuple[float, ...]
    timings: dict[str, float]
    parents: NDArray[np.int64] | None = None
    samples_per_curve: int = 0
    unsatisfied: tuple[str, ...] = ()
    cpu_timings: dict[str, float] = field(default_factory=dict)

    @property
    def n_handles(self) -> int:
        """Number of handles ``H``."""
        return int(self.handles.shape[0])

    @cached_property
    def axes(self) -> Array:
        """Long axis (radians) of each handle's reference cluster ``(H,)``: a handle drawn
        flipped between the keys turns over about it (``joints.long_axes``)."""
        return long_axes(self.ref_samples.xy, self.ref_labels, self.n_handles)
