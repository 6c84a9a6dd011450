"""The animator's poses over many keys (issue 14): posed keys and breakdowns on the timeline.

Two keys have one animator's pose, the timeline's target at ``t = 1``
(:attr:`toonrig.core.rig.Rig.pose`). Over ``N > 2`` keys the same idea is generalised to
every time of the timeline:

* a pose at a **key time** ``t = k`` (``1 <= k <= N - 1``) replaces key ``k``'s solved pose
  (the animator re-posed that key, as the two-key pose replaces key 1's);
* a pose at a time **between keys** is a **breakdown**: the timeline passes through it exactly
  at that time (an animator's extra key, drawn by dragging handles at that frame).

The reference (``t = 0``, and ``t = N`` when the keys loop) is the drawing itself and is never
posed. The timeline through the poses is the key-to-key interpolation of
:mod:`toonrig.core.timeline`, piecewise: segment ``k`` (key ``k`` -> key ``k + 1``) with its
breakdowns at uneased times ``s_1 < s_2 < …`` is cut at their *eased* times ``e_i = ease(s_i)``;
at ``t = k + s`` the eased ``e = ease(s)`` falls between two control poses ``P_i``, ``P_{i+1}``
and the frame is :func:`~toonrig.core.timeline.interpolate_between` of them at
``(e - e_i) / (e_{i+1} - e_i)``. So every control pose is shown exactly at its time, and with
no poses the timeline is exactly the keys' own.

"Target posed" per key: :attr:`KeyPoses.solved` lists keys whose pose is kept but not used
(the timeline shows the solved key there), as the two-key checkbox switches between the
animator's pose and the solved one.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np

from .geometry import Array
from .interpolate import ease
from .pose import Pose
from .timeline import interpolate_between, locate

#: Times closer than this are the same time (a breakdown at 1.5 and one at 1.5 + 1e-12).
TIME_DECIMALS = 6


def _time(t: float) -> float:
    return round(float(t), TIME_DECIMALS)


@dataclass(frozen=True)
class KeyPoses:
    """The animator's poses over many keys: ``(time, pose)`` sorted by time.

    Attributes
    ----------
    poses : tuple of (float, Pose)
        Poses at key times (integers ``1 … N-1``) and breakdowns (times between keys),
        sorted by time, one per time.
    solved : frozenset of int
        Keys whose pose is kept but not shown (the timeline uses the solved key there).
    """

    poses: tuple[tuple[float, Pose], ...] = ()
    solved: frozenset[int] = field(default_factory=frozenset)

    def __post_init__(self) -> None:
        times = [t for t, _ in self.poses]
        if any(not math.isfinite(t) or t <= 0.0 for t in times):
            raise ValueError("posed times must be finite and after the reference (t > 0)")
        if times != sorted(set(times)):
            raise ValueError("posed times must be sorted and distinct")

    @property
    def is_empty(self) -> bool:
        """No pose made."""
        return not self.poses

    @property
    def times(self) -> tuple[float, ...]:
        return tuple(t for t, _ in self.poses)

    def at(self, t: float) -> Pose | None:
        """The pose made at exactly time ``t`` (``None``: none)."""
        t = _time(t)
        for time, pose in self.poses:
            if time == t:
                return pose
        return None

    def with_pose(self, t: float, pose: Pose) -> KeyPoses:
        """A copy with ``pose`` at time ``t`` (replacing one there); a key time becomes
        posed (leaves :attr:`solved`)."""
        t = _time(t)
        poses = sorted([(time, p) for time, p in self.poses if time != t] + [(t, pose)],
                       key=lambda item: item[0])
        solved = self.solved - {int(t)} if float(t).is_integer() else self.solved
        return KeyPoses(tuple(poses), solved)

    def without(self, t: float) -> KeyPoses:
        """A copy without the pose at time ``t``."""
        t = _time(t)
        return replace(self, poses=tuple((time, p) for time, p in self.poses if time != t),
                       solved=self.solved - {int(t)} if float(t).is_integer() else self.solved)

    def set_posed(self, key: int, posed: bool) -> KeyPoses:
        """Use (``True``) or set aside (``False``) the animator's pose of ``key``."""
        solved = self.solved - {key} if posed else self.solved | {key}
        return replace(self, solved=frozenset(solved))

    def is_posed(self, key: int) -> bool:
        """Whether the timeline shows the animator's pose at key ``key``."""
        return self.at(float(key)) is not None and key not in self.solved

    def used(self) -> tuple[tuple[float, Pose], ...]:
        """The poses the timeline passes through (set-aside keys left out)."""
        return tuple((t, p) for t, p in self.poses
                     if not (float(t).is_integer() and int(t) in self.solved))


EMPTY_POSES = KeyPoses()


def posed_transforms(key_poses: Sequence[Pose], posed: KeyPoses, pivots: Array, t: float,
                     easings: Sequence[str], loop: bool,
                     parents: np.ndarray | None = None, axes: Array | None = None) -> Array:
    """Handle transforms ``(H, 2, 3)`` at time ``t`` of the timeline through the posed keys
    and breakdowns (module docstring).

    Parameters
    ----------
    key_poses : sequence of Pose
        Every key's solved pose, the reference (identity) first (``N`` of them).
    posed : KeyPoses
    pivots : (H, 2) float64
    t : float
        Time in ``[0, N - 1]`` (``[0, N]`` with ``loop``).
    easings : sequence of str
        The easing of each segment (``len >= `` the number of segments).
    loop : bool
    parents : (H,) int64, optional
    axes : (H,) float64, optional

    Returns
    -------
    (H, 2, 3) float64
    """
    n = len(key_poses)
    k, s = locate(t, n, loop)
    used = dict(posed.used())

    def control(time: float) -> Array:
        pose = used.get(_time(time))
        return pose.transforms if pose is not None else key_poses[int(round(time)) % n].transforms

    easing = easings[k]
    inner = [(tb - k, used[tb]) for tb in sorted(used) if k < tb < k + 1]
    stops = [(0.0, control(float(k)))] + [(ease(sb, easing), p.transforms) for sb, p in inner] \
        + [(1.0, control(float(k + 1)))]
    e = ease(s, easing)
    for (e0, a), (e1, b) in zip(stops[:-1], stops[1:], strict=True):
        if e <= e1 or e1 >= 1.0:
            u = 0.0 if e1 <= e0 else min(max((e - e0) / (e1 - e0), 0.0), 1.0)
            return interpolate_between(a, b, pivots, u, parents, axes)
    return np.array(stops[-1][1], dtype=np.float64)
