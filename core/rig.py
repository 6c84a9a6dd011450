"""The rig: the key frames, the solved handles, skinning weights and an optional pose.

A rig holds ``N >= 2`` keys: the reference (key 0) and keys 1 … N-1 (issue 14). Key 1 is
``deformed`` / ``result`` (so everything written for two keys reads a many-key rig as its first
pair); keys 2 … are :attr:`Rig.more_keys`. Time runs from 0 (the reference) to ``N - 1`` (to
``N`` when the timing loops back): :mod:`toonrig.core.timeline`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from functools import cached_property

import numpy as np

from .config import Config
from .corrections import EMPTY, Corrections, handle_names
from .drawing import Drawing
from .geometry import Array
from .keyposes import EMPTY_POSES, KeyPoses, posed_transforms
from .pose import Pose, Skinner
from .sampling import Samples
from .solver.keys import KeysResult
from .solver.result import SolveResult
from .timeline import DEFAULT_TIMING, Timing, interpolate_between, locate, t_max
from .weights import control_weights, solve_weights


@dataclass(frozen=True, eq=False)
class Key:
    """One key of a rig besides the reference: its drawing and its solved pose.

    Attributes
    ----------
    drawing : Drawing
    samples : Samples
        The key's samples (``m`` of them).
    handles : (H, 2, 3) float64
        Every handle's transform reference -> this key (root user space).
    correspondence : (n,) int64
        The key sample matched to each reference sample.
    labels : (m,) int64
        Handle of each key sample.
    """

    drawing: Drawing
    samples: Samples
    handles: Array
    correspondence: np.ndarray
    labels: np.ndarray

    @property
    def pose(self) -> Pose:
        """The key's pose (its handles' transforms)."""
        return Pose(self.handles)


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
    more_keys : tuple of Key
        Keys 2 … N-1 (empty for a two-key rig); key 1 is ``deformed`` / ``result``.
    timing : Timing
        Easing and in-betweens per segment, and whether the keys loop back to the reference.
    colours : tuple of str
        Display colour (``#rrggbb``) of each handle, as the app showed it, so a saved and
        reopened rig looks the same (``handles[i].colour`` in the rig file); empty: none
        chosen yet (the app then derives them from the rig, see ``docs/app.md``).
    posed_keys : KeyPoses
        Over many keys: the animator's posed keys and breakdowns
        (:mod:`toonrig.core.keyposes`); the timeline without a ``target`` passes through them.
        Empty: the solved keys (always empty for two keys, whose pose is :attr:`pose`).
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
    more_keys: tuple[Key, ...] = ()
    timing: Timing = field(default=DEFAULT_TIMING)
    colours: tuple[str, ...] = ()
    posed_keys: KeyPoses = field(default=EMPTY_POSES)

    @property
    def n_keys(self) -> int:
        """Keys ``N``, the reference included (2 for a pair)."""
        return 2 + len(self.more_keys)

    @property
    def keys(self) -> tuple[Key, ...]:
        """Keys 1 … N-1 (key ``k`` is ``keys[k - 1]``)."""
        res = self.result
        first = Key(self.deformed, res.def_samples, res.handles, res.correspondence,
                    res.def_labels)
        return (first, *self.more_keys)

    @property
    def drawings(self) -> tuple[Drawing, ...]:
        """Every key's drawing, the reference first (``N`` of them)."""
        return (self.reference, self.deformed, *(k.drawing for k in self.more_keys))

    def key_pose(self, k: int) -> Pose:
        """The pose of key ``k`` (0: the reference, every handle at the identity; ``N`` with a
        loop is the reference again)."""
        if k == 0 or k == self.n_keys:
            return Pose.identity(self.n_handles)
        if not 0 < k < self.n_keys:
            raise IndexError(f"key {k} out of range (0 … {self.n_keys - 1})")
        return self.solved_pose if k == 1 else Pose(self.more_keys[k - 2].handles)

    @property
    def key_poses(self) -> tuple[Pose, ...]:
        """The pose of every key, the reference (identity) first."""
        return tuple(self.key_pose(k) for k in range(self.n_keys))

    @property
    def loop(self) -> bool:
        """Whether the timeline goes from the last key back to the reference."""
        return self.timing.loop

    def t_max(self, loop: bool | None = None) -> float:
        """The last time of the timeline: ``N - 1``, or ``N`` with a loop."""
        return t_max(self.n_keys, self.loop if loop is None else loop)

    def segment(self, t: float, loop: bool | None = None) -> tuple[int, float]:
        """``(k, s)``: time ``t`` lies on segment ``k`` (key ``k`` -> ``k + 1``) at ``s`` in
        [0, 1] (before easing); see :func:`toonrig.core.timeline.locate`."""
        return locate(t, self.n_keys, self.loop if loop is None else loop)

    def _eased(self, t: float, easing: str | None, target: Pose | None,
               loop: bool | None) -> tuple[int, float]:
        """The segment and the eased time within it (``target``: one segment from 0)."""
        from .interpolate import ease

        if target is not None:
            return 0, ease(t, easing or self.timing.easing(0))
        k, s = self.segment(t, loop)
        return k, ease(s, self.timing.easing(k) if easing is None else easing)

    def transforms_at(self, t: float, easing: str | None = None, target: Pose | None = None,
                      loop: bool | None = None) -> Array:
        """Every handle's transform ``(H, 2, 3)`` at time ``t`` (see :meth:`frame`)."""
        if target is None and self.posed_keys.used():
            return self.posed_transforms(t, self.posed_keys, easing, loop)
        k, s = self._eased(t, easing, target, loop)
        start = Pose.identity(self.n_handles) if target is not None else self.key_pose(k)
        end = target if target is not None else self.key_pose(k + 1)
        return interpolate_between(start.transforms, end.transforms, self.pivots, s,
                                   self.parents, self.axes)

    def posed_transforms(self, t: float, posed: KeyPoses, easing: str | None = None,
                         loop: bool | None = None) -> Array:
        """Handle transforms ``(H, 2, 3)`` at ``t`` of the keys' timeline through the
        animator's ``posed`` keys and breakdowns (:mod:`toonrig.core.keyposes`)."""
        loop = self.loop if loop is None else loop
        segments = self.n_keys if loop else self.n_keys - 1
        easings = [easing or self.timing.easing(k) for k in range(segments)]
        return posed_transforms(self.key_poses, posed, self.pivots, t, easings, loop,
                                self.parents, self.axes)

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

    def frame(self, t: float, easing: str | None = None, target: Pose | None = None,
              loop: bool | None = None) -> Array:
        """Control points ``(n, 4, 2)`` at time ``t``.

        Without ``target``: the timeline over the keys, ``t`` in ``[0, N - 1]`` (``[0, N]``
        with a loop): ``t = k`` is key ``k``'s solved pose exactly, ``t = 0`` the reference
        drawing exactly, and in between the interpolation from key ``k`` to key ``k + 1``
        (:mod:`toonrig.core.timeline`) eased by ``easing`` (default: the segment's own,
        :attr:`timing`). With ``target`` (a pose made by the animator): ``t`` in [0, 1] from the
        reference to ``target``, as for two keys. Two keys: exactly the two-key in-betweens.
        """
        k, s = self._eased(t, easing, target, loop)
        if k == 0 and s == 0.0:
            return self.reference.curves.copy()
        if target is None and self.posed_keys.used():
            return self.skinner.skin(self.posed_transforms(t, self.posed_keys, easing, loop))
        start = Pose.identity(self.n_handles) if target is not None else self.key_pose(k)
        end = target if target is not None else self.key_pose(k + 1)
        if s >= 1.0 and target is None and end.is_identity():
            return self.reference.curves.copy()  # a cycle back at the reference
        return self.skinner.skin(interpolate_between(start.transforms, end.transforms,
                                                     self.pivots, s, self.parents, self.axes))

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
                                  user_tolerance(result.ref_samples.xy, config),
                                  result.handles, deformed.curves, config.rigid_element_slack)
    if config.distortion_warning > 0.0 and result.n_handles:
        from .rigidity import distortion_warning

        names = [el.id or f"<{el.tag}> #{k + 1}" for k, el in enumerate(reference.elements)]
        s = result.ref_samples
        alone = np.einsum("nij,nj->ni", result.handles[result.ref_labels, :, :2], s.xy) + \
            result.handles[result.ref_labels, :, 2]
        note = distortion_warning(reference.curves,
                                  Skinner(reference.curves, cweights).skin(result.handles),
                                  reference.curve_element, names, deformed.curves,
                                  config.distortion_warning, samples=s, alone=alone,
                                  matched=result.def_samples.xy[result.correspondence])
        if note:
            notes.append(f"{reference.name}: {note}")
    return Rig(reference, deformed, config, result, weights, cweights, None,
               corrections=corrections, warnings=tuple(notes))


