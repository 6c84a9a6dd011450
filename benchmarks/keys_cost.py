"""How the cost of one rig over N keys grows with N (issue 14 item 5).

Run from a checkout (after ``pip install -e '.[test]'``)::

    python benchmarks/keys_cost.py                       # 26 curves, 2 4 8 keys
    python benchmarks/keys_cost.py --curves 250 --keys 2 4

The drawings are the speed benchmark's synthetic characters (``benchmarks/speed.py``: limbs
of 8 connected cubics, each limb its own rigid motion, curve order shuffled and some curves
reversed), one independent random pose per key. For every N the script times, in CPU seconds of
this process (steadier than wall time on a shared machine), the whole many-key solve
(``solve_keys``: the pairwise solves plus the combine) and the weights (``build_key_rig``), and
reports the cost per pair: ``(solve + weights) / (N - 1)`` against the two-key rig (N = 2).
A small warm-up solve runs first, so one-off imports and compiled kernels are not charged to
the first row.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np


def synthetic_keys(n_curves: int, n_keys: int, seed: int = 0):
    """The reference and ``n_keys - 1`` posed keys of one synthetic character."""
    from speed import random_pose, synthetic_character

    from toonrig.core.drawing import drawing_from_curves

    rng = np.random.default_rng(seed)
    curves, part, limbs = synthetic_character(n_curves, rng)
    keys = [random_pose(curves, part, limbs, rng) for _ in range(n_keys - 1)]
    return drawing_from_curves(curves), keys


def measure(n_curves: int, n_keys: int, seed: int) -> dict[str, float]:
    from toonrig.core.config import DEFAULT_CONFIG
    from toonrig.core.rig import build_key_rig
    from toonrig.core.solver.keys import solve_keys

    reference, keys = synthetic_keys(n_curves, n_keys, seed)
    cpu, wall = time.process_time(), time.perf_counter()
    solved = solve_keys(reference, keys, DEFAULT_CONFIG)
    assert solved is not None
    solve_cpu = time.process_time() - cpu
    cpu2 = time.process_time()
    rig = build_key_rig(reference, keys, solved, DEFAULT_CONFIG)
    weights_cpu = time.process_time() - cpu2
    return {"curves": n_curves, "keys": n_keys, "handles": rig.n_handles,
            "pairwise_handles": list(solved.pairwise_handles),
            "solve_cpu": solve_cpu,
            "pairs_cpu": sum(sum(r.cpu_timings.values()) for r in solved.pairwise),
            "weights_cpu": weights_cpu, "wall": time.perf_counter() - wall}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--curves", type=int, default=26)
    parser.add_argument("--keys", type=int, nargs="*", default=[2, 4, 8])
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", help="also write the rows to this file")
    args = parser.parse_args()
    measure(11, 2, args.seed + 1)  # warm-up: imports and compiled kernels, not timed
    rows = [measure(args.curves, n, args.seed) for n in args.keys]
    base = None
    print("curves keys handles  solve_cpu  of_which_pairs  combine  weights  per_pair  ratio")
    for row in rows:
        total = row["solve_cpu"] + row["weights_cpu"]
        per_pair = total / (row["keys"] - 1)
        base = per_pair if base is None and row["keys"] == 2 else base
        combine = row["solve_cpu"] - row["pairs_cpu"]
        ratio = f"{per_pair / base:5.2f}" if base else "  -  "
        print(f"{row['curves']:6d} {row['keys']:4d} {row['handles']:7d} {row['solve_cpu']:10.2f} "
              f"{row['pairs_cpu']:15.2f} {combine:8.2f} {row['weights_cpu']:8.2f} "
              f"{per_pair:9.2f}  {ratio}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(rows, fh, indent=1)


if __name__ == "__main__":
    main()
