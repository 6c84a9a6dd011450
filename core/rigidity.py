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
                   curve_element: NDArray[np.int64], curves: Array, tolerance: float,
                   handles: Array | None = None, deformed_curves: Array | None = None,
                   slack: float = 0.0) -> Array:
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
    handles : (H, 2, 3) float64, optional
        The solved handles; with ``deformed_curves`` an element is made rigid only if its
        handle alone puts it as close to the deformed key as the blend does (within ``slack``
        × the diagonal): a part rigid in both keys. Where the blend fits the key better (a
        stroke that bends across a whole-curve cluster's edge) it is kept.
    deformed_curves : (m, 4, 2) float64, optional
    slack : float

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
    if handles is not None and deformed_curves is not None and len(deformed_curves):
        single &= _fits_alone(control, curves, element, lo, single, handles, deformed_curves,
                              slack)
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


def _fits_alone(control: Array, curves: Array, element: NDArray[np.int64],
                handle: NDArray[np.int64], single: NDArray[np.bool_], handles: Array,
                deformed_curves: Array, slack: float, per_curve: int = 6) -> NDArray[np.bool_]:
    """``(E,)``: which single-handle elements land within ``slack`` × diagonal as close to the
    deformed key at t = 1 with their handle alone as with the blended weights."""
    from scipy.spatial import cKDTree

    from .geometry import bezier_points, diagonal
    from .pose import Skinner

    mask = single[element]
    if not mask.any():
        return single
    t = np.linspace(0.0, 1.0, per_curve)
    tree = cKDTree(bezier_points(np.asarray(deformed_curves), t).reshape(-1, 2))
    one_hot = np.zeros_like(control[mask])
    one_hot[np.arange(one_hot.shape[0]), :, handle[element[mask]]] = 1.0

    def gaps(weights: Array) -> Array:
        posed = Skinner(curves[mask], weights).skin(handles)
        return tree.query(bezier_points(posed, t).reshape(-1, 2))[0].reshape(-1, per_curve)

    worst_blend = np.zeros(single.size)
    worst_alone = np.zeros(single.size)
    np.maximum.at(worst_blend, element[mask], gaps(control[mask]).max(1))
    np.maximum.at(worst_alone, element[mask], gaps(one_hot).max(1))
    diag = max(diagonal(np.asarray(curves)), 1e-12)
    return single & (worst_alone <= worst_blend + slack * diag)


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


#: Warning for an element the rig's t = 1 frame leaves far from the deformed key.
DISTORTED = ("{count} element(s) land up to {worst:.1f}% of the diagonal away from the deformed "
             "key at t = 1 (first: {first}); their handles blend into a shape the key does not "
             "have: check them, add pins or mark them 'together' (docs/limits.md)")


def distortion_warning(reference_curves: Array, posed: Array, curve_element: NDArray[np.int64],
                       element_names: list[str], deformed_curves: Array, bound: float,
                       per_curve: int = 8, samples: Samples | None = None,
                       alone: Array | None = None, matched: Array | None = None) -> str | None:
    """A one-line warning when some element of the posed t = 1 frame lies farther than
    ``bound`` × the diagonal from every point of the deformed key (a forearm ballooned into a
    triangle by blended handles), else ``None``.

    A balloon that stays *over* other parts of the drawing (a forearm swelling across the
    torso, or over the skeleton dots of ``boy.svg``) is near some point of the key everywhere.
    With ``samples``, ``alone`` and ``matched`` the warning also counts, per element, how far
    each posed sample lies from its own match where its own handle alone puts it near that
    match (within ``bound``): the blend, not the handle, moved it away.

    Parameters
    ----------
    reference_curves, posed : (n, 4, 2) float64
        The reference drawing and its frame at t = 1.
    curve_element : (n,) int64
    element_names : list of str
        How each element is named to the user (its id, or tag and index).
    deformed_curves : (m, 4, 2) float64
        The deformed key.
    bound : float
        Fraction of the reference's diagonal (0: never warn).
    samples : Samples, optional
        The reference samples (``N``).
    alone : (N, 2) float64, optional
        Where each sample's own handle puts it at t = 1.
    matched : (N, 2) float64, optional
        Its match in the deformed key.
    """
    from scipy.spatial import cKDTree

    from .geometry import bezier_points, diagonal

    if bound <= 0.0 or len(posed) == 0 or len(deformed_curves) == 0:
        return None
    t = np.linspace(0.0, 1.0, per_curve)
    dense = bezier_points(np.asarray(deformed_curves), t).reshape(-1, 2)
    drawn = bezier_points(np.asarray(posed), t)  # (n, k, 2)
    gap = cKDTree(dense).query(drawn.reshape(-1, 2))[0].reshape(drawn.shape[:2]).max(1)
    diag = max(diagonal(np.asarray(reference_curves)), 1e-12)
    element = np.asarray(curve_element, dtype=np.int64)
    worst = np.zeros(int(element.max()) + 1)
    np.maximum.at(worst, element, gap / diag)
    if samples is not None and alone is not None and matched is not None and len(samples):
        skinned = bezier_points(np.asarray(posed)[samples.curve], samples.t[:, None])[:, 0]
        blend_gap = np.linalg.norm(skinned - matched, axis=1)
        held = np.linalg.norm(np.asarray(alone) - matched, axis=1) <= bound * diag
        np.maximum.at(worst, element[samples.curve[held]], blend_gap[held] / diag)
    bad = np.flatnonzero(worst > bound)
    if bad.size == 0:
        return None
    first = int(bad[np.argmax(worst[bad])])
    return DISTORTED.format(count=bad.size, worst=100.0 * worst[first],
                            first=element_names[first])
