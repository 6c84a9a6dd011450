"""The rendering-order walk over an SVG element tree, shared by the reader and the writer.

It computes each drawn element's CTM and resolved style, follows ``<use>`` (optionally
replacing each ``<use>`` by an equivalent ``<g>`` holding a copy of its content, for the
writer), and refuses hostile structure (cycles, excessive nesting, too many visits/curves).
"""

from __future__ import annotations

import copy
import math
import xml.etree.ElementTree as ET
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..config import Config
from ..errors import LimitError, SvgError, raise_hint
from ..geometry import Array, apply, compose
from .css import StyleSheets, sheets_of
from .paths import PathDataError, Subpaths, parse_path
from .shapes import SHAPES, shape_subpaths
from .style import cascade, declarations, frozen
from .transforms import (
    TransformError,
    matrix_text,
    parse_length,
    parse_transform,
    parse_viewbox,
    translation,
    viewbox_transform,
)

SVG_NS = "http://www.w3.org/2000/svg"
XLINK_HREF = "{http://www.w3.org/1999/xlink}href"
#: Containers whose content is never drawn directly.
NOT_RENDERED = frozenset({
    "defs", "clipPath", "mask", "marker", "pattern", "symbol", "linearGradient",
    "radialGradient", "filter", "metadata", "title", "desc", "style", "script", "font",
    "font-face", "cursor", "view", "meshgradient", "hatch", "solidcolor",
})
#: Drawn content that is not geometry: ignored by the solver (with a warning), kept on export.
NOT_GEOMETRY = frozenset({"text", "image", "foreignObject", "video", "audio", "iframe", "canvas"})
_WARN_TAGS = NOT_GEOMETRY | {"linearGradient", "radialGradient", "pattern", "filter", "mask",
                             "clipPath", "marker", "meshgradient", "script", "animate",
                             "animateTransform", "animateMotion", "set"}
_WARN_ATTRS = ("clip-path", "mask", "filter", "marker-start", "marker-mid", "marker-end")
_USE_DROP = frozenset({"x", "y", "width", "height", "href", XLINK_HREF, "transform"})
_SYMBOL_DROP = frozenset({"viewBox", "preserveAspectRatio", "x", "y", "width", "height",
                          "refX", "refY", "transform"})


@dataclass(eq=False)
class UseSpan:
    """One ``<use>`` instance met by the walk: records ``start:end`` are what it draws."""

    node: ET.Element
    ctm: Array  # parent CTM times the use's own ``transform`` (before its x/y)
    start: int
    end: int = -1


@dataclass(frozen=True, eq=False)
class Record:
    """One drawn element found by the walk (``curves`` already in root user space)."""

    node: ET.Element
    tag: str
    id: str | None
    ctm: Array
    style: Mapping[str, str]
    curves: Array
    start: np.ndarray
    closed: np.ndarray
    locator: tuple[Any, ...]


def local_name(tag: Any) -> str | None:
    """Local name of an SVG (or un-namespaced) element; ``None`` for comments/foreign XML."""
    if not isinstance(tag, str):
        return None
    if tag.startswith("{"):
        ns, _, name = tag[1:].partition("}")
        return name if ns == SVG_NS else None
    return tag


