"""Ground truth with N poses: one articulated rig posed at N - 1 angle sets (issue 14).

A walk cycle is one character drawn in several poses. These cases are built that way: the
reference drawing is cut into parts ONCE (the same parts, the same kinematic tree, the same
joints for every key), and every further key ``k = 1 .. N-1`` poses that one rig with its own
joint angles and its own global motion, then is scrambled on its own (curve order, direction,
closed-subpath starts, splitting, local transforms, ids), exactly as the two-key generators do.

* :func:`make_multikey_case` — cut-out keys (:func:`.groundtruth.make_case` per key with the
  shared :class:`~.groundtruth_build.Skeleton`);
* :func:`make_soft_multikey_case` — soft keys (the partition and tree of
  :mod:`.soft` drawn once, a soft pose per key).

Key 0 is the reference itself (identity transforms); key ``k`` is exactly the posed rig:
``case.keys[k - 1]`` is an ordinary two-key case (reference -> key ``k``), so every answer the
two-key cases give (true positions, drawn points, parts, transforms, in-between poses) is there
per key. See ``docs/groundtruth.md``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from ..config import DEFAULT_CONFIG, Config
from ..drawing import Drawing
from ..geometry import IDENTITY, Array, bezier_points, diagonal, rigid
from .groundtruth import GroundTruthCase, _read_back, make_case
from .groundtruth_build import Skeleton, auto_skeleton, scramble, svg_document
from .soft import SoftCase, part_tree, partition

IntArray = NDArray[np.int64]

__all__ = ["MultiKeyCase", "make_multikey_case", "make_soft_multikey_case"]

#: Seed offset between keys, so key k's random stream never equals key j's.
KEY_SEED_STRIDE = 7919


@dataclass(frozen=True, eq=False)
class MultiKeyCase:
    """One rig over N keys: the reference and N - 1 posed, independently scrambled keys.

    Attributes
    ----------
    name : str
        ``"<drawing>#<seed>x<N>"``.
    style : str
        ``"cut-out"`` or ``"soft"`` (plus the drawing's style for soft cases).
    seed : int
    reference : Drawing
        Key 0.
    skeleton : Skeleton
        The shared parts, parents and joints (the same in every key).
    keys : tuple of GroundTruthCase or SoftCase
        ``keys[k - 1]`` is reference -> key ``k`` with its true answers.
    """

    name: str
    style: str
    seed: int
    reference: Drawing
    skeleton: Skeleton
    keys: tuple[GroundTruthCase | SoftCase, ...]

    @property
    def n_keys(self) -> int:
        """``N``: the reference plus the posed keys."""
        return 1 + len(self.keys)

    @property
    def n_parts(self) -> int:
        return int(self.skeleton.parent.shape[0])

    @property
    def drawings(self) -> tuple[Drawing, ...]:
        """All keys in order, ``(N,)``: the reference, then each posed key as read back."""
        return (self.reference, *(key.deformed for key in self.keys))

    @property
    def svgs(self) -> tuple[bytes, ...]:
        """The posed keys' SVG documents ``(N - 1,)``."""
        return tuple(key.deformed_svg for key in self.keys)

    def angles(self) -> Array:
        """Joint angles ``(N, P)`` of every key (radians; key 0 is all zero)."""
        return np.vstack([np.zeros(self.n_parts), *(key.angles for key in self.keys)])

    def part_transforms(self, k: int) -> Array:
        """Each part's reference -> key ``k`` transform ``(P, 2, 3)`` (identity for k = 0)."""
        if k == 0:
            return np.broadcast_to(IDENTITY, (self.n_parts, 2, 3)).copy()
        return self.keys[self._index(k)].transforms_at(1.0)

    def true_points_at(self, k: int, curve_index: IntArray, t: Array) -> Array:
        """Exact points ``(M, 2)`` of key ``k``'s drawing at reference ``(curve, t)`` ``(M,)``."""
        curve_index = np.asarray(curve_index, dtype=np.int64).reshape(-1)
        t = np.asarray(t, dtype=np.float64).reshape(-1)
        if k == 0:
            return bezier_points(self.reference.curves[curve_index], t[:, None])[:, 0]
        key = self.keys[self._index(k)]
        if isinstance(key, SoftCase):
            return key.points_at(curve_index, t)
        return key.true_points_at(curve_index, t)

    def true_parts(self, points: Array, curve_index: IntArray) -> IntArray:
        """True part ``(M,)`` of reference points ``(M, 2)`` on curves ``(M,)`` (every key)."""
        key = self.keys[0]
        if isinstance(key, SoftCase):
            return key.parts_of(points)
        return key.true_parts(curve_index)

    def key_parts(self, k: int, curve_index: IntArray, u: Array) -> IntArray:
        """True part ``(M,)`` of key ``k``'s points at its own ``(curve, u)`` ``(M,)``."""
        curve_index = np.asarray(curve_index, dtype=np.int64).reshape(-1)
        if k == 0:
            pts = bezier_points(self.reference.curves[curve_index],
                                np.asarray(u, float).reshape(-1, 1))[:, 0]
            return self.true_parts(pts, curve_index)
        key = self.keys[self._index(k)]
        src_curve, src_t = _reference_location(key, curve_index, u)
        pts = bezier_points(self.reference.curves[src_curve], src_t[:, None])[:, 0]
        return self.true_parts(pts, src_curve)

    def motion_groups(self) -> IntArray:
        """Part -> group ``(P,)``: parts that move identically in EVERY key are one group.

        A part that moves relative to its neighbour in any key is its own group, so this is
        the finest set of handles any method can find from these keys.
        """
        key = np.concatenate([np.round(self.part_transforms(k).reshape(self.n_parts, -1), 6)
                              for k in range(1, self.n_keys)], axis=1)
        return np.unique(key, axis=0, return_inverse=True)[1].ravel().astype(np.int64)

    def _index(self, k: int) -> int:
        if not 0 < k < self.n_keys:
            raise IndexError(f"key {k} out of 0..{self.n_keys - 1}")
        return k - 1


def _reference_location(key: GroundTruthCase | SoftCase, curve_index: IntArray,
                        u: Array) -> tuple[IntArray, Array]:
    t0, t1 = key.origin_t[curve_index, 0], key.origin_t[curve_index, 1]
    return key.origin_curve[curve_index], t0 + np.asarray(u, float).reshape(-1) * (t1 - t0)


def key_seed(seed: int, k: int) -> int:
    """The random seed of key ``k`` of a case made with ``seed`` (independent streams)."""
    return int(seed) * KEY_SEED_STRIDE + int(k)


def make_multikey_case(
    reference: Drawing,
    n_keys: int = 4,
    seed: int = 0,
    *,
    parts: IntArray | None = None,
    skeleton: Skeleton | None = None,
    angles_deg: Sequence[Array] | None = None,
    n_moving: int | None = None,
    max_angle_deg: float = 45.0,
    config: Config = DEFAULT_CONFIG,
    name: str | None = None,
    **scramble_options: float,
) -> MultiKeyCase:
    """Cut-out keys: one rig (parts, tree, joints) posed at ``n_keys - 1`` angle sets.

    Parameters
    ----------
    reference : Drawing
        Key 0.
    n_keys : int
        ``N >= 2`` (the reference included).
    seed : int
        Same arguments, same case; key ``k`` draws from :func:`key_seed` ``(seed, k)``.
    parts, skeleton
        The rig's parts as for :func:`.groundtruth.make_case`; cut once, shared by every key.
    angles_deg : sequence of (P,) float, optional
        Explicit joint angles per posed key (``n_keys - 1`` rows, degrees).
    n_moving : int, optional
        Parts turned per key (default 1-3 at random, drawn per key, so different keys move
        different parts).
    **scramble_options
        ``reverse_fraction``, ``split_fraction``, ``transform_fraction``, ``skin_radius``,
        ``global_angle_deg``, ``global_shift`` for every key.
    """
    if n_keys < 2:
        raise ValueError(f"n_keys must be at least 2, got {n_keys}")
    if angles_deg is not None and len(angles_deg) != n_keys - 1:
        raise ValueError(f"angles_deg needs {n_keys - 1} rows, got {len(angles_deg)}")
    if skeleton is None:
        diag = max(diagonal(reference.curves), 1e-12)
        tol = config.endpoint_tolerance * diag / config.scale_size
        skeleton = auto_skeleton(reference, parts, np.random.default_rng(seed), tol)
    base = name or reference.name.removesuffix(".svg")
    keys = tuple(
        make_case(reference, seed=key_seed(seed, k), skeleton=skeleton, n_moving=n_moving,
                  max_angle_deg=max_angle_deg, config=config, name=f"{base}#{seed} key {k}",
                  angles_deg=None if angles_deg is None else angles_deg[k - 1],
                  **scramble_options)  # type: ignore[arg-type]
        for k in range(1, n_keys))
    return MultiKeyCase(name=f"{base}#{seed}x{n_keys}", style="cut-out", seed=seed,
                        reference=reference, skeleton=skeleton, keys=keys)


def make_soft_multikey_case(
    reference: Drawing,
    n_keys: int = 4,
    seed: int = 0,
    *,
    style: str = "silhouette",
    n_parts: int | None = None,
    angle_range_deg: tuple[float, float] = (15.0, 45.0),
    global_angle_deg: float = 25.0,
    global_shift: float = 0.15,
    skin_width: float = 0.02,
    reverse_fraction: float = 0.35,
    split_fraction: float = 0.25,
    transform_fraction: float = 0.3,
    config: Config = DEFAULT_CONFIG,
) -> MultiKeyCase:
    """Soft keys: one spatial partition and tree (:mod:`.soft`), a soft pose per key.

    The partition (``P`` seeds, 3-6 by default) and its tree are drawn once from ``seed``;
    every posed key turns every non-root part by ``angle_range_deg`` (random sign) about its
    joint and adds a global rigid motion, drawn from :func:`key_seed` ``(seed, k)``; the
    control points are skinned with the soft weights and the key is scrambled on its own.
    """
    if n_keys < 2:
        raise ValueError(f"n_keys must be at least 2, got {n_keys}")
    rng = np.random.default_rng(seed)
    diag = max(diagonal(reference.curves), 1e-12)
    k_parts = int(n_parts) if n_parts is not None else int(rng.integers(3, 7))
    seeds = partition(reference, k_parts, rng)
    skeleton = part_tree(reference, seeds, skin_width * diag)
    pivot = 0.5 * (reference.bbox()[:2] + reference.bbox()[2:])
    n = reference.n_curves
    base = reference.name.removesuffix(".svg")
    keys = []
    for k in range(1, n_keys):
        key_rng = np.random.default_rng(key_seed(seed, k))
        lo, hi = np.radians(angle_range_deg)
        angles = key_rng.uniform(lo, hi, k_parts) * key_rng.choice([-1.0, 1.0], k_parts)
        angles[skeleton.parent < 0] = 0.0
        theta = np.radians(key_rng.uniform(-global_angle_deg, global_angle_deg))
        shift = key_rng.uniform(-1.0, 1.0, 2) * global_shift * diag / np.sqrt(2.0)
        posed = SoftCase(name=f"{base}#{seed} key {k}", style=style, seed=key_seed(seed, k),
                         reference=reference, seeds=seeds, skeleton=skeleton, angles=angles,
                         global_motion=rigid(theta, shift, pivot=pivot), global_pivot=pivot,
                         skin_radius=skin_width * diag, deformed_svg=b"", deformed=reference,
                         origin_curve=np.arange(n), origin_t=np.tile([0.0, 1.0], (n, 1)))
        pieces = scramble(reference, posed.curves_at(1.0), key_rng, reverse_fraction,
                          split_fraction)
        data = svg_document(reference, pieces, key_rng, transform_fraction)
        deformed, origin_curve, origin_t = _read_back(data, pieces, config)
        keys.append(replace(posed, deformed_svg=data, deformed=deformed,
                            origin_curve=origin_curve, origin_t=origin_t))
    return MultiKeyCase(name=f"{base}#{seed}x{n_keys}", style=f"soft {style}", seed=seed,
                        reference=reference, skeleton=skeleton, keys=tuple(keys))
