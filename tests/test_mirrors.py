"""Mirrored candidates only on filled shapes (``Config.mirror_filled_only``)."""

from __future__ import annotations

import dataclasses

import numpy as np

from toonrig.core.config import Config
from toonrig.core.solver import solve, stages
from toonrig.core.solver.state import filled_curves, prepare
from toonrig.core.svg.reader import parse_svg
from toonrig.core.testing import drawings
from toonrig.core.testing.soft import make_soft_case

SVG = b"""<svg xmlns="http://www.w3.org/2000/svg" viewBox="0 0 100 100">
  <path d="M 0 0 L 10 0 L 10 10 Z"/>
  <path d="M 20 0 L 30 0" fill="none" stroke="black"/>
  <path d="M 40 0 L 50 0 L 50 10 Z" fill="red" fill-opacity="0"/>
  <g fill="none"><path d="M 60 0 L 70 0 L 70 10 Z" stroke="black"/></g>
  <path d="M 80 0 L 90 0 L 90 10 Z" style="fill: #00f"/>
  <path d="M 0 20 L 10 20 L 10 30 Z" fill="transparent"/>
  <path d="M 20 20 L 30 20 L 30 30 Z" style="fill-opacity: 0%"/>
  <path d="M 40 20 L 50 20 L 50 30 Z" style="fill-opacity: 40%"/>
  <line x1="60" y1="20" x2="70" y2="30" stroke="black"/>
</svg>"""


def test_filled_curves_follow_the_painted_fill():
    drawing = parse_svg(SVG)
    filled = filled_curves(drawing)
    per_element = [bool(filled[drawing.curve_element == e].all())
                   for e in range(len(drawing.elements))]
    # SVG's default fill is black; none, transparent, a zero fill-opacity (or 0 %), an
    # inherited none and a <line> are not
    assert per_element == [True, False, False, False, True, False, False, True, False]


def mirrored_count(case, config: Config) -> int:
    setup = prepare(case.reference, case.deformed, config)
    pool = stages.initial_pool(setup, config, np.random.default_rng(0), None)
    assert pool is not None
    return int(pool.mirror.sum())


def test_line_art_gets_no_mirrored_candidates_filled_shapes_do():
    on = Config()
    off = dataclasses.replace(on, mirror_filled_only=False)
    assert on.mirror_filled_only
    strokes = make_soft_case(drawings.stick_figure(), seed=1)
    assert mirrored_count(strokes, off) > 0
    assert mirrored_count(strokes, on) == 0
    shapes = make_soft_case(drawings.hand(), seed=1)
    assert mirrored_count(shapes, on) == mirrored_count(shapes, off) > 0


def test_a_bent_stick_figure_gets_no_mirrored_handle():
    """A stick figure whose joints only turn: a handle that mirrors a limb onto its look-alike
    fits at t = 1 but turns the limb over in every in-between."""
    case = make_soft_case(drawings.stick_figure(), seed=1)

    def mirrored(config: Config) -> int:
        result = solve(case.reference, case.deformed, config)
        assert result is not None
        return int((np.linalg.det(result.handles[:, :, :2]) < 0).sum())

    assert mirrored(dataclasses.replace(Config(), mirror_filled_only=False)) > 0
    assert mirrored(Config()) == 0


def test_line_art_skips_the_mirrored_partner_search_and_keeps_its_pool(monkeypatch):
    """Without a fill in either key no mirrored pair could be kept, so the search for them is
    not run, and the pool is the one without mirrored candidates at all."""
    from dataclasses import replace

    from toonrig.core.solver import candidates as cand

    case = make_soft_case(drawings.stick_figure(), seed=1)
    config = Config()
    setup = prepare(case.reference, case.deformed, config)
    calls = []
    original = cand.candidate_pairs

    def counting(*args, **kwargs):
        calls.append(1)
        return original(*args, **kwargs)

    monkeypatch.setattr(cand, "candidate_pairs", counting)

    def pool_of(s, c):
        return stages.initial_pool(s, c, np.random.default_rng(0), None)

    pool = pool_of(setup, config)
    assert len(calls) == 1  # the rigid partners only
    np.testing.assert_array_equal(pool.matrices(),
                                  pool_of(setup, config.replace(mirror_candidates=False))
                                  .matrices())
    calls.clear()
    filled = replace(setup, ref_filled=np.ones(setup.n, bool), def_filled=np.ones(setup.m, bool))
    assert pool_of(filled, config).mirror.any() and len(calls) == 2