def build_key_rig(reference: Drawing, keys: Sequence[Drawing], solved: KeysResult,
                  config: Config, corrections: Corrections = EMPTY,
                  timing: Timing = DEFAULT_TIMING) -> Rig:
    """The rig over ``reference`` and ``keys`` from :func:`toonrig.core.solver.keys.solve_keys`.

    Weights are fitted to every key at once (:func:`~toonrig.core.weights.solve_weights` with
    ``more_keys``). One key: exactly :func:`build_rig`.

    Parameters
    ----------
    reference : Drawing
    keys : sequence of Drawing
        Keys 1 … N-1, in the order they were solved.
    solved : KeysResult
    config : Config
    corrections : Corrections
    timing : Timing
        Easing and in-betweens per segment, loop.

    Returns
    -------
    Rig
    """
    results = solved.results
    if len(results) != len(keys):
        raise ValueError(f"{len(keys)} keys but {len(results)} solved keys")
    if len(results) == 1:
        rig = build_rig(reference, keys[0], results[0], config, corrections)
        return replace(rig, timing=timing, warnings=(*solved.warnings, *rig.warnings))
    notes: list[str] = []
    first = results[0]
    weights = solve_weights(first, reference.curves, config, notes, tuple(results[1:]))
    cweights = control_weights(first.ref_samples, weights, reference.curves, config)
    more = tuple(Key(drawing, r.def_samples, r.handles, r.correspondence, r.def_labels)
                 for drawing, r in zip(keys[1:], results[1:], strict=True))
    return Rig(reference, keys[0], config, first, weights, cweights, None,
               corrections=corrections, warnings=tuple(notes), more_keys=more, timing=timing)