class Walker:
    """Walk a parsed document in painting order, collecting :class:`Record` s.

    Parameters
    ----------
    root : Element
        The ``<svg>`` root.
    name : str
        File name for messages.
    viewport : (width, height)
        Root viewport, for percentages.
    expand : bool
        Replace every drawn ``<use>`` in the tree by a ``<g>`` with a copy of its content...
    keep_use : callable, optional
        ... except the ``<use>`` instances ``k`` (numbered in walk order, as in
        :attr:`use_spans`) for which ``keep_use(k)`` is true: those stay and their content is
        walked in place.
    """

    def __init__(self, root: ET.Element, name: str, config: Config,
                 viewport: tuple[float, float], expand: bool = False,
                 max_curves: int | None = None,
                 keep_use: Callable[[int], bool] | None = None) -> None:
        self.root, self.name, self.config, self.viewport = root, name, config, viewport
        self.expand = expand
        self.keep_use = keep_use
        self.use_spans: list[UseSpan] = []
        self.max_curves = config.max_curves if max_curves is None else max_curves
        self.max_angle = math.radians(config.svg_arc_max_degrees)
        self.ids: dict[str, ET.Element] = {}
        for node in root.iter():
            ident = node.get("id") if isinstance(node.tag, str) else None
            if ident and ident not in self.ids:
                self.ids[ident] = node
        self.used_ids = set(self.ids)
        self.css: StyleSheets = sheets_of(root, lambda n: local_name(n.tag) == "style")
        self._own: dict[int, dict[str, str]] = {}
        #: ``id(copy) -> (copy, original)`` for every element the expansion of a ``<use>``
        #: made (the ``<g>`` stands for the ``<use>``): their sheet rules are the original's.
        self.origin: dict[int, tuple[ET.Element, ET.Element]] = {}
        self.records: list[Record] = []
        self.n_curves = 0
        self.visits = 0
        self.copies = 0
        self.warnings: dict[str, int] = {}

    # -- helpers -------------------------------------------------------------------------------
    def warn(self, message: str) -> None:
        self.warnings[message] = self.warnings.get(message, 0) + 1

    def fail(self, problem: str) -> SvgError:
        return SvgError(f"{self.name}: {problem}")

    def own_style(self, node: ET.Element) -> dict[str, str]:
        """The node's winning declarations (sheets, attributes, ``style=``), computed once."""
        key = id(node)
        own = self._own.get(key)
        if own is None:
            own = self._own[key] = declarations(node.attrib, self.css.declared(self.original(node)))
        return own

    def original(self, node: ET.Element) -> ET.Element:
        """The element of the source document that ``node`` is (or is a copy of)."""
        hit = self.origin.get(id(node))
        return hit[1] if hit is not None and hit[0] is node else node

    def cascade(self, parent: Mapping[str, str], node: ET.Element) -> dict[str, str]:
        """Resolved properties of ``node`` under its parent's (see :func:`.style.cascade`)."""
        return cascade(parent, node.attrib, self.own_style(node))

    def describe(self, node: ET.Element, tag: str) -> str:
        ident = node.get("id")
        return f"<{tag} id={ident!r}>" if ident else f"<{tag}>"

    def scan(self) -> list[str]:
        """Warnings about unsupported content anywhere in the document (counted)."""
        counts: dict[str, int] = {}
        attrs: dict[str, int] = {}
        for node in self.root.iter():
            tag = local_name(node.tag)
            if tag is None:
                continue
            if tag in _WARN_TAGS:
                counts[tag] = counts.get(tag, 0) + 1
            for attr in _WARN_ATTRS:
                if node.get(attr) or attr + ":" in (node.get("style") or "").replace(" ", ""):
                    attrs[attr] = attrs.get(attr, 0) + 1
        out = []
        for tag, n in counts.items():
            out.append(f"{self.name}: {n} <{tag}> element(s) ignored (not geometry); "
                       "kept unchanged on export")
        for attr, n in attrs.items():
            out.append(f"{self.name}: '{attr}' ignored on {n} element(s)")
        return out

    def all_warnings(self) -> tuple[str, ...]:
        walk = [f"{self.name}: {m}" + (f" ({n} times)" if n > 1 else "")
                for m, n in self.warnings.items()]
        css = [f"{self.name}: {m}" for m in self.css.warnings]
        return tuple(self.scan() + css + walk)

    # -- the walk ------------------------------------------------------------------------------
    def run(self, root_style: Mapping[str, str]) -> list[Record]:
        """Walk the root's children; returns the records in painting order."""
        style = self.cascade(root_style, self.root)
        if self.root.get("transform"):
            self.warn("transform on the root <svg> ignored (root user space is the viewBox)")
        ctm = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
        self.children(self.root, ctm, style, 1, (), frozenset({id(self.root)}), ())
        return self.records

    def children(self, node: ET.Element, ctm: Array, style: Mapping[str, str], depth: int,
                 use_targets: tuple[str, ...], ancestors: frozenset[int],
                 path: tuple[Any, ...]) -> None:
        for index, child in enumerate(list(node)):
            self.visit(child, node, index, ctm, style, depth, use_targets, ancestors,
                       path + (index,))

    def visit(self, node: ET.Element, parent: ET.Element, index: int, ctm: Array,
              pstyle: Mapping[str, str], depth: int, use_targets: tuple[str, ...],
              ancestors: frozenset[int], path: tuple[Any, ...]) -> None:
        tag = local_name(node.tag)
        if tag is None or tag in NOT_RENDERED or tag in NOT_GEOMETRY:
            return
        self.visits += 1
        if self.visits > self.config.svg_max_visits:
            raise LimitError(f"{self.name}: more than {self.config.svg_max_visits} elements "
                             "to visit (including <use> copies)"
                             + raise_hint("svg_max_visits", self.config.svg_max_visits))
        if depth > self.config.max_nesting_depth:
            raise self.fail(f"elements nested deeper than {self.config.max_nesting_depth}"
                            + raise_hint("max_nesting_depth", self.config.max_nesting_depth))
        style = self.cascade(pstyle, node)
        if style["display"] == "none":
            return
        # Overflowing transforms give non-finite CTMs, refused in geometry(): no warnings.
        with np.errstate(over="ignore", invalid="ignore"):
            try:
                if tag == "svg":
                    local = self.nested_svg(node)
                else:
                    local = parse_transform(node.get("transform"))
            except TransformError as exc:
                raise self.fail(f"{exc} on {self.describe(node, tag)}") from None
            parent_ctm, ctm = ctm, compose(ctm, local)
        inner = ancestors | {id(node)}
        if tag in ("g", "a", "svg"):
            self.children(node, ctm, style, depth + 1, use_targets, inner, path)
        elif tag == "switch":
            for i, child in enumerate(list(node)):
                if local_name(child.tag) is not None:
                    self.visit(child, node, i, ctm, style, depth + 1, use_targets, inner,
                               path + (i,))
                    break
        elif tag == "use":
            self.use(node, parent, index, parent_ctm, ctm, pstyle, style, depth, use_targets,
                     ancestors, path)
        elif tag == "path" or tag in SHAPES:
            if style["visibility"] in ("hidden", "collapse"):
                return
            self.geometry(node, tag, ctm, style, path)
        else:
            self.warn(f"unsupported element <{tag}> ignored")

    def nested_svg(self, node: ET.Element) -> Array:
        w, h = self.viewport
        x, y = parse_length(node.get("x"), w, 0.0), parse_length(node.get("y"), h, 0.0)
        m = translation(x, y)
        vb = parse_viewbox(node.get("viewBox"))
        if vb is not None:
            width = parse_length(node.get("width"), w, w)
            height = parse_length(node.get("height"), h, h)
            m = viewbox_transform(vb, x, y, width, height, node.get("preserveAspectRatio"))
        return m

    def use(self, node: ET.Element, parent: ET.Element, index: int, parent_ctm: Array,
            ctm_with_own: Array, pstyle: Mapping[str, str], style: Mapping[str, str], depth: int,
            use_targets: tuple[str, ...], ancestors: frozenset[int],
            path: tuple[Any, ...]) -> None:
        href = node.get("href") or node.get(XLINK_HREF)
        if not href:
            return
        href = href.strip()
        if not href.startswith("#"):
            self.warn(f"external reference {href[:60]!r} in <use> ignored")
            return
        target = self.ids.get(href[1:])
        if target is None:
            self.warn(f"<use> of missing {href[:60]!r} ignored")
            return
        if href[1:] in use_targets or id(target) in ancestors or target is node:
            raise self.fail(f"<use> cycle through {href[:60]!r}")
        w, h = self.viewport
        try:
            x = parse_length(node.get("x"), w, 0.0)
            y = parse_length(node.get("y"), h, 0.0)
        except TransformError as exc:
            raise self.fail(f"{exc} on {self.describe(node, 'use')}") from None
        ttag = local_name(target.tag)
        sym = None
        if ttag == "symbol":
            vb = parse_viewbox(target.get("viewBox"))
            if vb is not None:
                width = parse_length(node.get("width") or target.get("width"), w, w)
                height = parse_length(node.get("height") or target.get("height"), h, h)
                sym = viewbox_transform(vb, 0.0, 0.0, width, height,
                                        target.get("preserveAspectRatio"))
        targets = use_targets + (href[1:],)
        span = UseSpan(node, ctm_with_own, len(self.records))
        self.use_spans.append(span)
        keep = self.keep_use is not None and self.keep_use(len(self.use_spans) - 1)
        if self.expand and not keep:
            group = self.expansion(node, target, ttag, x, y, sym)
            parent[index] = group
            # walk the replacement exactly as a reader of the written file will
            self.visit(group, parent, index, parent_ctm, pstyle, depth, targets, ancestors,
                       path)
            span.end = len(self.records)
            return
        expand, self.expand = self.expand, False  # a kept <use>: its content stays shared
        try:
            self.instance(node, target, ttag, ctm_with_own, style, depth, targets, ancestors,
                          path + (href,), x, y, sym)
        finally:
            self.expand = expand
        span.end = len(self.records)

    def instance(self, node: ET.Element, target: ET.Element, ttag: str | None,
                 ctm_with_own: Array, style: Mapping[str, str], depth: int,
                 targets: tuple[str, ...], ancestors: frozenset[int], upath: tuple[Any, ...],
                 x: float, y: float, sym: Array | None) -> None:
        """Walk the content a ``<use>`` draws, in place (not expanded)."""
        ctm = compose(ctm_with_own, translation(x, y))
        inner = ancestors | {id(node)}
        if ttag == "symbol":
            if sym is not None:
                ctm = compose(ctm, sym)
            sstyle = self.cascade(style, target)
            if sstyle["display"] != "none":
                self.children(target, ctm, sstyle, depth + 1, targets, inner | {id(target)},
                              upath)
        else:
            self.visit(target, node, -1, ctm, style, depth + 1, targets, inner, upath)

    def expansion(self, node: ET.Element, target: ET.Element, ttag: str | None, x: float,
                  y: float, sym: Array | None) -> ET.Element:
        """A ``<g>`` equivalent to the ``<use>``, holding a copy with fresh ids."""
        ns = node.tag[: node.tag.index("}") + 1] if node.tag.startswith("{") else ""
        attrib = {k: v for k, v in node.attrib.items() if k not in _USE_DROP}
        transform = (node.get("transform") or "").strip()
        if x or y:
            transform = f"{transform} translate({x!r} {y!r})".strip()
        if transform:
            attrib["transform"] = transform
        group = ET.Element(ns + "g", attrib)
        group.tail = node.tail
        self.origin[id(group)] = (group, self.original(node))
        if ttag == "symbol":
            sattrib = {k: v for k, v in target.attrib.items() if k not in _SYMBOL_DROP}
            if sym is not None:
                sattrib["transform"] = matrix_text(sym)
            content = ET.SubElement(group, ns + "g", sattrib)
            content.text = target.text
            for child in target:
                content.append(copy.deepcopy(child))
            pairs = zip(content.iter(), target.iter(), strict=True)
        else:
            content = copy.deepcopy(target)
            content.tail = None
            group.append(content)
            pairs = zip(content.iter(), target.iter(), strict=True)
        for copied, source in pairs:
            self.origin[id(copied)] = (copied, self.original(source))
        self.copies += 1
        for el in content.iter():
            ident = el.get("id") if isinstance(el.tag, str) else None
            if ident:
                new, k = f"{ident}-{self.copies}", 1
                while new in self.used_ids:
                    k += 1
                    new = f"{ident}-{self.copies}-{k}"
                self.used_ids.add(new)
                el.set("id", new)
        return group

    def geometry(self, node: ET.Element, tag: str, ctm: Array, style: Mapping[str, str],
                 path: tuple[Any, ...]) -> None:
        budget = self.max_curves - self.n_curves
        try:
            if tag == "path":
                sub: Subpaths = parse_path(node.get("d") or "", self.max_angle, budget)
            else:
                sub = shape_subpaths(tag, node.attrib, self.viewport, self.max_angle)
        except PathDataError as exc:
            raise self.fail(f"bad path data in {self.describe(node, tag)}: {exc}") from None
        except OverflowError:
            raise LimitError(f"{self.name}: more than {self.max_curves} curves"
                             + raise_hint("max_curves", self.max_curves)) from None
        m = sub.curves.shape[0]
        if m == 0:
            return
        self.n_curves += m
        if self.n_curves > self.max_curves:
            raise LimitError(f"{self.name}: more than {self.max_curves} curves"
                             + raise_hint("max_curves", self.max_curves))
        lin = ctm[:, :2]
        with np.errstate(over="ignore", invalid="ignore"):  # inf is refused just below
            det = float(lin[0, 0] * lin[1, 1] - lin[0, 1] * lin[1, 0])
        size = float(np.max(np.abs(lin))) if np.all(np.isfinite(ctm)) else math.inf
        # (det and size**2 as floats: a finite scale(1e200) overflows to inf, not an error)
        if (not math.isfinite(size) or not math.isfinite(det)
                or abs(det) <= self.config.svg_singular_tolerance * np.float64(size) ** 2):
            raise self.fail(f"singular or non-finite transform on {self.describe(node, tag)}")
        if not np.all(np.isfinite(sub.curves)):
            raise self.fail(f"non-finite coordinates in {self.describe(node, tag)}")
        with np.errstate(over="ignore", invalid="ignore"):  # overflow is refused just below
            curves = apply(ctm, sub.curves)
        if not np.all(np.isfinite(curves)):
            raise self.fail(f"non-finite coordinates in {self.describe(node, tag)}")
        self.records.append(Record(node, tag, node.get("id"), ctm, frozen(style), curves,
                                   sub.start, sub.closed, path))
