"""Writing new geometry into a copy of the source document (pipeline step 14).

Only geometry changes: every drawn element keeps its id, attributes, ``transform``, order and
group. An element that did not move is left as it is; a basic shape that moved rigidly keeps
its kind with the motion appended to its ``transform`` (:mod:`.kinds`); otherwise it gets new
path data in its *own* coordinates (the inverse of its CTM applied to the root-space curves),
basic shapes becoming ``<path>`` elements with the same attributes minus their geometry
attributes. A ``<use>`` whose content moved rigidly stays a ``<use>``; any other drawn ``<use>``
cannot be rewritten in place (one symbol path drawn by several instances), so it is replaced by
a ``<g>`` with the use's attributes and transform and a copy of the referenced content (ids
suffixed to stay unique). Elements that change kind or are copied get the ``<style>`` sheet
rules that styled them written into ``style=``, so they look the same. Everything else (text,
images, gradients, comments, foreign namespaces) is kept.
"""

from __future__ import annotations

import contextlib
import os
import re
import xml.etree.ElementTree as ET
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..atomic import atomic_write_bytes
from ..config import DEFAULT_CONFIG, Config
from ..drawing import Drawing
from ..geometry import Array, apply, invert
from . import kinds
from .css import Declared, inline_text
from .paths import path_data
from .reader import parse_xml, root_viewport
from .shapes import GEOMETRY_ATTRIBUTES
from .style import root_style
from .walk import SVG_NS, Record, Walker

_AUTO_PREFIX = re.compile(r"ns\d+$")


def serialize(root: ET.Element, namespaces: dict[str, str]) -> bytes:
    """UTF-8 bytes with the document's own namespace prefixes where ElementTree allows.

    SVG elements are written unprefixed under a default ``xmlns`` (ElementTree's own
    ``default_namespace`` option refuses un-namespaced attributes).
    """
    for prefix, uri in namespaces.items():
        if prefix and not _AUTO_PREFIX.match(prefix) and uri != SVG_NS:
            with contextlib.suppress(ValueError):  # reserved prefixes (ns0...) are refused
                ET.register_namespace(prefix, uri)
    svg = "{" + SVG_NS + "}"
    if root.tag.startswith(svg):
        for el in root.iter():
            if isinstance(el.tag, str) and el.tag.startswith(svg):
                el.tag = el.tag[len(svg):]
        root.set("xmlns", SVG_NS)
    body = ET.tostring(root, encoding="unicode")
    return ('<?xml version="1.0" encoding="UTF-8"?>\n' + body + "\n").encode("utf-8")


_serialize = serialize  # the name other modules imported before it was public


#: An SVG length: a number and an optional unit (``%`` does not match: relative sizes stay).
LENGTH = re.compile(r"\s*([+-]?(?:\d+\.?\d*|\.\d+)(?:[eE][+-]?\d+)?)\s*([a-zA-Z]*)\s*")


