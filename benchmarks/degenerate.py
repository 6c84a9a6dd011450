"""Time and peak memory of ``toonrig rig`` on the small degenerate files of issue 20.

Run: ``python benchmarks/degenerate.py [--timeout S] [NAME ...]``. Each file is written into a
temporary folder and rigged against itself (or its shifted copy) in a child process with a
wall-clock timeout; the child's own user CPU time and peak RSS come from ``os.wait4`` (a fresh
interpreter each time, so Python's start-up is included). The numbers go
in docs/limits.md, "Degenerate geometry". Timings on a shared machine are inflated: compare
user CPU seconds, or runs made together.
"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

NS = 'xmlns="http://www.w3.org/2000/svg"'


def _doc(body: str, box: str = "0 0 100 100") -> str:
    return f'<svg {NS} viewBox="{box}">{body}</svg>'


def _rays(n: int, radius: float, turn: float = 0.0, through: bool = False) -> str:
    """``n`` straight rays from the origin (``through``: lines through it), turned by ``turn``."""
    parts = []
    for i in range(n):
        a = 2 * math.pi * i / n + turn
        x, y = radius * math.cos(a), radius * math.sin(a)
        start = f"{-x:.5f} {-y:.5f}" if through else "0 0"
        parts.append(f'<path d="M{start} L {x:.5f} {y:.5f}"/>')
    return "".join(parts)


def _ordinary(n_curves: int, turn: float) -> str:
    """``benchmarks/limits.py``'s short strokes (an ordinary drawing), half of them turned."""
    sys.path.insert(0, str(Path(__file__).parent))
    import numpy as np
    from limits import strokes

    from toonrig.core.geometry import apply, rigid

    curves = strokes(n_curves)
    left = curves[..., 0].mean(1) < 0.5 * (curves[..., 0].min() + curves[..., 0].max())
    if turn:
        curves[left] = apply(rigid(turn, np.array([5.0, -3.0])), curves[left])
    return "".join('<path d="M{:.4f} {:.4f} C {:.4f} {:.4f} {:.4f} {:.4f} {:.4f} {:.4f}"/>'
                   .format(*c.ravel()) for c in curves)


