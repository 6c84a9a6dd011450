"""SVG reading: path commands, shapes, transforms, <use>, styles, bad files, real files."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from toonrig.core.config import Config
from toonrig.core.errors import LimitError, SvgError
from toonrig.core.geometry import bezier_points
from toonrig.core.svg import parse_svg, read_svg

FIX = Path(__file__).parent / "fixtures"
DATA = Path("/work/shared/data")


def element(drawing, ident, nth=0):
    idx = [i for i, e in enumerate(drawing.elements) if e.id == ident][nth]
    return idx, drawing.curves[drawing.element_curves(idx)]


def line(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return np.array([a, a + (b - a) / 3, a + 2 * (b - a) / 3, b])


def svg(body: str, attrs: str = 'viewBox="0 0 100 100"') -> bytes:
    return f'<svg xmlns="http://www.w3.org/2000/svg" {attrs}>{body}</svg>'.encode()


# ---- path commands --------------------------------------------------------------------------
@pytest.fixture(scope="module")
def commands():
    return read_svg(FIX / "svg_commands.svg")


def test_lines_and_hv(commands):
    _, c = element(commands, "ML")
    np.testing.assert_allclose(c, [line((10, 10), (20, 10)), line((20, 10), (20, 20))])
    _, c = element(commands, "HV")
    np.testing.assert_allclose(c[:, 3], [(10, 0), (10, 5), (5, 5), (5, 0)])
    np.testing.assert_allclose(c[2], line((10, 5), (5, 5)))


def test_cubic_and_smooth(commands):
    _, c = element(commands, "C")
    np.testing.assert_allclose(c, [[(0, 0), (1, 2), (3, 4), (5, 6)],
                                   [(5, 6), (6, 7), (7, 8), (8, 9)]])
    _, c = element(commands, "S")
    np.testing.assert_allclose(c[1], [(10, 0), (10, -10), (20, -10), (20, 0)])
    np.testing.assert_allclose(c[2], [(20, 0), (20, 10), (30, 10), (30, 0)])
    _, c = element(commands, "S_alone")  # no previous C: first control = current point
    np.testing.assert_allclose(c, [[(0, 0), (0, 0), (5, 5), (10, 0)]])


def test_quadratic_and_smooth_quadratic(commands):
    _, c = element(commands, "Q")
    np.testing.assert_allclose(c, [[(0, 0), (20 / 3, 20 / 3), (40 / 3, 20 / 3), (20, 0)]])
    _, c = element(commands, "T")
    np.testing.assert_allclose(c[1], [(20, 0), (80 / 3, -20 / 3), (100 / 3, -20 / 3), (40, 0)])
    # t reflects (30, -10) about (40, 0): control (50, 10), end (60, 0)
    np.testing.assert_allclose(c[2], [(40, 0), (140 / 3, 20 / 3), (160 / 3, 20 / 3), (60, 0)])


def arc_radius_error(c, centre, r):
    pts = bezier_points(c, np.tile(np.linspace(0, 1, 33), (len(c), 1))).reshape(-1, 2)
    return np.abs(np.linalg.norm(pts - centre, axis=1) - r).max() / r


def test_arcs(commands):
    _, c = element(commands, "A")  # semicircle over the top (sweep 1 = clockwise on screen)
    assert len(c) == 2
    np.testing.assert_allclose(c[0, 3], (10, -10), atol=1e-12)
    np.testing.assert_allclose(c[-1, 3], (20, 0))
    assert arc_radius_error(c, (10, 0), 10) < 3e-4
    _, c = element(commands, "A_flags")  # "a10 10 0 00 20 0": sweep 0 goes below
    np.testing.assert_allclose(c[0, 3], (10, 10), atol=1e-12)
    _, c = element(commands, "A_large")  # 270 degrees about (10, 0): 3 quarter cubics
    assert len(c) == 3
    assert arc_radius_error(c, (10, 0), 10) < 3e-4
    np.testing.assert_allclose(c[-1, 3], (10, 10))
    _, c = element(commands, "A_small_radii")  # radii scaled up to reach the end point
    assert arc_radius_error(c, (10, 0), 10) < 3e-4
    _, c = element(commands, "A_zero")
    np.testing.assert_allclose(c, [line((0, 0), (10, 0))])


def test_closepath_and_subpaths(commands):
    i, c = element(commands, "Z")
    sel = commands.element_curves(i)
    np.testing.assert_allclose(c[2], line((10, 10), (0, 0)))
    assert commands.subpath_closed[sel].tolist() == [False, False, True]
    i, c = element(commands, "Z_rel")  # after z, 'l' starts at the subpath start (1, 1)
    np.testing.assert_allclose(c[-1], line((1, 1), (6, 1)))
    sel = commands.element_curves(i)
    assert commands.subpath_start[sel].tolist() == [True, False, False, True]
    i, c = element(commands, "multi")
    sel = commands.element_curves(i)
    assert commands.subpath_start[sel].tolist() == [True, True, False]
    assert commands.subpath_closed[sel].tolist() == [False, False, True]
    assert commands.curve_segment[sel].tolist() == [0, 1, 2]


def test_compact_numbers_and_implicit_repeats(commands):
    _, c = element(commands, "compact")
    np.testing.assert_allclose(c, [line((1.5, 0.5), (1.3, -2.5))])
    _, c = element(commands, "implicit")
    np.testing.assert_allclose(c[:, 3], [(10, 0), (10, 10), (16, 15)])


def test_zero_length_segment_kept(commands):
    _, c = element(commands, "zero_len")
    np.testing.assert_allclose(c, [np.full((4, 2), 3.0)])


def test_drawing_fields(commands):
    d = commands
    assert d.curves.shape == (len(d.curve_element), 4, 2)
    np.testing.assert_allclose(d.viewbox, [0, 0, 100, 100])
    assert d.source == FIX / "svg_commands.svg"
    assert d.document == (FIX / "svg_commands.svg").read_bytes()
    assert [e.tag for e in d.elements] == ["path"] * 18
    e = d.elements[0]
    np.testing.assert_allclose(e.ctm, [[1, 0, 0], [0, 1, 0]])
    assert e.style["fill"] == "black" and e.style["stroke"] == "none"
    # curves of consecutive segments of a subpath join exactly
    joined = ~d.subpath_start[1:] & (d.curve_element[1:] == d.curve_element[:-1])
    np.testing.assert_array_equal(d.curves[1:][joined, 0], d.curves[:-1][joined, 3])


# ---- shapes ---------------------------------------------------------------------------------
def test_basic_shapes():
    d = read_svg(FIX / "svg_shapes.svg")
    assert [e.id for e in d.elements] == ["rect", "rrect", "rrect_clamped", "circle",
                                          "ellipse", "line", "polyline", "polygon"]
    i, c = element(d, "rect")
    np.testing.assert_allclose(c[:, 0], [(10, 20), (40, 20), (40, 60), (10, 60)])
    assert d.subpath_closed[d.element_curves(i)][-1]
    assert d.elements[i].tag == "rect" and d.elements[i].style["fill"] == "red"
    _, c = element(d, "rrect")
    assert len(c) == 8
    np.testing.assert_allclose(c[0], line((105, 100), (135, 100)))
    assert arc_radius_error(c[1:2], (135, 105), 5) < 3e-4
    _, c = element(d, "rrect_clamped")  # rx clamped to width/2 -> zero-length top edge
    np.testing.assert_allclose(c[0, 0], c[0, 3])
    _, c = element(d, "circle")
    assert len(c) == 4 and arc_radius_error(c, (50, 50), 10) < 3e-4
    np.testing.assert_allclose(c[:, 0], [(60, 50), (50, 60), (40, 50), (50, 40)], atol=1e-12)
    _, c = element(d, "ellipse")
    np.testing.assert_allclose(c[:, 0], [(170, 50), (150, 60), (130, 50), (150, 40)],
                               atol=1e-12)
    _, c = element(d, "line")
    np.testing.assert_allclose(c, [line((1, 2), (7, 11))])
    i, c = element(d, "polyline")
    np.testing.assert_allclose(c[:, 3], [(10, 0), (10, 10)])
    assert not d.subpath_closed[d.element_curves(i)].any()
    i, c = element(d, "polygon")
    np.testing.assert_allclose(c[:, 3], [(30, 20), (25, 30), (20, 20)])
    assert d.subpath_closed[d.element_curves(i)][-1]


# ---- transforms -----------------------------------------------------------------------------
@pytest.mark.parametrize(("ident", "expected"), [
    ("nested", [(12, 22), (14, 22)]),
    ("rotate", [(50, 60), (50, 70)]),
    ("skewX", [(10, 10), (20, 20)]),
    ("reflect", [(90, 0), (80, 0)]),
    ("reflect_skew", [(90, 10), (80, 20)]),
    ("matrix", [(9, 12), (5, 6)]),
    ("list", [(8, -2), (5, 0)]),
])
def test_transforms(ident, expected):
    d = read_svg(FIX / "svg_transforms.svg")
    _, c = element(d, ident)
    np.testing.assert_allclose(c[0], line(*expected), atol=1e-12)


# ---- use ------------------------------------------------------------------------------------
def test_use_instances():
    d = read_svg(FIX / "svg_use.svg")
    assert [e.id for e in d.elements] == ["stroke", "stroke", "sympath", "stroke", "stroke",
                                          "plain"]
    ends = d.curves[:, [0, 3]]
    np.testing.assert_allclose(ends, [[(10, 20), (20, 20)], [(0, 5), (0, 15)],
                                      [(50, 50), (70, 70)], [(1, 80), (11, 80)],
                                      [(0, 82), (10, 82)], [(1, 1), (2, 2)]], atol=1e-12)
    assert d.elements[0].style["fill"] == "green"
    assert d.elements[2].style["fill"] == "blue"  # inherited from the <use>
    assert len({id(e.locator) for e in d.elements}) == 6


@pytest.mark.parametrize("body", [
    '<g id="a"><use href="#a"/></g>',
    '<use id="u" href="#u"/>',
    '<defs><g id="p"><use href="#q"/></g><g id="q"><use href="#p"/></g></defs><use href="#p"/>',
])
def test_use_cycles_refused(body):
    with pytest.raises(SvgError, match="cycle"):
        parse_svg(svg(body + '<path d="M0 0 L1 1"/>'))


def test_use_bomb_is_bounded():
    levels = ['<path id="l0" d="M0 0 L1 1"/>']
    for k in range(1, 12):
        levels.append(f'<g id="l{k}">' + f'<use href="#l{k - 1}"/>' * 10 + "</g>")
    body = "<defs>" + "".join(levels) + '</defs><use href="#l11"/>'
    with pytest.raises(LimitError):
        parse_svg(svg(body))


def test_external_and_missing_use_warn():
    d = parse_svg(svg('<use href="other.svg#x"/><use href="#nope"/><path d="M0 0 L1 1"/>'))
    assert d.n_curves == 1
    assert any("external" in w for w in d.warnings) and any("missing" in w for w in d.warnings)


# ---- style ----------------------------------------------------------------------------------
def test_style_inheritance_and_display():
    d = read_svg(FIX / "svg_style.svg")
    ids = [e.id for e in d.elements]
    assert ids == ["inherits", "overrides", "current", "visible_again", "default"]
    s = {e.id: e.style for e in d.elements}
    assert (s["inherits"]["fill"], s["inherits"]["stroke"]) == ("red", "blue")
    assert s["inherits"]["stroke-width"] == "3"
    assert float(s["inherits"]["opacity"]) == 0.5
    assert s["overrides"]["fill"] == "green" and float(s["overrides"]["opacity"]) == 0.25
    assert (s["current"]["fill"], s["current"]["stroke"]) == ("purple", "blue")
    assert (s["default"]["fill"], s["default"]["stroke"]) == ("black", "none")
    text = " ".join(d.warnings)
    for word in ("<text>", "<image>", "<clipPath>"):
        assert word in text
    assert all(w.startswith(str(FIX / "svg_style.svg")) for w in d.warnings)


# ---- documents ------------------------------------------------------------------------------
def test_no_namespace_and_utf16():
    plain = b'<svg viewBox="0 0 10 10"><path d="M0 0 L1 1"/></svg>'
    assert parse_svg(plain).n_curves == 1
    text = '<?xml version="1.0" encoding="UTF-16"?>\n' + svg('<path d="M0 0 L1 1"/>').decode()
    assert parse_svg(text.encode("utf-16")).n_curves == 1  # with BOM
    assert parse_svg(text.encode("utf-16-le")).n_curves == 1  # declaration only


def test_viewbox_choices():
    d = parse_svg(svg('<path d="M0 0 L1 1"/>', 'width="2in" height="30mm"'))
    np.testing.assert_allclose(d.viewbox, [0, 0, 192, 30 * 96 / 25.4])
    d = parse_svg(svg('<path d="M5 6 L7 10"/>', ""))
    np.testing.assert_allclose(d.viewbox, [5, 6, 2, 4])
    d = parse_svg(svg('<svg x="10" y="10" width="20" height="20" viewBox="0 0 2 2">'
                      '<path d="M0 0 L2 2"/></svg>'))
    np.testing.assert_allclose(d.curves[0, [0, 3]], [(10, 10), (30, 30)])


BAD = {
    "not_xml": (b"this is not xml", "well-formed"),
    "truncated": (b'<svg xmlns="http://www.w3.org/2000/svg"><path d="M0 0 L1 1"/>', "truncated"),
    "empty": (b"", "well-formed"),
    "html": (b"<html><body/></html>", "not an SVG"),
    "no_geometry": (svg("<defs><path d='M0 0 L1 1'/></defs><text>hi</text>"), "no drawable"),
    "entity": (b'<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY a "aaaa">]>'
               b'<svg xmlns="http://www.w3.org/2000/svg"><path d="M0 0 L1 1"/></svg>', "entit"),
    "external": (b'<?xml version="1.0"?><!DOCTYPE svg [<!ENTITY e SYSTEM "file:///etc/passwd">]>'
                 b'<svg><path d="&e;"/></svg>', "entit"),
    "bad_path": (svg('<path id="p1" d="M0 0 L1 x"/>'), "bad path data in <path id='p1'>"),
    "bad_count": (svg('<path d="M0 0 C1 1 2 2"/>'), "bad path data"),
    "no_moveto": (svg('<path d="L0 0 1 1"/>'), "bad path data"),
    "bad_arc_flag": (svg('<path d="M0 0 A1 1 0 2 1 5 5"/>'), "bad path data"),
    "nan": (svg('<path d="M0 0 L1e999 1"/>'), "non-finite"),
    "singular": (svg('<g transform="scale(0)"><path d="M0 0 L1 1"/></g>'), "singular"),
    "bad_transform": (svg('<path transform="rotate(1 2)" d="M0 0 L1 1"/>'), "rotate"),
    "deep": (svg("<g>" * 300 + '<path d="M0 0 L1 1"/>' + "</g>" * 300), "nested deeper"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_files_name_the_file(tmp_path, case):
    data, problem = BAD[case]
    path = tmp_path / f"{case}.svg"
    path.write_bytes(data)
    with pytest.raises(SvgError) as info:
        read_svg(path)
    message = str(info.value)
    assert str(path) in message and problem in message and "\n" not in message


def test_missing_folder_and_limits(tmp_path):
    with pytest.raises(SvgError, match="no such file"):
        read_svg(tmp_path / "missing.svg")
    with pytest.raises(SvgError, match="folder"):
        read_svg(tmp_path)
    path = tmp_path / "big.svg"
    path.write_bytes(svg('<path d="M0 0 L1 1 L2 2 L3 3"/>'))
    with pytest.raises(LimitError, match="larger"):
        read_svg(path, Config(max_file_bytes=20))
    with pytest.raises(LimitError, match="more than 2 curves"):
        read_svg(path, Config(max_curves=2))


# ---- real third-party files (not committed; skipped when absent) ---------------------------
REAL = {
    "kenney_platformer_characters/player_r0c0.svg": 27,
    "kenney_platformer_characters/player_vector.svg": None,
    "pose_animator/boy.svg": None,
    "live_sketch/horse_svg.svg": 16,
}


def qt_ink_bbox(path: Path, viewbox, size=400):
    pytest.importorskip("PySide6.QtSvg")
    from PySide6.QtCore import QRectF
    from PySide6.QtGui import QGuiApplication, QImage, QPainter
    from PySide6.QtSvg import QSvgRenderer

    _app = QGuiApplication.instance() or QGuiApplication([])
    scale = size / max(viewbox[2], viewbox[3])
    w, h = math.ceil(viewbox[2] * scale), math.ceil(viewbox[3] * scale)
    image = QImage(w, h, QImage.Format.Format_ARGB32)
    image.fill(0)
    painter = QPainter(image)
    QSvgRenderer(str(path)).render(painter, QRectF(0, 0, w, h))
    painter.end()
    alpha = np.frombuffer(image.constBits(), np.uint8).reshape(h, image.bytesPerLine())
    alpha = alpha[:, 3:4 * w:4] > 0
    ys, xs = np.nonzero(alpha)
    return np.array([xs.min(), ys.min(), xs.max() + 1, ys.max() + 1]) / scale + np.tile(
        viewbox[:2], 2)


@pytest.mark.parametrize("name", sorted(REAL))
def test_real_files_match_qt(name):
    path = DATA / name
    if not path.exists():
        pytest.skip(f"{path} not available")
    d = read_svg(path, Config(max_curves=20000))
    if REAL[name] is not None:
        assert len(d.elements) == REAL[name]
    pts = bezier_points(d.curves, np.tile(np.linspace(0, 1, 17), (d.n_curves, 1)))
    pts = pts.reshape(-1, 2)
    ours = np.concatenate([pts.min(0), pts.max(0)])
    vb = d.viewbox
    ours = np.clip(ours, np.tile(vb[:2], 2), np.tile(vb[:2] + vb[2:], 2))  # Qt clips too
    qt = qt_ink_bbox(path, vb)
    # Qt's ink includes stroke widths and anti-aliasing; allow 2% of the viewBox diagonal
    assert np.abs(ours - qt).max() < 0.02 * math.hypot(vb[2], vb[3]), (ours, qt)


@pytest.mark.parametrize("radii", ["1e308 1e308", "1e-320 1e-320"])
def test_arcs_of_absurd_radii_are_their_chords(radii):
    drawing = parse_svg(svg(f'<path d="M 10 10 A {radii} 0 1 1 50 30"/>'))
    assert drawing.n_curves == 1
    ends = drawing.curves[0, [0, 3]]
    np.testing.assert_allclose(ends, [[10, 10], [50, 30]], atol=1e-9)
    assert np.all(np.isfinite(drawing.curves))


@pytest.mark.parametrize("attrs", ['transform="scale(1e200)"', 'transform="scale(1e-200)"'])
def test_a_transform_beyond_float_range_is_refused_by_name(attrs):
    with pytest.raises(SvgError, match="transform"):
        parse_svg(svg(f'<g {attrs}><path d="M 0 0 L 10 10"/></g>'))


def test_a_selector_too_deep_to_compile_is_skipped():
    deep = " ".join(["g"] * 2000)
    drawing = parse_svg(svg(f'<style>{deep} {{ stroke: red }}</style>'
                            '<path d="M 0 0 L 10 10"/>'))
    assert drawing.n_curves == 1
