"""A drawing against a turned and shifted copy of itself: the answer is one rigid handle.

Run::

    python benchmarks/rigid_copy.py [--copies 2] [--seed 0] [--set NAME=VALUE] [--only boy]

Each drawing's content is wrapped in ``<g transform="translate(tx ty) rotate(a cx cy)">``
(a turn of 3-30 degrees either way about the drawing's centre, a shift of up to 5 % of its
diagonal, drawn from ``--seed`` and the file name), so every reference sample's true
position is known exactly.
The drawings are the bundled examples (reference and deformed key each) and, where the shared
data folder is there, ``boy.svg`` and two Kenney sprite cells: cut-out sprites, layered
outlines and 720 hand-drawn curves. No default was chosen on these cases (held out).

Reported per copy: handles (1 is the answer), the share of samples within 2 % of the diagonal
of their true position with the skinned rig, and CPU seconds of the solve.
"""

from __future__ import annotations

import argparse
import re
import sys
import tempfile
import time
import zlib
from pathlib import Path

import numpy as np

from toonrig.core.config import Config
from toonrig.core.geometry import apply, diagonal, rigid
from toonrig.core.interpolate import skin
from toonrig.core.rig import build_rig
from toonrig.core.solver import solve
from toonrig.core.svg import read_svg

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from kenney_cells import find_data  # noqa: E402

EXAMPLES = HERE.parent / "resources" / "examples"
DATA = find_data("")  # ../shared/data
SHARED = ["pose_animator/boy.svg", "kenney_platformer_characters/player_r0c0.svg",
          "kenney_platformer_characters/zombie_r0c0.svg"]


def drawings() -> list[Path]:
    """The bundled examples, then the shared drawings that are present."""
    found = sorted(EXAMPLES.glob("*_ref.svg")) + sorted(EXAMPLES.glob("*_def.svg"))
    return found + [DATA / name for name in SHARED if (DATA / name).is_file()]


def rigid_copy(text: str, degrees: float, shift: np.ndarray, centre: np.ndarray) -> str:
    """The SVG document ``text`` with its content wrapped in the rigid motion."""
    head = re.search(r"<svg\b[^>]*>", text)
    end = text.rfind("</svg>")
    if head is None or end < head.end():
        raise ValueError("no <svg> element")
    motion = (f"translate({shift[0]:.6f} {shift[1]:.6f}) "
              f"rotate({degrees:.6f} {centre[0]:.6f} {centre[1]:.6f})")
    return (text[: head.end()] + f'<g transform="{motion}">' + text[head.end() : end] + "</g>"
            + text[end:])


def motion_of(degrees: float, shift: np.ndarray, centre: np.ndarray):
    """The map ``x -> R (x - c) + c + t`` that ``rigid_copy`` applies."""
    motion = rigid(np.deg2rad(degrees), shift, centre)
    return lambda xy: apply(motion, xy)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--copies", type=int, default=2)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--set", action="append", default=[], metavar="NAME=VALUE")
    parser.add_argument("--only", help="drawings whose file name contains this")
    args = parser.parse_args(argv)
    from quality import parse_sets

    config = Config(**parse_sets(args.set))
    rows = []
    print("| drawing | turn | handles | within 2% | seconds |")
    print("|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as tmp:
        for path in drawings():
            if args.only and args.only not in path.name:
                continue
            ref = read_svg(path, config)
            box = ref.curves.reshape(-1, 2)
            centre = 0.5 * (box.min(0) + box.max(0))
            diag = diagonal(ref.curves)
            rng = np.random.default_rng([args.seed, zlib.crc32(path.name.encode())])
            for copy in range(args.copies):
                degrees = float(rng.uniform(3.0, 30.0) * rng.choice([-1.0, 1.0]))
                shift = rng.uniform(-0.05, 0.05, 2) * diag
                out = Path(tmp) / f"{path.stem}_copy{copy}.svg"
                out.write_text(rigid_copy(path.read_text(encoding="utf-8"), degrees, shift,
                                          centre), encoding="utf-8")
                dfm = read_svg(out, config)
                start = time.process_time()
                result = solve(ref, dfm, config)
                seconds = time.process_time() - start
                assert result is not None
                rig = build_rig(ref, dfm, result, config)
                s = result.ref_samples
                true = motion_of(degrees, shift, centre)(s.xy)
                posed = skin(s.xy, rig.weights, result.handles)
                within = float(np.mean(np.linalg.norm(posed - true, axis=1) < 0.02 * diag))
                rows.append((result.n_handles, within, seconds))
                print(f"| {path.name} | {degrees:+.1f} | {result.n_handles} | {within:.3f} | "
                      f"{seconds:.1f} |", flush=True)
    if rows:
        handles, within, seconds = (np.array(c, float) for c in zip(*rows, strict=True))
        print(f"| **mean** ({len(rows)} copies) | | {handles.mean():.2f} "
              f"(one handle: {np.mean(handles == 1):.2f}) | {within.mean():.3f} "
              f"(worst {within.min():.3f}) | {seconds.mean():.1f} |")
    return 0


if __name__ == "__main__":
    sys.exit(main())
