"""The Qt side of the colouring: paints :class:`~toonrig.app.colouring.ColouringModel` on the
two panes whenever it redraws (the model decides the colours, this only renders them)."""

from __future__ import annotations

from .colouring import ColouringModel
from .pane import DrawingPane


class ClusterView:
    """Renders a colouring on a reference and a deformed pane.

    A pane showing the posed drawing (:attr:`DrawingPane.posing`) is left alone: its curves
    move, so the handles carry the colours there.
    """

    def __init__(self, colouring: ColouringModel, ref_pane: DrawingPane,
                 def_pane: DrawingPane) -> None:
        self.colouring = colouring
        self.panes = (ref_pane, def_pane)
        colouring.redraw.connect(self._on_colouring_redraw)

    def _on_colouring_redraw(self) -> None:
        self.paint()

    def paint(self) -> None:
        """Show the model's colours (or the drawings' own colours when it has none)."""
        c = self.colouring
        ref_pane, def_pane = self.panes
        if c.sample_colours is None or c.ref_samples is None or c.def_samples is None:
            for pane in self.panes:
                if not pane.posing:
                    pane.clear_clusters()
            return
        n = len(c.ref_samples)
        for pane, curves, samples, colours in (
                (ref_pane, c.ref_curves, c.ref_samples, c.sample_colours[:n]),
                (def_pane, c.def_curves, c.def_samples, c.sample_colours[n:])):
            if pane.posing or curves is None or pane.drawing is None:
                continue
            if len(curves) != pane.drawing.n_curves:
                continue  # colours of other drawings (a pane just reopened): not these
            pane.set_clusters(curves, samples.xy, colours)
