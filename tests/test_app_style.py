"""Colours, painter paths and cluster bookkeeping of the app (no window)."""

from __future__ import annotations

import numpy as np
import pytest
from PySide6.QtCore import QPointF, Qt

from toonrig.app.palette import PALETTE, assign_colours, curve_majority, sample_colours
from toonrig.app.style import curves_path, element_brush, element_pen, is_hidden, parse_color


@pytest.mark.parametrize(("text", "rgb"), [
    ("#f00", (255, 0, 0)),
    ("#00ff80", (0, 255, 128)),
    ("red", (255, 0, 0)),
    ("rgb(10, 20, 30)", (10, 20, 30)),
    ("rgb(100%, 0%, 50%)", (255, 0, 128)),
    ("url(#grad) #0000ff", (0, 0, 255)),
])
def test_parse_color(text: str, rgb: tuple[int, int, int]) -> None:
    color = parse_color(text)
    assert color is not None
    assert (color.red(), color.green(), color.blue()) == rgb


@pytest.mark.parametrize("text", ["none", "", "url(#grad)", "notacolour", None])
def test_parse_color_unpaintable(text: str | None) -> None:
    assert parse_color(text) is None


def test_current_color_and_rgba() -> None:
    assert parse_color("currentColor", "#123456").name() == "#123456"
    assert parse_color("rgba(0, 0, 0, 0.5)").alphaF() == pytest.approx(0.5, abs=0.01)


def test_brush_defaults_to_black_and_respects_opacity() -> None:
    assert element_brush({}).color().name() == "#000000"
    assert element_brush({"fill": "none"}).style() == Qt.BrushStyle.NoBrush
    brush = element_brush({"fill": "#ff0000", "opacity": "0.5", "fill-opacity": "50%"})
    assert brush.color().alphaF() == pytest.approx(0.25, abs=0.01)


def test_pen_width_scales_with_transform_and_defaults_to_none() -> None:
    assert element_pen({}).style() == Qt.PenStyle.NoPen
    pen = element_pen({"stroke": "blue", "stroke-width": "2", "stroke-linecap": "round"}, 3.0)
    assert pen.widthF() == pytest.approx(6.0)
    assert pen.capStyle() == Qt.PenCapStyle.RoundCap
    assert pen.color().name() == "#0000ff"


def test_curves_path_honours_subpaths() -> None:
    # Two closed triangles (3 straight cubics each) in one path: two subpaths, 2 move-tos.
    tri = np.array([[0, 0], [10, 0], [0, 10]], float)
    curves = []
    for offset in (0.0, 20.0):
        p = tri + offset
        for a, b in ((p[0], p[1]), (p[1], p[2]), (p[2], p[0])):
            curves.append([a, a + (b - a) / 3, a + 2 * (b - a) / 3, b])
    starts = np.array([1, 0, 0, 1, 0, 0], bool)
    closed = np.array([0, 0, 1, 0, 0, 1], bool)
    path = curves_path(np.array(curves), starts, closed)
    moves = [i for i in range(path.elementCount()) if path.elementAt(i).isMoveTo()]
    assert len(moves) == 2
    assert path.contains(QPointF(2, 2)) and path.contains(QPointF(22, 22))
    assert not path.contains(QPointF(12, 12))


def test_curve_majority() -> None:
    curve = np.array([0, 0, 0, 1, 1, 2, 2, 2])
    labels = np.array([5, 5, 1, 3, 3, -1, -1, -1])
    assert curve_majority(curve, labels, 4).tolist() == [5, 3, -1, -1]
    # A tie goes to the smaller label.
    assert curve_majority(np.array([0, 0]), np.array([7, 2]), 1).tolist() == [2]


def test_assign_colours_keeps_previous_colours_across_renumbering() -> None:
    first = np.array([0, 0, 0, 1, 1, 2])
    colour = assign_colours(first, None, len(PALETTE))
    # Largest cluster first: label 0 -> colour 0, label 1 -> 1, label 2 -> 2.
    assert colour.tolist() == [0, 1, 2]
    prev = sample_colours(first, colour)
    # Same clusters, handles renumbered: colours follow the clusters, not the numbers.
    renumbered = np.array([4, 4, 4, 0, 0, 2])
    again = assign_colours(renumbered, prev, len(PALETTE))
    assert sample_colours(renumbered, again).tolist() == prev.tolist()


def test_assign_colours_new_cluster_gets_a_free_colour_and_palette_cycles() -> None:
    prev = np.array([3, 3, -1, -1])
    colour = assign_colours(np.array([0, 0, 1, 1]), prev, 4)
    assert colour[0] == 3 and colour[1] == 0
    many = assign_colours(np.arange(6), None, 4)
    assert many.tolist() == [0, 1, 2, 3, 0, 1]
    assert assign_colours(np.array([-1, -1]), None, 4).size == 0


def test_dashes_in_user_units_and_hidden_elements() -> None:
    pen = element_pen({"stroke": "black", "stroke-width": "2", "stroke-dasharray": "4 2"}, 1.0)
    assert pen.dashPattern() == [2.0, 1.0]
    odd = element_pen({"stroke": "black", "stroke-width": "1", "stroke-dasharray": "3"}, 1.0)
    assert odd.dashPattern() == [3.0, 3.0]
    assert element_pen({"stroke": "black", "stroke-dasharray": "none"}).style() == \
        Qt.PenStyle.SolidLine
    assert is_hidden({"display": "none"}) and is_hidden({"visibility": "hidden"})
    assert not is_hidden({"display": "inline", "visibility": "visible"})
