"""Correctness of big solves whose answer is known sample by sample (issue 16).

``boy``: the 720-curve ``boy.svg`` of ``../shared/data/pose_animator`` against itself (every
sample should map to itself); ``2000``...: ``scale.py``'s strokes of that many samples per
frame, the left half turned by 0.3 rad and moved (each stroke sampled alike in both frames, so
every reference sample's true partner is the deformed sample of the same index).

Prints, per case: samples, handles, the share of reference samples whose correspondence is
exactly their true partner, the share within 2 % of the drawing's diagonal of it, the solve's
CPU seconds (in-process, imports excluded) and the peak RSS.

    python benchmarks/identity.py boy 2000 5000 --set coarse_samples=0
"""

from __future__ import annotations

import argparse
import json
import resource
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DATA = HERE.parent / ".." / "shared" / "data"


def drawings(case: str, config):  # type: ignore[no-untyped-def]
    from toonrig.core.drawing import drawing_from_curves
    from toonrig.core.geometry import apply, rigid
    from toonrig.core.svg.reader import read_svg

    if case == "boy":
        boy = read_svg(DATA / "pose_animator" / "boy.svg", config)
        return boy, boy
    sys.path.insert(0, str(HERE))
    from limits import strokes

    ref = strokes(int(case) // 8)
    de = ref.copy()
    left = ref[..., 0].mean(1) < 0.5 * (ref[..., 0].min() + ref[..., 0].max())
    de[left] = apply(rigid(0.3, np.array([5.0, -3.0])), ref[left])
    return drawing_from_curves(ref), drawing_from_curves(de)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("cases", nargs="*", default=["boy"])
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--json", type=Path)
    args = parser.parse_args(argv)
    from toonrig.core.config import Config
    from toonrig.core.solver.loop import solve

    sets = {}
    for item in args.set:
        key, value = item.split("=", 1)
        sets[key] = type(getattr(Config(), key))(value) if getattr(Config(), key) is not None \
            else float(value)
    rows = []
    for case in args.cases:
        config = Config(**{"max_samples": 10**9, **sets})
        if case != "boy":
            config = config.replace(samples_per_curve=8, adaptive_samples=False)
        ref, de = drawings(case, config)
        cpu = time.process_time()
        result = solve(ref, de, config)
        cpu = time.process_time() - cpu
        assert result is not None
        n = len(result.ref_samples)
        truth = np.arange(n)
        exact = float(np.mean(result.correspondence == truth))
        xy = result.def_samples.xy
        diag = float(np.linalg.norm(xy.max(0) - xy.min(0)))
        dist = np.linalg.norm(xy[result.correspondence] - xy[truth], axis=1)
        within = float(np.mean(dist <= 0.02 * diag))
        row = dict(case=case, samples=n, handles=int(len(result.handles)), exact=exact,
                   within_2pct=within, cpu=cpu,
                   peak_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                   stages={k: round(v, 2) for k, v in (result.cpu_timings or {}).items()})
        rows.append(row)
        print(f"{case:>6}  samples {n:6d}  handles {row['handles']:3d}  exact {exact:.3f}  "
              f"within 2% {within:.3f}  CPU {cpu:7.2f} s  peak {row['peak_mb']:.0f} MB  "
              f"{row['stages']}", flush=True)
    if args.json:
        args.json.write_text(json.dumps(rows, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
