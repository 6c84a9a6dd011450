"""Stage 12: skinning weights (thesis section 4.9, eq. 4.10, plus a smoothness term).

The thesis solves, per reference sample ``p_i`` matched to deformed sample ``q_i``,

    min  Σ_i || q_i - Σ_j w_ij (R_j p_i + T_j) ||²      s.t.  w_ij >= 0,  Σ_j w_ij = 1   (4.10)

With that alone the weights come out one-hot, and a drag tears a curve where two handles meet.
DESIGN step 12 adds ``weight_smoothness × Σ_(i,k) ||w_i - w_k||²`` over the neighbour graph
(consecutive samples of a curve, and the end samples of curves sharing an endpoint). The data
term is measured in the solver's normalised units (reference diagonal = ``Config.scale_size``)
so ``weight_smoothness`` means the same at any drawing size. All samples are ONE problem,
solved by Clarabel on the assembled sparse matrices (:mod:`toonrig.core.qp`; no cvxpy).

Control points then get weights from their curve's samples (linear in the Bézier parameter),
and curve endpoints that coincide get the average of their weights, so joints never open.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from .config import Config
from .geometry import Array, apply
from .sampling import Samples
from .solver.neighbors import neighbor_edges as solver_neighbor_edges
from .solver.result import SolveResult
from .solver.scale import shared_normalization

#: Bézier parameters of the four control points, for interpolating weights along a curve.
_CONTROL_T = np.array([0.0, 1.0 / 3.0, 2.0 / 3.0, 1.0])


def user_tolerance(reference_points: Array, config: Config) -> float:
    """``config.endpoint_tolerance`` (solver units) converted to root user space.

    Parameters
    ----------
    reference_points : (N, 2) float64
        The reference samples; the solver's shared normalisation gives them the diagonal
        ``config.scale_size`` (:func:`toonrig.core.solver.scale.shared_normalization`).
    """
    if np.asarray(reference_points).size == 0:
        return float(config.endpoint_tolerance)
    norm = shared_normalization(reference_points, config.scale_size)
    return float(config.endpoint_tolerance / norm.scale)


def endpoint_groups(curves: Array, tolerance: float) -> NDArray[np.int64]:
    """Group curve endpoints that lie within ``tolerance`` of each other (transitively).

    Parameters
    ----------
    curves : (n, 4, 2) float64
    tolerance : float
        Distance in the curves' space.

    Returns
    -------
    (n, 2) int64
        Group id of the start (column 0) and end (column 1) point of each curve; endpoints with
        the same id form one joint.
    """
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    curves = np.asarray(curves, dtype=np.float64)
    n = curves.shape[0]
    if n == 0:
        return np.zeros((0, 2), dtype=np.int64)
    ends = curves[:, [0, 3]].reshape(-1, 2)  # (2n, 2): start0, end0, start1, ...
    pairs = cKDTree(ends).query_pairs(max(tolerance, 0.0), output_type="ndarray")
    graph = coo_matrix(
        (np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])) if len(pairs) else ([], ([], [])),
        shape=(2 * n, 2 * n),
    )
    _, ids = connected_components(graph, directed=False)
    return ids.astype(np.int64).reshape(n, 2)


def neighbor_edges(samples: Samples, curves: Array, config: Config) -> NDArray[np.int64]:
    """The weights' neighbour graph: the solver's graph of eq. 4.5 (``solver/neighbors.py``).

    Consecutive samples of a curve are neighbours, and so are the end samples of two curves whose
    endpoints coincide within ``config.endpoint_tolerance`` (solver units).

    Parameters
    ----------
    samples : Samples
        ``N`` samples of the reference drawing (a curve's samples consecutive, in order).
    curves : (n, 4, 2) float64
        The reference drawing's curves, root user space.

    Returns
    -------
    (E, 2) int64
        Undirected edges, each listed once.
    """
    return solver_neighbor_edges(samples, curves, user_tolerance(samples.xy, config))


def _one_hot(labels: NDArray[np.int64], n_handles: int) -> Array:
    weights = np.zeros((labels.shape[0], n_handles))
    weights[np.arange(labels.shape[0]), np.clip(labels, 0, n_handles - 1)] = 1.0
    return weights


def _normalise_rows(weights: Array, floor: float = 0.0) -> Array:
    """Zero weights below ``floor`` and rescale every row to sum to 1 (up to rounding)."""
    weights = np.clip(np.asarray(weights, dtype=np.float64), 0.0, None)
    weights[weights < floor] = 0.0
    total = weights.sum(1, keepdims=True)
    bad = total[:, 0] <= 0
    weights[bad] = 1.0 / max(weights.shape[1], 1)
    total[bad] = 1.0
    return weights / total


def cap_handles(weights: Array, max_handles: int | None) -> Array:
    """Keep the ``max_handles`` largest weights of each row and renormalise.

    Parameters
    ----------
    weights : (P, H) float64

    Returns
    -------
    (P, H) float64
    """
    weights = np.asarray(weights, dtype=np.float64)
    if max_handles is None or max_handles >= weights.shape[1]:
        return weights
    drop = np.argsort(-weights, axis=1, kind="stable")[:, max_handles:]
    capped = weights.copy()
    np.put_along_axis(capped, drop, 0.0, axis=1)
    return _normalise_rows(capped)


def sparse_support(allowed: NDArray[np.bool_], predictions: list[Array], targets: list[Array],
                   labels: NDArray[np.int64], max_handles: int | None) -> NDArray[np.bool_]:
    """At most ``max_handles`` unknowns per sample in the weights QP: its own handle and the
    allowed handles that put it nearest its match (summed over the keys).

    Capping *before* the QP (instead of only truncating its answer, :func:`cap_handles`) keeps
    the weights the exact optimum of eq. 4.10 + smoothness over a sparse support: rows still
    sum to 1 without renormalising, and the QP has fewer unknowns.

    Parameters
    ----------
    allowed : (N, H) bool
    predictions : list of (N, H, 2) float64
        Where each handle sends each sample, one array per key; ``targets`` (N, 2) the matches.
    labels : (N,) int64
        Each sample's own handle (always kept).
    max_handles : int or None
        ``None``: ``allowed`` unchanged.

    Returns
    -------
    (N, H) bool
    """
    n, n_handles = allowed.shape
    if max_handles is None or max_handles >= n_handles or n == 0:
        return allowed
    miss = np.zeros((n, n_handles))
    for predicted, q in zip(predictions, targets, strict=True):
        miss += np.linalg.norm(predicted - q[:, None, :], axis=2)
    miss[~allowed] = np.inf
    own = np.clip(labels, 0, n_handles - 1)
    miss[np.arange(n), own] = -np.inf
    keep = np.argsort(miss, axis=1, kind="stable")[:, :max(int(max_handles), 1)]
    out = np.zeros_like(allowed)
    np.put_along_axis(out, keep, True, axis=1)
    return out & allowed


#: Message when the weights QP did not solve (the rig then has one-hot weights).
QP_FAILED = ("the skinning-weights QP did not solve ({status}): one-hot weights used, so "
             "curves may tear where two handles meet")
#: Message when the QP solved only inaccurately (its weights are used, renormalised).
QP_INACCURATE = "the skinning-weights QP solved only inaccurately: weights renormalised"


def solve_weights(result: SolveResult, reference_curves: Array, config: Config,
                  notes: list[str] | None = None,
                  more_keys: tuple[SolveResult, ...] = ()) -> Array:
    """Per-sample skinning weights (eq. 4.10 + neighbour smoothness), one QP for all samples.

    Parameters
    ----------
    result : SolveResult
        The solved handles, labels and correspondence.
    reference_curves : (n, 4, 2) float64
        The reference drawing's curves (for the neighbour graph and the normalisation).
    config : Config
        Uses ``weight_smoothness``, ``weight_support`` (a handle that maps a sample farther
        than this from its match gets weight 0 there), ``max_handles_per_point``,
        ``endpoint_tolerance``, ``scale_size``, ``weight_floor``.
    notes : list of str, optional
        Receives a one-line warning (:data:`QP_FAILED`, :data:`QP_INACCURATE`) when the QP
        fails or is inaccurate, never silently.
    more_keys : tuple of SolveResult, optional
        The same handles in further keys (issue 14; same reference samples and labels): the
        data term is then the *mean* over all keys of eq. 4.10's (so ``weight_smoothness``
        means the same for any number of keys), and a handle may weigh on a sample only
        where it is within ``weight_support`` of the sample's match in every key.

    Returns
    -------
    (N, H) float64
        ``w >= 0`` with rows summing to 1; falls back to one-hot labels if the QP fails.
    """
    samples = result.ref_samples
    n, n_handles = len(samples), result.n_handles
    if n_handles == 0:
        return np.zeros((n, 0))
    if n == 0 or n_handles == 1:
        return np.ones((n, n_handles))
    scale = shared_normalization(samples.xy, config.scale_size).scale
    p = samples.xy
    predictions, targets = [], []
    for key in (result, *more_keys):
        targets.append(key.def_samples.xy[key.correspondence] * scale)
        # (H, N, 2) -> (N, H, 2): where each handle sends each sample, in normalised units.
        predictions.append(np.stack([apply(h, p) for h in key.handles], 1) * scale)
    edges = neighbor_edges(samples, reference_curves, config)
    allowed = np.zeros((n, n_handles), dtype=bool)
    allowed[np.arange(n), np.clip(result.ref_labels, 0, n_handles - 1)] = True
    if config.weight_support is None:
        allowed[:] = True
    else:
        near = np.ones((n, n_handles), dtype=bool)
        for predicted, q in zip(predictions, targets, strict=True):
            near &= np.linalg.norm(predicted - q[:, None, :], axis=2) <= config.weight_support
        allowed |= near
    allowed = sparse_support(allowed, predictions, targets, result.ref_labels,
                             config.max_handles_per_point)
    if more_keys:  # (K, N, H, 2): every key's rows in one data term, averaged over the keys
        predicted, q = np.stack(predictions), np.stack(targets)
    else:
        predicted, q = predictions[0], targets[0]
    own = np.clip(result.ref_labels, 0, n_handles - 1)
    weights, status = _solve_qp(predicted, q, edges, config.weight_smoothness, allowed,
                                own, config.weight_label_prior)
    if weights is None:
        weights = _one_hot(result.ref_labels, n_handles)
        if notes is not None:
            notes.append(QP_FAILED.format(status=status))
    elif status != "optimal" and notes is not None:
        notes.append(QP_INACCURATE)
    weights = _normalise_rows(weights, config.weight_floor)
    return cap_handles(weights, config.max_handles_per_point)


def _solve_qp(predicted: Array, target: Array, edges: NDArray[np.int64], smoothness: float,
              allowed: NDArray[np.bool_], own: NDArray[np.int64] | None = None,
              prior: float = 0.0) -> tuple[Array | None, str]:
    """The QP of :func:`solve_weights`, assembled here and solved by :func:`qp.simplex_qp`,
    and the solver's status (``"optimal"``, ``"optimal_inaccurate"`` or why it failed);
    ``None`` weights if it does not solve. ``predicted`` is ``(N, H, 2)`` and ``target``
    ``(N, 2)`` for one key, or ``(K, N, H, 2)`` and ``(K, N, 2)`` for ``K`` keys (their rows
    stacked, each scaled by ``1/√K``: the mean of the keys' data terms).

    Only the ``K`` allowed (sample, handle) pairs are unknowns (the others are 0). The data term
    is the sparse ``||A w - q||²``, ``A`` of shape ``(2N, K)``; the smoothness term is
    ``||S w||²`` with one row of ``S`` per (edge, handle) where either end may use the handle;
    with ``prior > 0`` also ``prior · ||w - e||²``, ``e`` one-hot on each sample's own handle
    ``own``. As ``½ wᵀ P w + cᵀ w``: ``P = 2 (AᵀA + s SᵀS + prior I)``,
    ``c = -2 (Aᵀ q + prior e)`` (the constants dropped). Returns ``None`` if it does not solve.
    """
    import scipy.sparse as sp

    from .qp import simplex_qp

    n, n_handles = allowed.shape
    sample, handle = np.nonzero(allowed)
    k = sample.size
    index = np.full((n, n_handles), -1, dtype=np.int64)
    index[sample, handle] = np.arange(k)
    # Centred on each sample's match: with Σ_j w_ij = 1, Σ_j w_ij (T_j p_i - q_i) equals
    # Σ_j w_ij T_j p_i - q_i exactly, and the matrices no longer carry the drawing's position
    # (at coordinates in the thousands the uncentred form lost accuracy to cancellation).
    blocks = []
    keys = [(predicted, target)] if predicted.ndim == 3 else list(zip(predicted, target,
                                                                      strict=True))
    for key_predicted, key_target in keys:
        offset = key_predicted - key_target[:, None, :]
        if len(keys) > 1:  # the mean over the keys (issue 14)
            offset = offset / np.sqrt(len(keys))
        blocks.append(sp.csr_matrix(
            (np.concatenate([offset[sample, handle, 0], offset[sample, handle, 1]]),
             (np.concatenate([sample, sample + n]), np.concatenate([np.arange(k)] * 2))),
            shape=(2 * n, k)))
    data_matrix = blocks[0] if len(blocks) == 1 else sp.vstack(blocks, format="csr")
    rhs = np.zeros(data_matrix.shape[0])
    hessian = 2.0 * (data_matrix.T @ data_matrix)
    if smoothness > 0 and len(edges):
        a_idx, b_idx = index[edges[:, 0]], index[edges[:, 1]]  # (E, H)
        rows_used = (a_idx >= 0) | (b_idx >= 0)
        row_of = np.cumsum(rows_used.ravel()).reshape(rows_used.shape) - 1
        pa, pb = a_idx >= 0, b_idx >= 0
        diff = sp.csr_matrix(
            (np.concatenate([np.ones(pa.sum()), -np.ones(pb.sum())]),
             (np.concatenate([row_of[pa], row_of[pb]]),
              np.concatenate([a_idx[pa], b_idx[pb]]))),
            shape=(int(rows_used.sum()), k))
        hessian = hessian + 2.0 * smoothness * (diff.T @ diff)
    linear = -2.0 * (data_matrix.T @ rhs)
    if prior > 0 and own is not None:
        hessian = hessian + 2.0 * prior * sp.identity(k, format="csr")
        linear = linear - 2.0 * prior * (handle == own[sample]).astype(float)
    w, status = simplex_qp(hessian, linear, sample, n)
    if w is None:
        return None, status
    out = np.zeros((n, n_handles))
    out[sample, handle] = w
    return out, status


def control_weights(samples: Samples, sample_weights: Array, curves: Array,
                    config: Config) -> Array:
    """Weights of every control point, from its curve's samples, joints made identical.

    Each control point ``k`` of a curve sits at Bézier parameter ``k/3`` and gets its curve's
    sample weights linearly interpolated at that parameter (clamped to the end samples). Curve
    endpoints within ``config.endpoint_tolerance`` of each other (a joint, including the joins
    between segments of one path) then all get the average of their weights, so skinning moves
    them identically and a joint never opens. A curve without samples takes the weights of the
    nearest sample.

    Parameters
    ----------
    samples : Samples
        ``N`` samples of the reference drawing.
    sample_weights : (N, H) float64
    curves : (n, 4, 2) float64

    Returns
    -------
    (n, 4, H) float64
        Non-negative, each control point's weights summing to 1.
    """
    curves = np.asarray(curves, dtype=np.float64)
    sample_weights = np.asarray(sample_weights, dtype=np.float64)
    n, n_handles = curves.shape[0], sample_weights.shape[1]
    out = np.zeros((n, 4, n_handles))
    if n == 0 or len(samples) == 0:
        return out + (1.0 / n_handles if n_handles else 0.0)
    order = np.lexsort((samples.t, samples.curve))
    s_curve, s_t = samples.curve[order], samples.t[order]
    s_w = sample_weights[order]
    start = np.searchsorted(s_curve, np.arange(n), side="left")
    stop = np.searchsorted(s_curve, np.arange(n), side="right")  # exclusive
    has = stop > start
    idx = np.flatnonzero(has)
    # Sorted key curve*2 + t is increasing; locate each control parameter within its curve.
    key = s_curve * 2.0 + s_t
    query = idx[:, None] * 2.0 + _CONTROL_T[None, :]  # (c, 4)
    hi = np.searchsorted(key, query, side="left")
    hi = np.clip(hi, (start[idx] + 1)[:, None], (stop[idx] - 1)[:, None])
    lo = np.maximum(hi - 1, start[idx][:, None])
    t_lo, t_hi = s_t[lo], s_t[hi]
    span = t_hi - t_lo
    frac = np.where(span > 0, (_CONTROL_T[None, :] - t_lo) / np.where(span > 0, span, 1), 0.0)
    frac = np.clip(frac, 0.0, 1.0)[..., None]
    out[idx] = (1 - frac) * s_w[lo] + frac * s_w[hi]
    if not has.all():
        from scipy.spatial import cKDTree

        missing = np.flatnonzero(~has)
        _, nearest = cKDTree(samples.xy).query(curves[missing].reshape(-1, 2))
        out[missing] = sample_weights[nearest].reshape(len(missing), 4, n_handles)
    shared = share_joint_weights(out, curves, user_tolerance(samples.xy, config))
    # the cap holds for control points too: interpolating between samples and averaging a
    # joint unite the samples' supports (coinciding endpoints have equal rows, so they stay
    # equal after the cap)
    return cap_handles(shared.reshape(n * 4, n_handles),
                       config.max_handles_per_point).reshape(shared.shape)


def share_joint_weights(weights: Array, curves: Array, tolerance: float) -> Array:
    """Give coinciding curve endpoints the average of their weights (joints stay closed).

    Parameters
    ----------
    weights : (n, 4, H) float64
        Control-point weights.
    curves : (n, 4, 2) float64
    tolerance : float
        Endpoints closer than this (root user space) are one joint.

    Returns
    -------
    (n, 4, H) float64
    """
    weights = np.array(weights, dtype=np.float64)
    n = curves.shape[0]
    if n == 0:
        return weights
    groups = endpoint_groups(curves, tolerance).ravel()
    ends = weights[:, [0, 3]].reshape(2 * n, -1)
    sums = np.zeros((int(groups.max()) + 1, ends.shape[1]))
    np.add.at(sums, groups, ends)
    counts = np.bincount(groups)[:, None]
    shared = sums / counts
    weights[:, [0, 3]] = shared[groups].reshape(n, 2, -1)
    return _normalise_rows(weights.reshape(n * 4, -1)).reshape(weights.shape)
