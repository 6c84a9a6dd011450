"""A drawing pane: a zoomable, pannable view of one key frame, with cluster colours on top."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PySide6.QtCore import QPointF, QRectF, Qt, Signal
from PySide6.QtGui import (
    QBrush,
    QColor,
    QDragEnterEvent,
    QDropEvent,
    QPainter,
    QPainterPath,
    QPen,
    QPolygonF,
    QWheelEvent,
)
from PySide6.QtWidgets import (
    QGraphicsItem,
    QGraphicsPathItem,
    QGraphicsRectItem,
    QGraphicsScene,
    QGraphicsView,
    QStyleOptionGraphicsItem,
    QWidget,
)

from toonrig.core.drawing import Drawing

from .palette import PALETTE
from .skinpaths import SkinnedPaths
from .style import curves_path, element_paths

#: Opacity of the drawing's own colours while cluster colours are shown over it.
DIMMED_OPACITY = 0.3
#: Width in screen pixels of cluster-coloured curves and of sample dots.
CLUSTER_PEN_PX = 2.5
DOT_PX = 5.0
#: Zoom limits relative to "fit to window".
MIN_ZOOM, MAX_ZOOM = 0.05, 200.0
#: Uncoloured curves (no labelled sample yet) are drawn in this colour.
UNLABELLED = "#9a9a9a"


class ClusterOverlay(QGraphicsItem):
    """Curves stroked in their cluster's colour and sample dots, in screen-sized pens."""

    def __init__(self) -> None:
        super().__init__()
        self._paths: list[tuple[QColor, QPainterPath]] = []
        self._dots: list[tuple[QColor, QPolygonF]] = []
        self._rect = QRectF()
        self.show_dots = True

    def set_content(self, paths: list[tuple[QColor, QPainterPath]],
                    dots: list[tuple[QColor, QPolygonF]], rect: QRectF) -> None:
        """Replace what is drawn; ``rect`` bounds it in scene units."""
        self.prepareGeometryChange()
        self._paths, self._dots, self._rect = paths, dots, rect
        self.update()

    def colours_in_use(self) -> set[str]:
        """Names (``#rrggbb``) of the colours of the curves drawn, for tests and status."""
        return {c.name() for c, _ in self._paths}

    def boundingRect(self) -> QRectF:  # noqa: N802 (Qt API)
        return self._rect

    def paint(self, painter: QPainter, option: QStyleOptionGraphicsItem,
              widget: QWidget | None = None) -> None:
        painter.setRenderHint(QPainter.RenderHint.Antialiasing)
        painter.setBrush(Qt.BrushStyle.NoBrush)
        for colour, path in self._paths:
            pen = QPen(colour, CLUSTER_PEN_PX)
            pen.setCosmetic(True)
            pen.setCapStyle(Qt.PenCapStyle.RoundCap)
            painter.setPen(pen)
            painter.drawPath(path)
        if not self.show_dots:
            return
        for colour, points in self._dots:
            outline = QPen(QColor(255, 255, 255, 230), DOT_PX + 2.0)
            outline.setCosmetic(True)
            outline.setCapStyle(Qt.PenCapStyle.RoundCap)
            painter.setPen(outline)
            painter.drawPoints(points)
            pen = QPen(colour, DOT_PX)
            pen.setCosmetic(True)
            pen.setCapStyle(Qt.PenCapStyle.RoundCap)
            painter.setPen(pen)
            painter.drawPoints(points)


