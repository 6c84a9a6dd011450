"""The hostile-input corpus: broken SVGs that must be refused and odd ones that must work.

Small files are committed in ``bad/`` and ``good/`` (``python tests/corpus/make_corpus.py``
rewrites them from the tables below); big or machine-specific ones (10,000 nested groups, a file
over ``max_file_bytes``, more curves or samples than allowed, a gzip bomb, a FIFO, a folder, a
missing file) are written at test time by :func:`write_generated` into a temporary folder.

Every bad case names a fragment of the one-line error message it must produce.
"""

from __future__ import annotations

import gzip
import os
import random
import sys
from dataclasses import dataclass
from pathlib import Path

HERE = Path(__file__).parent
BAD_DIR, GOOD_DIR = HERE / "bad", HERE / "good"

NS = 'xmlns="http://www.w3.org/2000/svg"'
HEAD = f'<svg {NS} viewBox="0 0 100 100">'
LINE = '<path d="M 10 10 C 30 0 60 0 90 20"/>'
SVG = f'{HEAD}{LINE}</svg>'.encode()
#: ``max_samples`` of the too-many-samples case (the default limits cannot be exceeded at the
#: solver's coarsest sampling without exceeding ``max_curves`` first).
SAMPLES_CASE_LIMIT = 5000


def _doc(body: str) -> bytes:
    return f'{HEAD}{body}</svg>'.encode()


def _laughs() -> bytes:
    ents = ['<!ENTITY lol "lol">'] + [
        f'<!ENTITY lol{i} "{("&lol%s;" % ("" if i == 1 else i - 1)) * 10}">' for i in range(1, 10)]
    return ('<?xml version="1.0"?>\n<!DOCTYPE svg [\n' + "\n".join(ents) + "\n]>\n"
            f'{HEAD}<text>&lol9;</text>{LINE}</svg>').encode()


def _use_bomb() -> bytes:
    groups = "".join(f'<g id="b{i + 1}"><use href="#b{i}"/><use href="#b{i}"/></g>'
                     for i in range(40))
    return _doc(f'<defs><path id="b0" d="M 0 0 L 1 1"/>{groups}</defs><use href="#b40"/>')


def _random_bytes() -> bytes:
    rng = random.Random(7)
    return bytes(rng.randrange(256) for _ in range(4096))