def svg_bytes(drawing: Drawing, curves: Array, config: Config = DEFAULT_CONFIG,
              viewbox: Array | None = None, grow: Array | None = None,
              pieces: Mapping[int, Array] | None = None) -> bytes:
    """The drawing's source document with its geometry replaced by ``curves``.

    Parameters
    ----------
    drawing : Drawing
        As read by :func:`~toonrig.core.svg.read_svg` (its ``document`` is re-parsed).
    curves : (n, 4, 2) float64
        New control points in root user space, same structure as ``drawing.curves``.
    config : Config
        ``svg_write_digits`` and ``svg_close_snap``.
    viewbox : (4,) float64, optional
        A new root ``viewBox`` (``x, y, width, height`` in root user space), e.g. to follow a
        character between two key frames drawn in different places of their canvases.
    grow : (2,) float64, optional
        Factors for the root's ``width`` and ``height`` attributes (where they are absolute
        lengths), so a larger ``viewBox`` keeps the drawing's scale on the page.
    pieces : dict of int to (k, 4, 2) float64, optional
        Curves written as several cubics (a posed curve subdivided to follow a bend,
        :mod:`toonrig.core.subdivide`): curve index -> its pieces in root user space, the
        first starting and the last ending where ``curves[index]`` does. Only elements that
        are rewritten as path data use them (docs/svg.md).

    Returns
    -------
    bytes
        A UTF-8 SVG document.

    Raises
    ------
    ValueError
        ``curves`` has the wrong shape or non-finite values, or the document does not match
        the drawing.
    """
    curves = np.asarray(curves, dtype=np.float64)
    if curves.shape != drawing.curves.shape:
        raise ValueError(f"expected curves of shape {drawing.curves.shape}, got {curves.shape}")
    if not np.all(np.isfinite(curves)):
        raise ValueError("curves contain NaN or infinite coordinates")
    name = str(drawing.source) if drawing.source is not None else "<memory>"
    root, namespaces = parse_xml(drawing.document, name)
    _, viewport = root_viewport(root, name)
    limits = config.replace(max_curves=max(config.max_curves, drawing.n_curves),
                            max_file_bytes=max(config.max_file_bytes, len(drawing.document)))
    extent = float(np.ptp(curves.reshape(-1, 2), axis=0).max()) if curves.size else 0.0
    extent = max(extent, float(np.abs(curves).max(initial=0.0)) * 1e-3, 1e-300)
    # Pass 1, on a throwaway tree: what moved, and how (docs/svg.md "Element kinds").
    probe = Walker(parse_xml(drawing.document, name)[0], name, limits, viewport)
    _check_structure(probe.run(root_style()), drawing, name)
    selections = [drawing.element_curves(i) for i in range(len(drawing.elements))]
    todo = kinds.plan(probe.records, probe.use_spans, [curves[sel] for sel in selections],
                      config.svg_keep_tolerance * extent)
    # Pass 2: expand the <use> that cannot stay, then rewrite what changed.
    walker = Walker(root, name, limits, viewport, expand=True,
                    keep_use=todo.keep_use.__contains__)
    records = walker.run(root_style())
    _check_structure(records, drawing, name)
    shared = np.zeros(len(records), dtype=bool)  # drawn through a kept <use>: leave alone
    for k in todo.keep_use:
        span = walker.use_spans[k]
        shared[span.start:span.end] = True
        if not all(todo.still[span.start:span.end]):
            _append_transform(span.node, kinds.local_motion(span.ctm, todo.use_motion[k]),
                              config.svg_write_digits)
    for index, record in enumerate(records):
        if shared[index] or todo.still[index]:
            continue
        motion = todo.motion[index]
        if record.tag != "path" and motion is not None:  # a rigidly moved shape stays a shape
            _append_transform(record.node, kinds.local_motion(record.ctm, motion),
                              config.svg_write_digits)
            continue
        sel = selections[index]
        drawn, starts, closes = _with_pieces(curves, sel, drawing.subpath_start,
                                             drawing.subpath_closed, pieces)
        local = apply(invert(record.ctm), drawn)
        lin = np.abs(invert(record.ctm)[:, :2]).max()
        d = path_data(local, starts, closes, config.svg_write_digits,
                      config.svg_close_snap * extent * max(lin, 1e-300))
        node = record.node
        if record.tag != "path":
            ns = node.tag[: node.tag.index("}") + 1] if node.tag.startswith("{") else ""
            for attr in GEOMETRY_ATTRIBUTES[record.tag]:
                node.attrib.pop(attr, None)
            node.tag = ns + "path"
            _inline_sheet(node, walker.css.declared(walker.original(node)))
        node.set("d", d)
    for copy, original in walker.origin.values():  # copies lost their ids and places
        _inline_sheet(copy, walker.css.declared(original))
    if viewbox is not None:
        box = np.asarray(viewbox, dtype=np.float64)
        if box.shape != (4,) or not np.all(np.isfinite(box)) or box[2] <= 0 or box[3] <= 0:
            raise ValueError(f"bad viewBox {viewbox!r}")
        root.set("viewBox", " ".join(f"{v:.{config.svg_write_digits}g}" for v in box))
    if grow is not None:
        for attr, factor in zip(("width", "height"), np.asarray(grow, dtype=np.float64),
                                strict=True):
            length = LENGTH.fullmatch(root.get(attr, ""))
            if length is not None and factor > 0.0:
                try:
                    value = float(length.group(1)) * float(factor)
                except ValueError:
                    continue
                root.set(attr, f"{value:.{config.svg_write_digits}g}{length.group(2)}")
    return serialize(root, namespaces)


def _with_pieces(curves: Array, sel: NDArray[np.int64], start: NDArray[np.bool_],
                 closed: NDArray[np.bool_], pieces: Mapping[int, Array] | None
                 ) -> tuple[Array, NDArray[np.bool_], NDArray[np.bool_]]:
    """One element's cubics ``(m, 4, 2)`` and subpath flags, subdivided curves expanded
    (a curve's pieces continue its subpath; only the last may close it)."""
    sel = np.asarray(sel, dtype=np.int64)
    if not pieces or not any(int(c) in pieces for c in sel):
        return curves[sel], start[sel], closed[sel]
    drawn, starts, closes = [], [], []
    for c in sel.tolist():
        part = pieces.get(c)
        part = curves[c][None] if part is None else np.asarray(part, dtype=np.float64)
        k = part.shape[0]
        drawn.append(part)
        starts.append(np.r_[bool(start[c]), np.zeros(k - 1, dtype=bool)])
        closes.append(np.r_[np.zeros(k - 1, dtype=bool), bool(closed[c])])
    return np.concatenate(drawn), np.concatenate(starts), np.concatenate(closes)


def _check_structure(records: list[Record], drawing: Drawing, name: str) -> None:
    counts = np.bincount(drawing.curve_element, minlength=len(drawing.elements))
    if len(records) != len(drawing.elements) or any(
        r.tag != e.tag or r.curves.shape[0] != c
        for r, e, c in zip(records, drawing.elements, counts, strict=False)
    ):
        raise ValueError(f"{name}: the document does not match the drawing's structure")


def _append_transform(node: ET.Element, motion: Array, digits: int) -> None:
    """Append ``motion`` (the element's own coordinates) to its ``transform``."""
    text = f"{(node.get('transform') or '').strip()} {kinds.motion_text(motion, digits)}"
    node.set("transform", text.strip())


def _inline_sheet(node: ET.Element, sheet: Declared) -> None:
    """Write the sheet rules that styled ``node`` into its ``style=`` (:func:`.css.inline_text`)."""
    if sheet:
        text = inline_text(node.get("style"), sheet)
        if text is not None:
            node.set("style", text)


def write_svg(drawing: Drawing, curves: Array, path: str | os.PathLike[str],
              config: Config = DEFAULT_CONFIG) -> Path:
    """Write :func:`svg_bytes` atomically to ``path``; returns the path.

    Raises
    ------
    OutputError
        The folder does not exist or cannot be written.
    """
    return atomic_write_bytes(path, svg_bytes(drawing, curves, config))


__all__ = ["svg_bytes", "write_svg"]
