"""Cluster colours: a fixed qualitative palette and label -> colour bookkeeping (numpy only).

Handle numbers change from one solver snapshot to the next, so colours are carried over by
overlap: a handle keeps the colour most of its samples had in the previous snapshot, and the
animator sees the same cluster in the same colour while it forms.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

#: Qualitative palette (Tableau 10 without its grey, then lighter and darker companions),
#: chosen so neighbouring handles stay distinguishable over a dimmed drawing.
PALETTE: tuple[str, ...] = (
    "#4e79a7", "#f28e2b", "#e15759", "#59a14f", "#b07aa1", "#edc948", "#76b7b2", "#ff9da7",
    "#9c755f", "#1b9e77", "#7570b3", "#d95f02", "#e7298a", "#66a61e", "#a6761d", "#17becf",
    "#8c564b", "#bcbd22", "#393b79", "#ad494a",
)

IntArray = NDArray[np.int64]


def curve_majority(sample_curve: IntArray, labels: IntArray, n_curves: int) -> IntArray:
    """The most frequent label among each curve's samples.

    Parameters
    ----------
    sample_curve : (N,) int64
        Curve index of each sample.
    labels : (N,) int64
        Label (or colour) of each sample; negative means unlabelled and is ignored.
    n_curves : int
        Number of curves.

    Returns
    -------
    (n_curves,) int64
        Majority label per curve (ties go to the smaller label), ``-1`` for a curve with no
        labelled sample.
    """
    out = np.full(n_curves, -1, dtype=np.int64)
    sample_curve = np.asarray(sample_curve, dtype=np.int64)
    labels = np.asarray(labels, dtype=np.int64)
    keep = (labels >= 0) & (sample_curve >= 0) & (sample_curve < n_curves)
    if not np.any(keep):
        return out
    curve, label = sample_curve[keep], labels[keep]
    pairs, counts = np.unique(np.stack([curve, label], 1), axis=0, return_counts=True)
    # Sort by curve, then by count descending, then label ascending; first row per curve wins.
    order = np.lexsort((pairs[:, 1], -counts, pairs[:, 0]))
    pairs = pairs[order]
    first = np.ones(len(pairs), dtype=bool)
    first[1:] = pairs[1:, 0] != pairs[:-1, 0]
    out[pairs[first, 0]] = pairs[first, 1]
    return out


def assign_colours(labels: IntArray, previous: IntArray | None, n_colours: int,
                   frames: IntArray | None = None) -> IntArray:
    """Colour index per label, keeping each cluster's previous colour where it can.

    Parameters
    ----------
    labels : (N,) int64
        Label per sample (both frames concatenated); negative means unlabelled.
    previous : (N,) int64 or None
        Colour index per sample from the previous snapshot (negative: none), or ``None``.
    n_colours : int
        Palette size.
    frames : (N,) int64, optional
        Frame of each sample (0: reference, 1: deformed). Two labels that are never in the
        same frame may then share a colour: mid-iteration the solver labels one frame with new
        candidate labels while the other keeps the old ones, and the same cluster should keep
        its colour in both panes. Without it every label gets its own colour.

    Returns
    -------
    (L,) int64
        Colour of each label ``0 .. L-1`` with ``L = labels.max() + 1`` (``-1`` for labels not
        in use). Labels are matched to previous colours greedily by overlap, largest first; the
        rest take the free colours in order of cluster size, cycling when the palette runs out.
    """
    labels = np.asarray(labels, dtype=np.int64)
    n_labels = int(labels.max()) + 1 if labels.size and labels.max() >= 0 else 0
    colour = np.full(n_labels, -1, dtype=np.int64)
    if n_labels == 0:
        return colour
    used = labels >= 0
    sizes = np.bincount(labels[used], minlength=n_labels)
    frame = (np.zeros(len(labels), dtype=np.int64) if frames is None
             else np.asarray(frames, dtype=np.int64))
    n_frames = int(frame.max()) + 1 if frame.size else 1
    # in_frame[l, f]: label l has samples in frame f; taken[f, c]: colour c is used in frame f
    in_frame = np.zeros((n_labels, n_frames), dtype=bool)
    in_frame[labels[used], frame[used]] = True
    taken = np.zeros((n_frames, n_colours), dtype=bool)

    def give(lab: int, col: int) -> None:
        colour[lab] = col
        taken[in_frame[lab], col] = True

    if previous is not None and len(previous) == len(labels):
        previous = np.asarray(previous, dtype=np.int64)
        both = used & (previous >= 0) & (previous < n_colours)
        if np.any(both):
            pairs, counts = np.unique(np.stack([labels[both], previous[both]], 1), axis=0,
                                      return_counts=True)
            for k in np.argsort(-counts, kind="stable"):
                lab, col = (int(v) for v in pairs[k])
                if colour[lab] < 0 and not taken[in_frame[lab], col].any():
                    give(lab, col)
    rest = [int(lab) for lab in np.argsort(-sizes, kind="stable")
            if sizes[lab] > 0 and colour[lab] < 0]
    spill = 0
    for lab in rest:
        free = np.flatnonzero(~taken[in_frame[lab]].any(axis=0))
        if free.size:
            give(lab, int(free[0]))
        else:  # the palette ran out in this frame: cycle
            give(lab, spill % n_colours)
            spill += 1
    return colour


def sample_colours(labels: IntArray, colour_of_label: IntArray) -> IntArray:
    """Colour per sample (``-1`` where unlabelled) from the colour of each label."""
    labels = np.asarray(labels, dtype=np.int64)
    out = np.full(labels.shape, -1, dtype=np.int64)
    ok = (labels >= 0) & (labels < len(colour_of_label))
    out[ok] = colour_of_label[labels[ok]]
    return out