#: name -> (content, fragment of the expected one-line error)
BAD: dict[str, tuple[bytes, str]] = {
    "empty.svg": (b"", "not a well-formed XML file"),
    "truncated.svg": (SVG[: len(SVG) // 2], "truncated file?"),
    "not_xml.svg": (b"This is a shopping list, not a drawing.\n- milk\n", "not a well-formed XML"),
    "random_bytes.svg": (_random_bytes(), "not a well-formed XML"),
    "html_page.svg": (b"<!DOCTYPE html><html><body><p>Hello<br>world</body></html>",
                      "not a well-formed XML"),
    "xhtml_root.svg": (b'<html xmlns="http://www.w3.org/1999/xhtml"><body/></html>',
                       "not an SVG document"),
    "billion_laughs.svg": (_laughs(), "refused XML entities"),
    "xxe_local_file.svg": (
        b'<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY x SYSTEM "file:///etc/passwd">]>'
        + _doc("<text>&x;</text>" + LINE), "refused XML entities"),
    "xxe_network.svg": (
        b'<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY x SYSTEM "http://127.0.0.1:9/x">]>'
        + _doc("<text>&x;</text>" + LINE), "refused XML entities"),
    "xxe_parameter_entity.svg": (
        b'<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY % p SYSTEM "http://127.0.0.1:9/p.dtd">'
        b' %p;]>' + SVG, "refused XML entities"),
    "no_geometry.svg": (_doc('<defs><path id="p" d="M 0 0 L 9 9"/></defs><g/>'),
                        "no drawable geometry"),
    "only_text.svg": (_doc('<text x="10" y="20">Just words</text>'), "no drawable geometry"),
    "only_image.svg": (_doc('<image href="file:///etc/passwd" width="50" height="50"/>'),
                       "no drawable geometry"),
    "bad_path_data.svg": (_doc('<path d="M 10 10 L banana 20"/>'), "bad path data"),
    "nan_coordinates.svg": (_doc('<path d="M NaN 10 L 20 20"/>'), "bad path data"),
    "infinite_coordinates.svg": (_doc('<path d="M 0 0 L 1e999 10"/>'), "non-finite coordinates"),
    "enormous_coordinates.svg": (_doc('<path d="M 0 0 L 1e308 0 L 1e308 10"/>'),
                                 "coordinates too large"),
    "zero_length_curves.svg": (_doc('<path d="M 5 5 L 5 5 L 5 5 Z"/>'), "no extent"),
    "degenerate_curves.svg": (_doc('<path d="M 7 7 C 7 7 7 7 7 7"/><circle cx="7" cy="7" r="0"/>'),
                              "no extent"),
    "malformed_transform.svg": (_doc(f'<g transform="rotate(45">{LINE}</g>'), "bad transform"),
    "singular_transform.svg": (_doc(f'<g transform="scale(0)">{LINE}</g>'), "singular"),
    "overflowing_transform.svg": (_doc(f'<g transform="scale(1e200) scale(1e200)">{LINE}</g>'),
                                  "non-finite transform"),
    "nan_transform.svg": (_doc(f'<g transform="matrix(1 0 0 1 NaN 0)">{LINE}</g>'),
                          "bad arguments in matrix"),
    "use_cycle.svg": (_doc('<g id="a"><use href="#b"/></g><g id="b"><use href="#a"/></g>'),
                      "<use> cycle"),
    "use_self_reference.svg": (_doc('<use id="me" href="#me"/>'), "<use> cycle"),
    "use_bomb.svg": (_use_bomb(), "more than"),
    "utf8_declared_latin1_bytes.svg": (
        b'<?xml version="1.0" encoding="UTF-8"?>' + _doc("<title>caf\xe9</title>" + LINE)
        .replace(b"caf\xc3\xa9", b"caf\xe9"), "not a well-formed XML"),
    "latin1_declared_control_bytes.svg": (
        b'<?xml version="1.0" encoding="ISO-8859-1"?>' + _doc("<title>a\x01b</title>" + LINE),
        "not a well-formed XML"),
    "unknown_encoding.svg": (b'<?xml version="1.0" encoding="klingon"?>' + SVG, "cannot decode"),
    "utf16_declared_utf8_bytes.svg": (b'<?xml version="1.0" encoding="UTF-16"?>' + SVG,
                                      "encoding specified in XML declaration is incorrect"),
    "utf32.svg": (('<?xml version="1.0" encoding="UTF-32"?>' + SVG.decode()).encode("utf-32"),
                  "not a well-formed XML"),
    "truncated_gzip.svgz": (gzip.compress(SVG, mtime=0)[:30], "truncated gzip"),
    "corrupt_gzip.svgz": (b"\x1f\x8b\x08\x00garbage-garbage-garbage", "corrupt gzip"),
    "not_svg_root.svg": (b"<drawing><path d='M 0 0 L 1 1'/></drawing>", "not an SVG document"),
    "bad_arc_flags.svg": (_doc('<path d="M 0 0 A 5 5 0 2 1 10 10"/>'), "bad path data"),
    # Small files that cost unbounded work before issue 20 (coincident stacks of curves).
    "coincident_circles.svg": (_doc('<circle cx="50" cy="50" r="20"/>' * 300),
                               "curves lie on top of one another"),
    "use_copies.svg": (_doc('<defs><path id="l" d="M 10 10 L 20 20"/></defs>'
                            + '<use href="#l"/>' * 1000), "curves lie on top of one another"),
    "giant_arcs.svg": (_doc("".join(f'<path d="M{i} 0 A 1e14 1e14 0 1 1 {i + 0.001} 0"/>'
                                    for i in range(200))), "curves lie on top of one another"),
    "near_coincident_circles.svg": (_doc("".join(f'<circle cx="50" cy="50" r="{20 + i / 1000}"/>'
                                                 for i in range(300))),
                                    "curves lie on top of one another"),
    "zero_length_pile.svg": (_doc(LINE + '<path d="' + "M 50 50 L 50 50 " * 50 + '"/>'),
                             "curves lie on top of one another"),
}

#: Odd but valid files: each must read and rig (with itself as the deformed frame).
GOOD: dict[str, bytes] = {
    "no_namespace.svg": b'<svg viewBox="0 0 100 100"><path d="M 10 10 C 30 0 60 0 90 20"/>'
                        b'<path d="M 10 50 L 90 60"/></svg>',
    "utf16_bom.svg": ('<?xml version="1.0" encoding="UTF-16"?>\n' + HEAD
                      + "<title>Café</title>" + LINE + '<path d="M 10 60 L 80 90"/></svg>')
    .encode("utf-16"),
    "utf16_no_bom.svg": (HEAD + LINE + '<path d="M 10 60 L 80 90"/></svg>').encode("utf-16-le"),
    "utf8_bom.svg": b"\xef\xbb\xbf" + _doc(LINE + '<path d="M 10 60 L 80 90"/>'),
    "latin1.svg": b'<?xml version="1.0" encoding="ISO-8859-1"?>'
                  + _doc("<title>caf\xe9</title>" + LINE).replace(b"caf\xc3\xa9", b"caf\xe9"),
    "zero_radius_arc.svg": _doc('<path d="M 10 10 A 0 0 0 0 1 50 50 A 0 5 30 1 0 90 10"/>'),
    "no_viewbox.svg": f'<svg {NS}><path d="M 10 10 C 30 0 60 0 90 20"/>'
                      '<rect x="20" y="30" width="40" height="20"/></svg>'.encode(),
    "single_curve.svg": SVG,
    "mixed_zero_length.svg": _doc('<path d="M 10 10 L 10 10 L 50 50 L 50 50 L 90 20 Z"/>'),
    "compressed.svgz": gzip.compress(_doc(LINE + '<circle cx="50" cy="50" r="20"/>'), mtime=0),
    "external_dtd.svg": b'<?xml version="1.0"?>\n<!DOCTYPE svg PUBLIC "-//W3C//DTD SVG 1.1//EN" '
                        b'"http://127.0.0.1:9/svg11.dtd">\n'
                        + _doc(LINE + '<path d="M 0 90 L 90 90"/>'),
    "comments_and_cdata.svg": _doc('<!-- a comment --><?pi data?><style><![CDATA[ path {} ]]>'
                                   '</style>' + LINE + '<path d="M 5 80 L 95 85"/>'),
    "external_use_ignored.svg": _doc('<use href="file:///etc/passwd#x"/><use href="http://'
                                     '127.0.0.1:9/a.svg#b"/>' + LINE
                                     + '<path d="M 0 50 L 50 95"/>'),
}


def _square(per_side: int, shift: tuple[float, float] = (0.0, 0.0)) -> bytes:
    """A square outline of ``4 * per_side`` straight curves (same shape at any count)."""
    corners = [(10, 10), (90, 10), (90, 90), (10, 90), (10, 10)]
    parts = []
    for (x0, y0), (x1, y1) in zip(corners[:-1], corners[1:], strict=True):
        for k in range(per_side):
            a, b = k / per_side, (k + 1) / per_side
            xa, ya = x0 + a * (x1 - x0) + shift[0], y0 + a * (y1 - y0) + shift[1]
            xb, yb = x0 + b * (x1 - x0) + shift[0], y0 + b * (y1 - y0) + shift[1]
            parts.append(f'<path d="M {xa:.6g} {ya:.6g} L {xb:.6g} {yb:.6g}"/>')
    return _doc("".join(parts))


#: Odd but valid pairs (reference, deformed) that must rig.
PAIR_FILES: dict[str, bytes] = {
    "square_4_curves.svg": _square(1),
    "square_40_curves.svg": _square(10, (3.0, 2.0)),
    "single_curve_moved.svg": _doc('<path d="M 15 12 C 35 2 65 2 95 22"/>'),
}
GOOD.update(PAIR_FILES)
PAIRS: list[tuple[str, str]] = [
    ("square_4_curves.svg", "square_40_curves.svg"),
    ("square_40_curves.svg", "square_4_curves.svg"),
    ("single_curve.svg", "single_curve_moved.svg"),
]


@dataclass(frozen=True)
class Case:
    """One corpus input.

    Attributes
    ----------
    name : str
        Short name (the file name).
    path : Path
        Where it is.
    expect : str or None
        Fragment of the one-line error, ``None`` for a file that must work.
    stage : str
        ``"read"`` (the reader refuses it) or ``"solve"`` (it reads, the solver refuses it).
    settings : tuple of (str, int)
        ``Config`` fields the case is meant under (``toonrig rig --set NAME=VALUE``).
    """

    name: str
    path: Path
    expect: str | None
    stage: str = "read"
    settings: tuple[tuple[str, int], ...] = ()


def write_small(bad_dir: Path = BAD_DIR, good_dir: Path = GOOD_DIR) -> None:
    """(Re)write the committed small files."""
    for folder, table in ((bad_dir, {k: v[0] for k, v in BAD.items()}), (good_dir, GOOD)):
        folder.mkdir(parents=True, exist_ok=True)
        for name, data in table.items():
            (folder / name).write_bytes(data)


def committed_bad() -> list[Case]:
    return [Case(name, BAD_DIR / name, expect) for name, (_, expect) in BAD.items()]


def committed_good() -> list[Case]:
    return [Case(name, GOOD_DIR / name, None) for name in GOOD]


def _many_curves(n: int) -> bytes:
    side = max(1, int(n**0.5))
    d = " ".join(f"M {(i % side) * 3} {(i // side) * 3} l 2 1" for i in range(n))
    return f'<svg {NS}><path d="{d}"/></svg>'.encode()


def write_generated(folder: Path, config=None) -> list[Case]:
    """Write the big and special inputs into ``folder``; returns their cases.

    Parameters
    ----------
    folder : Path
        An existing, empty temporary folder.
    config : Config, optional
        Limits to exceed (default ``DEFAULT_CONFIG``).
    """
    from toonrig.core.config import DEFAULT_CONFIG

    config = config or DEFAULT_CONFIG
    cases = []

    def add(name: str, data: bytes, expect: str, stage: str = "read",
            settings: tuple[tuple[str, int], ...] = ()) -> None:
        (folder / name).write_bytes(data)
        cases.append(Case(name, folder / name, expect, stage, settings))

    depth = 10_000
    add("deep_nesting.svg", (HEAD + "<g>" * depth + LINE + "</g>" * depth + "</svg>").encode(),
        "nested deeper than")
    big = folder / "huge_file.svg"
    with big.open("wb") as handle:  # sparse: over the limit without writing 50 MB
        handle.write(SVG[:-6] + b"<!--")
        handle.truncate(config.max_file_bytes + 1)
    cases.append(Case(big.name, big, "larger than"))
    add("too_many_curves.svg", _many_curves(config.max_curves + 1),
        f"more than {config.max_curves} curves")
    # Even the coarsest sampling the solver falls back to must not fit. The default limits
    # cannot meet that (max_curves at 2 per curve is below max_samples: the reader's curve
    # limit binds first), so the case is meant under a lower max_samples.
    coarsest = config.budget_min_samples_per_curve
    limit = min(config.max_samples, SAMPLES_CASE_LIMIT)
    add("too_many_samples.svg", _many_curves(limit // coarsest + 1), "samples exceed", "solve",
        (("max_samples", limit),))
    add("gzip_bomb.svgz", gzip.compress(SVG[:-6] + b" " * (config.max_file_bytes + 10)
                                        + b"</svg>", compresslevel=9, mtime=0),
        "once decompressed")
    blob = "x" * 50_000
    add("quadratic_blowup.svg", (f'<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY a "{blob}">]>'
                                 f'{HEAD}<text>{"&a;" * 2000}</text>{LINE}</svg>').encode(),
        "refused XML entities")
    add("many_empty_groups.svg", (HEAD + LINE + "<g/>" * (config.svg_max_tags + 1)
                                  + "</svg>").encode(), "refused before parsing")
    fifo = folder / "named_pipe.svg"
    os.mkfifo(fifo)
    cases.append(Case(fifo.name, fifo, "not a regular file"))
    sub = folder / "a_folder.svg"
    sub.mkdir()
    cases.append(Case(sub.name, sub, "is a folder"))
    cases.append(Case("missing.svg", folder / "missing.svg", "no such file"))
    return cases


if __name__ == "__main__":
    write_small()
    print(f"wrote {len(BAD)} bad and {len(GOOD)} good files in {HERE}", file=sys.stderr)
