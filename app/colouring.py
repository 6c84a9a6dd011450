"""The cluster colouring as a Qt-free model: which palette colour each sample, curve and
handle shows (napari's model/Qt split; the panes render it).

Colours follow the clusters, not the solver's handle numbers:

* during a solve each snapshot's clusters take the colours of the clusters they overlap in
  the previous picture (:func:`~toonrig.app.palette.assign_colours`), so a cluster keeps its
  colour while it forms; a re-solve starts from the last picture, so the handles it keeps keep
  their colours (when the samples changed, overlap is counted through the curves);
* a rig keeps its handles' colours (:attr:`Rig.colours`, saved in the rig file), so Save →
  reopen and crash recovery show the same colours; a rig without them (made by the command
  line) gets the colours of :func:`rig_colours`, a function of the rig alone.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from toonrig.core.rig import Rig
from toonrig.core.sampling import Samples
from toonrig.core.solver.result import SolveResult

from .events import Event, EventedModel
from .palette import PALETTE, assign_colours, curve_majority, sample_colours

IntArray = np.ndarray


def handles_in_use(ref_labels: np.ndarray, def_labels: np.ndarray) -> int:
    """Number of distinct non-negative labels over both frames."""
    labels = np.concatenate([np.asarray(ref_labels), np.asarray(def_labels)])
    return int(np.unique(labels[labels >= 0]).size)


def palette_index(colour: str) -> int:
    """Index of ``#rrggbb`` in the palette (``-1`` if it is not a palette colour)."""
    try:
        return PALETTE.index(colour.lower())
    except ValueError:
        return -1


def rig_colours(rig: Rig) -> np.ndarray:
    """Palette index of each handle ``(H,)`` as the rig shows it.

    The rig's own :attr:`~toonrig.core.rig.Rig.colours` where they are palette colours;
    otherwise (none stored) a function of the rig alone: handles in order of cluster size
    (both frames' samples), the largest first, take the palette in order.
    """
    res = rig.result
    n = res.n_handles
    stored = np.array([palette_index(c) for c in rig.colours] if len(rig.colours) == n
                      else [-1] * n, dtype=np.int64)
    if n and np.all(stored >= 0):
        return stored
    labels = np.concatenate([res.ref_labels, res.def_labels]).astype(np.int64)
    labels = np.where(labels < n, labels, -1)
    previous = stored[np.clip(labels, 0, None)] if n else np.zeros(0, np.int64)
    previous = np.where(labels >= 0, previous, -1)
    colour = assign_colours(labels, previous if np.any(stored >= 0) else None, len(PALETTE))
    out = np.full(n, -1, dtype=np.int64)
    out[:len(colour)] = colour[:n]
    # handles without a sample still get a colour (the next free one)
    free = [c for c in range(len(PALETTE)) if c not in set(out.tolist())]
    for h in np.flatnonzero(out < 0):
        out[h] = free.pop(0) if free else h % len(PALETTE)
    return out