def files() -> dict[str, tuple[str, str]]:
    """name -> (reference text, deformed text)."""
    arcs = "".join(f'<path d="M{i} 0 A 1e14 1e14 0 1 1 {i + 0.001} 0"/>' for i in range(200))
    circles = '<circle cx="50" cy="50" r="20"/>' * 300
    uses = '<defs><path id="l" d="M 10 10 L 20 20"/></defs>' + '<use href="#l"/>' * 1000
    groups = '<path d="M0 0 L 10 10"/>' + "<g/>" * 12_000_000
    near = "".join(f'<circle cx="50" cy="50" r="{20 + i * 1e-3:.4f}"/>' for i in range(300))
    star = "".join(f'<path d="M0 0 L {40 * math.cos(i * 0.00628):.5f} '
                   f'{40 * math.sin(i * 0.00628):.5f}"/>' for i in range(1000))
    # Relatives of the star (issue 20): each must cost what an ordinary drawing of its size
    # costs (``ordinary_625_strokes``: about as many samples) or be refused early.
    mesh = "".join(f'<path d="M{i} {j} l 1 0"/><path d="M{i} {j} l 0 1"/>'
                   for i in range(35) for j in range(35))
    zigzag = '<path d="M0 0 ' + "l1 1 l1 -1 " * 500 + '"/>'
    nested = "".join(f'<circle cx="0" cy="0" r="{10 + 0.3 * i:.1f}"/>' for i in range(300))
    tiny = '<path d="M0 0 L 1e9 0"/>' + "".join(f'<path d="M{i * 1e-3:.3f} 1 l 0 1e-3"/>'
                                                 for i in range(500))
    comb = '<path d="M0 0 L 1000 0"/>' + "".join(f'<path d="M{i} 0 L {i} 10"/>'
                                                  for i in range(1000))
    melon = "".join(f'<path d="M0 0 Q 50 {h:.3f} 100 0"/>' for h in
                    [-50 + 100 * k / 499 for k in range(500)])
    box = "-110 -110 220 220"
    return {
        "giant_arcs": (_doc(arcs, "0 0 300 100"),) * 2,
        "coincident_circles": (_doc(circles), _doc(circles.replace('cx="50"', 'cx="52"'))),
        "use_copies": (_doc(uses),) * 2,
        "empty_groups_12M": (_doc(groups),) * 2,
        "near_coincident_circles": (_doc(near), _doc(near.replace('cx="50"', 'cx="52"'))),
        "star_1000_rays": (_doc(star, "-50 -50 100 100"),) * 2,
        "ordinary_625_strokes": (_doc(_ordinary(625, 0.0), "0 0 260 260"),
                                 _doc(_ordinary(625, 0.3), "0 0 260 260")),
        "star_1000_rays_turned": (_doc(_rays(1000, 100), box), _doc(_rays(1000, 100, 0.02), box)),
        "lines_1000_through_one_point": (_doc(_rays(1000, 100, through=True), box),
                                         _doc(_rays(1000, 100, 0.02, through=True), box)),
        "mesh_2450_tiny_segments": (_doc(mesh, "0 0 36 36"),
                                    _doc(mesh, "0 0 36 36").replace("<path", '<path transform='
                                                                    '"translate(0.3 0.2)"')),
        "zigzag_1000_segments": (_doc(zigzag, "0 -1 1000 3"),
                                 _doc(zigzag.replace("M0 0", "M2 1"), "0 -1 1000 3")),
        "nested_circles_300": (_doc(nested, box), _doc(nested.replace('cx="0"', 'cx="2"'), box)),
        "huge_line_500_tiny_curves": (_doc(tiny, "0 0 1e9 10"),) * 2,
        "comb_1000_teeth_on_one_line": (_doc(comb, "0 -1 1000 12"),
                                        _doc(comb, "0 -1 1000 12").replace(
                                            "<path", '<path transform="rotate(2)"')),
        "melon_500_curves_two_ends": (_doc(melon, "0 -30 100 60"),
                                      _doc(melon, "0 -30 100 60").replace(
                                          "<path", '<path transform="rotate(3)"')),
    }


def run(name: str, ref: str, de: str, folder: Path, timeout: float) -> dict[str, object]:
    """Rig the pair in a child; its own user CPU and peak RSS come from ``os.wait4``."""
    (folder / "ref.svg").write_text(ref)
    (folder / "def.svg").write_text(de)
    start = time.perf_counter()
    with open(folder / "err.txt", "w") as err:
        child = subprocess.Popen([sys.executable, "-m", "toonrig.core.cli", "rig",
                                  str(folder / "ref.svg"), str(folder / "def.svg"), "-o",
                                  str(folder / "out.rig.json"), "-q"], stderr=err)
        outcome = ""
        while True:
            pid, _, usage = os.wait4(child.pid, os.WNOHANG)
            if pid:
                break
            if time.perf_counter() - start > timeout:
                child.kill()
                _, _, usage = os.wait4(child.pid, 0)
                outcome = f"still running at {timeout:.0f} s (stopped)"
                break
            time.sleep(0.05)
        child.returncode = 0  # reaped above
    wall = time.perf_counter() - start
    text = (folder / "err.txt").read_text().strip().splitlines()
    outcome = outcome or (text[-1][:120] if text else "ok")
    return {"name": name, "wall_s": round(wall, 2), "user_s": round(usage.ru_utime, 2),
            "peak_mb": round(usage.ru_maxrss / 1024), "outcome": outcome}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="subset of the files (default: all)")
    parser.add_argument("--timeout", type=float, default=120.0)
    args = parser.parse_args()
    table = files()
    for name in args.names or list(table):
        with tempfile.TemporaryDirectory() as tmp:
            print(run(name, *table[name], Path(tmp), args.timeout), flush=True)


if __name__ == "__main__":
    main()
