"""Stage 2: arc-length sampling of curves with unit tangents (thesis section 4.2)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .config import Config
from .geometry import Array, bezier_derivative, bezier_points


@dataclass(frozen=True, eq=False)
class Samples:
    """Points sampled on a drawing's curves.

    Attributes
    ----------
    xy : (N, 2) float64
        Sample positions.
    tangent : (N, 2) float64
        Unit tangents, in the curve's own direction.
    curve : (N,) int64
        Index of the curve each sample lies on (samples of a curve are consecutive, in order).
    t : (N,) float64
        Bézier parameter of the sample on its curve, in [0, 1].
    """

    xy: Array
    tangent: Array
    curve: NDArray[np.int64]
    t: Array

    def __len__(self) -> int:
        return int(self.xy.shape[0])