class ColouringModel(EventedModel):
    """The colours on screen: per sample, per curve and per handle (palette indices).

    Fields (each emits ``events.<field>``; ``events.changed`` after any)
    ------
    ref_samples, def_samples : Samples or None
        The samples the colours refer to.
    sample_colours : (n + m,) int64 or None
        Palette index per sample of both frames (``-1``: not labelled); ``None``: no colours.
    ref_curves, def_curves : (n_curves,) int64 or None
        Palette index per curve (the majority of its samples).
    label_colours : (L,) int64 or None
        Palette index of each label (handle) of the last labelling shown.

    Events
    ------
    redraw()
        After every :meth:`show_labels` and :meth:`clear`, even when no colour changed (the
        panes may have been reset meanwhile): the view paints the model again.
    """

    FIELDS: ClassVar[tuple[str, ...]] = (
        "ref_samples", "def_samples", "sample_colours", "ref_curves", "def_curves",
        "label_colours")

    ref_samples: Samples | None
    def_samples: Samples | None
    sample_colours: np.ndarray | None
    ref_curves: np.ndarray | None
    def_curves: np.ndarray | None
    label_colours: np.ndarray | None

    def __init__(self) -> None:
        super().__init__()
        self.redraw = Event("redraw")
        self.ref_samples = self.def_samples = None
        self.sample_colours = None
        self.ref_curves = self.def_curves = None
        self.label_colours = None
        # what the next labelling is matched against (kept over clear(keep=True))
        self._previous: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None = None

    @property
    def shown(self) -> bool:
        return self.sample_colours is not None

    def clear(self, keep: bool = False) -> None:
        """No colours on screen; ``keep``: the next labelling still matches the last one (a
        re-solve of the same drawings keeps its clusters' colours)."""
        if not keep:
            self._previous = None
        self.update(sample_colours=None, ref_curves=None, def_curves=None, label_colours=None,
                    ref_samples=None, def_samples=None)
        self.redraw.emit()

    def set_samples(self, ref_samples: Samples, def_samples: Samples) -> None:
        """The samples the next labels refer to (the solver's first snapshot carries them)."""
        self.ref_samples, self.def_samples = ref_samples, def_samples

    def _previous_per_sample(self) -> np.ndarray | None:
        prev, ref, dfm = self._previous, self.ref_samples, self.def_samples
        if prev is None or ref is None or dfm is None:
            return None
        prev_curve, prev_colours, prev_ref_curves, prev_def_curves = prev
        curve = np.concatenate([ref.curve, dfm.curve]).astype(np.int64)
        if len(prev_curve) == len(curve) and np.array_equal(prev_curve, curve):
            return prev_colours  # the same samples: overlap counted sample by sample
        # other samples (another sampling): overlap counted through the curves
        out = np.full(len(curve), -1, dtype=np.int64)
        for lo, hi, curves in ((0, len(ref), prev_ref_curves),
                               (len(ref), len(curve), prev_def_curves)):
            c = curve[lo:hi]
            ok = (c >= 0) & (c < len(curves))
            out[lo:hi][ok] = curves[c[ok]]
        return out

    def show_labels(self, ref_labels: np.ndarray, def_labels: np.ndarray,
                    n_ref_curves: int, n_def_curves: int,
                    fixed: np.ndarray | None = None, per_frame: bool = True,
                    as_base: bool = True) -> None:
        """Colour a labelling of :attr:`ref_samples` / :attr:`def_samples`.

        Labels take the colours of the clusters they overlap in the last picture; with
        ``fixed`` (palette index per label, e.g. a rig's stored colours) they take those.
        ``per_frame`` (a solver snapshot): two labels never in the same frame may share a
        colour (mid-iteration one frame carries new candidate labels, the other the old ones:
        the same cluster keeps its colour in both panes); a finished solve gives every handle
        its own colour. ``as_base=False`` (a one-sided stage's picture): later pictures are
        still matched against the last picture shown with ``as_base``, so the colours of a
        coherent labelling never drift through the one-sided ones in between.
        """
        ref, dfm = self.ref_samples, self.def_samples
        if ref is None or dfm is None:
            raise ValueError("show_labels before set_samples")
        if len(ref_labels) != len(ref) or len(def_labels) != len(dfm):
            # the labels come with the solver's own samples, so this is a bug, not a drawing
            raise ValueError(f"{len(ref_labels)} + {len(def_labels)} labels for "
                             f"{len(ref)} + {len(dfm)} samples")
        labels = np.concatenate([ref_labels, def_labels]).astype(np.int64)
        if fixed is not None:
            colour_of = np.asarray(fixed, dtype=np.int64)
            n_labels = int(labels.max()) + 1 if labels.size and labels.max() >= 0 else 0
            if len(colour_of) < n_labels:
                colour_of = np.r_[colour_of, np.full(n_labels - len(colour_of), -1)]
        else:
            frames = (np.r_[np.zeros(len(ref_labels), np.int64),
                            np.ones(len(def_labels), np.int64)] if per_frame else None)
            colour_of = assign_colours(labels, self._previous_per_sample(), len(PALETTE),
                                       frames)
        per_sample = sample_colours(labels, colour_of)
        n = len(ref_labels)
        ref_curves = curve_majority(ref.curve, per_sample[:n], n_ref_curves)
        def_curves = curve_majority(dfm.curve, per_sample[n:], n_def_curves)
        curve = np.concatenate([ref.curve, dfm.curve]).astype(np.int64)
        if as_base or self._previous is None:
            self._previous = (curve, per_sample, ref_curves, def_curves)
        self.update(label_colours=colour_of, ref_curves=ref_curves, def_curves=def_curves,
                    sample_colours=per_sample)
        self.redraw.emit()

    def show_result(self, result: SolveResult, n_ref_curves: int, n_def_curves: int,
                    fixed: np.ndarray | None = None) -> None:
        """Colour a finished solve (or a rig's result; ``fixed``: its handle colours)."""
        self.set_samples(result.ref_samples, result.def_samples)
        self.show_labels(result.ref_labels, result.def_labels, n_ref_curves, n_def_curves,
                         fixed, per_frame=False)

    def show_rig(self, rig: Rig) -> None:
        """Colour an opened rig with its own handle colours (:func:`rig_colours`)."""
        self.show_result(rig.result, rig.reference.n_curves, rig.deformed.n_curves,
                         rig_colours(rig))

    def handle_colours(self, n_handles: int) -> np.ndarray:
        """Palette index of each of ``n_handles`` handles as last shown (labels are handles);
        a handle the labelling did not use takes a free colour."""
        out = np.full(n_handles, -1, dtype=np.int64)
        if self.label_colours is not None:
            k = min(n_handles, len(self.label_colours))
            out[:k] = self.label_colours[:k]
        used = set(out[out >= 0].tolist())
        free = [c for c in range(len(PALETTE)) if c not in used]
        for h in np.flatnonzero(out < 0):
            out[h] = free.pop(0) if free else h % len(PALETTE)
        return out

    def handle_names(self, n_handles: int) -> tuple[str, ...]:
        """``#rrggbb`` of each handle (what a rig stores in :attr:`Rig.colours`)."""
        return tuple(PALETTE[int(c) % len(PALETTE)] for c in self.handle_colours(n_handles))
