"""A walk-cycle key pair in the project's style, with its ground truth (issue 13's back arm).

The thesis's walk figure is not in the project, so this draws one with the bundled examples'
generator (``resources/examples/generate.py``): a side-view figure walking to the right whose
**back arm** swings from in front of the body (reference) to hanging straight down *onto the
torso* (deformed key, t = 1), drawn behind it; legs and front arm swing the other way. The
deformed key is written like an independent drawing (paths shuffled, reversed, split, under
other transforms), as the bundled examples are. Run from a checkout::

    python benchmarks/walk.py            # writes benchmarks/data/walk_ref.svg, walk_def.svg

:func:`truth` gives every reference point's true position at t = 1 (part motions).
"""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DATA = HERE / "data"
GENERATOR = HERE.parent / "resources" / "examples" / "generate.py"
SEED = 15


def _generator():  # the examples' generator, loaded by path (it is a script, not a module)
    spec = importlib.util.spec_from_file_location("toonrig_examples_generate", GENERATOR)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def walk_parts():
    """The walking figure's parts, posed (``world_ref``, ``world_def`` set)."""
    g = _generator()
    torso = g.Part("torso", [g.Sub([g.cubic((0, -62), (20, -62), (30, -44), (28, -8)),
                                    g.cubic((28, -8), (26, 28), (24, 58), (0, 58)),
                                    g.cubic((0, 58), (-24, 58), (-30, 28), (-30, -8)),
                                    g.cubic((-30, -8), (-32, -44), (-20, -62), (0, -62))], True,
                                   g.SHIRT, "body")], None, (0, 0), 0, 4, 4)
    head = g.Part("head", [g.Sub(g.circle(6, -40, 32), True, g.SKIN, "face"),
                           g.Sub([g.line((18, -48), (26, -48), 0.35)], False, name="eye", z=1),
                           g.Sub([g.cubic((14, -26), (20, -20), (28, -22), (32, -28))], False,
                                 name="mouth", z=1)],
                  "torso", (0, -56), 0, 3, 6)
    parts = [torso, head]

    def chain(side: str, specs: list) -> None:
        parent = "torso"
        for name, joint, a_ref, a_def, segs, fill, z in specs:
            parts.append(g.Part(f"{name}-{side}", [g.Sub(segs, True, fill, "outline")], parent,
                                joint, a_ref, a_def, z))
            parent = f"{name}-{side}"

    # angles in degrees from hanging straight down; positive swings the limb backwards (to -x)
    chain("back", [("upper-arm", (2, -46), -55, 4, g.limb(56, 10, 9, 8), g.SHIRT, 1),
                   ("lower-arm", (0, 56), -40, -6, g.limb(50, 8, 7, 7), g.SKIN, 2),
                   ("hand", (0, 50), 0, 0, g.oval(0, 9, 10, 11), g.SKIN, 3)])
    chain("back", [("upper-leg", (-4, 50), 28, -24, g.limb(62, 13, 11, 8), g.PANTS, 0),
                   ("lower-leg", (0, 62), 20, 10, g.limb(58, 10, 9, 6), g.PANTS, 0)])
    chain("front", [("upper-leg", (4, 50), -30, 22, g.limb(62, 13, 11, 8), g.PANTS, 5),
                    ("lower-leg", (0, 62), 6, 34, g.limb(58, 10, 9, 6), g.PANTS, 5)])
    chain("front", [("upper-arm", (2, -46), 42, -30, g.limb(56, 10, 9, 8), g.SHIRT, 7),
                    ("lower-arm", (0, 56), -20, -45, g.limb(50, 8, 7, 7), g.SKIN, 8),
                    ("hand", (0, 50), 0, 0, g.oval(0, 9, 10, 11), g.SKIN, 9)])
    g.pose(parts, g.mat(0, 200, 150), g.mat(0, 214, 146))
    return g, parts


def write(folder: Path = DATA) -> tuple[Path, Path]:
    """Write ``walk_ref.svg`` and ``walk_def.svg`` into ``folder``."""
    g, parts = walk_parts()
    folder.mkdir(parents=True, exist_ok=True)
    ref, dfm = folder / "walk_ref.svg", folder / "walk_def.svg"
    ref.write_text(g.write_reference("walk", "Walk cycle", parts), encoding="utf-8")
    dfm.write_text(g.write_deformed("walk", "Walk cycle", parts, SEED), encoding="utf-8")
    return ref, dfm


def pair(folder: Path = DATA) -> tuple[Path, Path]:
    """The pair's files (written first if missing)."""
    ref, dfm = folder / "walk_ref.svg", folder / "walk_def.svg"
    if not (ref.exists() and dfm.exists()):
        return write(folder)
    return ref, dfm


def part_of_curves(reference) -> list[str]:
    """The part name of every reference curve (its path id is ``<part>-<sub>``)."""
    _, parts = walk_parts()
    names = sorted((p.name for p in parts), key=len, reverse=True)
    out = []
    for c in range(reference.n_curves):
        eid = reference.elements[int(reference.curve_element[c])].id or ""
        out.append(next(n for n in names if eid.startswith(n + "-")))
    return out


def truth(reference, xy: np.ndarray, curve: np.ndarray) -> np.ndarray:
    """True deformed positions ``(n, 2)`` of reference points on ``curve`` (rigid parts)."""
    g, parts = walk_parts()
    by = {p.name: p for p in parts}
    names = np.array(part_of_curves(reference))[curve]
    out = np.empty_like(xy)
    for name in np.unique(names):
        p = by[str(name)]
        m = p.world_def @ np.linalg.inv(g.exact(p.world_ref, "rotate"))
        sel = names == name
        out[sel] = xy[sel] @ m[:2, :2].T + m[:2, 2]
    return out


if __name__ == "__main__":
    for path in write():
        print(path)
