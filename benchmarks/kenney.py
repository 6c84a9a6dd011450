"""Real-data check: Kenney's platformer character, idle -> cheer, against its part ground truth.

Needs the third-party files in ``../shared/data/kenney_platformer_characters`` (not shipped with
toonrig; see that folder's SOURCES.md). Run::

    python benchmarks/kenney.py [--data DIR] [--pair player_r0c0 player_r0c7] [--set NAME=VALUE]

Each pose file places the character's parts (top-level groups: legLeft, body, armLeft, ...) with
an affine matrix; ``*_parts_gt.json`` lists them, so a part's true motion is ``M_B · M_A⁻¹`` and
every reference sample has an exact true position. Kenney mirrors some parts between poses,
which no rigid handle can reproduce exactly; the report gives both the share of samples within
2 % of the diagonal and the best any rigid motion per part could do (its Kabsch fit).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import defusedxml.ElementTree as ET
import numpy as np

from toonrig.core.config import Config
from toonrig.core.geometry import apply, compose, diagonal, invert, kabsch
from toonrig.core.interpolate import skin
from toonrig.core.rig import build_rig
from toonrig.core.solver import solve
from toonrig.core.svg import read_svg

HERE = Path(__file__).resolve().parent
DATA = HERE.parent.parent / "shared" / "data" / "kenney_platformer_characters"


def part_of_elements(drawing) -> list[str]:
    """The top-level part group (``legLeft``, ``body``...) of every drawn element."""
    root = ET.fromstring(drawing.document)
    names = []
    for element in drawing.elements:
        node = root
        name = "?"
        for depth, index in enumerate(element.locator):
            node = list(node)[index]
            if depth == 1:
                name = node.get("id", "?")
        names.append(name)
    return names


def matrices(gt: list[dict]) -> dict[str, np.ndarray]:
    """Part name -> 2x3 matrix of one pose file's ground truth."""
    out = {}
    for entry in gt:
        a, b, c, d, e, f = entry["matrix_abcdef"]
        out[entry["part"]] = np.array([[a, c, e], [b, d, f]])
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--data", type=Path, default=DATA)
    parser.add_argument("--pair", nargs=2, default=["player_r0c0", "player_r0c7"])
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    args = parser.parse_args(argv)
    if not args.data.is_dir():
        print(f"kenney: {args.data} not found; this benchmark needs the shared data folder")
        return 0
    sys.path.insert(0, str(HERE))
    from quality import adjusted_rand_index, parse_sets

    config = Config(**parse_sets(args.set))
    character = args.pair[0].split("_")[0]
    gt = json.loads((args.data / f"{character}_parts_gt.json").read_text())
    ref = read_svg(args.data / f"{args.pair[0]}.svg", config)
    dfm = read_svg(args.data / f"{args.pair[1]}.svg", config)
    ma, mb = matrices(gt[f"{args.pair[0]}.svg"]), matrices(gt[f"{args.pair[1]}.svg"])
    start = time.perf_counter()
    result = solve(ref, dfm, config)
    seconds = time.perf_counter() - start
    assert result is not None
    rig = build_rig(ref, dfm, result, config)
    s = result.ref_samples
    parts = np.array(part_of_elements(ref))[ref.curve_element[s.curve]]
    true = np.empty_like(s.xy)
    best_rigid = np.empty_like(s.xy)
    for name in np.unique(parts):
        m = parts == name
        motion = compose(mb[name], invert(ma[name]))
        true[m] = apply(motion, s.xy[m])
        best_rigid[m] = apply(kabsch(s.xy[m], true[m]), s.xy[m])
    tol = 0.02 * diagonal(ref.curves)
    h = result.handles[result.ref_labels]
    by_handle = np.einsum("nij,nj->ni", h[:, :, :2], s.xy) + h[:, :, 2]
    skinned = skin(s.xy, rig.weights, result.handles)
    _, groups = np.unique(parts, return_inverse=True)
    print(f"{args.pair[0]} -> {args.pair[1]}: {ref.n_curves} curves, {len(s)} samples, "
          f"{len(np.unique(parts))} parts, {result.n_handles} handles, {seconds:.2f} s")
    print(f"  within 2% by handle:   {np.mean(np.linalg.norm(by_handle - true, axis=1) < tol):.3f}")
    print(f"  within 2% skinned:     {np.mean(np.linalg.norm(skinned - true, axis=1) < tol):.3f}")
    best = np.mean(np.linalg.norm(best_rigid - true, axis=1) < tol)
    print(f"  best rigid per part:   {best:.3f}")
    print(f"  ARI vs parts:          {adjusted_rand_index(result.ref_labels, groups):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
