"""Stage 3: one shared uniform scale for both frames (thesis 4.3, as corrected in DESIGN step 3).

Both frames are mapped by the same similarity ``x -> s (x - o)`` taken from the reference
drawing's extent, so rigid motions stay rigid (scaling each frame to its own box would squash a
pose whose arms are raised).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..geometry import Array, bounding_box


@dataclass(frozen=True)
class Normalization:
    """The shared similarity ``x -> scale * (x - origin)`` into solver units."""

    origin: Array
    scale: float

    def to_units(self, points: Array) -> Array:
        """Map points ``(..., 2)`` from root user space to solver units."""
        return (np.asarray(points, dtype=np.float64) - self.origin) * self.scale

    def transforms_to_root(self, transforms: Array) -> Array:
        """Express transforms ``(..., 2, 3)`` acting in solver units in root user space.

        ``T_root(x) = N^-1(T(N(x)))``: the linear part is unchanged, the translation becomes
        ``t / s + o - A o``.
        """
        transforms = np.asarray(transforms, dtype=np.float64)
        lin = transforms[..., :, :2]
        trans = transforms[..., :, 2] / self.scale + self.origin - lin @ self.origin
        return np.concatenate([lin, trans[..., None]], axis=-1)


def shared_normalization(reference_points: Array, size: float) -> Normalization:
    """The normalisation that gives the reference points a bounding-box diagonal of ``size``.

    Parameters
    ----------
    reference_points : (n, 2) float64
        Reference samples in root user space.
    size : float
        Target diagonal (``Config.scale_size``).
    """
    box = bounding_box(reference_points)
    diag = float(np.hypot(box[2] - box[0], box[3] - box[1]))
    scale = size / diag if diag > 0.0 else 1.0
    return Normalization(origin=box[:2].copy(), scale=scale)
