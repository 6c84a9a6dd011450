"""The rig: two key frames, the solved handles, skinning weights and an optional pose."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from .config import Config
from .corrections import EMPTY, Corrections, handle_names
from .drawing import Drawing
from .geometry import Array
from .pose import Pose, Skinner
from .solver.result import SolveResult
from .weights import control_weights, solve_weights


@dataclass(frozen=True, eq=False)
class Rig:
    """Everything needed to pose and in-between a character.

    Attributes
    ----------
    reference, deformed : Drawing
        The two key frames.
    config : Config
        The settings the rig was made with.
    result : SolveResult
        Correspondence, handles ``(H, 2, 3)`` and pivots ``(H, 2)``.
    weights : (N, H) float64
        Skinning weights per reference sample.
    control_weights : (n, 4, H) float64
        Skinning weights per reference control point (identical at joints).
    pose : Pose or None
        A pose made by the animator (``None``: none yet).
    warnings : tuple of str
        One-line warnings from building the rig (e.g. the weights QP fell back to one-hot
        weights); the CLI prints them and the app shows them.
    corrections : Corrections
        The corrections the rig was solved with (issue 13; empty by default).
    """

    reference: Drawing
    deformed: Drawing
    config: Config
    result: SolveResult
    weights: Array
    control_weights: Array
    pose: Pose | None = field(default=None)
    warnings: tuple[str, ...] = ()
    corrections: Corrections = field(default=EMPTY)

    @property
    def n_handles(self) -> int:
        """Number of handles ``H``."""
        return self.result.n_handles

    @property
    def pivots(self) -> Array:
        """Pivot of each handle in the reference frame ``(H, 2)``."""
        return self.result.pivots

    @property
    def parents(self) -> np.ndarray | None:
        """Parent of each handle ``(H,)`` (``-1``: root), or ``None`` (all roots)."""
        return self.result.parents

    @property
    def axes(self) -> Array:
        """Flip axis of each handle ``(H,)`` (radians; used by mirrored handles)."""
        return self.result.axes

    @property
    def solved_pose(self) -> Pose:
        """The solved deformed pose (the handles' transforms)."""
        return Pose(self.result.handles)

    @cached_property
    def skinner(self) -> Skinner:
        """The precomputed skinner of the reference control points."""
        return Skinner(self.reference.curves, self.control_weights)

    def target(self, posed: bool = False) -> Pose:
        """The timeline's target pose: the animator's pose if ``posed`` and set, else solved."""
        return self.pose if posed and self.pose is not None else self.solved_pose

    def frame(self, t: float, easing: str = "linear", target: Pose | None = None) -> Array:
        """Control points ``(n, 4, 2)`` at time ``t`` from the reference to ``target``.

        ``target`` defaults to the solved pose; ``t = 0`` is the reference drawing exactly.
        """
        target = self.solved_pose if target is None else target
        return self.skinner.frame(target, self.pivots, t, easing, self.parents, self.axes)

    def posed_curves(self, pose: Pose) -> Array:
        """Control points ``(n, 4, 2)`` of the reference drawing skinned by ``pose``."""
        return self.skinner.pose(pose)

    def with_pose(self, pose: Pose | None) -> Rig:
        """A copy holding ``pose``."""
        if pose is not None and pose.n_handles != self.n_handles:
            raise ValueError(f"pose has {pose.n_handles} handles, rig has {self.n_handles}")
        return replace(self, pose=pose)

    def curve_handles(self) -> np.ndarray:
        """The dominant handle of each reference curve ``(n,)`` (largest mean weight)."""
        return curve_handles(self.control_weights)

    @cached_property
    def names(self) -> list[str | None]:
        """The part name of each handle from the ``names`` corrections (``None``: unnamed)."""
        return handle_names(self.corrections, self.reference, self.curve_handles(),
                            self.n_handles)

    def handle_label(self, handle: int) -> str:
        """How a handle is named to the user: its part name, else ``"handle N"`` (1-based)."""
        name = self.names[handle] if 0 <= handle < self.n_handles else None
        return name if name else f"handle {handle + 1}"


def curve_handles(weights: Array) -> np.ndarray:
    """The handle with the largest mean weight over each curve's control points.

    Parameters
    ----------
    weights : (n, 4, H) float64

    Returns
    -------
    (n,) int64
    """
    weights = np.asarray(weights, dtype=np.float64)
    if weights.shape[-1] == 0:
        return np.zeros(weights.shape[0], dtype=np.int64)
    return weights.mean(1).argmax(1).astype(np.int64)


def build_rig(reference: Drawing, deformed: Drawing, result: SolveResult, config: Config,
              corrections: Corrections = EMPTY) -> Rig:
    """Compute skinning weights for a solved correspondence and bundle the rig.

    Parameters
    ----------
    reference, deformed : Drawing
    result : SolveResult
        From :func:`toonrig.core.solver.solve`.
    config : Config
    corrections : Corrections
        What the result was solved with (kept in the rig and its file).

    Returns
    -------
    Rig
    """
    notes: list[str] = []
    weights = solve_weights(result, reference.curves, config, notes)
    cweights = control_weights(result.ref_samples, weights, reference.curves, config)
    if config.rigid_elements:
        from .rigidity import rigid_elements
        from .weights import user_tolerance

        cweights = rigid_elements(cweights, result.ref_samples, result.ref_labels,
                                  reference.curve_element, reference.curves,
                                  user_tolerance(result.ref_samples.xy, config))
    return Rig(reference, deformed, config, result, weights, cweights, None,
               corrections=corrections, warnings=tuple(notes))
