"""Cut pose cells out of Kenney's platformer sprite sheet, with each part's true placement.

The sheet (``../shared/data/kenney_platformer_characters/player_vector.svg``, CC0, NOT shipped
with toonrig; see ``../shared/data/SOURCES.md``) is a 9 x 3 grid of 80 x 110 px cells. Every
pose is a run of top-level groups (``legLeft_FL...``, ``body_FL...``, ``head_FL...``), each a
``transform="matrix(...)"`` around one or more inner groups that ``<use>`` a part symbol of
``<defs>``. A group belongs to the cell its placement (the matrix's translation) falls in.

For each requested cell this writes ``<sheet>_r<R>c<C>.svg`` — the sheet's ``<defs>`` and that
cell's groups, under a ``viewBox`` of the cell; the geometry is the sheet's own, untouched —
and ``<sheet>_cells_gt.json``: per cell, each part's name (the group id before ``_FL``), its
symbols and composite matrices (symbol space -> sheet space), in the layout of the data
folder's ``*_parts_gt.json``. The true motion of a part from cell A to cell B is then
``M_B · M_A⁻¹`` wherever the part uses the same symbols in both.

Output goes to a cache folder (default ``$XDG_CACHE_HOME/toonrig-benchmarks/kenney``), never
into the repository. Run::

    python benchmarks/kenney_cells.py --cells r0c0 r1c0 r1c1 r1c4 [--out DIR]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import sys
from dataclasses import dataclass
from pathlib import Path

import defusedxml.ElementTree as ET
import numpy as np

HERE = Path(__file__).resolve().parent


def find_data(name: str = "kenney_platformer_characters") -> Path:
    """``shared/data/<name>`` beside the checkout (or beside any folder above it, so a git
    worktree finds it too); ``$TOONRIG_DATA/<name>`` first when set."""
    if os.environ.get("TOONRIG_DATA"):
        return Path(os.environ["TOONRIG_DATA"]) / name
    for up in HERE.parents:
        if (up / "shared" / "data" / name).is_dir():
            return up / "shared" / "data" / name
    return HERE.parent.parent / "shared" / "data" / name


DATA = find_data()
SHEET = DATA / "player_vector.svg"
#: The sheet's grid: cell size (px) and columns x rows.
CELL_W, CELL_H, COLUMNS, ROWS = 80.0, 110.0, 9, 3
#: Four poses of the player that share one head symbol (the side-view cells draw another
#: head): idle, two walk frames, a running stride with a raised fist.
WALK_CELLS = ("r0c0", "r1c0", "r1c1", "r1c4")
SVG_NS = "http://www.w3.org/2000/svg"
XLINK = "{http://www.w3.org/1999/xlink}href"

_NUMBER = re.compile(r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?")


def default_cache() -> Path:
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "toonrig-benchmarks" / "kenney"


def parse_cell(name: str) -> tuple[int, int]:
    """``"r1c7"`` -> ``(1, 7)``; a bad name raises ``ValueError``."""
    m = re.fullmatch(r"r(\d+)c(\d+)", name)
    if not m or int(m[1]) >= ROWS or int(m[2]) >= COLUMNS:
        raise ValueError(f"not a cell of the {COLUMNS}x{ROWS} sheet: {name!r} (use rRcC)")
    return int(m[1]), int(m[2])


def matrix_of(node) -> np.ndarray:  # type: ignore[no-untyped-def]
    """The 3x3 matrix of a ``transform="matrix(a b c d e f)"`` (identity if none)."""
    text = node.get("transform", "")
    if not text.strip():
        return np.eye(3)
    if not text.strip().startswith("matrix"):
        raise ValueError(f"unexpected transform {text!r} (the sheet uses matrix() only)")
    a, b, c, d, e, f = (float(v) for v in _NUMBER.findall(text))
    return np.array([[a, c, e], [b, d, f], [0.0, 0.0, 1.0]])


@dataclass(frozen=True)
class Placement:
    """One top-level group of the sheet: part name, cell and its symbols' composite matrices."""

    part: str
    cell: tuple[int, int]
    node: object
    symbols: tuple[tuple[str, np.ndarray], ...]


