"""Raster output: SVG bytes -> QImage with QtSvg, PNG frame sequences and animated GIFs.

Works headless: a ``QApplication`` is created if none exists, on the ``offscreen`` platform
when there is no display. Pillow assembles the GIF. Callbacks and atomic writes follow
:mod:`toonrig.core.export`.
"""

from __future__ import annotations

import contextlib
import io
import os
import sys
from pathlib import Path

from PySide6.QtCore import QBuffer, QByteArray, QIODevice, QRectF
from PySide6.QtGui import QColor, QGuiApplication, QImage, QPainter
from PySide6.QtSvg import QSvgRenderer
from PySide6.QtWidgets import QApplication

from toonrig.core.atomic import atomic_write_bytes
from toonrig.core.errors import OutputError, ToonrigError
from toonrig.core.export import (
    Cancel,
    Progress,
    frame_document,
    iter_frames,
    motion_padding,
    write_frames,
)
from toonrig.core.pose import Pose
from toonrig.core.rig import Rig
from toonrig.core.subdivide import bend_cuts
from toonrig.core.svg.flatten import css_flattened

#: Default GIF frame rate (frames per second).
DEFAULT_FPS = 12.0

_APP: QGuiApplication | None = None  # a QApplication, so windows can follow in-process


def ensure_gui() -> None:
    """Make sure a Qt GUI application exists (offscreen when there is no display)."""
    global _APP
    if QGuiApplication.instance() is not None:
        return
    if not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")) \
            and sys.platform.startswith("linux"):
        os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    _APP = QApplication(sys.argv[:1])


def render_svg(data: bytes, size: int | None = None, name: str = "<svg>",
               background: str = "white") -> QImage:
    """Render an SVG document on ``background`` (a colour name or ``#rrggbb``; white).

    Parameters
    ----------
    data : bytes
        The SVG document.
    size : int, optional
        Pixels of the longer side (default: the document's own size).
    name : str
        For error messages.
    background : str
        What shows where the drawing leaves the canvas empty.

    Returns
    -------
    QImage
        ``Format_RGB32``, aspect ratio of the document.

    Raises
    ------
    OutputError
        If Qt cannot render the document.
    """
    ensure_gui()
    with contextlib.suppress(ToonrigError):  # Qt SVG's CSS is partial: resolve sheets first
        data = css_flattened(data, name)
    renderer = QSvgRenderer(QByteArray(data))
    if not renderer.isValid():
        raise OutputError(f"{name}: Qt cannot render this SVG")
    box = renderer.viewBoxF()
    w, h = box.width(), box.height()
    if w <= 0 or h <= 0:
        default = renderer.defaultSize()
        w, h = float(max(default.width(), 1)), float(max(default.height(), 1))
    scale = (size / max(w, h)) if size else 1.0
    width, height = max(1, round(w * scale)), max(1, round(h * scale))
    image = QImage(width, height, QImage.Format.Format_RGB32)
    image.fill(QColor(background))
    painter = QPainter(image)
    try:
        painter.setRenderHint(QPainter.RenderHint.Antialiasing)
        renderer.render(painter, QRectF(0, 0, width, height))
    finally:
        painter.end()
    return image


def png_bytes(image: QImage) -> bytes:
    """Encode a QImage as PNG."""
    buffer = QBuffer()
    buffer.open(QIODevice.OpenModeFlag.WriteOnly)
    if not image.save(buffer, "PNG"):  # type: ignore[call-overload]  # (stubs say bytes)
        raise OutputError("cannot encode the frame as PNG")
    return bytes(buffer.data().data())


def to_pil(image: QImage):  # -> PIL.Image.Image
    """Convert a QImage to a Pillow RGB image."""
    from PIL import Image

    rgb = image.convertToFormat(QImage.Format.Format_RGB888)
    data = bytes(rgb.constBits())
    return Image.frombuffer("RGB", (rgb.width(), rgb.height()), data, "raw", "RGB",
                            rgb.bytesPerLine(), 1).copy()


def side_by_side(documents: list[bytes], size: int | None = None,
                 background: str = "white"):  # -> PIL.Image.Image
    """SVG documents rendered (:func:`render_svg`) and set side by side on ``background``
    (a colour Pillow knows), as one Pillow RGB image (the comparison sheets of tools/ and
    benchmarks/)."""
    from PIL import Image

    panels = [to_pil(render_svg(doc, size, background=background)).convert("RGBA")
              for doc in documents]
    sheet = Image.new("RGBA", (sum(p.width for p in panels), max(p.height for p in panels)),
                      background)
    x = 0
    for panel in panels:
        sheet.alpha_composite(panel, (x, 0))
        x += panel.width
    return sheet.convert("RGB")


def export_png_frames(rig: Rig, folder: str | os.PathLike[str], inbetweens: int,
                      easing: str = "linear", target: Pose | None = None,
                      size: int | None = None, progress: Progress | None = None,
                      cancel: Cancel | None = None) -> list[Path]:
    """Write ``frame_0000.png`` … (``t = i / (K + 1)``, keys included) into ``folder``.

    Returns the files written (fewer if cancelled); each is written atomically.
    """
    return write_frames(rig, folder, inbetweens,
                        lambda data: png_bytes(render_svg(data, size, rig.reference.name)),
                        "png", easing, target, progress, cancel)


def export_gif(rig: Rig, path: str | os.PathLike[str], inbetweens: int,
               easing: str = "linear", target: Pose | None = None, size: int | None = None,
               fps: float = DEFAULT_FPS, progress: Progress | None = None,
               cancel: Cancel | None = None) -> Path | None:
    """Write an animated GIF of the frames ``t = i / (K + 1)`` (looping forever).

    Returns the path, or ``None`` if cancelled (nothing is written then).
    """
    total = inbetweens + 2
    frames = []
    cuts = bend_cuts(rig, easing, target)
    pad = motion_padding(rig, easing, target, cuts=cuts)
    for index, t, curves in iter_frames(rig, inbetweens, easing, target):
        if cancel is not None and cancel():
            return None
        data = frame_document(rig, curves, t, easing, pad, cuts=cuts, target=target)
        image = render_svg(data, size, rig.reference.name)
        frames.append(to_pil(image))
        if progress is not None:
            progress(index + 1, total)
    out = io.BytesIO()
    duration = max(int(round(1000.0 / fps)), 10)
    frames[0].save(out, format="GIF", save_all=True, append_images=frames[1:],
                   duration=duration, loop=0, disposal=1)
    return atomic_write_bytes(path, out.getvalue(),
                              inputs=(rig.reference.source, rig.deformed.source))
