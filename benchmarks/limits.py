"""Peak memory and time of the solver (and the weights) near the sample limit.

Run: ``/work/venv/bin/python benchmarks/limits.py [SAMPLES ...]``. Each size runs in its own
child process so its peak RSS (``resource.getrusage``) is its own; a size that takes longer
than ``--timeout`` seconds is stopped and reported as such. The numbers go in docs/limits.md.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time

import numpy as np

CHILD = r"""
import json, resource, sys, time
import numpy as np
from toonrig.core.config import Config
from toonrig.core.drawing import drawing_from_curves
from toonrig.core.geometry import apply, rigid
from toonrig.core.solver import solve
sys.path.insert(0, {here!r})
from limits import strokes
n_curves, k, weights = {n_curves}, {k}, {weights}
config = Config(samples_per_curve=k, adaptive_samples=False, iterations={iterations},
                max_samples=10**9)
ref = strokes(n_curves)
de = ref.copy()
left = ref[..., 0].mean(1) < 0.5 * (ref[..., 0].min() + ref[..., 0].max())
de[left] = apply(rigid(0.3, np.array([5.0, -3.0])), ref[left])
R, D = drawing_from_curves(ref), drawing_from_curves(de)
t0 = time.perf_counter()
result = solve(R, D, config)
t1 = time.perf_counter()
rss_solve = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
out = dict(samples=len(result.ref_samples), handles=result.n_handles, solve_s=t1 - t0,
           rss_solve_mb=rss_solve / 1024)
if weights:
    from toonrig.core.rig import build_rig
    build_rig(R, D, result, config)
    out["weights_s"] = time.perf_counter() - t1
    out["rss_total_mb"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(out))
"""


def strokes(n_curves: int) -> np.ndarray:
    """``n_curves`` short curved strokes on a square grid, ``(n, 4, 2)``, deterministic."""
    from toonrig.core.testing.drawings import grid_strokes

    return grid_strokes(n_curves, seed=1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("samples", nargs="*", type=int, default=[2000, 5000, 10000, 20000])
    parser.add_argument("--per-curve", type=int, default=8)
    parser.add_argument("--iterations", type=int, default=5)
    parser.add_argument("--timeout", type=float, default=900.0)
    parser.add_argument("--no-weights", action="store_true")
    args = parser.parse_args()
    here = str(__import__("pathlib").Path(__file__).parent)
    for samples in args.samples:
        code = CHILD.format(here=here, n_curves=samples // args.per_curve, k=args.per_curve,
                            weights=not args.no_weights, iterations=args.iterations)
        start = time.perf_counter()
        try:
            done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                                  timeout=args.timeout)
        except subprocess.TimeoutExpired:
            print(f"{samples:6d} samples: more than {args.timeout:.0f} s (stopped)", flush=True)
            continue
        if done.returncode != 0:
            print(f"{samples:6d} samples: failed: {done.stderr.strip().splitlines()[-1]}")
            continue
        got = json.loads(done.stdout.strip().splitlines()[-1])
        got["wall_s"] = time.perf_counter() - start
        print(f"{samples:6d} samples: " + ", ".join(
            f"{k} {v:.1f}" if isinstance(v, float) else f"{k} {v}" for k, v in got.items()),
            flush=True)


if __name__ == "__main__":
    main()