def placements(root) -> list[Placement]:  # type: ignore[no-untyped-def]
    """Every top-level group of the sheet, in document order."""
    out = []
    for group in root:
        if group.tag.rsplit("}", 1)[-1] != "g":
            continue
        outer = matrix_of(group)
        x, y = outer[0, 2], outer[1, 2]
        cell = (int(y // CELL_H), int(x // CELL_W))
        symbols = []
        for inner in group:
            for use in inner.iter(f"{{{SVG_NS}}}use"):
                symbols.append((use.get(XLINK, "").lstrip("#"), outer @ matrix_of(inner)))
        # a few head groups carry no id: name them by their first symbol
        ident = group.get("id") or f"group-{symbols[0][0] if symbols else '?'}"
        out.append(Placement(part=ident.split("_FL")[0], cell=cell, node=group,
                             symbols=tuple(symbols)))
    return out


def element_parts(drawing) -> list[str]:  # type: ignore[no-untyped-def]
    """The part (top-level group, named as in the ground truth) of every element of a cell
    written by :func:`cut_cells` (its locator starts at the root's child index)."""
    root = ET.fromstring(drawing.document)
    children = list(root)
    names = {id(p.node): p.part for p in placements(root)}
    return [names.get(id(children[int(e.locator[0])]), "?") for e in drawing.elements]


def cut_cells(sheet: Path, cells: list[str], out: Path) -> dict[str, Path]:
    """Write the requested cells of ``sheet`` and their ground truth under ``out``.

    Returns
    -------
    dict
        Cell name -> written SVG path (the ground truth is ``<stem>_cells_gt.json``).
    """
    from xml.etree import ElementTree as PlainET  # only to serialise the parsed nodes

    root = ET.parse(sheet).getroot()
    defs = next(c for c in root if c.tag.rsplit("}", 1)[-1] == "defs")
    groups = placements(root)
    stem = sheet.stem.removesuffix("_vector")
    out.mkdir(parents=True, exist_ok=True)
    PlainET.register_namespace("", SVG_NS)
    PlainET.register_namespace("xlink", XLINK[1:].split("}")[0])
    written, truth = {}, {}
    for name in cells:
        row, col = parse_cell(name)
        mine = [g for g in groups if g.cell == (row, col)]
        if not mine:
            raise ValueError(f"{sheet.name}: cell {name} is empty")
        svg = PlainET.Element(f"{{{SVG_NS}}}svg", {
            "version": "1.1", "width": f"{CELL_W:g}px", "height": f"{CELL_H:g}px",
            "viewBox": f"{col * CELL_W:g} {row * CELL_H:g} {CELL_W:g} {CELL_H:g}"})
        svg.append(defs)
        for g in mine:
            svg.append(g.node)  # type: ignore[arg-type]
        path = out / f"{stem}_{name}.svg"
        tmp = path.with_suffix(".svg.tmp")
        tmp.write_bytes(PlainET.tostring(svg, encoding="utf-8", xml_declaration=True))
        tmp.replace(path)
        written[name] = path
        truth[path.name] = [{"part": g.part, "symbol": sym,
                             "matrix_abcdef": [float(m[0, 0]), float(m[1, 0]), float(m[0, 1]),
                                               float(m[1, 1]), float(m[0, 2]), float(m[1, 2])]}
                            for g in mine for sym, m in g.symbols]
    gt = out / f"{stem}_cells_gt.json"
    gt.write_text(json.dumps(truth, indent=1))
    return written


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sheet", type=Path, default=SHEET)
    parser.add_argument("--cells", nargs="+", default=list(WALK_CELLS))
    parser.add_argument("--out", type=Path, default=default_cache())
    args = parser.parse_args(argv)
    if not args.sheet.is_file():
        print(f"kenney_cells: {args.sheet} not found; this needs the shared data folder")
        return 0
    for name, path in cut_cells(args.sheet, args.cells, args.out).items():
        print(f"{name}: {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
