"""Speed benchmark: seconds per solver stage, total and peak memory, by drawing size.

Run from a checkout (after ``pip install -e '.[test]'``)::

    python benchmarks/speed.py                    # 11, 26, 50, 100, 250, 500 curves
    python benchmarks/speed.py --sizes 26 250 --samples-per-curve 8
    python benchmarks/speed.py --files REF.svg DEF.svg   # a real pair as well

Each size runs in a fresh Python process so its peak resident memory is its own. Drawings are
synthetic characters: limbs made of 8 connected cubic curves (closed outlines), each limb moved
by its own rigid motion, then curve order shuffled and some curves reversed. The 26-curve row at
8 samples per curve is the thesis's "Man" (23.7 min per iteration in its C++).
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time

import numpy as np


def synthetic_character(n_curves: int, rng: np.random.Generator):
    """``(curves, part, limbs)``: ``n_curves`` cubics ``(n, 4, 2)`` in limbs of 8 connected
    cubics, ``part`` the limb of each curve."""
    curves, part = [], []
    per_limb = 8
    limbs = int(np.ceil(n_curves / per_limb))
    side = int(np.ceil(np.sqrt(limbs)))
    for k in range(limbs):
        centre = np.array([k % side, k // side], float) * 90.0
        radii = rng.uniform(12, 35, 2)
        angles = np.linspace(0, 2 * np.pi, per_limb + 1)
        wobble = 1 + 0.25 * rng.standard_normal(per_limb + 1)
        wobble[-1] = wobble[0]
        ring = np.stack([np.cos(angles) * radii[0], np.sin(angles) * radii[1]], 1)
        pts = centre + ring * wobble[:, None]
        for i in range(per_limb):
            a, b = pts[i], pts[i + 1]
            bend = rng.normal(0, 5, (2, 2))
            curves.append([a, a + (b - a) / 3 + bend[0], a + 2 * (b - a) / 3 + bend[1], b])
            part.append(k)
    return np.array(curves[:n_curves]), np.array(part[:n_curves]), limbs


def random_pose(curves, part, limbs: int, rng: np.random.Generator):
    """A posed copy of the character: each limb its own rigid motion, the curve order
    shuffled and some curves reversed (a :class:`~toonrig.core.drawing.Drawing`)."""
    from toonrig.core.drawing import drawing_from_curves
    from toonrig.core.geometry import apply, rigid

    motions = [rigid(rng.uniform(-0.7, 0.7), rng.normal(0, 10, 2),
                     pivot=curves[part == k].reshape(-1, 2).mean(0)) for k in range(limbs)]
    moved = np.stack([apply(motions[part[i]], c) for i, c in enumerate(curves)])
    moved = moved[rng.permutation(len(moved))]
    flip = rng.random(len(moved)) < 0.4
    moved[flip] = moved[flip][:, ::-1]
    return drawing_from_curves(moved)


def synthetic_pair(n_curves: int, seed: int = 0):
    """A reference and a deformed drawing with ``n_curves`` curves each."""
    from toonrig.core.drawing import drawing_from_curves

    rng = np.random.default_rng(seed)
    curves, part, limbs = synthetic_character(n_curves, rng)
    return drawing_from_curves(curves), random_pose(curves, part, limbs, rng)


def child(spec: dict) -> dict:
    """Run one solve and report its numbers (called in a fresh process)."""
    from toonrig.core.config import Config
    from toonrig.core.solver import solve

    config = Config(samples_per_curve=spec["samples_per_curve"])
    if spec.get("files"):
        from toonrig.core.svg import read_svg

        ref, dfm = (read_svg(path, config) for path in spec["files"])
    else:
        ref, dfm = synthetic_pair(spec["curves"])
    start = time.perf_counter()
    result = solve(ref, dfm, config)
    total = time.perf_counter() - start
    assert result is not None
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    return {
        "curves": ref.n_curves, "samples": len(result.ref_samples),
        "def_samples": len(result.def_samples), "handles": result.n_handles,
        "seconds": total, "peak_mb": peak_mb, "stages": result.timings,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--sizes", type=int, nargs="*", default=[11, 26, 50, 100, 250, 500])
    parser.add_argument("--samples-per-curve", type=int, default=8)
    parser.add_argument("--files", nargs=2, action="append", default=[], metavar=("REF", "DEF"))
    parser.add_argument("--json", help="also write the rows to this JSON file")
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.child:
        print(json.dumps(child(json.loads(args.child))))
        return 0
    specs = [{"curves": n, "samples_per_curve": args.samples_per_curve} for n in args.sizes]
    specs += [{"files": pair, "samples_per_curve": args.samples_per_curve} for pair in args.files]
    stages = ["sampling", "candidates", "forward", "reverse", "bidirectional", "refit"]
    print("| curves | samples (ref/def) | handles | " + " | ".join(stages)
          + " | total s | peak MB |")
    print("|---" * (6 + len(stages)) + "|")
    rows = []
    for spec in specs:
        out = subprocess.run([sys.executable, __file__, "--child", json.dumps(spec)],
                             capture_output=True, text=True, check=True)
        row = json.loads(out.stdout.strip().splitlines()[-1])
        rows.append(row)
        cells = " | ".join(f"{row['stages'].get(s, 0.0):.3f}" for s in stages)
        print(f"| {row['curves']} | {row['samples']}/{row['def_samples']} | {row['handles']} | "
              f"{cells} | {row['seconds']:.2f} | {row['peak_mb']:.0f} |", flush=True)
    if len(rows) >= 2:
        n = np.array([r["samples"] for r in rows if "files" not in r], float)
        t = np.array([r["seconds"] for r in rows if "files" not in r], float)
        if n.size >= 2:
            slope = np.polyfit(np.log(n), np.log(t), 1)[0]
            print(f"\ncost grows like samples^{slope:.2f} over this range")
    if args.json:
        with open(args.json, "w") as handle:
            json.dump(rows, handle, indent=1)
    return 0


if __name__ == "__main__":
    sys.exit(main())
