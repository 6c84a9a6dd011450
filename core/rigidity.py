"""Parts rigid in both keys stay rigid in every in-between (issue 12).

The weights QP blends handles smoothly across the contacts between clusters, so a cut-out part
touching another (a lamp's lower arm on its post) gets control points weighted by both. The
blend of two handles is rigid only where the two agree: at t = 1 they nearly do (both fit the
contact), but each handle is interpolated on its own path (forward kinematics about different
pivots), so in the in-betweens the blended points part ways and the part bows or skews.

A drawn element (one ``path``, ``circle`` …) whose samples all belong to one handle is a part the
solver found rigid between the keys: :func:`rigid_elements` gives its control points that
handle's weight alone, so it moves rigidly at every t. Endpoints it shares with *another*
element (two strokes joined end to end) keep their shared average
(:func:`toonrig.core.weights.share_joint_weights`), so no joint opens; elements split between
handles (a stroke that bends) are left alone.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .geometry import Array
from .sampling import Samples
from .weights import share_joint_weights


def rigid_elements(control: Array, samples: Samples, labels: NDArray[np.int64],
                   curve_element: NDArray[np.int64], curves: Array, tolerance: float) -> Array:
    """Control-point weights with every single-handle element made one-hot on its handle.

    Parameters
    ----------
    control : (n, 4, H) float64
        Control-point weights (rows sum to 1).
    samples : Samples
        The reference samples (``samples.curve`` their curves).
    labels : (N,) int64
        Handle of each sample.
    curve_element : (n,) int64
        Element of each curve.
    curves : (n, 4, 2) float64
        The reference curves (for the shared endpoints).
    tolerance : float
        Endpoints closer than this (user units) are one joint.

    Returns
    -------
    (n, 4, H) float64
    """
    control = np.array(control, dtype=np.float64)
    n, n_handles = control.shape[0], control.shape[-1]
    if n == 0 or n_handles < 2 or len(samples) == 0:
        return control
    element = np.asarray(curve_element, dtype=np.int64)
    sample_element = element[samples.curve]
    n_elements = int(element.max()) + 1
    lo = np.full(n_elements, n_handles, np.int64)
    hi = np.full(n_elements, -1, np.int64)
    np.minimum.at(lo, sample_element, labels)
    np.maximum.at(hi, sample_element, labels)
    single = (lo == hi) & (hi >= 0)
    if not single.any():
        return control
    rigid_curve = single[element]
    one_hot = np.zeros((int(rigid_curve.sum()), 4, n_handles))
    one_hot[np.arange(one_hot.shape[0]), :, lo[element[rigid_curve]]] = 1.0
    out = control.copy()
    out[rigid_curve] = one_hot
    # Joints between elements stay closed: endpoints shared with another element are averaged.
    shared = _shared_with_other(curves, element, tolerance)
    if shared.any():
        averaged = share_joint_weights(out, curves, tolerance)
        out[:, [0, 3]] = np.where(shared[..., None], averaged[:, [0, 3]], out[:, [0, 3]])
    return out


def _shared_with_other(curves: Array, element: NDArray[np.int64], tolerance: float
                       ) -> NDArray[np.bool_]:
    """``(n, 2)``: which curve ends lie within ``tolerance`` of an end of another element."""
    from scipy.spatial import cKDTree

    ends = np.asarray(curves, dtype=np.float64)[:, [0, 3]].reshape(-1, 2)
    owner = np.repeat(element, 2)
    out = np.zeros(ends.shape[0], dtype=bool)
    for i, j in cKDTree(ends).query_pairs(tolerance):
        if owner[i] != owner[j]:
            out[i] = out[j] = True
    return out.reshape(-1, 2)
