"""Stage 2: arc-length sampling of curves with unit tangents (thesis section 4.2)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from .config import Config
from .drawing import Drawing
from .errors import LimitError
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


def samples_per_curve(lengths: Array, config: Config) -> NDArray[np.int64]:
    """Number of samples for each curve.

    With ``config.adaptive_samples`` a curve gets samples in proportion to its length relative
    to the median curve, between ``min_samples_per_curve`` and ``samples_per_curve``; otherwise
    every curve gets ``samples_per_curve`` (the thesis's fixed rate).

    Parameters
    ----------
    lengths : (n,) float64
        Arc length of each curve.
    """
    k = config.samples_per_curve
    if not config.adaptive_samples or lengths.size == 0:
        return np.full(lengths.shape, k, dtype=np.int64)
    median = float(np.median(lengths))
    if median <= 0.0:
        return np.full(lengths.shape, k, dtype=np.int64)
    lo = min(config.min_samples_per_curve, k)
    counts = np.rint(k * lengths / median)
    return np.clip(counts, lo, k).astype(np.int64)


def arc_length_tables(curves: Array, resolution: int) -> tuple[Array, Array]:
    """Cumulative arc length of each curve at ``resolution`` uniform parameter values.

    Returns
    -------
    t : (resolution,) float64
        Parameter values in [0, 1].
    cumulative : (n, resolution) float64
        Arc length from the curve's start to each ``t`` (polyline approximation).
    """
    t = np.linspace(0.0, 1.0, resolution)
    pts = bezier_points(curves, np.broadcast_to(t, (curves.shape[0], resolution)))
    steps = np.linalg.norm(np.diff(pts, axis=1), axis=-1)
    cumulative = np.concatenate([np.zeros((curves.shape[0], 1)), np.cumsum(steps, axis=1)], 1)
    return t, cumulative


def _unit_tangents(curves: Array, curve: NDArray[np.int64], t: Array, eps: float) -> Array:
    """Unit tangents, robust at cusps and zero-length control handles.

    Where the derivative vanishes, the direction of the chord ``B(t+h) - B(t-h)`` is used, and
    for a curve of zero length the chord ``p3 - p0`` or finally the x axis.
    """
    c = curves[curve]
    d = bezier_derivative(c, t[:, None])[:, 0]
    norm = np.linalg.norm(d, axis=1)
    scale = np.maximum(np.abs(c).max(axis=(1, 2)), 1.0)
    bad = norm <= eps * scale
    if np.any(bad):
        h = 1e-3
        lo = np.clip(t[bad] - h, 0.0, 1.0)[:, None]
        hi = np.clip(t[bad] + h, 0.0, 1.0)[:, None]
        chord = bezier_points(c[bad], hi)[:, 0] - bezier_points(c[bad], lo)[:, 0]
        flat = np.linalg.norm(chord, axis=1) <= eps * scale[bad]
        chord[flat] = c[bad][flat, 3] - c[bad][flat, 0]
        flat = np.linalg.norm(chord, axis=1) <= eps * scale[bad]
        chord[flat] = (1.0, 0.0)
        d[bad] = chord
        norm = np.linalg.norm(d, axis=1)
    return d / norm[:, None]


def sample_curves(curves: Array, config: Config) -> Samples:
    """Sample cubic Béziers uniformly in arc length, with unit tangents (thesis 4.2).

    Samples sit at arc-length fractions ``(i + 0.5) / k`` of each curve, so two curves that share
    an endpoint never produce two coincident samples.

    Parameters
    ----------
    curves : (n, 4, 2) float64
        Control points.
    config : Config
        ``samples_per_curve``, ``adaptive_samples``, ``min_samples_per_curve``,
        ``arclength_resolution``.

    Returns
    -------
    Samples
    """
    curves = np.asarray(curves, dtype=np.float64)
    n = curves.shape[0]
    if n == 0:
        empty = np.zeros((0, 2))
        return Samples(empty, empty.copy(), np.zeros(0, np.int64), np.zeros(0))
    t_table, cumulative = arc_length_tables(curves, config.arclength_resolution)
    lengths = cumulative[:, -1]
    counts = samples_per_curve(lengths, config)
    curve = np.repeat(np.arange(n, dtype=np.int64), counts)
    starts = np.cumsum(counts) - counts
    rank = np.arange(curve.size) - starts[curve]
    fraction = (rank + 0.5) / counts[curve]
    # Invert arc length per curve: the tables are offset by 2 per curve, so one searchsorted on
    # the flattened (globally increasing) table serves every curve at once.
    safe = np.where(lengths > 0.0, lengths, 1.0)
    norm_table = cumulative / safe[:, None]
    norm_table[lengths <= 0.0] = t_table
    flat = (norm_table + 2.0 * np.arange(n)[:, None]).ravel()
    target = fraction + 2.0 * curve
    idx = np.clip(np.searchsorted(flat, target, side="right") - 1, 0, flat.size - 2)
    local = idx - curve * t_table.size
    local = np.clip(local, 0, t_table.size - 2)
    lo = norm_table[curve, local]
    hi = norm_table[curve, local + 1]
    span = np.where(hi > lo, hi - lo, 1.0)
    alpha = np.clip((fraction - lo) / span, 0.0, 1.0)
    t = t_table[local] + alpha * (t_table[local + 1] - t_table[local])
    xy = bezier_points(curves[curve], t[:, None])[:, 0]
    tangent = _unit_tangents(curves, curve, t, 1e-12)
    return Samples(xy=xy, tangent=tangent, curve=curve, t=t)


def sample_within_budget(reference: Drawing, deformed: Drawing, config: Config
                         ) -> tuple[Samples, Samples, int]:
    """Sample both frames, lowering the samples per curve until both fit ``max_samples``.

    A big drawing (a 700-curve illustration at 8 per curve) is then solved a little coarser
    instead of refused; only when even ``budget_min_samples_per_curve`` does not fit is it a
    :class:`LimitError`.

    Returns
    -------
    ref_samples, def_samples : Samples
    per_curve : int
        The samples per curve used.
    """
    def at(per_curve: int) -> Config:
        return config.replace(samples_per_curve=per_curve,
                              min_samples_per_curve=min(config.min_samples_per_curve, per_curve))

    lengths = [arc_length_tables(np.asarray(d.curves, np.float64),
                                 config.arclength_resolution)[1][:, -1]
               if d.n_curves else np.zeros(0) for d in (reference, deformed)]

    def fits(per_curve: int) -> bool:  # counted, not sampled: cheap at any rate
        return max(int(samples_per_curve(lens, at(per_curve)).sum())
                   for lens in lengths) <= config.max_samples

    # The most samples per curve (at most the setting, at least the floor) that fit: the
    # counts grow with the rate, so a bisection finds what stepping down one by one would.
    per_curve = config.samples_per_curve
    floor = min(per_curve, config.budget_min_samples_per_curve)
    if not fits(per_curve):
        lo, hi = floor, per_curve  # fits(hi) is False; lo is the answer unless lo + 1 fits
        while hi - lo > 1:
            mid = (lo + hi) // 2
            lo, hi = (mid, hi) if fits(mid) else (lo, mid)
        per_curve = lo
    ref_s = sample_curves(reference.curves, at(per_curve))
    def_s = sample_curves(deformed.curves, at(per_curve))
    for drawing, s in ((reference, ref_s), (deformed, def_s)):
        if len(s) > config.max_samples:
            raise LimitError(
                f"{drawing.name}: {len(s)} samples exceed the limit of {config.max_samples} even "
                f"at {per_curve} per curve; the drawing has too many curves ({drawing.n_curves}) "
                f"(the setting max_samples raises the limit: --set max_samples={len(s)})"
            )
    return ref_s, def_s, per_curve
