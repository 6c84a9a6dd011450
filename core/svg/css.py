"""CSS ``<style>`` sheets and ``style=`` declarations (the author cascade of CSS 2.1 § 6.4).

Sheets are parsed by :mod:`tinycss2` and matched by :mod:`cssselect2` (the pair cairosvg uses),
so every selector of Selectors Level 3 that makes sense without a browser works: type, class,
id, attribute, descendant and child combinators, ``:first-child``... For each element and
property the winning declaration is, from weakest to strongest (SVG 2 § 6.4, CSS 2.1 § 6.4.3):

1. a presentation attribute (``fill="red"``: author level, specificity 0, before any sheet);
2. sheet rules, by specificity, then by order in the document;
3. the ``style`` attribute;
4. ``!important`` sheet rules, by specificity, then by order;
5. ``!important`` declarations in the ``style`` attribute.

Only the properties :mod:`.style` knows are kept (the presentation properties toonrig draws).
Not applied, with a warning: ``@import`` (nothing outside the file is ever read), ``@media``
and other at-rules, rules with pseudo-elements.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

import tinycss2

#: Declarations of one element: ``property -> (value, important)``.
Declared = dict[str, tuple[str, bool]]


def parse_declarations(text: str, known: Iterable[str] | None = None) -> Declared:
    """Declarations of a ``style=`` attribute or a rule's block, later ones winning.

    An ``!important`` declaration is only replaced by another ``!important`` one. Invalid
    declarations are skipped (CSS error recovery); names are lower-cased.

    Parameters
    ----------
    text : str
        ``"fill: red; stroke: blue !important"``.
    known : iterable of str, optional
        Keep only these property names.
    """
    keep = None if known is None else frozenset(known)
    out: Declared = {}
    items = tinycss2.parse_declaration_list(text, skip_comments=True, skip_whitespace=True)
    for item in items:
        if item.type != "declaration":
            continue
        name = item.lower_name
        if keep is not None and name not in keep:
            continue
        value = tinycss2.serialize(item.value).strip()
        if not value:
            continue
        if item.important or not out.get(name, ("", False))[1]:
            out[name] = (value, bool(item.important))
    return out


def _is_css(node: ET.Element) -> bool:
    kind = (node.get("type") or "text/css").strip().lower()
    return kind in ("text/css", "")


@dataclass
class StyleSheets:
    """The document's ``<style>`` sheets, matched once against every element.

    Parameters
    ----------
    root : Element
        The document root.
    style_tags : iterable of Element
        The ``<style>`` elements (in document order).
    Every property is kept (the writer copies them onto elements it changes); the reader
    keeps only the ones it knows, in :func:`cascaded`.
    """

    root: ET.Element
    style_tags: list[ET.Element]
    warnings: list[str] = field(default_factory=list)
    by_node: dict[int, tuple[ET.Element, Declared]] = field(default_factory=dict)
    n_rules: int = 0

    def __post_init__(self) -> None:
        if not self.style_tags:
            return
        import cssselect2  # only for documents with sheets

        normal, important = cssselect2.Matcher(), cssselect2.Matcher()
        skipped: dict[str, int] = {}
        for tag in self.style_tags:
            if not _is_css(tag):
                skipped[f"<style type={tag.get('type')!r}>"] = 1
                continue
            text = "".join(tag.itertext())
            rules = tinycss2.parse_stylesheet(text, skip_comments=True, skip_whitespace=True)
            for rule in rules:
                if rule.type == "at-rule":
                    key = f"@{rule.lower_at_keyword}"
                    skipped[key] = skipped.get(key, 0) + 1
                    continue
                if rule.type != "qualified-rule":
                    continue
                decls = parse_declarations(tinycss2.serialize(rule.content))
                try:
                    selectors = cssselect2.compile_selector_list(rule.prelude)
                except (cssselect2.SelectorError, RecursionError):  # a 2,000-deep selector
                    skipped["rule with an unsupported selector"] = skipped.get(
                        "rule with an unsupported selector", 0) + 1
                    continue
                self.n_rules += 1
                plain = {k: v for k, (v, imp) in decls.items() if not imp}
                strong = {k: v for k, (v, imp) in decls.items() if imp}
                for selector in selectors:
                    if selector.pseudo_element is not None:
                        skipped["rule with a pseudo-element"] = skipped.get(
                            "rule with a pseudo-element", 0) + 1
                        continue
                    if selector.never_matches:
                        continue
                    if plain:
                        normal.add_selector(selector, plain)
                    if strong:
                        important.add_selector(selector, strong)
        for what, n in skipped.items():
            self.warnings.append(f"CSS {what} ignored" + (f" ({n} times)" if n > 1 else ""))
        if self.n_rules:
            self._match(normal, important)

    def _match(self, normal: Any, important: Any) -> None:  # cssselect2.Matcher
        import cssselect2

        wrapper = cssselect2.ElementWrapper.from_xml_root(self.root)
        for element in wrapper.iter_subtree():
            node = element.etree_element
            if not isinstance(node.tag, str):
                continue
            plain, strong = normal.match(element), important.match(element)
            if not plain and not strong:
                continue
            out: Declared = {}
            # match() returns (specificity, order, pseudo, payload) sorted weakest first
            for *_, payload in plain:
                out.update((k, (v, False)) for k, v in payload.items())
            for *_, payload in strong:
                out.update((k, (v, True)) for k, v in payload.items())
            self.by_node[id(node)] = (node, out)  # the node is kept alive: ids stay unique

    def declared(self, node: ET.Element) -> Declared:
        """The sheets' winning declarations for ``node`` (empty if no rule matches)."""
        hit = self.by_node.get(id(node))
        return hit[1] if hit is not None and hit[0] is node else {}


