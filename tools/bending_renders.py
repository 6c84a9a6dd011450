"""Render a bending hand and a bending leg at t = 0, ½, 1 beside the true deformed key.

Makes ``docs/images/bending-hand.png`` and ``docs/images/bending-leg.png`` (docs/solver.md,
"Labels below the curve"): soft articulated cases of the tuning set (one closed outline each,
parts cut across its curves, ``core/testing/soft.py``), rigged with the hybrid labels
(``sample_label_iterations=2``; or ``--set NAME=VALUE``), exported as SVG frames the way
``toonrig export`` writes them (posed curves subdivided where they bend, docs/svg.md) and
rendered by the project's PNG export (Qt). Run from a checkout::

    QT_QPA_PLATFORM=offscreen python tools/bending_renders.py [--out docs/images]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from toonrig.core.config import Config, parse_setting
from toonrig.core.export import frame_svg
from toonrig.core.rig import build_rig
from toonrig.core.solver import solve
from toonrig.core.testing import drawings as dr
from toonrig.core.testing.soft import make_soft_case

#: (file name, drawing, case seed, parts): the two cases shown.
CASES = (("bending-hand.png", "hand", 1, 4), ("bending-leg.png", "limb", 1, 3))


def render(name: str, drawing: str, seed: int, parts: int, config: Config, out: Path,
           size: int = 260) -> Path:
    """Rig one case and write its four panels (t = 0, ½, 1, the true key) side by side."""

    from toonrig.app.render import ensure_gui, side_by_side

    ensure_gui()
    reference = dr.hand(config=config) if drawing == "hand" else dr.limb(config=config)
    case = make_soft_case(reference, seed, n_parts=parts, config=config)
    result = solve(case.reference, case.deformed, config)
    assert result is not None
    rig = build_rig(case.reference, case.deformed, result, config)
    documents = [frame_svg(rig, t) for t in (0.0, 0.5, 1.0)] + [case.deformed_svg]
    sheet = side_by_side(documents, size)
    path = out / name
    sheet.save(path)
    return path


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("docs/images"))
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    args = parser.parse_args(argv)
    sets: dict[str, object] = {}
    for item in args.set:
        sets.update(parse_setting(item))
    config = Config(**{"sample_label_iterations": 2, **sets})
    for name, drawing, seed, parts in CASES:
        print(render(name, drawing, seed, parts, config, args.out))
    return 0


if __name__ == "__main__":
    sys.exit(main())