class DrawingPane(QGraphicsView):
    """One key frame: its curves in their own styles; wheel zoom, drag pan, file drops.

    Signals
    -------
    files_dropped(list)
        Paths (``str``) of the files dropped onto the pane.
    """

    files_dropped = Signal(list)

    def __init__(self, placeholder: str, parent: QWidget | None = None) -> None:
        super().__init__(parent)
        self.placeholder = placeholder
        self.drawing: Drawing | None = None
        self.setScene(QGraphicsScene(self))
        self.setRenderHints(QPainter.RenderHint.Antialiasing
                            | QPainter.RenderHint.SmoothPixmapTransform)
        self.setDragMode(QGraphicsView.DragMode.ScrollHandDrag)
        self.setTransformationAnchor(QGraphicsView.ViewportAnchor.AnchorUnderMouse)
        self.setResizeAnchor(QGraphicsView.ViewportAnchor.AnchorViewCenter)
        self.setViewportUpdateMode(QGraphicsView.ViewportUpdateMode.FullViewportUpdate)
        self.setHorizontalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
        self.setVerticalScrollBarPolicy(Qt.ScrollBarPolicy.ScrollBarAlwaysOff)
        self.setBackgroundBrush(QBrush(QColor("#ffffff")))
        self.setAcceptDrops(True)
        self.setMinimumSize(200, 200)
        self._layer = QGraphicsRectItem()
        self._layer.setPen(QPen(Qt.PenStyle.NoPen))
        self._overlay = ClusterOverlay()
        self._overlay.setZValue(1.0)
        self._bounds = QRectF()
        self._follow = QPointF()  # see follow()
        self._centre: tuple[QPointF | None, QPointF | None] = (None, None)
        self._fit_scale = 1.0
        self._curve_colours: np.ndarray | None = None
        self._items: list[QGraphicsPathItem] = []
        self._skinned: SkinnedPaths | None = None
        self.scene().addItem(self._layer)
        self.scene().addItem(self._overlay)

    # --- content -------------------------------------------------------------------------------

    def set_drawing(self, drawing: Drawing | None) -> None:
        """Show a drawing (``None``: empty pane); clears cluster colours and fits the view."""
        for item in self._layer.childItems():
            self.scene().removeItem(item)
        self.drawing = drawing
        self._items, self._skinned = [], None
        self.clear_clusters()
        if drawing is None or drawing.n_curves == 0:
            self._bounds = QRectF()
        else:
            for path, pen, brush in element_paths(drawing):
                item = QGraphicsPathItem(path, self._layer)
                item.setPen(pen)
                item.setBrush(brush)
                self._items.append(item)
            x0, y0, x1, y1 = (float(v) for v in drawing.bbox())
            self._bounds = QRectF(x0, y0, max(x1 - x0, 1e-6), max(y1 - y0, 1e-6))
            # Room to pan well past the drawing in every direction.
            big = max(self._bounds.width(), self._bounds.height()) * 20.0
            self.setSceneRect(self._bounds.adjusted(-big, -big, big, big))
        self.fit()
        self.viewport().update()

    def show_posed(self, drawing: Drawing) -> None:
        """Show ``drawing`` (the reference) ready for live re-skinning by :meth:`set_curves`."""
        self.set_drawing(drawing)
        if drawing is not None:
            self._skinned = SkinnedPaths(drawing, [item.path() for item in self._items])

    def fit_box(self, box: np.ndarray) -> None:
        """Fit the view to ``box`` ``(x0, y0, x1, y1)`` (e.g. the posed frames' extent)."""
        self._follow = QPointF()
        x0, y0, x1, y1 = (float(v) for v in box)
        self._bounds = QRectF(x0, y0, max(x1 - x0, 1e-6), max(y1 - y0, 1e-6))
        self.fit()

    @property
    def posing(self) -> bool:
        """Whether the pane shows a re-skinnable (posed) drawing."""
        return self._skinned is not None

    def set_curves(self, curves: np.ndarray) -> None:
        """Move the posed drawing to new control points ``(n, 4, 2)`` (paths updated in place)."""
        if self._skinned is None:
            return
        for item, path in zip(self._items, self._skinned.update(curves), strict=True):
            item.setPath(path)

    def element_items(self) -> list[QGraphicsPathItem]:
        """The drawing's path items, one per element (for tests and screenshots)."""
        return list(self._items)

    def set_clusters(self, curve_colours: np.ndarray, sample_xy: np.ndarray | None = None,
                     sample_colours: np.ndarray | None = None) -> None:
        """Stroke each curve in its palette colour and draw sample dots over a dimmed drawing.

        Parameters
        ----------
        curve_colours : (n_curves,) int64
            Palette index per curve, ``-1`` for uncoloured (drawn grey).
        sample_xy : (N, 2) float64, optional
            Sample positions, drawn as dots.
        sample_colours : (N,) int64, optional
            Palette index per sample (``-1``: not drawn).
        """
        drawing = self.drawing
        if drawing is None:
            return
        curve_colours = np.asarray(curve_colours, dtype=np.int64)
        self._curve_colours = curve_colours
        paths: list[tuple[QColor, QPainterPath]] = []
        for colour in np.unique(curve_colours):
            idx = np.flatnonzero(curve_colours == colour)
            name = UNLABELLED if colour < 0 else PALETTE[int(colour) % len(PALETTE)]
            paths.append((QColor(name), curves_path(drawing.curves[idx])))
        # Uncoloured curves first, so clusters are painted on top of them.
        paths.sort(key=lambda p: p[0].name() != QColor(UNLABELLED).name())
        dots: list[tuple[QColor, QPolygonF]] = []
        if sample_xy is not None and sample_colours is not None:
            sample_colours = np.asarray(sample_colours, dtype=np.int64)
            for colour in np.unique(sample_colours[sample_colours >= 0]):
                pts = np.asarray(sample_xy, dtype=np.float64)[sample_colours == colour].tolist()
                dots.append((QColor(PALETTE[int(colour) % len(PALETTE)]),
                             QPolygonF([QPointF(x, y) for x, y in pts])))
        margin = max(self._bounds.width(), self._bounds.height()) * 0.05 + 1.0
        self._overlay.set_content(paths, dots, self._bounds.adjusted(-margin, -margin,
                                                                     margin, margin))
        self._layer.setOpacity(DIMMED_OPACITY)
        self._overlay.setVisible(True)

    def clear_clusters(self) -> None:
        """Back to the drawing's own colours."""
        self._curve_colours = None
        self._overlay.set_content([], [], QRectF())
        self._overlay.setVisible(False)
        self._layer.setOpacity(1.0)

    @property
    def curve_colours(self) -> np.ndarray | None:
        """Palette index per curve currently shown (``None`` when showing the drawing's own)."""
        return self._curve_colours

    def cluster_colour_names(self) -> set[str]:
        """The cluster colours on screen (``#rrggbb``)."""
        return self._overlay.colours_in_use() if self._overlay.isVisible() else set()

    def set_show_samples(self, show: bool) -> None:
        """Show or hide the sample dots."""
        self._overlay.show_dots = show
        self._overlay.update()

    # --- view ----------------------------------------------------------------------------------

    def fit(self) -> None:
        """Fit the drawing to the pane, with a small margin."""
        if self._bounds.isEmpty():
            self.resetTransform()
            return
        margin = max(self._bounds.width(), self._bounds.height()) * 0.04
        self.fitInView(self._bounds.adjusted(-margin, -margin, margin, margin).translated(
            self._follow), Qt.AspectRatioMode.KeepAspectRatio)
        self._fit_scale = self.transform().m11()

    def follow(self, dx: float, dy: float) -> None:
        """Follow a moving camera: the view (and :meth:`fit`) is ``(dx, dy)`` scene units off the
        fitted box, keeping the zoom (the posed pane, as the keys' viewBoxes move)."""
        step = QPointF(dx, dy) - self._follow
        if abs(step.x()) + abs(step.y()) < 1e-9:
            return  # (scrolling makes Qt re-send the mouse position: never scroll for nothing)
        self._follow = QPointF(dx, dy)
        # Scroll positions are whole pixels: carry on from the centre last asked for (unless the
        # animator moved the view since), so many small steps do not drift.
        now = self.mapToScene(self.viewport().rect().center())
        asked, seen = self._centre
        moved = seen is None or abs(now.x() - seen.x()) + abs(now.y() - seen.y()) > 1e-9
        centre = (now if moved or asked is None else asked) + step
        self.centerOn(centre)
        self._centre = (centre, self.mapToScene(self.viewport().rect().center()))

    def zoom_by(self, factor: float, anchor_under_mouse: bool = False) -> None:
        """Zoom by ``factor`` (about the cursor if asked, else the view's centre)."""
        current = self.transform().m11() / (self._fit_scale or 1.0)
        factor = min(max(factor, MIN_ZOOM / current), MAX_ZOOM / current)
        anchor = (QGraphicsView.ViewportAnchor.AnchorUnderMouse if anchor_under_mouse
                  else QGraphicsView.ViewportAnchor.AnchorViewCenter)
        self.setTransformationAnchor(anchor)
        self.scale(factor, factor)
        self.setTransformationAnchor(QGraphicsView.ViewportAnchor.AnchorUnderMouse)

    def zoom_level(self) -> float:
        """Current zoom relative to "fit to window"."""
        return self.transform().m11() / (self._fit_scale or 1.0)

    def wheelEvent(self, event: QWheelEvent) -> None:  # noqa: N802 (Qt API)
        delta = event.angleDelta().y() or event.pixelDelta().y()
        if delta:
            self.zoom_by(1.0015 ** delta, anchor_under_mouse=True)
        event.accept()

    def resizeEvent(self, event) -> None:  # noqa: N802 (Qt API)
        keep = self.zoom_level()
        super().resizeEvent(event)
        if abs(keep - 1.0) < 1e-6:
            self.fit()

    def drawForeground(self, painter: QPainter, rect) -> None:  # noqa: N802 (Qt API)
        if self.drawing is not None:
            return
        painter.save()
        painter.resetTransform()
        painter.setPen(QColor("#7a7a7a"))
        painter.drawText(self.viewport().rect(), Qt.AlignmentFlag.AlignCenter
                         | Qt.TextFlag.TextWordWrap, self.placeholder)
        painter.restore()

    # --- drag and drop -------------------------------------------------------------------------

    @staticmethod
    def _svg_paths(event: QDragEnterEvent | QDropEvent) -> list[str]:
        mime = event.mimeData()
        if not mime.hasUrls():
            return []
        return [u.toLocalFile() for u in mime.urls()
                if u.isLocalFile() and Path(u.toLocalFile()).suffix.lower() in (".svg", ".svgz")]

    def dragEnterEvent(self, event: QDragEnterEvent) -> None:  # noqa: N802 (Qt API)
        if self._svg_paths(event):
            event.acceptProposedAction()
        else:
            event.ignore()

    def dragMoveEvent(self, event) -> None:  # noqa: N802 (Qt API)
        event.acceptProposedAction()

    def dropEvent(self, event: QDropEvent) -> None:  # noqa: N802 (Qt API)
        paths = self._svg_paths(event)
        if paths:
            event.acceptProposedAction()
            self.files_dropped.emit(paths)