def sheets_of(root: ET.Element, is_style: Callable[[ET.Element], bool]) -> StyleSheets:
    """Collect the ``<style>`` elements of ``root`` (``is_style(node)`` picks them)."""
    return StyleSheets(root, [n for n in root.iter() if isinstance(n.tag, str) and is_style(n)])


def cascaded(node_attrib: Mapping[str, str], sheet: Declared, known: frozenset[str]) -> Declared:
    """Winning declarations of one element: attributes < sheet < style= < !important.

    Parameters
    ----------
    node_attrib : Mapping[str, str]
        The element's attributes (presentation attributes and ``style``).
    sheet : Declared
        :meth:`StyleSheets.declared` for the element.
    known : frozenset of str
        Property names to keep.
    """
    out: Declared = {k: (v.strip(), False) for k, v in node_attrib.items()
                     if k in known and v.strip()}
    inline = parse_declarations(node_attrib.get("style") or "", known)
    mine = {k: d for k, d in sheet.items() if k in known}
    for k, (v, imp) in mine.items():
        if not imp:
            out[k] = (v, False)
    for k, (v, imp) in inline.items():
        if not imp:
            out[k] = (v, False)
    for k, (v, imp) in mine.items():
        if imp:
            out[k] = (v, True)
    for k, (v, imp) in inline.items():
        if imp:
            out[k] = (v, True)
    return out


def inline_text(style_attr: str | None, sheet: Declared) -> str | None:
    """A ``style=`` value that gives an element its sheet rules' effect without the sheet.

    For an element the writer changes (a ``rect`` become a ``path``, a copy of ``<use>``
    content with a new id) selectors may stop matching; writing the winning sheet
    declarations into ``style=`` keeps its look. A declaration the element's own ``style=``
    already wins is not repeated; one that beat ``style=`` by ``!important`` stays
    ``!important``.

    Returns
    -------
    str or None
        The new ``style`` attribute (``None``: leave it as it is).
    """
    inline = parse_declarations(style_attr or "")
    extra = []
    for name, (value, important) in sheet.items():
        mine = inline.get(name)
        if mine is not None and (mine[1] or not important):
            continue
        extra.append(f"{name}:{value}" + (" !important" if important else ""))
    if not extra:
        return None
    base = (style_attr or "").strip().rstrip(";").strip()
    return ";".join(([base] if base else []) + extra)
